"""Trained (or linear) policies against the best open-loop gait on the same seeds and conditions, and the
closed-loop stride-map eigenvalues of policy + plant beside the open-loop gait's: the work of
``rhex-gym evaluate``, callable from Python.

A model spec is a run directory of ``rhex-gym train`` (its last checkpoint), of ``examples/rllib_ppo.py``
(its RLlib checkpoint), ``gait:NAME`` for a Table 3 gait as an open-loop policy, or ``control:lqr`` /
``control:library``."""

from __future__ import annotations

import hashlib
import math
import pathlib
import re
import sys
from collections.abc import Mapping, Sequence

import numpy as np

from rhex_gym import ConfigError
from rhex_gym.rl.config import CONDITIONS

METRICS = ("mean_speed", "speed_error", "return", "fall_rate", "recovery_strides", "cot")
# Metrics with an IQM and a bootstrap interval across seeds; the first two also over evaluation episodes.
IQM_METRICS = ("speed_error", "fall_rate", "return", "recovery_strides", "cot")
EPISODE_METRICS = ("speed_error", "fall_rate")
BEST_GAIT = "best_gait"
# Thresholds of the performance profile of the speed error (m/s); a fall exceeds every threshold.
PROFILE_TAUS = tuple(round(0.005 * i, 3) for i in range(61))


def load_model(spec: str):
    """``(policy, info)`` for a MODEL argument."""
    from rhex_gym.rl.policies import ConstantGait

    if spec.startswith("gait:"):
        pol = ConstantGait(spec[5:])
        return pol, {"kind": "open_loop", "gait": spec[5:], "env_kwargs": {}, "domain": None}
    if spec.startswith("control:") or spec == "lqr":
        from rhex_gym.rl.policies import from_spec

        pol = from_spec(spec)
        return pol, {"kind": "linear" if not pol.open_loop else "open_loop", "spec": spec, "env_kwargs": {},
                     "domain": None}
    run = pathlib.Path(spec)
    if (run / "rllib_run.json").exists():  # an RLlib checkpoint (examples/rllib_ppo.py)
        from rhex_gym.io import read_json
        from rhex_gym.rllib import load_run

        pol, info = load_run(run)
        meta = read_json(run / "rllib_run.json")
        # RLlib resets env runner w (0: the local one) of n envs with seed + n w, env i of it seed + n w + i:
        # the seeds below seed + n (runners + 1) (examples/rllib_ppo.py records runners and n).
        per, runners = int(meta.get("envs_per_runner") or 1), int(meta.get("env_runners") or 0)
        info["config_name"] = pathlib.Path(str(meta.get("train_config") or "")).stem or _strip_seed(run.name)
        info["config_sha256"] = _digest([str(meta.get("train_config")).encode(), repr(sorted(
            (meta.get("task_kwargs") or {}).items())).encode(), f"{per}/{runners}".encode()])
        info["train_seeds"] = train_seed_range(info.get("seed"), per * (runners + 1))
        return pol, info
    if not (run / "checkpoint.json").exists():
        raise ConfigError(f"{spec}: neither gait:NAME nor a run directory with checkpoint.json")
    try:
        import torch
    except ImportError:
        raise ConfigError("evaluating a trained model needs the sb3 extra: pip install 'rhex-gym[sb3]'") from None
    from rhex_gym.rl.config import CONDITIONS as ALL_CONDITIONS
    from rhex_gym.rl.config import DOMAIN_KEYS, MIXTURE, PERTURBATION_KEYS, ROUGH_KEYS
    from rhex_gym.rl.policies import SB3Policy
    from rhex_gym.rl.training import load_policy, run_config

    torch.set_num_threads(1)
    model, vecnorm, rec = load_policy(run)
    cfg = run_config(run)
    # The task of training without its condition: evaluation sets the condition.
    skip = (*DOMAIN_KEYS, *PERTURBATION_KEYS, *ROUGH_KEYS)
    env_kwargs = {k: v for k, v in cfg.env_kwargs.items() if k not in skip}
    dom = (cfg.raw.get("rhex_gym") or {}).get("domain")
    assert cfg.condition in (*ALL_CONDITIONS, MIXTURE)
    info = {"kind": "sb3", "run": str(run), "num_timesteps": rec["num_timesteps"], "seed": rec.get("seed"),
            "algo": rec.get("algo"), "env_kwargs": env_kwargs, "domain": str(run / dom) if dom else None,
            "wall_time_s": rec.get("wall_time_s")}
    # What groups the seeds of one training config (group_models) and what they trained on (check_seeds).
    info["config_name"] = pathlib.Path(str(rec.get("config") or "")).stem or _strip_seed(run.name)
    info["config_sha256"] = _config_digest(run, dom)
    info["train_seeds"] = train_seed_range(rec.get("seed"), cfg.n_envs)
    pol = SB3Policy(model, vecnorm, name=f"{rec.get('algo', 'ppo')}[{run.name}]")
    if cfg.residual is not None:
        from rhex_gym.rl.policies import from_spec
        from rhex_gym.rl.residual import ResidualPolicy

        info["residual"] = cfg.residual
        base = from_spec(cfg.residual["base"])
        pol = ResidualPolicy(base, pol, cfg.residual["scale"], name=f"{pol.name}+{base.name}")
    return pol, info


