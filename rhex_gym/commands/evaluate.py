"""``rhex-gym evaluate MODEL [MODEL ...]``: trained policies against the best open-loop gait on the same seeds
and conditions, as a table (per model and, for several models, mean and spread across them); and the
closed-loop stride-map eigenvalues of policy + plant beside the open-loop gait's.

MODEL is a run directory of ``rhex-gym train`` (its last checkpoint), of ``examples/rllib_ppo.py`` (its RLlib
checkpoint) or ``gait:NAME`` for a Table 3 gait
as an open-loop policy (whose eigenvalues then match ``rhex-gym analyze --gait NAME``)."""

from __future__ import annotations

import pathlib
import time

from rhex_gym.commands.flags import TARGET_SPEED, THREADS, THREADS_HELP, add_episode_options, floats_in, names, out_dir
from rhex_gym.io import write_json
from rhex_gym.rl.config import CONDITIONS

HELP = "a trained policy vs the best open-loop gait (same seeds, conditions) and closed-loop eigenvalues"
# The default conditions; `rough` (rough ground, README "Terrain") is allowed besides them.
DEFAULT_CONDITIONS = tuple(c for c in CONDITIONS if c != "rough")


def add_parser(sub) -> None:
    p = sub.add_parser("evaluate", help=HELP, description=HELP)
    p.add_argument("models", nargs="+", metavar="MODEL",
                   help="run directory of rhex-gym train, gait:NAME, control:lqr or control:library")
    p.add_argument("--conditions", type=names(CONDITIONS, "conditions"), default=",".join(DEFAULT_CONDITIONS),
                   help=f"comma-separated (default {','.join(DEFAULT_CONDITIONS)}; also: rough)")
    p.add_argument("--domain", help="domain spec (default: the run's own, else configs/domain_default.yaml)")
    add_episode_options(p, 64, "condition", 20_000, "default 20000; training used others")
    p.add_argument("--target-speed", default=None, help="lo:hi (default: the run's training range, else 0.3:0.7)")
    p.add_argument("--eigen-targets", type=floats_in(*TARGET_SPEED), default="0.6,0.8",
                   help=f"target speeds for the eigenvalues, m/s, each in [{TARGET_SPEED[0]:g}, {TARGET_SPEED[1]:g}] "
                   "('' to skip)")
    p.add_argument("--out", type=out_dir, default="results/evaluate", help="output dir (evaluate.json)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--no-plot", action="store_true")
    p.add_argument("--threads", type=THREADS, default=1, help=f"core threads, {THREADS_HELP} (default 1)")
    p.set_defaults(run=main)


