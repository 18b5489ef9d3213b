"""The paper's stride-map analysis (Sec. 3) from Python: periodic gaits and their eigenvalues,
perturbation recovery, long-run attractors and the gait atlas. The work runs in the Rust core.

Every function takes ``config`` (a plant TOML path, a dict, or None for the paper's values),
``gait`` (a preset name that replaces the config's ``[gait]``; None keeps the config's) and
``lo_rule`` (None keeps the config's).
"""

from __future__ import annotations

import json
import math
import pathlib
import time
from dataclasses import dataclass

import numpy as np

from rhex_gym import _rhex

PAPER_GAITS = ("slow_walking", "medium_walking", "jogging", "running")
# The paper's combined perturbation (Sec. 3): 0.4 m/s, 0.4 rad, 0.04 s (the core's params::PAPER_KICK).
PAPER_PERTURBATION = dict(zip(("speed", "heading", "phase"), _rhex.control_constants()["paper_kick"]))


# Strides at the end of an attractor run over which its mean speed is taken (src/analysis/attractor.rs).
ATTRACTOR_TAIL = 400


def config_value(config, table: str, key: str):
    """A value of a plant config with every default filled in (``config_value(None, "plant", "lo_rule")``)."""
    return json.loads(_rhex.config_json(config))[table][key]


def is_pitching(config) -> bool:
    """Does ``config`` select the pitching body (``[plant] body = "pitching"``, docs/PITCHING.md)?"""
    # The written config leaves ``plant.body`` out for the point model (its default).
    return config is not None and json.loads(_rhex.config_json(config))["plant"].get("body") == "pitching"


def gait_table(config=None, strides: int = 100, lo_rule: str | None = None) -> list[dict]:
    """Every preset gait simulated from a nearby start for ``strides`` strides (``rhex-gym gaits
    --json``): a dict per gait. Under the pitching body (``plant.body = "pitching"``) the same keys plus
    ``body_model``, ``body``, ``pitch_amplitude`` (rad, peak to peak), ``pitch_range``, ``stance_legs`` and
    ``stance_at_section`` (src/pitching/atlas.rs)."""
    if is_pitching(config):
        return json.loads(_rhex.pitching_gait_table_json(config, strides, lo_rule))
    return json.loads(_rhex.gait_table_json(config, strides, lo_rule))


def analyze(gait: str | None = None, lo_rule: str | None = None, config=None) -> dict:
    """Periodic gait (settle, then Newton to a residual of 1e-10), eigenvalues of DP, recovery from the paper's
    perturbations. Keys as ``rhex-gym analyze --json``."""
    return json.loads(_rhex.analyze_json(config, gait, lo_rule))


def pitching_trace(gait: str | None = None, config=None, dt: float = 0.002) -> dict:
    """One stride of the pitching body (``plant.body = "pitching"``) from its periodic gait, or from the preset's
    start where it has none, beside the point model's stride from its periodic gait, sampled every ``dt`` s:
    ``{"pitching": [[t, y, z, theta], ...], "point": [[t, y, z], ...], "pitching_start": ...}``."""
    return json.loads(_rhex.pitching_trace_json(config, gait, float(dt)))


def body_of(config) -> str:
    """The config's body: ``"point"`` (the paper's) or ``"pitching"`` (docs/PITCHING.md)."""
    return json.loads(_rhex.config_json(config))["plant"].get("body", "point")


def attractor(gait: str | None = None, lo_rule: str | None = None, strides: int = 6000, config=None) -> dict:
    """A long run from the config's starting state, classified as periodic, quasi-periodic or chaotic; under
    the pitching body the same classification on its section (``pitching::report::attractor``: the same
    keys, plus ``td_theta``, the pitch at every section)."""
    if body_of(config) == "pitching":
        return json.loads(_rhex.pitching_attractor_json(config, gait, lo_rule, strides))
    return json.loads(_rhex.attractor_json(config, gait, lo_rule, strides))