class SeedOverlapError(ConfigError):
    """Evaluation (or schedule calibration) episodes seeded like episodes a model was trained on."""


def train_seed_range(seed, n_envs: int) -> list[int] | None:
    """The reset seeds of a training run, ``[lo, hi)``: env i of its vector env is reset first with
    ``seed + i`` (``RHexSLIPVecEnv.seed``, rhex_gym/rl/training.py ``build_env``); its later episodes
    continue each env's own stream, not a new integer seed. None if the run records no seed."""
    return None if seed is None else [int(seed), int(seed) + int(n_envs)]


def _strip_seed(name: str) -> str:
    return re.sub(r"-seed\d+$", "", name)


def _digest(parts) -> str:
    h = hashlib.sha256()
    for b in parts:
        h.update(len(b).to_bytes(8, "little"))
        h.update(b)
    return h.hexdigest()


def _config_digest(run: pathlib.Path, domain: str | None) -> str:
    """SHA-256 of a run's config.yaml (and the domain file beside it): the same for every seed of one config
    (the seed is a flag of rhex-gym train, not in the file)."""
    parts = [(run / "config.yaml").read_bytes()]
    if domain and (run / domain).exists():
        parts.append((run / domain).read_bytes())
    return _digest(parts)


def check_seeds(models, ranges: Mapping[str, Sequence[int]]) -> None:
    """Raises :class:`SeedOverlapError` if any seed range of ``ranges`` (``name -> [lo, hi)``: the
    evaluation episodes, the schedule's calibration episodes) meets a model's training seeds
    (``info["train_seeds"]``), naming the model and both ranges. Baselines (gaits, linear controllers)
    were not trained on episodes."""
    for spec, _pol, info in models:
        tr = info.get("train_seeds")
        if tr is None:
            if info.get("kind") in ("sb3", "rllib"):
                raise SeedOverlapError(f"{spec}: its checkpoint records no training seed, so the evaluation seeds "
                                       "cannot be checked against it")
            continue
        for what, (lo, hi) in ranges.items():
            if lo < tr[1] and tr[0] < hi:
                raise SeedOverlapError(
                    f"{spec}: {what} seeds [{lo}, {hi}) overlap its training seeds [{tr[0]}, {tr[1]}); choose a "
                    f"--seed whose [seed, seed + 2 x episodes) (evaluation, then schedule calibration) misses them")


def group_key(spec: str, info: Mapping) -> tuple[str, str]:
    """``(kind, identity)`` of the group a model belongs to: the seeds of one training config (same
    config file and domain file) are one group; each baseline (a gait, a linear controller) is its own."""
    kind = info.get("kind", "")
    if kind in ("sb3", "rllib"):
        return kind, str(info.get("config_sha256") or info.get("run"))
    if spec.startswith("gait:"):
        return "gait", spec
    return "control", "control:lqr" if spec in ("lqr", "control:lqr") else spec


def group_models(models) -> list[dict]:
    """The models grouped by kind, in order of first appearance: ``{"label", "kind", "key", "models":
    [spec, ...], "index": [i, ...]}``. A model given twice is an error (it would count as two runs)."""
    groups: dict[tuple[str, str], dict] = {}
    seen: dict[str, str] = {}
    for i, (spec, _pol, info) in enumerate(models):
        where = str(pathlib.Path(info["run"]).resolve()) if info.get("run") else group_key(spec, info)[1]
        if where in seen:
            raise ConfigError(f"model {spec} is given twice (also as {seen[where]}); each run counts once")
        seen[where] = spec
        key = group_key(spec, info)
        if key not in groups:
            label = str(info.get("config_name") or key[1]) if key[0] in ("sb3", "rllib") else key[1]
            groups[key] = {"label": label, "kind": key[0], "key": key[1], "models": [], "index": []}
        groups[key]["models"].append(spec)
        groups[key]["index"].append(i)
    out = list(groups.values())
    labels = [g["label"] for g in out]
    for g in out:  # two configs of the same file name: told apart by their digest
        if labels.count(g["label"]) > 1 or g["label"] == BEST_GAIT:
            g["label"] = f"{g['label']}#{g['key'][:8]}"
    return out


