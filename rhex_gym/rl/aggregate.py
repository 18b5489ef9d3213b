"""Aggregate statistics across training seeds as RL papers report them (Agarwal et al., NeurIPS 2021, "Deep
RL at the edge of the statistical precipice"), computed with ``rliable`` (the ``eval`` extra):

- the interquartile mean (IQM: the 25% trimmed mean) across runs of each run's mean over its evaluation
  episodes, with a stratified bootstrap 95% confidence interval over runs (what another set of training
  seeds would give);
- beside it, a bootstrap interval over the evaluation episodes (resampled within each run), the
  uncertainty left for a group of one run (a deterministic baseline has no training seeds);
- performance profiles: the fraction of evaluation episodes whose score exceeds a threshold tau, with
  bootstrap bands over the episodes.

Every bootstrap is seeded: rliable 1.2's ``StratifiedBootstrap`` draws its resamples from NumPy's global
generator (its ``random_state`` argument does not reach ``update_indices``), so each interval is computed
with the global generator seeded from a base seed and the interval's name (:func:`stream_seed`), and the
caller's global state restored afterwards. Two calls with the same inputs give the same intervals, and an
interval does not depend on which other groups or metrics are computed beside it."""

from __future__ import annotations

import contextlib
import warnings
import zlib
from collections.abc import Iterator, Sequence

import numpy as np

from rhex_gym import ConfigError

CONFIDENCE = 0.95
DEFAULT_REPS = 2000  # bootstrap resamples per interval (rliable's default for profiles)
TRIM = 0.25  # the IQM's cut at each end


def rliable():
    """``(library, metrics)`` of rliable, or a ConfigError naming the extra that installs it."""
    try:
        from rliable import library, metrics
    except ImportError:
        raise ConfigError("the IQM, stratified bootstrap intervals and performance profiles of rhex-gym evaluate "
                          "need rliable: pip install 'rhex-gym[eval]' (or pip install 'rliable>=1.2')") from None
    return library, metrics


def stream_seed(base: int, *names: object) -> int:
    """A seed for one interval: the base seed and the interval's names (condition, group, metric) hashed
    by CRC-32, stable across processes (unlike ``hash``)."""
    key = "/".join(str(n) for n in names).encode()
    return (int(base) * 1_000_003 + zlib.crc32(key)) % 2**32


@contextlib.contextmanager
def seeded_global_numpy(seed: int) -> Iterator[None]:
    """NumPy's global generator seeded for the block, the caller's state restored after it."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def iqm(values: Sequence[float] | np.ndarray) -> float:
    """The interquartile mean (rliable's ``aggregate_iqm``: scipy's 25% trimmed mean) of the values."""
    _, metrics = rliable()
    return float(metrics.aggregate_iqm(np.asarray(values, dtype=np.float64)))


def _finite(values) -> np.ndarray:
    x = np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    return x[np.isfinite(x)]


def seed_interval(per_run: Sequence[float | None], reps: int, seed: int) -> dict:
    """IQM across runs of the per-run values, its stratified bootstrap 95% interval over runs, and the
    runs' mean and sample standard deviation. Runs without a value (None, NaN) are left out and counted."""
    library, metrics = rliable()
    x = _finite(per_run)
    out = {"n_runs": int(x.size), "n_missing": len(per_run) - int(x.size), "per_run": x.tolist()}
    if x.size == 0:
        return {**out, "iqm": None, "ci95": [None, None], "mean": None, "sd": None}
    scores = x[:, None]  # (runs, tasks): one task per condition
    if x.size == 1:  # every resample of one run is that run: the interval is the point, no bootstrap needed
        v = float(x[0])
        return {**out, "iqm": v, "ci95": [v, v], "mean": v, "sd": 0.0}
    with seeded_global_numpy(seed):
        point, ci = library.get_interval_estimates({"g": scores}, lambda s: np.array([metrics.aggregate_iqm(s)]),
                                                   reps=reps, confidence_interval_size=CONFIDENCE)
    return {**out, "iqm": float(point["g"][0]), "ci95": [float(ci["g"][0, 0]), float(ci["g"][1, 0])],
            "mean": float(x.mean()), "sd": float(x.std(ddof=1)) if x.size > 1 else 0.0}


def episode_interval(per_episode: np.ndarray, reps: int, seed: int) -> list[float | None]:
    """Bootstrap 95% interval of the IQM across runs of each run's episode mean, the episodes resampled
    within each run (``per_episode``: ``(episodes, runs)``, NaN for an episode without a value)."""
    library, _ = rliable()
    m = np.asarray(per_episode, dtype=np.float64)
    keep = ~np.all(np.isnan(m), axis=0)
    m = m[:, keep]
    if m.size == 0:
        return [None, None]

    def stat(s: np.ndarray) -> np.ndarray:
        with warnings.catch_warnings():  # a resample whose episodes of a run are all NaN: that run is left out
            warnings.simplefilter("ignore", RuntimeWarning)
            runs = np.nanmean(s, axis=0)
        runs = runs[np.isfinite(runs)]
        return np.array([_trim_mean(runs) if runs.size else np.nan])

    with seeded_global_numpy(seed):
        _, ci = library.get_interval_estimates({"g": m}, stat, reps=reps, confidence_interval_size=CONFIDENCE)
    lo, hi = float(ci["g"][0, 0]), float(ci["g"][1, 0])
    return [lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None]


def _trim_mean(x: np.ndarray) -> float:
    from scipy.stats import trim_mean

    return float(trim_mean(x, TRIM))


def profile(per_episode: np.ndarray, taus: Sequence[float], reps: int, seed: int) -> dict:
    """Performance profile: for each tau, the fraction of all episodes (of all runs) whose score exceeds
    tau, and its bootstrap 95% band, the episodes resampled within each run (``per_episode``:
    ``(episodes, runs)``; an episode scored +inf exceeds every tau)."""
    library, _ = rliable()
    m = np.asarray(per_episode, dtype=np.float64)
    tau = np.asarray(taus, dtype=np.float64)

    def fractions(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        return np.mean(s[..., None] > t, axis=(0, 1))

    with seeded_global_numpy(seed):
        prof, cis = library.create_performance_profile({"g": m}, tau, custom_profile_func=fractions, reps=reps,
                                                       confidence_interval_size=CONFIDENCE)
    return {"tau": tau.tolist(), "fraction": prof["g"].tolist(), "lo": cis["g"][0].tolist(),
            "hi": cis["g"][1].tolist()}
