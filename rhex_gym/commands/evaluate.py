"""``rhex-gym evaluate MODEL [MODEL ...]``: trained policies and baselines against the best open-loop gait on the
same unseen seeds and conditions, as RL papers report them (docs/RL.md, "Evaluation"): per condition and group
of models (the seeds of one training config are one group, each baseline its own, never averaged together),
the interquartile mean across runs with stratified bootstrap 95% intervals and a performance profile (rliable,
the ``eval`` extra); a table per model; a plot per condition; and the closed-loop stride-map eigenvalues of
policy + plant beside the open-loop gait's.

MODEL is a run directory of ``rhex-gym train`` (its last checkpoint), of ``examples/rllib_ppo.py`` (its RLlib
checkpoint), ``gait:NAME`` for a Table 3 gait as an open-loop policy (whose eigenvalues then match ``rhex-gym
analyze --gait NAME``), ``control:lqr`` or ``control:library``."""

from __future__ import annotations

import pathlib
import time

from rhex_gym.commands.flags import (
    TARGET_SPEED,
    THREADS,
    THREADS_HELP,
    add_episode_options,
    floats_in,
    int_in,
    names,
    out_dir,
)
from rhex_gym.io import write_atomic, write_json
from rhex_gym.rl.aggregate import DEFAULT_REPS
from rhex_gym.rl.config import CONDITIONS

HELP = ("trained policies and baselines on the same unseen seeds per condition: IQM across seeds with bootstrap "
        "95% intervals, performance profiles, closed-loop eigenvalues")
# The default conditions; `rough` (rough ground, docs/TERRAIN.md) is allowed besides them.
DEFAULT_CONDITIONS = tuple(c for c in CONDITIONS if c != "rough")


def add_parser(sub) -> None:
    p = sub.add_parser("evaluate", help=HELP.replace("%", "%%"), description=HELP)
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
    p.add_argument("--bootstrap-reps", type=int_in(10, 10**6), default=DEFAULT_REPS,
                   help=f"resamples of each bootstrap interval, 10-1000000 (default {DEFAULT_REPS})")
    p.add_argument("--bootstrap-seed", type=int_in(0, 2**32 - 1), default=0,
                   help="seed of the bootstrap resampling (default 0)")
    p.set_defaults(run=main)


PLOT_METRICS = (("speed_error", "|speed - target| (m/s)"), ("fall_rate", "fraction of episodes that fall"))