def task_for(env_kwargs, target):
    """Task kwargs of the comparison: the run's (reward weights, ...) with the target range."""
    kw = {k: v for k, v in env_kwargs.items() if k != "target_speed"}
    kw["target_speed"] = target
    return kw


def mean_spread(values):
    xs = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    if not xs:
        return None, None
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
    return m, sd


def paired(a, b):
    """Fraction of the episodes in which ``b`` fell that ``a`` survived (None if ``b`` never fell)."""
    idx = [i for i, f in enumerate(b["fell_by_episode"]) if f]
    return sum(not a["fell_by_episode"][i] for i in idx) / len(idx) if idx else None


def load_models(specs) -> list[tuple[str, object, dict]]:
    """``(spec, policy, info)`` for each model spec."""
    return [(spec, *load_model(spec)) for spec in specs]


def check_conditions(conditions) -> list[str]:
    bad = [c for c in conditions if c not in CONDITIONS]
    if bad:
        raise ConfigError(f"unknown conditions {bad}; allowed: {', '.join(CONDITIONS)}")
    return list(conditions)


def evaluation_seeds(seed: int, episodes: int) -> dict[str, list[int]]:
    """The seed ranges ``[lo, hi)`` of a comparison: its evaluation episodes (the same for every policy)
    and, after them, the nominal episodes that calibrate the best-gait schedule (kept apart so that no
    policy, the schedule included, is fitted on the episodes it is scored on)."""
    return {"evaluation": [seed, seed + episodes], "schedule calibration": [seed + episodes, seed + 2 * episodes]}


def compare(models, conditions, target, domain, episodes: int, strides: int, seed: int, threads: int = 1,
            progress: bool = True, reps: int | None = None, bootstrap_seed: int = 0) -> tuple[object, list[dict], dict]:
    """``(schedule, rows, summary)``: each model (``(spec, policy, info)`` of :func:`load_models`) and the best
    open-loop gait schedule for ``target`` evaluated in each condition on the same seeds (checked disjoint
    from every model's training seeds); ``summary`` per condition: per group of models (:func:`group_models`;
    the best gait is one more) the IQM across its runs with bootstrap intervals and a performance profile
    (:func:`group_summary`), and the keys of one group (the first model's): ``policy`` (mean and sd across
    its models), ``per_model``, the paired fall comparisons against the best gait."""
    from tqdm import tqdm

    from rhex_gym.rl import aggregate as A
    from rhex_gym.rl import eval as E
    from rhex_gym.rl.baselines import best_schedule, measure_gait_speeds
    from rhex_gym.rl.config import condition_kwargs
    from rhex_gym.rl.policies import TABLE3_GAITS

    check_conditions(conditions)
    A.rliable()  # the missing extra named before any episode runs
    reps = A.DEFAULT_REPS if reps is None else reps
    groups = group_models(models)
    seeds = evaluation_seeds(seed, episodes)
    check_seeds(models, seeds)
    label_of = {i: g["label"] for g in groups for i in g["index"]}
    info0 = models[0][2]
    task = task_for(info0["env_kwargs"], target)
    nominal = measure_gait_speeds(TABLE3_GAITS, episodes, strides, seeds["schedule calibration"][0], target, threads)
    schedule = best_schedule(nominal)
    bar = tqdm(total=len(conditions) * (len(models) + 1), desc="evaluate", unit="run", file=sys.stderr,
               disable=not progress, dynamic_ncols=True)
    rows = []
    for c in conditions:
        kw = {**task, **condition_kwargs(domain, c)}
        s, ep = E.evaluate(schedule, kw, episodes, seed, strides, threads)
        rows.append({"policy": BEST_GAIT, "condition": c, "group": BEST_GAIT, **s, **_by_episode(ep)})
        bar.update()
        for i, (spec, pol, _inf) in enumerate(models):
            s, ep = E.evaluate(pol, {**kw, **getattr(pol, "start_kwargs", {})}, episodes, seed, strides, threads)
            rows.append({"policy": pol.name, "condition": c, "model": spec, "group": label_of[i], **s,
                         **_by_episode(ep)})
            bar.update()
    bar.close()
    summary = {}
    first = groups[0]["label"]
    for c in conditions:
        gait_row = next(r for r in rows if r["condition"] == c and r["policy"] == BEST_GAIT)
        pol_rows = [r for r in rows if r["condition"] == c and r["policy"] != BEST_GAIT]
        mine = [r for r in pol_rows if r["group"] == first]
        summary[c] = {
            # The first model's group only: models of different kinds are never averaged together.
            "policy_group": first,
            "policy": {m: mean_spread([r[m] for r in mine]) for m in METRICS},
            "best_gait": {m: (gait_row[m], 0.0) for m in METRICS},
            "per_model": {r["model"]: {m: r[m] for m in METRICS} for r in pol_rows},
            # Paired on the same seeds: of the episodes in which the best gait fell, the fraction the policy
            # survived (and the reverse), per model.
            "survived_where_gait_fell": mean_spread([paired(r, gait_row) for r in mine]),
            "fell_where_gait_survived": mean_spread([paired(gait_row, r) for r in mine]),
            "groups": {BEST_GAIT: group_summary([gait_row], gait_row, c, BEST_GAIT, reps, bootstrap_seed)},
        }
        for g in groups:
            grows = [r for r in pol_rows if r["group"] == g["label"]]
            summary[c]["groups"][g["label"]] = group_summary(grows, gait_row, c, g["label"], reps, bootstrap_seed)
    return schedule, rows, summary


