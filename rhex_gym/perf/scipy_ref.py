"""The SciPy reference model: found, loaded and timed head to head against the core."""

from __future__ import annotations

import importlib.util
import os
import pathlib
from typing import Any

from rhex_gym.perf.accuracy import plant_of
from rhex_gym.perf.cases import batch_case
from rhex_gym.perf.timing import Case, run_rounds

AGREEMENT_TOL = 1e-6


def find_reference(arg: str | None) -> pathlib.Path | None:
    """The folder with the SciPy reference (``scipy_model.py``, ``scipy_bench.py``): ``arg``, else
    ``$RHEX_GYM_REFERENCE`` (its first name ``$RHEX_GYM_BENCHMARKS``), else ``./reference`` (the
    repository's, from its root); the package never looks for the repository by its own install path."""
    env = os.environ.get("RHEX_GYM_REFERENCE") or os.environ.get("RHEX_GYM_BENCHMARKS")
    cands = [arg, env, "reference"]
    for c in cands:
        if c and (pathlib.Path(c) / "scipy_bench.py").is_file() and (pathlib.Path(c) / "scipy_model.py").is_file():
            return pathlib.Path(c).resolve()
    return None


def load_scipy_bench(folder: pathlib.Path):
    spec = importlib.util.spec_from_file_location("rhex_scipy_bench", folder / "scipy_bench.py")
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {folder / 'scipy_bench.py'}")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def head_to_head(sb, x, method: str, rtol: float, fastest: dict, rounds: int, block: float) -> dict[str, Any]:
    def scipy_step():
        _, counts = sb.map(x, method, rtol)
        return 1, counts["stride_seconds"], float(counts["nfev"])

    plant = plant_of(fastest["integrator"], fastest["control_rate"], fastest.get("rtol"))
    cases = [
        batch_case(64, 1),
        batch_case(64, 1, {"plant": plant}),
        Case("scipy", f"SciPy {method} rtol {rtol:.0e}", 1, 1, scipy_step),
    ]
    run_rounds(cases, rounds, block)
    core, fast, sp = (c.result() for c in cases)
    return {
        "core_us": core["us_per_stride"],
        "fastest_us": fast["us_per_stride"],
        "fastest": plant,
        "scipy_us": sp["us_per_stride"],
        "scipy_method": method,
        "scipy_rtol": rtol,
        "scipy_rhs_evals_per_stride": sp["rhs_evals_per_stride"],
        "num_envs_core": 64,
    }
