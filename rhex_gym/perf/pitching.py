"""The pitching body's cost per stride beside the point model's (``rhex-gym perf``, section ``pitching``):
each body from its own periodic gait at a Table 3 gait, timed in the core in interleaved rounds
(``_rhex.pitching_cost_json``; configs/pitching.toml's body)."""

from __future__ import annotations

import json
import pathlib
from typing import Any

from rhex_gym import _rhex

# The gaits with a period-1 gait under both bodies (docs/PITCHING.md): jogging has none under the pitching body.
GAITS = ("slow_walking", "medium_walking", "running")
CONFIG = pathlib.Path("configs") / "pitching.toml"  # from the repository root, as the workload's ./configs/ppo.yaml


def run_pitching(quick: bool, config: str | None = None, say=lambda msg: None) -> dict[str, Any]:
    """Per gait: us and RHS evaluations per stride of each body, and the pitching body's ratio over the point's."""
    cfg = config or (str(CONFIG) if CONFIG.exists() else None)
    if cfg is None:
        return {"available": False, "why": "./configs/pitching.toml not found (run from the repository root)"}
    strides, rounds = (20, 2) if quick else (200, 3)
    rows = []
    for g in GAITS:
        say(f"pitching: {g}, {strides} strides x {rounds} rounds per body")
        c = json.loads(_rhex.pitching_cost_json(cfg, g, strides, rounds))
        if c is None:
            rows.append({"gait": g, "available": False})
            continue
        c["available"] = True
        c["time_ratio"] = c["pitching_us"] / c["point_us"]
        c["evals_ratio"] = c["pitching_rhs_evals"] / c["point_rhs_evals"]
        rows.append(c)
    return {"available": True, "config": cfg, "rows": rows}


def format_pitching(p: dict[str, Any]) -> list[str]:
    lines = ["", "== Pitching body vs point model: one stride from each body's periodic gait (configs/pitching.toml)"]
    if not p.get("available"):
        return lines + [f"  not run: {p.get('why')}"]
    lines.append(f"{'gait':<16}{'point us':>10}{'RHS':>7}{'pitching us':>13}{'RHS':>7}{'time x':>8}{'RHS x':>7}")
    for r in p["rows"]:
        if not r["available"]:
            lines.append(f"{r['gait']:<16}  no period-1 gait under one of the bodies")
            continue
        lines.append(f"{r['gait']:<16}{r['point_us']:>10.1f}{r['point_rhs_evals']:>7.0f}{r['pitching_us']:>13.1f}"
                     f"{r['pitching_rhs_evals']:>7.0f}{r['time_ratio']:>8.2f}{r['evals_ratio']:>7.2f}")
    return lines