def terrain(
    gaits=PAPER_GAITS,
    lo_rule: str | None = None,
    config=None,
    tolerance: float = 1e-4,
    recovery_step: float = -0.03,
    num_threads: int | None = None,
) -> dict:
    """The stride map with a ground-height input, per gait: dP/dh at the periodic gait, the largest single
    step down and up it survives (bisection to ``tolerance``, m, and again to half of it) and the recovery
    after a ``recovery_step`` (m). Keys as ``rhex-gym terrain --json`` (schema ``rhex-gym.terrain/1``)."""
    return json.loads(
        _rhex.terrain_json(list(gaits), config, lo_rule, float(tolerance), float(recovery_step), num_threads)
    )


def trajectory(x, strides: int, gait: str | None = None, lo_rule: str | None = None, config=None) -> dict:
    """Control-rate samples of ``strides`` strides from the section state ``x``."""
    return _rhex.section_trajectory(list(map(float, x)), int(strides), config, gait, lo_rule)


@dataclass(frozen=True)
class Axis:
    """An atlas axis ``name:lo:hi:n`` over one gait field."""

    name: str
    lo: float
    hi: float
    n: int

    FIELDS = ("t_c", "duty", "phi_s", "phi_o", "k_p", "k_d")

    @classmethod
    def parse(cls, text: str) -> Axis:
        parts = text.split(":")
        if len(parts) != 4:
            raise _rhex.ConfigError(f"axis {text!r} must be name:lo:hi:n, e.g. t_c:0.3:1.0:40")
        name, lo, hi, n = parts
        if name not in cls.FIELDS:
            raise _rhex.ConfigError(f"axis name {name!r} is unknown; allowed: {', '.join(cls.FIELDS)}")
        try:
            lo_f, hi_f, n_i = float(lo), float(hi), int(n)
        except ValueError as e:
            raise _rhex.ConfigError(f"axis {text!r}: {e}") from None
        if not (math.isfinite(lo_f) and math.isfinite(hi_f) and lo_f < hi_f):
            raise _rhex.ConfigError(f"axis {text!r}: need finite lo < hi")
        if not 1 <= n_i <= 1000:
            raise _rhex.ConfigError(f"axis {text!r}: n = {n_i} is outside the allowed range [1, 1000]")
        return cls(name, lo_f, hi_f, n_i)

    def values(self) -> np.ndarray:
        return np.linspace(self.lo, self.hi, self.n) if self.n > 1 else np.array([self.lo])

    def spec(self) -> str:
        return f"{self.name}:{self.lo}:{self.hi}:{self.n}"


def atlas_row(x: Axis, y: Axis, j: int, gait=None, lo_rule=None, config=None, num_threads=None) -> list[dict]:
    """The cells of row ``j`` (fixed y value) of the atlas; under the pitching body the pitching map's
    period-1 gaits (``_rhex.pitching_atlas_json``: the point cells' keys plus the pitching ones)."""
    yv = float(y.values()[j])
    points = [(float(xv), yv) for xv in x.values()]
    if is_pitching(config):
        return json.loads(_rhex.pitching_atlas_json(points, x.name, y.name, config, gait, lo_rule, num_threads))
    return json.loads(_rhex.atlas_json(points, x.name, y.name, config, gait, lo_rule, num_threads))


def atlas(x: Axis, y: Axis, gait=None, lo_rule=None, config=None, threads=None, out=None, progress=True) -> dict:
    """The atlas over axes ``x`` and ``y`` (the other gait fields from ``gait`` or the config's), computed
    row by row, or resumed from ``out`` when it holds the same axes, gait, rule and config; every finished
    row is written to ``out`` atomically. Returns the result dict written there."""
    from tqdm import tqdm

    from rhex_gym.io import write_json

    result, path = atlas_start(x, y, gait, lo_rule, config, out)
    t0 = time.perf_counter() - result["seconds"]
    rows = range(result["rows_done"], y.n)
    for j in tqdm(rows, total=y.n, initial=result["rows_done"], desc="atlas rows", disable=not progress):
        cells = atlas_row(x, y, j, gait, lo_rule, config, threads)
        for i, c in enumerate(cells):
            result["cells"].append({**c, "i": i, "j": j})
        result["rows_done"] = j + 1
        result["seconds"] = time.perf_counter() - t0
        if path:
            write_json(path, result)
    return result


