"""Accuracy against speed: the core's stride map at the jogging fixed point under each integrator and
tick, against a tight run of the same code, and the cost of one RHS evaluation."""

from __future__ import annotations

import json
import pathlib
import time
from typing import Any

import numpy as np

import rhex_gym
from rhex_gym import BatchSim
from rhex_gym.perf.cases import JOGGING, NO_LIMIT, batch_case
from rhex_gym.perf.timing import run_rounds

DEFAULT_SETTING = ("dop853", 1000.0, 1e-10)
BEFORE_SETTING = ("rk4", 1000.0, None)


def rust_map(x, plant: dict | None = None) -> tuple[np.ndarray, float]:
    """The core's stride map P(x) at the section state x = (v, delta, tau) (tripod 2 in flight), through
    BatchSim: reset puts the robot at that touchdown, one jogging step passes the next one."""
    task = {
        "initial_gait": "jogging",
        "initial_speed": [x[0], x[0]],
        "initial_heading": [x[1], x[1]],
        "initial_phase": [x[2], x[2]],
        "max_strides": NO_LIMIT,
    }
    sim = BatchSim(1, config={"plant": plant} if plant else None, seed=0, num_threads=1, task=task)
    sim.reset(seed=0)
    _, _, _, _, info = sim.step(JOGGING[None, :])
    p = np.array([info["td_speed"][0], info["td_heading"][0], info["td_phase"][0]])
    return p, float(info["rhs_evals"][0])


RUST_REF = {"integrator": "rk5", "control_rate": 40000.0}


def plant_of(integ: str, rate: float, rtol: float | None) -> dict[str, Any]:
    """The `[plant]` keys of a setting: an error-controlled method at `rtol` (atol = rtol / 100), or a
    fixed-step method at `rate`."""
    plant: dict[str, Any] = {"integrator": integ, "control_rate": float(rate)}
    if rtol is not None:
        plant.update(rtol=float(rtol), atol=float(rtol) * 1e-2)
    return plant


def setting_label(row: dict[str, Any]) -> str:
    if row.get("rtol") is not None:
        return f"{row['integrator']} rtol {row['rtol']:.0e}"
    return f"{row['integrator']} {row['control_rate']:.0f} Hz"


def is_setting(row: dict[str, Any], setting: tuple) -> bool:
    return (row["integrator"], row["control_rate"], row.get("rtol")) == setting


def rust_sweep(x, configs, rounds: int, block_time: float, n: int) -> tuple[list[dict], np.ndarray]:
    ref, _ = rust_map(x, RUST_REF)
    cases, rows = [], []
    for integ, rate, rtol in configs:
        plant = plant_of(integ, rate, rtol)
        p, _ = rust_map(x, plant)
        c = batch_case(n, 1, {"plant": plant})
        cases.append(c)
        rows.append(
            {
                "integrator": integ,
                "control_rate": float(rate),
                "rtol": rtol,
                "map_error": float(np.max(np.abs(p - ref))),
            }
        )
    run_rounds(cases, rounds, block_time)
    for row, c in zip(rows, cases):
        r = c.result()
        row.update(
            rhs_evals_per_stride=r["rhs_evals_per_stride"],
            us_per_stride=r["us_per_stride"],
            strides_per_second=r["strides_per_second"],
        )
    return rows, ref


def rhs_regression(rows: list[dict]) -> dict[str, Any] | None:
    """Marginal cost of one RHS evaluation: the slope of time per stride against RHS evaluations per
    stride between RK2 and RK4 at the same tick (same steps, guards and events; only the stages differ)."""
    by = {(r["integrator"], r["control_rate"]): r for r in rows}
    for rate in (1000.0, 500.0, 2000.0):
        a, b = by.get(("rk2", rate)), by.get(("rk4", rate))
        if a and b and b["rhs_evals_per_stride"] > a["rhs_evals_per_stride"]:
            slope = (b["us_per_stride"] - a["us_per_stride"]) / (b["rhs_evals_per_stride"] - a["rhs_evals_per_stride"])
            return {
                "control_rate": rate,
                "ns_per_rhs_eval": slope * 1e3,
                "intercept_us": a["us_per_stride"] - slope * a["rhs_evals_per_stride"],
            }
    return None


def criterion_rhs(folder: pathlib.Path) -> dict[str, Any] | None:
    """ns per RHS evaluation from ``cargo bench --bench core`` (group ``rhs``), if its results are there."""
    out: dict[str, Any] = {}
    for name in ("eval", "eval_stance", "rk4_step"):
        d = folder / "rhs" / name
        try:
            est = json.loads((d / "new" / "estimates.json").read_text())
            meta = json.loads((d / "new" / "benchmark.json").read_text())
            elements = meta["throughput"]["Elements"]
            out[f"ns_per_rhs_eval_{name}"] = est["mean"]["point_estimate"] / elements
            out[f"measured_at_{name}"] = time.strftime(
                "%Y-%m-%d %H:%M", time.localtime((d / "new" / "estimates.json").stat().st_mtime)
            )
        except (OSError, KeyError, ValueError, TypeError, ZeroDivisionError):
            continue
    if out:
        out["folder"] = str(folder)
    return out or None


def rust_fixed_point() -> np.ndarray:
    a = json.loads(rhex_gym._rhex.analyze_json(None, gait="jogging"))
    return np.array(a["fixed_point"]["values"], float)
