"""Action and observation spaces of RHexSLIP-v0, and the normalised <-> physical action maps.

An action is a point of ``Box(-1, 1, (6,), float32)``, mapped affinely onto physical clock and PD
parameters ``(t_c, duty, phi_s, phi_o, k_p, k_d)`` within per-field bounds (``action_bounds``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any, Union

import numpy as np
from gymnasium import spaces

from rhex_gym._rhex import ActionError, BatchSim, ConfigError, limits, presets, task_defaults_json
from rhex_gym._rhex import observation_bounds as core_observation_bounds
from rhex_gym.envs import inputs

#: The six action fields, in action order (the core's gait order).
ACTION_NAMES: tuple[str, ...] = ("t_c", "duty", "phi_s", "phi_o", "k_p", "k_d")

#: Units of the action fields, for docs and error messages.
ACTION_UNITS: dict[str, str] = {
    "t_c": "s",
    "duty": "1",
    "phi_s": "rad",
    "phi_o": "rad",
    "k_p": "V/rad",
    "k_d": "V s/rad",
}

#: Default physical range of each action field: Table 3's gaits with margin on both sides.
DEFAULT_ACTION_BOUNDS: dict[str, tuple[float, float]] = {
    "t_c": (0.2, 1.0),
    "duty": (0.2, 0.8),
    "phi_s": (0.3, 1.2),
    "phi_o": (-0.4, 0.4),
    "k_p": (5.0, 60.0),
    "k_d": (0.1, 2.5),
}

# What the core accepts, read from it (src/params.rs GAIT_BOUNDS, src/task.rs).
_LIMITS = limits()
#: The core's task spec with every default (src/task.rs `TaskSpec::default`).
TASK_DEFAULTS: dict[str, Any] = json.loads(task_defaults_json())
#: Strides before an episode is truncated, by default: the core's `task.max_strides`.
MAX_EPISODE_STEPS: int = TASK_DEFAULTS["max_strides"]
_CORE_GAIT_LIMITS: dict[str, tuple[float, float]] = {k: (lo, hi) for k, (lo, hi) in _LIMITS["gait"].items()}

#: Positions of the gait in force (the six action fields) in the observation, by name.
GAIT_IN_OBS: list[int] = [BatchSim.obs_names.index(name) for name in ACTION_NAMES]

GaitLike = Union[str, Mapping[str, float], Sequence[float], np.ndarray]


def action_bounds(bounds: Mapping[str, Sequence[float]] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Physical ``(low, high)`` float64 arrays of the six action fields.

    ``bounds`` overrides some fields of :data:`DEFAULT_ACTION_BOUNDS` (``{"t_c": (0.3, 0.9)}``); each range
    must have ``lo < hi`` and lie inside what the core accepts.
    """
    merged = dict(DEFAULT_ACTION_BOUNDS)
    if bounds is not None and not isinstance(bounds, Mapping):
        raise ConfigError(
            f"action_bounds = {bounds!r} must be None or a dict of (lo, hi) pairs by field ({', '.join(ACTION_NAMES)})"
        )
    for name, rng in (bounds or {}).items():
        if name not in merged:
            raise ConfigError(f"action_bounds: unknown field {name!r}; allowed: {', '.join(ACTION_NAMES)}")
        merged[name] = inputs.pair(f"action_bounds.{name}", rng)
    low = np.empty(6)
    high = np.empty(6)
    for i, name in enumerate(ACTION_NAMES):
        lo, hi = merged[name]
        c_lo, c_hi = _CORE_GAIT_LIMITS[name]
        if not (math.isfinite(lo) and math.isfinite(hi) and c_lo <= lo < hi <= c_hi):
            raise ConfigError(f"action_bounds.{name} = ({lo}, {hi}) must have lo < hi inside [{c_lo}, {c_hi}]")
        low[i], high[i] = lo, hi
    return low, high


def _bounds_arrays(bounds: Mapping[str, Sequence[float]] | tuple[np.ndarray, np.ndarray] | None):
    if isinstance(bounds, tuple) and len(bounds) == 2 and isinstance(bounds[0], np.ndarray):
        return bounds
    return action_bounds(bounds)  # type: ignore[arg-type]


def float_actions(action: Any, name: str = "action") -> np.ndarray:
    """``action`` as a float64 array in native byte order: ints or floats of any width and byte order
    (a big-endian array too); strings, complex numbers and bools raise :class:`rhex_gym.ActionError`
    naming the dtype (NumPy would parse a string, drop an imaginary part, read a bool as 0 or 1)."""
    try:
        a = np.asarray(action)
    except (ValueError, TypeError):  # a ragged list
        raise ActionError(f"{name} must be an array of numbers; got {type(action).__name__} {action!r}") from None
    if a.dtype.kind in "fiu":
        return a.astype(np.float64, copy=False)
    if a.dtype.kind == "O":  # e.g. a list holding None, which becomes NaN and fails the finite check
        try:
            return a.astype(np.float64)
        except (ValueError, TypeError):
            pass
    raise ActionError(f"{name} must hold ints or floats (any width or byte order); got dtype {a.dtype}")


