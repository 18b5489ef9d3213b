"""``rhex-gym terrain``: the stride map with a ground-height input (issue 16): dP/dh at each periodic gait,
the largest single step down and up each gait survives, and the recovery after a step down."""

from __future__ import annotations

import json
import pathlib

from rhex_gym import analysis
from rhex_gym.commands import add_plant_options
from rhex_gym.commands.flags import THREADS, THREADS_HELP, out_dir

HELP = "dP/dh, the largest survivable step down and up, and the recovery after a step, per Table 3 gait"
SCHEMA = "rhex-gym.terrain/1"


def add_parser(sub) -> None:
    p = sub.add_parser("terrain", help=HELP, description=HELP)
    p.add_argument("--gait", default="all", help="preset name, or 'all' for the paper's four gaits (default)")
    add_plant_options(p)
    p.add_argument("--tolerance", type=float, default=1e-4, help="bisection tolerance of the step height, m")
    p.add_argument("--recovery-step", type=float, default=-0.03,
                   help="the step of the recovery figure, m (negative: down; default -0.03)")
    p.add_argument("--threads", type=THREADS, default=None,
                   help=f"threads, {THREADS_HELP} (one gait each; default: all cores)")
    p.add_argument("--json", action="store_true", help=f"print the result as JSON (schema {SCHEMA})")
    p.add_argument("--plot", type=out_dir, metavar="DIR",
                   help="write the recovery figure terrain_recovery.png into DIR")
    p.set_defaults(run=main)


def _cm(h) -> str:
    return f">{100 * _max_height():.0f}" if h is None else f"{100 * h:.2f}"


def _max_height() -> float:
    from rhex_gym._rhex import limits

    return float(limits()["terrain_max_height"])


def format_report(r: dict) -> str:
    lines = [
        f"largest single step survived ({r['survive_strides']} strides after it, no fall), cm; "
        f"bisection to {100 * r['tolerance']:.3g} cm (and to half of it)",
        f"{'gait':<16}{'down':>8}{'(half)':>9}{'up':>8}{'(half)':>9}   dP/dh at the gait (per m)",
    ]
    for g in r["gaits"]:
        if not g["periodic"]:
            lines.append(f"{g['gait']:<16}  no periodic gait: {g['note']}")
            continue
        d = g["dp_dh"]
        dp = ", ".join(f"d{k}/dh={v:+.3g}" for k, v in zip(g["labels"], d)) if d else g["note"]
        lines.append(
            f"{g['gait']:<16}{_cm(g['max_step_down']):>8}{_cm(g['max_step_down_half_tol']):>9}"
            f"{_cm(g['max_step_up']):>8}{_cm(g['max_step_up_half_tol']):>9}   {dp}"
        )
    lines.append(f"recovery after a step of {100 * r['recovery_step']:+.1f} cm (to within 1% of the gait):")
    for g in r["gaits"]:
        rec = g.get("recovery")
        if rec:
            n = rec["strides_within_1pct"]
            lines.append(f"  {g['gait']:<16}{rec['outcome']}, " + (f"{n} strides" if n else "not within 1%"))
    return "\n".join(lines)


def main(args) -> int:
    gaits = list(analysis.PAPER_GAITS) if args.gait == "all" else [args.gait]
    r = analysis.terrain(gaits, args.lo_rule, args.config, args.tolerance, args.recovery_step, args.threads)
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        print(format_report(r))
    if args.plot:
        from rhex_gym import plots

        print(f"wrote {plots.terrain_recovery(r, pathlib.Path(args.plot) / 'terrain_recovery.png')}")
    return 0
