"""``run``: the sections of ``rhex-gym perf`` in order, each a function of one concern, their results
gathered into one JSON-able dict (keys in docs/BENCHMARKS.md)."""

from __future__ import annotations

import pathlib
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from rhex_gym.perf.accuracy import (
    BEFORE_SETTING,
    DEFAULT_SETTING,
    RUST_REF,
    criterion_rhs,
    is_setting,
    rhs_regression,
    rust_fixed_point,
    rust_sweep,
    setting_label,
)
from rhex_gym.perf.cases import (
    JOGGING,
    START,
    batch_case,
    call_overhead_us,
    gym_make_case,
    sb3_case,
    sync_case,
    vector_case,
)
from rhex_gym.perf.machine import CpuMeter, load_average, machine
from rhex_gym.perf.report import targets
from rhex_gym.perf.scipy_ref import AGREEMENT_TOL, find_reference, head_to_head, load_scipy_bench
from rhex_gym.perf.timing import Case, optional, paired_overhead, run_rounds

Say = Callable[[str], None]
N_VEC = 1024


def settings(rounds: int, block: float) -> dict[str, Any]:
    return {
        "gait": "jogging",
        "action": JOGGING.tolist(),
        "plant": "defaults (continuous PD, dop853 rtol 1e-10 atol 1e-12 in stance, closed-form flight, 1 kHz ticks)",
        "start": START,
        "rounds": rounds,
        "block_seconds": block,
        "timing": "best of `rounds` interleaved rounds; each round runs every case for about block_seconds",
    }


def throughput(out: dict[str, Any], quick: bool, rounds: int, block: float, say: Say) -> None:
    """The core and each wrapper on the jogging stride, all interleaved: ``throughput``,
    ``batch_step_call_us``, ``gym_make_paired`` and ``other_load_cpus_during_throughput``."""
    say("throughput: building cases")
    cases: list[Case] = [batch_case(n, t) for t in (1, 2) for n in (1, 64, 1024)]
    n_sync = 16 if quick else 64
    extra: dict[str, Case | dict[str, Any]] = {
        "gym_make": optional("gym_make", "gymnasium.make", gym_make_case),
        **{
            f"vector_env_t{t}_n{N_VEC}": optional(
                "vector_env", "gymnasium.make_vec (native)", lambda t=t: vector_case(N_VEC, t)
            )
            for t in (1, 2)
        },
        **{
            f"sb3_vec_env_t{t}_n{N_VEC}": optional("sb3", "SB3 VecEnv (RHexSLIPVecEnv)", lambda t=t: sb3_case(N_VEC, t))
            for t in (1, 2)
        },
        f"sync_vector_env_n{n_sync}": optional("sync", "SyncVectorEnv of gymnasium.make", lambda: sync_case(n_sync)),
    }
    cases += [c for c in extra.values() if isinstance(c, Case)]
    say(f"throughput: {len(cases)} cases x {rounds} rounds")
    meter = CpuMeter()
    run_rounds(cases, rounds, block)
    out["other_load_cpus_during_throughput"] = meter.others()
    thr: dict[str, Any] = {c.key: c.result() for c in cases}
    for k, v in extra.items():
        if not isinstance(v, Case):
            thr[k] = v
    out["throughput"] = thr
    out["batch_step_call_us"] = call_overhead_us(rounds)
    g = extra["gym_make"]
    if isinstance(g, Case):
        raw = batch_case(1, 1)
        raw.calibrate(0.0)
        out["gym_make_paired"] = paired_overhead(g._step, raw._step, 300 if quick else 2000)