def atlas_start(x: Axis, y: Axis, gait=None, lo_rule=None, config=None, out=None) -> tuple[dict, pathlib.Path | None]:
    """The atlas so far: ``out``'s when it holds the same axes, gait, rule and config (to resume), else
    an empty one; and ``out`` as a path."""
    result = {"gait": gait or "as configured", "lo_rule": lo_rule or "as configured", "config": config,
              "x": {"name": x.name, "values": x.values().tolist()},
              "y": {"name": y.name, "values": y.values().tolist()}, "axes": [x.spec(), y.spec()],
              "cells": [], "rows_done": 0, "seconds": 0.0}
    if is_pitching(config):
        # The pitching atlas says so (its cells are period-1 gaits of the pitching map); the point atlas's
        # file keeps its keys.
        result["body"] = json.loads(_rhex.pitching_body_json(config))
        result["body_model"] = "pitching"
    path = pathlib.Path(out) if out else None
    if path and path.exists():
        from rhex_gym.io import read_json

        old = read_json(path)
        if not isinstance(old, dict):
            raise _rhex.ConfigError(f"{path}: not an atlas result (a JSON object) to resume; remove it or pick "
                                    "another --out")
        same = all(old.get(k) == result[k] for k in ("axes", "gait", "lo_rule", "config"))
        same = same and all(old.get(k) == result.get(k) for k in ("body_model", "body"))
        if same:
            _check_resumed(path, old, result, x.n, y.n)
            result = old
    return result, path


def _check_resumed(path: pathlib.Path, old: dict, new: dict, nx: int, ny: int) -> None:
    """A result file to resume holds what the atlas wrote: its axes' values, ``rows_done`` finished rows of
    ``nx`` cells in order, and the time so far; anything else (a damaged or edited file) is a ConfigError
    naming the file and the field."""

    def bad(field: str, what: str):
        return _rhex.ConfigError(f"{path}: {field} {what}; remove the file or pick another --out to start over")

    for k in ("x", "y"):
        if old.get(k) != new[k]:
            raise bad(k, f"= {old.get(k)!r} does not match its axes {new['axes']}")
    rows = old.get("rows_done")
    if isinstance(rows, bool) or not isinstance(rows, int) or not 0 <= rows <= ny:
        raise bad("rows_done", f"= {rows!r} is outside the allowed range [0, {ny}]")
    secs = old.get("seconds")
    if isinstance(secs, bool) or not isinstance(secs, (int, float)) or not (math.isfinite(secs) and secs >= 0):
        raise bad("seconds", f"= {secs!r} must be a finite number >= 0")
    cells = old.get("cells")
    if not isinstance(cells, list) or len(cells) != rows * nx:
        n = len(cells) if isinstance(cells, list) else cells
        raise bad("cells", f"has {n!r} entries; {rows} finished rows of {nx} make {rows * nx}")
    for k, c in enumerate(cells):
        if not isinstance(c, dict) or c.get("i") != k % nx or c.get("j") != k // nx:
            raise bad(f"cells[{k}]", f"must be the cell i = {k % nx}, j = {k // nx}")
        for flag in ("periodic", "stable"):
            if not isinstance(c.get(flag), bool):
                raise bad(f"cells[{k}].{flag}", f"= {c.get(flag)!r} must be true or false")
        for key in ("period_strides", "mean_speed", "max_abs_eigenvalue"):
            v = c.get(key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise bad(f"cells[{k}].{key}", f"= {v!r} must be a number or null")


def naive_speed_clock(t_c, c: float = 0.3):
    """Sec. 3.1's first naive theory: <v> = C / t_c with C = 0.3 m."""
    return c / np.asarray(t_c, dtype=float)


def naive_speed_geometry(t_c: float, duty: float, phi_s: float, leg_length: float = 0.17) -> float:
    """Sec. 3.1's second naive theory (phi_o = 0): <v> = 2 zeta0 sin(phi_s / 2) / t_s."""
    return 2.0 * leg_length * math.sin(phi_s / 2.0) / (duty * t_c)