def _by_episode(ep: list[dict]) -> dict:
    return {"fell_by_episode": [e["fell"] for e in ep], "speed_error_by_episode": [e["speed_error"] for e in ep]}


def episode_matrix(rows: list[dict], metric: str) -> np.ndarray:
    """``(episodes, runs)`` of a per-episode metric: ``fall_rate`` (1 if it fell), ``speed_error``, or
    ``speed_error_or_fall`` (the speed error, +inf for an episode that fell: the score of the profiles)."""
    cols = []
    for r in rows:
        fell = np.asarray(r["fell_by_episode"], dtype=np.float64)
        err = np.array([np.nan if v is None else v for v in r["speed_error_by_episode"]], dtype=np.float64)
        cols.append({"fall_rate": fell, "speed_error": err,
                     "speed_error_or_fall": np.where(fell > 0, np.inf, err)}[metric])
    return np.stack(cols, axis=1)


def group_summary(rows: list[dict], gait_row: dict, condition: str, label: str, reps: int, seed: int) -> dict:
    """One group's statistics in one condition: per metric of :data:`IQM_METRICS` the IQM across its runs
    with a stratified bootstrap 95% interval over runs (``ci95``), mean, sd and the per-run values; for
    :data:`EPISODE_METRICS` also ``episode_ci95`` (episodes resampled within each run); the performance
    profile of the speed error (falls exceed every threshold); the paired fall comparison against the
    best gait (mean across runs)."""
    from rhex_gym.rl import aggregate as A

    out: dict = {"models": [r.get("model", BEST_GAIT) for r in rows], "n_runs": len(rows), "metrics": {}}
    for m in IQM_METRICS:
        st = A.seed_interval([r[m] for r in rows], reps, A.stream_seed(seed, condition, label, m))
        if m in EPISODE_METRICS:
            st["episode_ci95"] = A.episode_interval(episode_matrix(rows, m), reps,
                                                    A.stream_seed(seed, condition, label, m, "episodes"))
        out["metrics"][m] = st
    scores = episode_matrix(rows, "speed_error_or_fall")
    prof = A.profile(scores, PROFILE_TAUS, reps, A.stream_seed(seed, condition, label, "profile"))
    out["profile"] = {"score": "speed_error_or_fall", **prof}
    out["survived_where_gait_fell"] = mean_spread([paired(r, gait_row) for r in rows])[0]
    out["fell_where_gait_survived"] = mean_spread([paired(gait_row, r) for r in rows])[0]
    return out


def eigen_comparison(models, schedule, targets, threads: int = 1) -> list[dict]:
    """Per target speed and model: the closed-loop stride-map eigenvalues of policy + plant, beside the
    open-loop gait's, ``rhex-gym analyze``'s and, for a linear design, its prediction eig(A - B K)."""
    from rhex_gym import analysis
    from rhex_gym.rl.eigen import closed_loop_eigenvalues
    from rhex_gym.rl.policies import ConstantGait

    info0 = models[0][2]
    eig = []
    for t in targets:
        gait = schedule.gait_for(t)
        gp = ConstantGait(gait)
        ol = closed_loop_eigenvalues(gp, {**task_for(info0["env_kwargs"], t), **gp.start_kwargs}, num_threads=threads)
        an = analysis.analyze(gait)["eigenvalues_abs"]
        for _spec, pol, _inf in models:
            cl = closed_loop_eigenvalues(pol, {**task_for(_inf["env_kwargs"], t), **getattr(pol, "start_kwargs", {})},
                                         num_threads=threads)
            e = {"target": t, "policy": pol.name, "gait": gait, "closed_loop": cl, "open_loop": ol, "analyze_abs": an}
            if hasattr(pol, "design_for") and not pol.open_loop:
                # The linear design's prediction, eig(A - B K) of the augmented map at the scheduled gait.
                d = pol.design_for(t)
                e["predicted_abs"] = sorted((math.hypot(*c) for c in d["closed_loop"]), reverse=True)
                e["design_speed"] = d["speed"]
            eig.append(e)
    return eig
