"""``rhex-gym attractor``: thousands of strides, classified (paper Sec. 3.2, Fig. 12)."""

from __future__ import annotations

import json
import pathlib

from rhex_gym import analysis
from rhex_gym.io import write_json

HELP = "long-run attractor of a gait and liftoff rule: periodic, quasi-periodic or chaotic"


def add_parser(sub) -> None:
    p = sub.add_parser("attractor", help=HELP, description=HELP)
    p.add_argument("--gait", help="preset name (default: the config's gait, or jogging without --config)")
    p.add_argument("--lo-rule", default="leg_force", help="liftoff rule (default leg_force, as Fig. 12)")
    p.add_argument("--strides", type=int, default=6000, help="strides to simulate (default 6000, as Fig. 12)")
    p.add_argument("--config", help="plant config TOML")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--plot", metavar="DIR", help="write Fig. 12 and the touchdown sequence into DIR")
    p.set_defaults(run=main)


SUMMARY_KEYS = ("strides", "end", "kind", "period_strides", "distinct_states", "lyapunov", "mean_speed")


def main(args) -> int:
    if args.gait is None and args.config is None:
        args.gait = "jogging"
    r = analysis.attractor(args.gait, args.lo_rule, args.strides, args.config)
    name = args.gait or pathlib.Path(args.config).stem
    summary = {"gait": name, "lo_rule": args.lo_rule, **{k: r[k] for k in SUMMARY_KEYS}}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        lyap = "-" if r["lyapunov"] is None else f"{r['lyapunov']:.4g} per stride"
        print(
            f"{name} with LO rule {args.lo_rule}: {r['kind']} after {r['strides']} strides ({r['end']}); "
            f"period {r['period_strides']}, {r['distinct_states']} distinct touchdown states in the tail, "
            f"largest Lyapunov exponent {lyap}, mean speed {r['mean_speed']:.4f} m/s"
        )
    if args.plot:
        from rhex_gym import plots

        out = pathlib.Path(args.plot)
        write_json(out / f"attractor_{name}_{args.lo_rule}.json", {**summary, **r})
        seg = _segment(args, r) if r["kind"] != "fell" else None
        print(f"wrote {plots.fig12(r, seg, out / f'fig12_{name}_{args.lo_rule}.png')}")
    return 0


def _segment(args, r: dict):
    """Five strides of the gait in (y, z) from the run's last touchdown."""
    if len(r["last_state"]) < 3:
        return None
    return analysis.trajectory(r["last_state"], 5, args.gait, args.lo_rule, args.config)
