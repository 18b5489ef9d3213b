"""A finished (or interrupted) sweep's results: one row per trial, the best point over its seeds, written as
``sweep_results.json`` and ``sweep_results.csv``, and printed as a text table."""

from __future__ import annotations

import csv
import io
import json
import math
import pathlib
from collections.abc import Mapping
from typing import Any

from rhex_gym.io import write_atomic, write_json
from rhex_gym.ray.sweep.config import SweepConfig
from rhex_gym.ray.sweep.plots import plot_curves
from rhex_gym.ray.sweep.records import attempt_log

RESULTS = "sweep_results.json"

NOT_STARTED = "not started"  # a trial no attempt of which began (a sweep interrupted before it ran)


def _history(result) -> list[dict[str, Any]]:
    df = result.metrics_dataframe
    return [] if df is None else df.to_dict("records")


def _attempts_from_history(history: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Attempts as the distinct pids of the reported results: the fallback where there is no attempt log (a
    trial folder on remote storage). It misses attempts whose lines Tune's restore lost."""
    out: dict[int, dict[str, Any]] = {}
    for h in history:
        if h.get("pid") is not None and math.isfinite(h["pid"]) and int(h["pid"]) not in out:
            rf = h.get("resumed_from")
            node = h.get("node_id")
            out[int(h["pid"])] = {"pid": int(h["pid"]), "node_id": node if isinstance(node, str) else None,
                                  "resumed_from": int(rf) if rf is not None and math.isfinite(rf) else None}
    return list(out.values())


def _trial_configs(grid) -> list[dict[str, Any]]:
    """The config of every trial of a ResultGrid, in its order, from Tune's trials: a trial that never
    reported has no ``result.config``, but its point of the search space is known."""
    try:
        return [dict(t.config or {}) for t in grid._experiment_analysis.trials]
    except (AttributeError, TypeError):  # another Ray's layout: rows of unstarted trials then show no params
        return []


def trial_row(result, cfg: SweepConfig, config: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One row of the results table from a Tune ``Result`` (``config``: the trial's, where the result has
    none because it never reported)."""
    m = result.metrics or {}
    conf = dict(result.config or config or {})
    history = _history(result)
    attempts = attempt_log(result.path) or _attempts_from_history(history)
    if result.error:
        status = "error"
    elif m.get("num_timesteps") is None and not attempts:  # Tune's metrics may hold its own keys only
        status = NOT_STARTED
    else:
        status = "done" if (m.get("num_timesteps") or 0) >= cfg.timesteps else "unfinished"
    return {
        "trial": pathlib.Path(result.path).name,
        "params": {k: v for k, v in conf.items() if k != "seed"},
        "seed": conf.get("seed"),
        "status": status,
        "num_timesteps": m.get("num_timesteps"),
        "mean_episode_return": _finite(m.get("mean_episode_return")),
        "mean_episode_length": _finite(m.get("mean_episode_length")),
        "episodes": m.get("episodes"),
        "attempts": len(attempts),
        "nodes": sorted({a["node_id"] for a in attempts if a.get("node_id")}
                        | {h["node_id"] for h in history if h.get("node_id")}),
        "resumed_from": [a.get("resumed_from") for a in attempts],
        "policy_sha256": m.get("policy_sha256") or None,
        "error": str(result.error).splitlines()[0] if result.error else None,
    }


def _row_order(row: dict[str, Any]) -> tuple[str, int]:
    return json.dumps(row["params"], sort_keys=True, default=str), -1 if row["seed"] is None else int(row["seed"])


def interrupted(res: dict[str, Any]) -> bool:
    """True when the sweep stopped with trials neither finished nor failed: Tune returns from ``fit`` before
    every trial ends only when it was stopped (Ctrl-C), so ``--resume`` has work left."""
    return any(t["status"] in ("unfinished", NOT_STARTED) for t in res["trials"])


def summarise(grid, cfg: SweepConfig, exp: pathlib.Path) -> dict[str, Any]:
    """The results table (one row per trial), the best config and the learning curves."""
    rows, curves = [], {}
    configs = _trial_configs(grid)
    for i, result in enumerate(grid):
        row = trial_row(result, cfg, configs[i] if i < len(configs) else None)
        rows.append(row)
        if result.checkpoint is not None:
            with result.checkpoint.as_directory() as d:
                log = json.loads((pathlib.Path(d) / "log.json").read_text())
            curves[row["trial"]] = {
                "label": _label(row),
                "num_timesteps": [r["num_timesteps"] for r in log],
                "mean_episode_return": [r.get("mean_episode_return") for r in log],
            }
    rows.sort(key=_row_order)
    best = _best(rows, cfg)
    out = {"config": cfg.source, "metric": cfg.metric, "mode": cfg.mode, "timesteps": cfg.timesteps,
           "trials": rows, "best": best, "curves": curves}
    write_json(exp / RESULTS, out)
    _write_csv(exp / "sweep_results.csv", rows)
    if curves:
        out["plot"] = str(plot_curves(curves, exp / "curves.png"))
    return out


def _finite(v: Any) -> float | None:
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def _label(row: dict[str, Any]) -> str:
    p = ", ".join(f"{k}={_short(v)}" for k, v in sorted(row["params"].items()))
    return f"{p}{', ' if p else ''}seed={row['seed']}"


def _short(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def _best(rows: list[dict[str, Any]], cfg: SweepConfig) -> dict[str, Any] | None:
    """The best point by the metric averaged over its seeds (finished trials only)."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        if r["status"] == "done" and r.get(cfg.metric) is not None:
            groups.setdefault(json.dumps(r["params"], sort_keys=True), []).append(r)
    if not groups:
        return None
    scored = [(sum(r[cfg.metric] for r in g) / len(g), k, g) for k, g in groups.items()]
    score, key, g = (max if cfg.mode == "max" else min)(scored, key=lambda t: t[0])
    return {"params": json.loads(key), cfg.metric: score, "seeds": sorted(r["seed"] for r in g)}


def _write_csv(path: pathlib.Path, rows: list[dict[str, Any]]) -> None:
    keys = sorted({k for r in rows for k in r["params"]})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["trial", *keys, "seed", "status", "num_timesteps", "mean_episode_return", "mean_episode_length",
                "episodes", "attempts", "nodes", "policy_sha256", "resumed_from"])
    for r in rows:
        w.writerow([r["trial"], *[r["params"].get(k) for k in keys], r["seed"], r["status"], r["num_timesteps"],
                    r["mean_episode_return"], r["mean_episode_length"], r["episodes"], r["attempts"],
                    " ".join(r["nodes"]), r["policy_sha256"], " ".join(map(str, r["resumed_from"]))])
    write_atomic(path, buf.getvalue())


def format_table(res: dict[str, Any]) -> str:
    """The results as a text table; a value a trial has not reported (one not started) shows as ``-``."""
    rows = res["trials"]
    keys = sorted({k for r in rows for k in r["params"]})
    head = "".join(f"{k:>15}" for k in keys) + f"{'seed':>6}{'status':>12}{'steps':>7}{'return':>10}" \
        f"{'ep len':>8}{'tries':>6}  node     policy sha256"
    lines = [head, "-" * len(head)]
    for r in rows:
        ret = "-" if r["mean_episode_return"] is None else f"{r['mean_episode_return']:.2f}"
        ln = "-" if r["mean_episode_length"] is None else f"{r['mean_episode_length']:.1f}"
        nodes = ",".join(n[:6] for n in r["nodes"]) or "-"
        params = "".join(f"{'-' if k not in r['params'] else _short(r['params'][k]):>15}" for k in keys)
        seed = "-" if r["seed"] is None else str(r["seed"])
        steps = "-" if r["num_timesteps"] is None else str(r["num_timesteps"])
        lines.append(f"{params}{seed:>6}{r['status']:>12}{steps:>7}{ret:>10}{ln:>8}"
                     f"{r['attempts']:>6}  {nodes:<8} {(r['policy_sha256'] or '-')[:12]}")
    b = res["best"]
    if b is not None:
        lines.append(f"best ({res['metric']}, {res['mode']}, mean over seeds {b['seeds']}): "
                     f"{b['params']} -> {b[res['metric']]:.3f}")
    else:
        lines.append("best: no trial finished")
    return "\n".join(lines)
