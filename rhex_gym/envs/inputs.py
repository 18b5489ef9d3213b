"""Checks of the values a user hands the envs (kwargs, seeds, indices, reset options): each returns the
value as the core wants it or raises :class:`rhex_gym.ConfigError` naming the field, the value and what
is allowed. Python would otherwise misread some silently: a string is a sequence (``"15"`` the pair
``(1, 5)``), any object is truthy, and ``int(1.5)`` is 1."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rhex_gym import ranges, schema
from rhex_gym._rhex import ConfigError


def real(value: Any) -> float | None:
    """``value`` as a float if it is a real number (Python's or NumPy's, or a 0-d NumPy array of ints or
    floats; not a bool, not a string), else None. An int too large for a float gives inf."""
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iuf":
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def number(name: str, value: Any) -> float:
    """A finite real number, as a float."""
    v = real(value)
    if v is None:
        raise ConfigError(f"{name} = {value!r} must be a number (int or float)")
    if not math.isfinite(v):
        raise ConfigError(f"{name} = {value!r} must be finite")
    return v


def _pair(value: Any) -> tuple[float | None, float | None] | None:
    """The two entries of a list, tuple or 1-d array of length 2 as reals (None where not a real)."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        return None
    if isinstance(value, np.ndarray) and value.ndim != 1:
        return None
    if len(value) != 2:
        return None
    return real(value[0]), real(value[1])


def _checked_pair(name: str, value: Any, expected: str) -> list[float]:
    p = _pair(value)
    if p is None or p[0] is None or p[1] is None:
        raise ConfigError(f"{name} = {value!r} must be {expected}")
    if not (math.isfinite(p[0]) and math.isfinite(p[1])):
        raise ConfigError(f"{name} = {value!r} must be finite")
    return [p[0], p[1]]


def pair(name: str, value: Any) -> tuple[float, float]:
    """A ``(lo, hi)`` pair of finite numbers (the caller checks their order and range)."""
    lo, hi = _checked_pair(name, value, "a (lo, hi) pair of numbers")
    return lo, hi


def number_or_pair(name: str, value: Any, symmetric: bool = False) -> list[float]:
    """A kwarg given as a number or a ``(lo, hi)`` pair, as the core's ``[lo, hi]``; with ``symmetric`` a
    number ``m`` is the magnitude ``[-m, m]``, otherwise a fixed value ``[v, v]``."""
    v = real(value)
    if v is None:
        return _checked_pair(name, value, "a number or a (lo, hi) pair of numbers")
    if not math.isfinite(v):
        raise ConfigError(f"{name} = {value!r} must be finite")
    return [-abs(v), abs(v)] if symmetric else [v, v]


def flag(name: str, value: Any) -> bool:
    """``True`` or ``False`` (NumPy's bool too); any other value would be read by its truthiness."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"{name} = {value!r} must be True or False")
    return bool(value)


def integer(name: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """An int (Python's or NumPy's; not a bool, not a float such as 1.5 or 2.0) within ``[lo, hi]``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"{name} = {value!r} must be an int")
    return ranges.check(name, int(value), -math.inf if lo is None else lo, math.inf if hi is None else hi)


def seed(name: str, value: Any) -> int | None:
    """A seed: None or an int >= 0 (NumPy's too), as Gymnasium's ``reset(seed=...)`` takes it."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) or value < 0:
        raise ConfigError(f"{name} = {value!r} must be None or an int >= 0")
    return int(value)


def seed_list(value: Any, num_envs: int) -> list[int | None]:
    """A vector env's ``reset(seed=...)`` given as a list (tuple, array) of one seed per env."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ConfigError(
            f"seed = {value!r} must be None, an int >= 0 or a list of {num_envs} seeds (each None or an int >= 0)"
        )
    seeds = list(value)
    if len(seeds) != num_envs:
        raise ConfigError(f"seed: a list of {len(seeds)} seeds for num_envs = {num_envs}")
    return [seed(f"seed[{i}]", s) for i, s in enumerate(seeds)]


#: Reset options the core takes as numbers: the target speed and the numeric domain keys (the core's
#: schema; ``lo_rule`` is a rule name, which the core checks).
NUMERIC_OPTIONS: tuple[str, ...] = ("target_speed", *(k for k in schema.names("domain") if k != "lo_rule"))


def reset_options(options: Any) -> dict[str, Any] | None:
    """The reset options as the core takes them (None if there are none): a dict with str keys whose
    numeric entries are numbers or None (the core names unknown keys and checks the ranges)."""
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise ConfigError(f"options = {options!r} must be a dict")
    for key, v in options.items():
        if not isinstance(key, str):
            allowed = ", ".join((*NUMERIC_OPTIONS, "lo_rule"))
            raise ConfigError(f"options: key {key!r} must be a str; allowed: {allowed}")
        if key in NUMERIC_OPTIONS and v is not None and real(v) is None:
            raise ConfigError(f"options[{key!r}] = {v!r} must be a number (int or float)")
    return dict(options) if options else None