def accuracy(quick: bool, rounds: int, block: float, say: Say) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    """The core's integrators and ticks: map error against a tight run, and time per stride. Returns the
    ``accuracy`` section, the fixed point and the core's tight reference map."""
    say("accuracy: the core's integrators and ticks")
    x = rust_fixed_point()
    adaptive = [("dop853", 1000.0, t) for t in (1e-8, 1e-9, 1e-10, 1e-11)] + [("dopri5", 1000.0, 1e-10)]
    if quick:
        fixed = [("rk2", 1000), ("rk4", 500), ("rk4", 1000), ("rk4", 2000), ("rk5", 250), ("rk5", 500)]
    else:
        fixed = [(i, r) for i in ("rk2", "rk4", "rk5") for r in (250, 500, 1000, 2000, 4000)]
    configs = [(i, float(r), None) for i, r in fixed] + adaptive
    rust_rows, rust_ref = rust_sweep(x, configs, rounds, block, 64 if quick else 128)
    default = next(r for r in rust_rows if is_setting(r, DEFAULT_SETTING))
    before = next(r for r in rust_rows if is_setting(r, BEFORE_SETTING))
    section = {
        "x": x.tolist(),
        "x_meaning": "the core's jogging fixed point (v, delta, tau) at its defaults; P is evaluated there",
        "map_error": "max over (v, delta, tau) of |P(x) - P_ref(x)|, P_ref the same code run tight",
        "rust_reference": RUST_REF,
        "rust": rust_rows,
        "default": default,
        "before": before,
        "default_over_before_speed": before["us_per_stride"] / default["us_per_stride"],
    }
    return section, x, rust_ref


def scipy_section(
    x: np.ndarray, rust_ref: np.ndarray, default: dict[str, Any], reference: str | None, quick: bool,
    rounds: int, block: float, say: Say,
) -> tuple[dict[str, Any], Any]:
    """SciPy: agreement on the fixed point, then accuracy and speed per tolerance. Returns the section and
    the loaded bench (None when SciPy or the reference is missing)."""
    folder = find_reference(reference)
    scipy: dict[str, Any] = {"available": False}
    sb = None
    try:
        import scipy as _  # noqa: F401

        if folder is None:
            raise ImportError("reference/scipy_model.py not found: run from the repository root or pass --reference")
        sbm = load_scipy_bench(folder)
        say("scipy: fixed point (Newton, DOP853 rtol 1e-10)")
        sb = sbm.ScipyBench("jogging")
        x_sp, res = sb.fixed_point(x)
        diff = float(np.max(np.abs(x_sp - x)))
        scipy = {
            "available": True,
            "folder": str(folder),
            "fixed_point": x_sp.tolist(),
            "fixed_point_residual": res,
            "fixed_point_difference": diff,
            "agrees": diff <= AGREEMENT_TOL,
            "agreement_tolerance": AGREEMENT_TOL,
            "reference": {"method": sbm.REF_METHOD, "rtol": sbm.REF_RTOL, "atol": sbm.REF_ATOL},
        }
        sp_ref = sb.reference(x)
        scipy["reference_difference_to_rust"] = float(np.max(np.abs(sp_ref - rust_ref)))
        say("scipy: accuracy and time per tolerance")
        # Down to 1e-12/1e-13: the default's map error (about 1e-12) needs SciPy that tight to match.
        rtols = (1e-8, 1e-10, 1e-12) if quick else tuple(sbm.RTOLS_FULL) + (1e-12, 1e-13)
        scipy["rows"] = sb.sweep(x, sp_ref, rtols, repeats=rounds, min_time=block / 2)
        scipy["matched"] = sbm.matched(scipy["rows"], default["map_error"])
    except ImportError as e:
        scipy["reason"] = f"{type(e).__name__}: {e}"
        sb = None
    return scipy, sb