def action_to_physical(
    action: Any, bounds: Mapping[str, Sequence[float]] | tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """Maps normalised actions (shape ``(6,)`` or ``(N, 6)``) to physical gaits (float64, same shape).

    Values outside ``[-1, 1]`` are clipped to it (a policy's Gaussian samples routinely overshoot);
    NaN or inf raises :class:`rhex_gym.ActionError`.
    """
    low, high = _bounds_arrays(bounds)
    a = float_actions(action)
    if a.shape[-1:] != (6,) or a.ndim not in (1, 2):
        raise ActionError(f"action must have shape (6,) or (N, 6); got shape {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        idx = tuple(int(v) for v in np.argwhere(bad)[0])
        field = ACTION_NAMES[idx[-1]]
        where = f"action[{idx[0]}].{field}" if a.ndim == 2 else f"action.{field}"
        raise ActionError(f"{where} = {a[idx]} must be finite")
    # np.clip as minimum(maximum()): the same values (no NaN gets here), at half the cost for one env.
    a = np.minimum(np.maximum(a, -1.0), 1.0)
    # The final clip removes the rounding of the affine map, so a = +-1 lands exactly on a bound.
    g = low + (a + 1.0) * 0.5 * (high - low)
    return np.minimum(np.maximum(g, low, out=g), high, out=g)


def single_action_to_physical(action: Sequence[float], low: Sequence[float], high: Sequence[float]) -> list[float]:
    """:func:`action_to_physical` for one action given as six floats, with ``low``/``high`` as floats.

    Plain Python, the same arithmetic in the same order, so the gait is bit-identical; for one env,
    numpy's cost per call made its ten array operations the largest Python cost of a step (issue 12).
    """
    out = []
    for name, v, lo, hi in zip(ACTION_NAMES, action, low, high):
        if not math.isfinite(v):
            raise ActionError(f"action.{name} = {v} must be finite")
        v = -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)
        g = lo + (v + 1.0) * 0.5 * (hi - lo)
        out.append(lo if g < lo else (hi if g > hi else g))
    return out


def _preset_gait(name: str) -> np.ndarray:
    for p in presets():
        if p["name"] == name:
            return np.array([p[k] for k in ACTION_NAMES], dtype=np.float64)
    names = ", ".join(p["name"] for p in presets())
    raise ActionError(f"unknown preset gait {name!r}; presets: {names}")


def physical_gait(gait: GaitLike) -> np.ndarray:
    """A gait as a float64 array ``(6,)`` (or ``(N, 6)``): from a preset name, a mapping with the six
    fields (extra keys such as a preset's ``name`` are ignored) or an array-like."""
    if isinstance(gait, str):
        return _preset_gait(gait)
    if isinstance(gait, Mapping):
        missing = [k for k in ACTION_NAMES if k not in gait]
        if missing:
            raise ActionError(f"gait is missing {', '.join(missing)}; a gait has {', '.join(ACTION_NAMES)}")
        values = [inputs.real(gait[k]) for k in ACTION_NAMES]
        for k, v in zip(ACTION_NAMES, values):
            if v is None:
                raise ActionError(f"gait.{k} = {gait[k]!r} must be a number (int or float)")
        return np.array(values, dtype=np.float64)
    g = np.asarray(gait, dtype=np.float64)
    if g.shape[-1:] != (6,) or g.ndim not in (1, 2):
        raise ActionError(f"gait must have shape (6,) or (N, 6); got shape {g.shape}")
    return g


def physical_to_action(
    gait: GaitLike, bounds: Mapping[str, Sequence[float]] | tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """The normalised action (float32) of a physical gait: a preset name (``"jogging"``), a mapping with
    the six fields, or an array ``(6,)`` / ``(N, 6)``. A gait outside the bounds raises
    :class:`rhex_gym.ActionError` (it has no action; clipping it would silently change the gait)."""
    low, high = _bounds_arrays(bounds)
    g = physical_gait(gait)
    bad = ~(np.isfinite(g) & (g >= low) & (g <= high))
    if bad.any():
        idx = tuple(int(v) for v in np.argwhere(bad)[0])
        f = idx[-1]
        raise ActionError(f"gait.{ACTION_NAMES[f]} = {g[idx]} is outside the action bounds [{low[f]}, {high[f]}]")
    a = 2.0 * (g - low) / (high - low) - 1.0
    return np.clip(a, -1.0, 1.0).astype(np.float32)


def action_space() -> spaces.Box:
    """``Box(-1, 1, (6,), float32)``."""
    return spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)


def observation_bounds(low: np.ndarray, high: np.ndarray, leg_length: float) -> dict[str, tuple[float, float]]:
    """Bounds of each observation entry, by name, for action bounds ``(low, high)`` and rest leg length:
    the core's (``src/spaces.rs``), which hold for any task and reset options the core accepts (so the
    space never changes after construction). Speeds, heights and foot offsets get generous physical
    limits, to which the envs clip."""
    return dict(core_observation_bounds(low.tolist(), high.tolist(), float(leg_length)))


def observation_space(low: np.ndarray, high: np.ndarray, leg_length: float, sim: Any = None) -> spaces.Box:
    """The float32 observation Box in the core's order (``BatchSim.obs_names``; for a ``sim``, its
    ``observation_names``: under the pitching body ``pitch`` and ``pitch_rate`` follow, with the bounds
    ``sim.extra_obs_bounds``)."""
    b = observation_bounds(low, high, leg_length)
    names = list(BatchSim.obs_names)
    if sim is not None:
        b.update(sim.extra_obs_bounds)
        names = list(sim.observation_names)
    lo = np.array([b[n][0] for n in names], dtype=np.float32)
    hi = np.array([b[n][1] for n in names], dtype=np.float32)
    return spaces.Box(lo, hi, dtype=np.float32)
