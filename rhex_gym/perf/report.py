"""The targets and the text report of ``rhex-gym perf``."""

from __future__ import annotations

import math
from typing import Any

from rhex_gym.perf.accuracy import setting_label

TARGETS = {
    "batch_vs_scipy_per_core": 300.0,
    "time_over_rhs_limit": 1.5,
    "vector_env_over_batch_n1024": 0.95,
    "threads_2_over_1_n1024": 1.8,
    "gym_make_overhead_us": 8.0,
    "us_per_jogging_stride": 10.0,
    "rhs_evals_per_jogging_stride": 300.0,
}
# The default numerics and the previous default (one RK4 step per 1 ms tick), compared side by side.


def targets(r: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    spec = [
        ("batch_vs_scipy_per_core", ">=", "raw batch (1 thread, N=1024) vs SciPy at matched accuracy, per core"),
        ("time_over_rhs_limit", "<=", "time per stride / (RHS evaluations the accuracy needs x ns per RHS)"),
        ("vector_env_over_batch_n1024", ">=", "Gymnasium vector env vs raw BatchSim, N=1024, 1 thread each"),
        ("threads_2_over_1_n1024", ">=", "raw BatchSim N=1024: 2 threads vs 1"),
        ("gym_make_overhead_us", "<=", "gymnasium.make env: us per step beyond the stride's simulation"),
        ("us_per_jogging_stride", "<=", "raw BatchSim N=1024, 1 thread: us per jogging stride"),
        ("rhs_evals_per_jogging_stride", "<=", "RHS evaluations per jogging stride at the defaults"),
    ]
    for key, op, what in spec:
        target = TARGETS[key]
        v = r.get(key)
        if v is None:
            rows.append({"name": key, "what": what, "target": f"{op} {target:g}", "measured": None, "met": None})
            continue
        met = v >= target if op == ">=" else v <= target
        by = v / target if op == ">=" else target / v if v > 0 else math.inf
        rows.append({"name": key, "what": what, "target": f"{op} {target:g}", "measured": v, "met": met, "factor": by})
    return rows


def _f(v: Any, spec: str = ".3g") -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def format_report(r: dict) -> str:
    """The report as text: the machine, then each section the run has."""
    m = r["machine"]
    during = r.get("other_load_cpus_during_throughput")
    lines = [
        f"machine: {m['cpu_model']}, {m['logical_cpus']} logical CPUs ({m['usable_cpus']} usable), {m['platform']}",
        f"load average: {r['load_average_start']} at start, {r['load_average_end']} at end; other processes used "
        f"{_f(r['other_load_cpus'], '.2f')} CPUs on average"
        + (f" ({_f(during, '.2f')} during the throughput cases)" if "throughput" in r else ""),
        f"timing: {r['settings']['timing']} ({r['settings']['rounds']} rounds)",
    ]
    if "throughput" in r:
        lines += stride_lines(r)
    if "pitching" in r:
        from rhex_gym.perf.pitching import format_pitching

        lines += format_pitching(r["pitching"])
    if "workload" in r:
        from rhex_gym.perf.workload import format_workload

        lines += format_workload(r["workload"])
    lines.append(f"\nwall time {r['wall_seconds']:.0f} s")
    return "\n".join(lines)


def stride_lines(r: dict) -> list[str]:
    """The stride part: throughput, accuracy, agreement, the RHS limit, ratios and targets."""
    return _throughput_lines(r) + _accuracy_lines(r) + _limit_lines(r) + _ratio_target_lines(r)


def _throughput_lines(r: dict) -> list[str]:
    """Strides per second of each throughput case, and SciPy's at its matched setting."""
    lines = [
        "",
        "== Throughput: jogging, defaults (one step = one stride of every env)",
        f"{'case':<34}{'N':>6}{'thr':>4}{'strides/s':>12}{'sim s/s':>10}{'us/stride':>11}"
        f"{'RHS/stride':>11}{'ns/RHS':>8}",
    ]
    for c in r["throughput"].values():
        if not c.get("available"):
            lines.append(f"{c['label']:<34}  not available ({c['reason']})")
            continue
        lines.append(
            f"{c['label']:<34}{c['num_envs']:>6}{c['threads']:>4}{c['strides_per_second']:>12.0f}"
            f"{c['sim_seconds_per_second']:>10.0f}{c['us_per_stride']:>11.1f}{c['rhs_evals_per_stride']:>11.0f}"
            f"{c['ns_per_rhs_eval_all_in']:>8.1f}"
        )
    sp = r["scipy"]
    if sp.get("available") and r["ratios"].get("scipy_matched"):
        sm = r["ratios"]["scipy_matched"]
        row = next(x for x in sp["rows"] if x["method"] == sm["method"] and x["rtol"] == sm["rtol"])
        us = sp["head_to_head"]["scipy_us"]
        lines.append(
            f"{'SciPy solve_ivp ' + sm['method'] + ' rtol ' + format(sm['rtol'], '.0e'):<34}{1:>6}{1:>4}"
            f"{1e6 / us:>12.0f}{row['sim_seconds_per_second'] * row['us_per_stride'] / us:>10.1f}{us:>11.1f}"
            f"{row['rhs_evals_per_stride']:>11}{us / row['rhs_evals_per_stride'] * 1e3:>8.0f}"
        )
    elif not sp.get("available"):
        lines.append(f"{'SciPy solve_ivp':<34}  not available ({sp.get('reason')})")
    return lines


def _accuracy_lines(r: dict) -> list[str]:
    """Stride-map error against cost for each setting of the core and of SciPy; their agreement."""
    sp, acc = r["scipy"], r["accuracy"]
    lines = [
        "",
        "== Accuracy vs speed: stride-map error at the jogging fixed point vs a tight run of the same code",
        f"{'implementation':<16}{'setting':<22}{'map error':>11}{'RHS/stride':>12}{'us/stride':>11}",
    ]
    for x in acc["rust"]:
        setting = setting_label(x) + (" (default)" if x is acc["default"] or x == acc["default"] else "")
        lines.append(
            f"{'core (1 thread)':<16}{setting:<22}{x['map_error']:>11.2e}{x['rhs_evals_per_stride']:>12.0f}"
            f"{x['us_per_stride']:>11.1f}"
        )
    if sp.get("available"):
        for x in sp["rows"]:
            setting = f"{x['method']} rtol {x['rtol']:.0e}"
            lines.append(
                f"{'SciPy':<16}{setting:<22}{x['map_error']:>11.2e}{x['rhs_evals_per_stride']:>12}"
                f"{x['us_per_stride']:>11.1f}"
            )
        lines += [
            "",
            f"== Agreement: jogging fixed point, core (defaults) vs SciPy (DOP853 rtol 1e-10): max difference "
            f"{sp['fixed_point_difference']:.2e} ({'agree' if sp['agrees'] else 'DISAGREE'}"
            f" to {sp['agreement_tolerance']:g});"
            f" tight references differ by {sp['reference_difference_to_rust']:.1e}",
        ]
    return lines


def _limit_lines(r: dict) -> list[str]:
    """The RHS-evaluation floor and how far the stride's time is above it."""
    lim = r["rhs_limit"]
    lines = [
        "",
        "== RHS-evaluation limit (raw batch, 1 thread, N=1024)",
        f"ns per RHS evaluation: {_f(lim['ns_per_rhs_eval'], '.1f')} ({lim['ns_per_rhs_eval_source']})"
        + (f"; rk2/rk4 regression {lim['regression']['ns_per_rhs_eval']:.1f}" if lim["regression"] else ""),
        f"RHS evaluations per stride: {lim['rhs_evals_per_stride']:.0f} used (defaults), "
        f"{lim['rhs_evals_needed_per_stride']:.0f} needed for the same error "
        f"({setting_label(lim['needed_by'])})",
        f"time per stride {lim['us_per_stride']:.1f} us = {lim['time_over_floor']:.2f} x the floor "
        f"{lim['floor_us']:.1f} us ({lim['time_over_floor_at_own_evals']:.2f} x {lim['floor_us_at_own_evals']:.1f} us "
        f"at the evaluations used)",
        f"with the cost of an evaluation inside an RK4 step ({_f(lim.get('ns_per_rhs_eval_in_rk4_step'), '.1f')} ns):"
        f" {_f(lim.get('time_over_floor_in_rk4_step'), '.2f')} x"
        f" ({_f(lim.get('time_over_floor_in_rk4_step_at_own_evals'), '.2f')} x at the evaluations used)",
    ]
    return lines


def _ratio_target_lines(r: dict) -> list[str]:
    """The same run's ratios, then each target met or missed."""
    lines = ["", "== Ratios (same run)"]
    for k, v in r["ratios"].items():
        if isinstance(v, dict):
            v = ", ".join(f"{a}={b:.3g}" if isinstance(b, float) else f"{a}={b}" for a, b in v.items())
        elif isinstance(v, float):
            v = f"{v:.3g}"
        lines.append(f"  {k:<40}{v}")
    lines += [f"  {'batch_step_call_us':<40}{r['batch_step_call_us']:.3g}", "", "== Targets"]
    for t in r["targets"]:
        if t["measured"] is None:
            lines.append(f"  n/a   {t['name']:<30} target {t['target']:<8} (not measured)")
            continue
        verdict = "MET " if t["met"] else "MISS"
        lines.append(
            f"  {verdict}  {t['name']:<30} target {t['target']:<8} measured {t['measured']:.3g}"
            f"  ({'x' + format(t['factor'], '.2f') + ' of target' if not t['met'] else 'ok'})"
        )
    busy = r["other_load_cpus_during_throughput"]
    if busy is not None and busy > 0.2:
        lines.append(
            f"  note: other processes used {busy:.2f} CPUs during the throughput cases; the thread-scaling ratio"
            " is not meaningful on a busy machine (re-run when it is quiet)"
        )
    return lines