def rhs_limit(rust_rows: list[dict], default: dict[str, Any], raw1: dict[str, Any], criterion: str | None) -> dict:
    """The RHS-evaluation limit: time per stride against the evaluations the accuracy needs times the
    cost of one evaluation."""
    reg = rhs_regression(rust_rows)
    crit = criterion_rhs(pathlib.Path(criterion) if criterion else pathlib.Path("target") / "criterion")
    needed = min(
        (r for r in rust_rows if r["map_error"] <= default["map_error"]), key=lambda r: r["rhs_evals_per_stride"]
    )
    if reg and reg["ns_per_rhs_eval"] > 0:
        ns, source = reg["ns_per_rhs_eval"], "rk2_rk4_regression"
    else:  # too noisy a run for the slope: the all-in cost per evaluation, an upper bound
        ns, source = raw1["ns_per_rhs_eval_all_in"], "all_in (the rk2/rk4 regression failed)"
    if crit and "ns_per_rhs_eval_eval_stance" in crit:
        # The adaptive stepper evaluates the right-hand side in stance only (flight is closed form).
        ns, source = crit["ns_per_rhs_eval_eval_stance"], "criterion rhs/eval_stance"
    elif crit and "ns_per_rhs_eval_eval" in crit:
        ns, source = crit["ns_per_rhs_eval_eval"], "criterion rhs/eval (flight and stance states)"
    limit = {
        "ns_per_rhs_eval": ns,
        "ns_per_rhs_eval_source": source,
        "regression": reg,
        "criterion": crit,
        "rhs_evals_per_stride": raw1["rhs_evals_per_stride"],
        "rhs_evals_needed_per_stride": needed["rhs_evals_per_stride"],
        "needed_by": {k: needed[k] for k in ("integrator", "control_rate", "rtol")},
        "us_per_stride": raw1["us_per_stride"],
        "floor_us_at_own_evals": raw1["rhs_evals_per_stride"] * ns * 1e-3,
        "floor_us": needed["rhs_evals_per_stride"] * ns * 1e-3,
    }
    limit["time_over_floor_at_own_evals"] = raw1["us_per_stride"] / limit["floor_us_at_own_evals"]
    # The same with the cost of an evaluation inside an RK4 step (dependent stages plus their arithmetic).
    step_ns = crit.get("ns_per_rhs_eval_rk4_step") if crit else None
    step_ns = step_ns if step_ns is not None else (reg["ns_per_rhs_eval"] if reg else None)
    step_ns = step_ns if step_ns is not None and step_ns > 0 else None
    if step_ns:
        limit["ns_per_rhs_eval_in_rk4_step"] = step_ns
        limit["time_over_floor_in_rk4_step"] = raw1["us_per_stride"] / (needed["rhs_evals_per_stride"] * step_ns * 1e-3)
        limit["time_over_floor_in_rk4_step_at_own_evals"] = raw1["us_per_stride"] / (
            raw1["rhs_evals_per_stride"] * step_ns * 1e-3
        )
    limit["time_over_floor"] = raw1["us_per_stride"] / limit["floor_us"]
    return limit


def wrapper_ratios(out: dict[str, Any]) -> dict[str, Any]:
    """Thread scaling and each wrapper against the raw batch, from the throughput section."""
    thr, limit = out["throughput"], out["rhs_limit"]
    t1, t2 = thr["batch_t1_n1024"], thr["batch_t2_n1024"]
    ratios: dict[str, Any] = {
        "threads_2_over_1_n1024": t2["strides_per_second"] / t1["strides_per_second"],
        "threads_2_over_1_n64": thr["batch_t2_n64"]["strides_per_second"] / thr["batch_t1_n64"]["strides_per_second"],
        "time_over_rhs_limit": limit["time_over_floor"],
        "time_over_rhs_limit_at_own_evals": limit["time_over_floor_at_own_evals"],
    }
    # Wrapper against raw batch at the same thread count; the target is judged on one thread, where the
    # wrapper's (serial) Python cost shows and the other load of a shared machine hits both alike.
    for name, prefix in (("vector_env", "vector_env"), ("sb3", "sb3_vec_env")):
        for t, raw in ((1, t1), (2, t2)):
            row = thr.get(f"{prefix}_t{t}_n{N_VEC}", {})
            if row.get("available"):
                ratios[f"{name}_over_batch_t{t}_n1024"] = row["strides_per_second"] / raw["strides_per_second"]
    if "vector_env_over_batch_t1_n1024" in ratios:
        ratios["vector_env_over_batch_n1024"] = ratios["vector_env_over_batch_t1_n1024"]
    gm = thr.get("gym_make", {})
    call = out["batch_step_call_us"]
    if gm.get("available"):
        # The stride's own simulation: raw BatchSim(1) less its per-call cost (measured on a finished env);
        # env and raw steps alternate call by call (medians).
        pp = out["gym_make_paired"]
        python_layers = pp["env_us"] - pp["raw_us"]
        ratios["gym_make_overhead_us"] = python_layers + call
        ratios["gym_make_python_layers_us"] = python_layers
        ratios["gym_make_overhead_vs_batch_n1024_us"] = gm["us_per_stride"] - t1["us_per_stride"]
    sync = next((v for k, v in thr.items() if k.startswith("sync_vector_env_n")), {})
    if sync.get("available"):
        ratios["sync_vector_env_over_batch_t1_n64"] = (
            sync["strides_per_second"] / thr["batch_t1_n64"]["strides_per_second"]
        )
    ratios["us_per_jogging_stride"] = t1["us_per_stride"]
    ratios["rhs_evals_per_jogging_stride"] = t1["rhs_evals_per_stride"]
    return ratios