def plot(summary, conditions, out) -> pathlib.Path:
    """Policy (mean ± sd across models, dots: each model) beside the best open-loop gait, per condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from rhex_gym.plots import _save

    metrics = [("speed_error", "mean |speed - target| (m/s)"), ("fall_rate", "fraction of episodes that fall"),
               ("recovery_strides", "strides to recover"), ("cot", "cost of transport")]
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.8), constrained_layout=True)
    x = np.arange(len(conditions))
    for ax, (key, label) in zip(axes, metrics):
        g = [summary[c]["best_gait"][key][0] for c in conditions]
        pm = [summary[c]["policy"][key][0] for c in conditions]
        ps = [summary[c]["policy"][key][1] for c in conditions]
        nan = lambda v: np.nan if v is None else v
        ax.bar(x - 0.2, [nan(v) for v in g], 0.4, label="best open-loop gait", color="C7")
        ax.bar(x + 0.2, [nan(v) for v in pm], 0.4, yerr=[nan(v) for v in ps], capsize=3, label="policy", color="C0")
        for j, c in enumerate(conditions):
            vals = [v[key] for v in summary[c]["per_model"].values() if v[key] is not None]
            ax.plot([j + 0.2] * len(vals), vals, "k.", ms=4)
        ax.set_xticks(x, conditions, rotation=20, fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    return _save(fig, out)


def _fmt(v, spec):
    if v is None:
        width = "".join(ch for ch in spec.split(".")[0] if ch.isdigit())
        return "-".rjust(int(width) if width else 1)
    return format(v, spec)


def format_table(rows, conditions) -> str:
    head = f"{'condition':<14}{'policy':<22}{'speed':>7}{'|err|':>8}{'return':>9}{'falls':>8}{'recover':>9}{'CoT':>7}"
    lines = [head, "-" * len(head)]
    for c in conditions:
        for r in (r for r in rows if r["condition"] == c):
            lines.append(f"{c:<14}{r['policy']:<22}{_fmt(r['mean_speed'], '7.3f')}{_fmt(r['speed_error'], '8.4f')}"
                         f"{_fmt(r['return'], '9.1f')}{_fmt(r['fall_rate'], '8.3f')}"
                         f"{_fmt(r['recovery_strides'], '9.2f')}{_fmt(r['cot'], '7.2f')}")
        lines.append("")
    lines.append("falls: fraction of episodes that fell; other columns as in rhex-gym benchmark.")
    return "\n".join(lines)


def format_summary(summary, conditions) -> str:
    head = f"{'condition':<14}{'metric':<18}{'policy mean ± sd':>22}{'best gait mean ± sd':>24}"
    lines = [head, "-" * len(head)]
    for c in conditions:
        for m in ("speed_error", "fall_rate", "recovery_strides", "return"):
            p, g = summary[c]["policy"][m], summary[c]["best_gait"][m]
            ps = "-" if p[0] is None else f"{p[0]:.4f} ± {p[1]:.4f}"
            gs = "-" if g[0] is None else f"{g[0]:.4f} ± {g[1]:.4f}"
            lines.append(f"{c:<14}{m:<18}{ps:>22}{gs:>24}")
        sw = summary[c]["survived_where_gait_fell"]
        if sw[0] is not None:
            lines.append(f"{c:<14}policy survived {sw[0]:.1%} ± {sw[1]:.1%} of the episodes where the best gait fell")
        lines.append("")
    return "\n".join(lines)


def format_eigen(eig) -> str:
    lines = []
    for e in eig:
        def show(r):
            if r.get("error"):
                return r["error"]
            if not r["period"]:
                return (f"no periodic gait of period <= 8 after 300 strides (1-stride residual {r['residual']:.1e}): "
                        "no eigenvalues")
            ev = ", ".join(f"{v:.4f}" for v in r["nontrivial_abs"][:6])
            per = r["period"]
            verdict = "stable" if r["stable"] else "NOT stable"
            return f"period {per}; |eig| {ev} (±{_fmt(r['precision'], '.1e')}); {verdict}"
        lines.append(f"target {e['target']:.2f} m/s")
        lines.append(f"  {e['policy']:<22} {show(e['closed_loop'])}")
        lines.append(f"  {'open loop: ' + e['gait']:<22} {show(e['open_loop'])}")
        if e.get("analyze_abs") is not None:
            lines.append(f"  {'rhex-gym analyze':<22} |eig| " + ", ".join(f"{v:.4f}" for v in e["analyze_abs"]))
        if e.get("predicted_abs") is not None:
            pred = ", ".join(f"{v:.4f}" for v in e["predicted_abs"] if v > 1e-4)
            lines.append(f"  {'predicted (A - B K)':<22} |eig| {pred} (design at {e['design_speed']:.3f} m/s)")
    return "\n".join(lines)


def main(args) -> int:
    from rhex_gym.rl.baselines import domain_path, parse_range
    from rhex_gym.rl.compare import check_conditions, compare, eigen_comparison, load_models
    from rhex_gym.rl.config import load_domain

    conditions = check_conditions(args.conditions)
    t0 = time.monotonic()
    models = load_models(args.models)
    info0 = models[0][2]
    if args.target_speed:
        target = parse_range(args.target_speed)
    else:
        ts = info0["env_kwargs"].get("target_speed", (0.3, 0.7))
        target = (float(ts), float(ts)) if isinstance(ts, (int, float)) else tuple(float(x) for x in ts)
    domain = load_domain(args.domain or info0["domain"] or domain_path(None))
    schedule, rows, summary = compare(models, conditions, target, domain, args.episodes, args.strides, args.seed,
                                      args.threads, progress=not args.no_progress)
    print(format_table(rows, conditions))
    if len(models) > 1:
        print(f"across {len(models)} models (sd: sample standard deviation across models; the best gait is one "
              "deterministic schedule, evaluated once on the same seeds):")
        print(format_summary(summary, conditions))
    eig = eigen_comparison(models, schedule, args.eigen_targets, args.threads)
    if eig:
        print("closed-loop stride-map eigenvalues (finite differences at the periodic gait; nominal plant, no "
              "perturbations):")
        print(format_eigen(eig))
    out = pathlib.Path(args.out)
    write_json(out / "evaluate.json", {
        "models": [inf for _, _, inf in models], "conditions": conditions, "episodes": args.episodes,
        "strides": args.strides, "seed": args.seed, "target_speed": list(target),
        "schedule": {"gaits": dict(zip(schedule.names, schedule.speeds.tolist()))},
        "rows": rows, "summary": summary, "eigen": eig, "elapsed_s": round(time.monotonic() - t0, 1),
    })
    print(f"wrote {out / 'evaluate.json'}")
    if not args.no_plot:
        print(f"wrote {plot(summary, conditions, out / 'evaluate.png')}")
    print(f"({time.monotonic() - t0:.0f} s)")
    return 0
