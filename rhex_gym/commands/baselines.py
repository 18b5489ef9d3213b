"""``rhex-gym baselines`` (alias ``benchmark``): fixed open-loop policies on RHexSLIP-v0 (each Table 3 gait
as a constant action, the best of them per target speed, and a random policy) under three conditions:
nominal, random perturbations, perturbations and domain randomisation. Prints a table, writes JSON and
CSV, and plots."""

from __future__ import annotations

import csv
import io
import pathlib
import time

from rhex_gym.commands.flags import THREADS, THREADS_HELP, add_episode_options, names, out_dir
from rhex_gym.io import write_atomic, write_json
from rhex_gym.rl.baselines import domain_path, parse_range, run
from rhex_gym.rl.config import CONDITIONS

HELP = "open-loop baselines (Table 3 gaits, best gait per target speed, random) under three conditions"
DEFAULT_CONDITIONS = ("nominal", "perturbed", "perturbed_dr")
COLUMNS = ("mean_speed", "speed_error", "return", "falls", "recovery_strides", "cot")


def add_parser(sub) -> None:
    # `benchmark` is the command's first name, kept as an alias (`bench`, now `perf`, times the core).
    p = sub.add_parser("baselines", aliases=["benchmark"], help=HELP, description=HELP)
    p.add_argument("--domain", help="domain randomisation spec (default configs/domain_default.yaml if present, "
                   "else the built-in copy of it)")
    p.add_argument("--conditions", type=names(CONDITIONS, "conditions"), default=",".join(DEFAULT_CONDITIONS),
                   help="comma-separated: nominal, perturbed, perturbed_dr, strong, rough (default the first three)")
    add_episode_options(p, 32, "policy and condition", 10_000, "episode i: seed + i")
    p.add_argument("--target-speed", default="0.3:0.7", help="target speed range lo:hi, m/s (default 0.3:0.7, "
                   "around the Table 3 gaits' model speeds 0.33-0.58)")
    p.add_argument("--out", type=out_dir, default="results/benchmark", help="output dir for JSON, CSV and plot")
    p.add_argument("--no-plot", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--threads", type=THREADS, default=1, help=f"core threads, {THREADS_HELP} (default 1)")
    p.add_argument("--policy", action="append", default=[], metavar="SPEC",
                   help="also evaluate this baseline (repeatable): control:lqr, control:library, gait:NAME")
    p.set_defaults(run=main)


def _fmt(v, spec):
    if v is None:
        width = "".join(ch for ch in spec.split(".")[0] if ch.isdigit())
        return "-".rjust(int(width) if width else 1)
    return format(v, spec)


def format_table(rows: list[dict], conditions) -> str:
    head = (f"{'condition':<14}{'policy':<16}{'speed':>7}{'|err|':>7}{'return':>9}{'falls':>8}"
            f"{'recover':>9}{'CoT':>7}")
    lines = [head, "-" * len(head)]
    for cond in conditions:
        for r in (r for r in rows if r["condition"] == cond):
            lines.append(
                f"{cond:<14}{r['policy']:<16}{_fmt(r['mean_speed'], '7.3f')}{_fmt(r['speed_error'], '7.3f')}"
                f"{_fmt(r['return'], '9.1f')}{r['falls']:>4d}/{r['episodes']:<3d}"
                f"{_fmt(r['recovery_strides'], '9.2f')}{_fmt(r['cot'], '7.2f')}"
            )
        lines.append("")
    lines.append(
        "speed: mean stride speed after a 10-stride warm-up (m/s); |err|: mean |speed - target|; return: sum of "
        "rewards;\nfalls: episodes ended by a fall; recover: mean strides until the speed is back within "
        "max(10%, 0.05 m/s)\nof its pre-perturbation value (recovered events only); CoT: mean cost of transport."
    )
    return "\n".join(lines)


def to_csv(rows: list[dict]) -> str:
    keys = ["condition", "policy", "episodes", "mean_speed", "speed_error", "return", "falls", "fall_rate",
            "mean_length", "recovery_strides", "recovery_events", "recovered", "recovery_fell",
            "recovery_censored", "cot"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})
    return buf.getvalue()


def plot(rows: list[dict], conditions, out) -> pathlib.Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from rhex_gym.plots import _save

    policies = list(dict.fromkeys(r["policy"] for r in rows))
    metrics = [("speed_error", "mean |speed - target| (m/s)"), ("fall_rate", "fraction of episodes that fall"),
               ("recovery_strides", "strides to recover"), ("cot", "cost of transport")]
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 4), constrained_layout=True)
    width = 0.8 / max(1, len(conditions))
    x = np.arange(len(policies))
    for ax, (key, label) in zip(axes, metrics):
        for j, cond in enumerate(conditions):
            by = {r["policy"]: r for r in rows if r["condition"] == cond}
            vals = [by[p][key] if p in by and by[p][key] is not None else np.nan for p in policies]
            ax.bar(x + (j - (len(conditions) - 1) / 2) * width, vals, width, label=cond)
        ax.set_xticks(x, policies, rotation=45, ha="right", fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    return _save(fig, out)


def main(args) -> int:
    from rhex_gym.rl.config import load_domain

    conditions = args.conditions
    dpath = domain_path(args.domain)
    domain = load_domain(dpath)
    target = parse_range(args.target_speed)
    t0 = time.monotonic()
    from rhex_gym.rl.policies import from_spec

    extra = [from_spec(spec) for spec in args.policy]
    res = run(conditions, domain, args.episodes, args.strides, args.seed, target, args.threads,
              progress=not args.no_progress, extra_policies=extra)
    elapsed = time.monotonic() - t0
    print(format_table(res["rows"], conditions))
    by_target = res["schedule"]["by_target"].items()
    print("best gait per target speed: " + ", ".join(f"{t} m/s -> {g}" for t, g in by_target))
    out = pathlib.Path(args.out)
    meta = {"domain": dpath or "built-in default", "conditions": conditions, "episodes": args.episodes,
            "strides": args.strides, "seed": args.seed, "target_speed": list(target), "elapsed_s": round(elapsed, 1),
            "domain_spec": {k: {kk: list(vv) if isinstance(vv, tuple) else vv for kk, vv in v.items()}
                            for k, v in domain.items()}}
    write_json(out / "benchmark.json", {**meta, **res})
    write_atomic(out / "benchmark.csv", to_csv(res["rows"]))
    print(f"wrote {out / 'benchmark.json'}, {out / 'benchmark.csv'}")
    if not args.no_plot:
        print(f"wrote {plot(res['rows'], conditions, out / 'benchmark.png')}")
    print(f"({elapsed:.0f} s)")
    return 0