def scipy_ratios(
    ratios: dict[str, Any], scipy: dict[str, Any], sb: Any, x: np.ndarray, rust_rows: list[dict],
    default: dict[str, Any], rounds: int, block: float, say: Say,
) -> None:
    """The core against SciPy at matched accuracy, head to head (adds to ``ratios`` and ``scipy``)."""
    if not scipy.get("available"):
        return
    m = {k: v for k, v in scipy["matched"].items() if v is not None}
    if not m:
        return
    method, best = min(m.items(), key=lambda kv: kv[1]["us_per_stride"])
    fastest = min((r for r in rust_rows if r["map_error"] <= default["map_error"]), key=lambda r: r["us_per_stride"])
    # Head to head, interleaved: the core at its defaults, the fastest core setting as accurate, and
    # SciPy at the matched tolerance, one core each.
    say("head to head: core vs SciPy at matched accuracy")
    h2h = head_to_head(sb, x, method, best["rtol"], fastest, rounds, block)
    scipy["head_to_head"] = h2h
    interp = best["us_per_stride_interpolated"] / best["us_per_stride"]
    ratios["scipy_matched"] = {"method": method, "rtol": best["rtol"], "map_error": best["map_error"]}
    ratios["batch_vs_scipy_per_core"] = h2h["scipy_us"] / h2h["core_us"]
    ratios["batch_vs_scipy_per_core_interpolated"] = interp * h2h["scipy_us"] / h2h["core_us"]
    ratios["fastest_rust_config_vs_scipy_per_core"] = {
        "setting": setting_label(fastest),
        "ratio": h2h["scipy_us"] / h2h["fastest_us"],
    }
    if not scipy["agrees"]:
        ratios["batch_vs_scipy_note"] = (
            "the fixed points disagree beyond 1e-6: the speed ratio compares different models"
        )


def run(
    quick: bool = False,
    reference: str | None = None,
    criterion: str | None = None,
    log=None,
    workload: bool = False,
    stride: bool = True,
    policy: str | None = None,
    ppo_config: str | None = None,
) -> dict:
    """Every section of the benchmark: ``stride`` (throughput of the jogging stride, accuracy, SciPy, the
    RHS limit, ratios and targets) and ``workload`` (the training workload, :mod:`rhex_gym.perf.workload`);
    ``policy`` is a training run directory whose policy the workload adds as an action distribution."""

    def say(msg: str) -> None:
        if log is not None:
            print(msg, file=log, flush=True)

    t_start = time.perf_counter()
    whole = CpuMeter()
    rounds, block = (3, 0.08) if quick else (5, 0.3)
    out: dict[str, Any] = {
        "schema": "rhex-gym-bench/1",
        "quick": quick,
        "machine": machine(),
        "load_average_start": load_average(),
        "settings": settings(rounds, block),
    }
    if stride:
        throughput(out, quick, rounds, block, say)
        out["accuracy"], x, rust_ref = accuracy(quick, rounds, block, say)
        default = out["accuracy"]["default"]
        rust_rows = out["accuracy"]["rust"]
        out["scipy"], sb = scipy_section(x, rust_ref, default, reference, quick, rounds, block, say)
        out["rhs_limit"] = rhs_limit(rust_rows, default, out["throughput"]["batch_t1_n1024"], criterion)
        ratios = wrapper_ratios(out)
        scipy_ratios(ratios, out["scipy"], sb, x, rust_rows, default, rounds, block, say)
        out["ratios"] = ratios
        out["targets"] = targets(ratios)
    if stride:
        from rhex_gym.perf.pitching import run_pitching

        out["pitching"] = run_pitching(quick, say=say)
    if workload:
        from rhex_gym.perf.workload import run_workload

        out["workload"] = run_workload(quick=quick, policy=policy, ppo_config=ppo_config, say=say)
    out["load_average_end"] = load_average()
    out["other_load_cpus"] = whole.others()
    out["wall_seconds"] = time.perf_counter() - t_start
    return out