def plot(summary, conditions, out) -> pathlib.Path:
    """Per condition and group: the IQM across runs with its bootstrap 95% interval over runs (bar and
    black whisker), the interval over evaluation episodes (grey whisker) and each run (dots)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from rhex_gym.plots import _save

    labels = list(summary[conditions[0]]["groups"])
    fig, axes = plt.subplots(1, len(PLOT_METRICS), figsize=(6.0 * len(PLOT_METRICS), 3.8), constrained_layout=True)
    x = np.arange(len(conditions))
    w = 0.8 / len(labels)
    for ax, (key, title) in zip(axes, PLOT_METRICS):
        for k, lab in enumerate(labels):
            xs = x - 0.4 + w * (k + 0.5)
            st = [summary[c]["groups"][lab]["metrics"][key] for c in conditions]
            v = np.array([np.nan if s["iqm"] is None else s["iqm"] for s in st])
            ax.bar(xs, v, w * 0.9, label=lab, color=f"C{k}")
            _whiskers(ax, xs, v, [s["ci95"] for s in st], "k", 0)
            _whiskers(ax, xs + w * 0.2, v, [s.get("episode_ci95", [None, None]) for s in st], "0.55", 0)
            for xx, s in zip(xs, st):
                ax.plot([xx] * len(s["per_run"]), s["per_run"], "k.", ms=3)
        ax.set_xticks(x, conditions, rotation=20, fontsize=8)
        ax.set_title(f"{title}: IQM across runs, 95% CI", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=7)
    return _save(fig, out)


def _whiskers(ax, xs, v, cis, color, _z) -> None:
    import numpy as np

    lo = np.array([np.nan if c[0] is None else c[0] for c in cis])
    hi = np.array([np.nan if c[1] is None else c[1] for c in cis])
    ok = np.isfinite(lo) & np.isfinite(hi) & np.isfinite(v)
    if ok.any():
        ax.errorbar(xs[ok], v[ok], yerr=[v[ok] - lo[ok], hi[ok] - v[ok]], fmt="none", ecolor=color, capsize=2, lw=1)


def plot_condition(summary, condition, out) -> pathlib.Path:
    """One condition: the IQM and 95% intervals of speed error and falls per group, and the performance
    profile (fraction of episodes whose speed error exceeds tau, a fall exceeding every tau; lower is
    better) with its bootstrap band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from rhex_gym.plots import _save

    groups = summary[condition]["groups"]
    labels = list(groups)
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8), constrained_layout=True)
    y = np.arange(len(labels))
    for ax, (key, title) in zip(axes[:2], PLOT_METRICS):
        st = [groups[lab]["metrics"][key] for lab in labels]
        for k, s in enumerate(st):
            if s["iqm"] is None:
                continue
            lo, hi = s["ci95"]
            ax.barh(k, hi - lo, left=lo, height=0.5, color=f"C{k}", alpha=0.6)
            ax.plot([s["iqm"]] * 2, [k - 0.25, k + 0.25], "k-", lw=2)
            e = s.get("episode_ci95") or [None, None]
            if e[0] is not None:
                ax.plot(e, [k - 0.35] * 2, "-", color="0.45", lw=1)
            ax.plot(s["per_run"], [k] * len(s["per_run"]), "k.", ms=3)
        ax.set_xlim(left=0.0)
        ax.set_yticks(y, labels, fontsize=8)
        ax.set_title(f"{condition}: {title}\nIQM (line), 95% CI over runs (bar), over episodes (grey)", fontsize=9)
        ax.grid(axis="x", alpha=0.3)
    ax = axes[2]
    for k, lab in enumerate(labels):
        p = groups[lab]["profile"]
        ax.plot(p["tau"], p["fraction"], color=f"C{k}", label=lab)
        ax.fill_between(p["tau"], p["lo"], p["hi"], color=f"C{k}", alpha=0.2)
    ax.set_xlabel("tau: speed error (m/s)")
    ax.set_ylabel("fraction of episodes with error > tau or a fall")
    ax.set_title(f"{condition}: performance profile (lower is better)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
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


def _ci(st, scale: float = 1.0, spec: str = ".4f") -> str:
    if st["iqm"] is None:
        return "-"
    lo, hi = st["ci95"]
    return f"{st['iqm'] * scale:{spec}} [{lo * scale:{spec}}, {hi * scale:{spec}}]"


def _group_rows(summary, conditions):
    """Per condition, its groups' cells: (condition, group, runs, speed error, falls, falls over episodes),
    each as text: IQM across runs [95% CI over runs], and the falls' interval over the episodes."""
    for c in conditions:
        rows = []
        for lab, g in summary[c]["groups"].items():
            f = g["metrics"]["fall_rate"]
            e = f.get("episode_ci95") or [None, None]
            ep = "-" if e[0] is None else f"[{100 * e[0]:.1f}, {100 * e[1]:.1f}]"
            rows.append((c, lab, g["n_runs"], _ci(g["metrics"]["speed_error"]), _ci(f, 100.0, ".1f"), ep))
        yield rows


def format_groups(summary, conditions) -> str:
    """Per condition and group: IQM across runs [95% CI over runs] of the speed error and the falls."""
    head = (f"{'condition':<14}{'group':<24}{'runs':>5}  {'|err| m/s: IQM [95% CI]':<32}"
            f"{'falls %: IQM [95% CI]':<26}falls %, CI over episodes")
    lines = [head, "-" * len(head)]
    for rows in _group_rows(summary, conditions):
        lines += [f"{c:<14}{lab:<24}{n:>5}  {err:<32}{falls:<26}{ep}" for c, lab, n, err, falls, ep in rows]
        lines.append("")
    return "\n".join(lines)


def markdown_table(summary, conditions, episodes: int) -> str:
    """The comparison as a Markdown table (evaluate.md; the README's table is this one): the cells of
    `format_groups`, one row per condition and group."""
    lines = [f"| condition | group | runs | speed error, m/s: IQM [95% CI] | falls, %: IQM [95% CI] | falls, %: 95% CI "
             f"over the {episodes} episodes |", "| --- | --- | --- | --- | --- | --- |"]
    for rows in _group_rows(summary, conditions):
        lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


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


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "?"


def main(args) -> int:
    from rhex_gym.rl.baselines import domain_path, parse_range
    from rhex_gym.rl.compare import (
        check_conditions,
        compare,
        eigen_comparison,
        evaluation_seeds,
        group_models,
        load_models,
    )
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
                                      args.threads, progress=not args.no_progress, reps=args.bootstrap_reps,
                                      bootstrap_seed=args.bootstrap_seed)
    groups = group_models(models)
    print(format_table(rows, conditions))
    print(f"per group of models (the seeds of one training config are one group, each baseline its own; IQM across "
          f"runs of each run's mean over the {args.episodes} episodes, stratified bootstrap 95% CI over runs, "
          f"{args.bootstrap_reps} resamples, seed {args.bootstrap_seed}; a group of one run has no interval over "
          "runs, see the one over episodes):")
    print(format_groups(summary, conditions))
    first = [g for g in groups if g["label"] == summary[conditions[0]]["policy_group"]][0]
    if len(first["models"]) > 1:
        print(f"{first['label']}: mean ± sd across its {len(first['models'])} runs (sd: sample standard deviation "
              "across runs; the best gait is one deterministic schedule, evaluated once on the same seeds):")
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
        "groups": [{k: g[k] for k in ("label", "kind", "models")} for g in groups],
        "seeds": evaluation_seeds(args.seed, args.episodes),
        "bootstrap": {"reps": args.bootstrap_reps, "seed": args.bootstrap_seed, "method": "percentile",
                      "confidence": 0.95, "library": f"rliable {_version('rliable')}"},
    })
    print(f"wrote {out / 'evaluate.json'}")
    print(f"wrote {write_atomic(out / 'evaluate.md', markdown_table(summary, conditions, args.episodes))}")
    if not args.no_plot:
        print(f"wrote {plot(summary, conditions, out / 'evaluate.png')}")
        for c in conditions:
            print(f"wrote {plot_condition(summary, c, out / f'evaluate_{c}.png')}")
    print(f"({time.monotonic() - t0:.0f} s)")
    return 0
