"""One range check for the Python fronts (the env inputs, the training and sweep configs, the CLI's flags,
the file checks of checkpoints and atlases): an interval and a value written as the core writes them
(``src/error.rs``, ``check_range`` and ``readable``), so that a value Python refuses reads like one the
core refuses: ``field = value is outside the allowed range [lo, hi]``, an open end as ``(`` or ``)``, an
infinite end always open."""

from __future__ import annotations

import math
import numbers
from typing import Any

from rhex_gym._rhex import ConfigError


def readable(v: Any) -> str:
    """A number as the core shows it: an int in full; a float in its shortest exact form, plain
    (``0.00001``, ``10``) where that is short and in exponent form (``1e300``, ``1.5e-14``) outside
    ``1e-5 <= |v| < 1e9``; ``inf``, ``-inf``, ``NaN``."""
    if isinstance(v, numbers.Integral) and not isinstance(v, bool):
        return str(int(v))
    f = float(v)
    if math.isnan(f):
        return "NaN"
    if math.isinf(f):
        return "inf" if f > 0 else "-inf"
    mantissa, _, exp = repr(f).partition("e")  # repr: the shortest digits that read back as f
    digits = mantissa.lstrip("-").replace(".", "")
    point = mantissa.lstrip("-").find(".")
    point = len(mantissa.lstrip("-")) if point < 0 else point
    e10 = point + (int(exp) if exp else 0)  # f = 0.DIGITS * 10**e10
    lead = len(digits) - len(digits.lstrip("0"))
    digits, e10 = digits.strip("0") or "0", e10 - lead
    sign = "-" if math.copysign(1.0, f) < 0 else ""
    if f != 0 and not 1e-5 <= abs(f) < 1e9:
        tail = f".{digits[1:]}" if len(digits) > 1 else ""
        return f"{sign}{digits[0]}{tail}e{e10 - 1}"
    if digits == "0":
        return "0" if not sign else "-0"
    if e10 <= 0:
        return f"{sign}0.{'0' * -e10}{digits}"
    if e10 >= len(digits):
        return f"{sign}{digits}{'0' * (e10 - len(digits))}"
    return f"{sign}{digits[:e10]}.{digits[e10:]}"


def interval(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> str:
    """``[lo, hi]``, ``(lo, hi]``, ...; an infinite end is open: ``[1, inf)``."""
    left = "(" if lo_open or lo == -math.inf else "["
    right = ")" if hi_open or hi == math.inf else "]"
    return f"{left}{readable(lo)}, {readable(hi)}{right}"


def inside(v: float, lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> bool:
    """``v`` is finite and in the interval (the core's test)."""
    if isinstance(v, numbers.Integral):  # exact: a 20-digit int is not rounded to a float first
        return (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    return math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)


def outside(field: str, shown: str, lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> str:
    """The message for a value out of range: ``{field} = {shown} is outside the allowed range {interval}``."""
    return f"{field} = {unnamed(shown, lo, hi, lo_open, hi_open)}"


def unnamed(shown: str, lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> str:
    """:func:`outside` without the field, for a front that names it itself (argparse's ``argument --flag:``):
    ``{shown} is outside the allowed range {interval}``."""
    return f"{shown} is outside the allowed range {interval(lo, hi, lo_open, hi_open)}"


def check(field: str, value: Any, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False,
          hi_open: bool = False, shown: str | None = None):
    """``value`` (a real number, already of the right type) if it is in range, else a ``ConfigError`` naming
    the field, the value (``shown``, or as the core shows it) and the interval."""
    if not inside(value, lo, hi, lo_open, hi_open):
        raise ConfigError(outside(field, readable(value) if shown is None else shown, lo, hi, lo_open, hi_open))
    return value
