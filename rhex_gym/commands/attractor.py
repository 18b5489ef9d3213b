"""``rhex-gym attractor``: thousands of strides, classified (paper Sec. 3.2, Fig. 12)."""

from __future__ import annotations

import json
import pathlib

from rhex_gym import analysis
from rhex_gym.commands import add_plant_options
from rhex_gym.commands.flags import ATTRACTOR_STRIDES, int_in, out_dir
from rhex_gym.io import write_json

HELP = "long-run attractor of a gait and liftoff rule: periodic, quasi-periodic or chaotic"


def add_parser(sub) -> None:
    p = sub.add_parser("attractor", help=HELP, description=HELP)
    p.add_argument("--gait", help="preset name (default: the config's gait, or jogging without --config)")
    p.add_argument("--strides", type=int_in(*ATTRACTOR_STRIDES), default=6000,
                   help="strides to simulate, {}-{} (default 6000, as Fig. 12)".format(*ATTRACTOR_STRIDES))
    add_plant_options(p, "the config's; leg_force, as Fig. 12, without --config")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--plot", type=out_dir, metavar="DIR", help="write Fig. 12 and the touchdown sequence into DIR")
    p.set_defaults(run=main)


SUMMARY_KEYS = ("strides", "end", "kind", "period_strides", "distinct_states", "lyapunov", "mean_speed")


def main(args) -> int:
    if args.config is None:
        # Without a config: Fig. 12's jogging under leg_force. With one, an option left unset keeps the
        # config's value.
        args.gait = args.gait or "jogging"
        args.lo_rule = args.lo_rule or "leg_force"
    r = analysis.attractor(args.gait, args.lo_rule, args.strides, args.config)
    name = args.gait or pathlib.Path(args.config).stem
    rule = args.lo_rule or analysis.config_value(args.config, "plant", "lo_rule")
    window = min(analysis.ATTRACTOR_TAIL, r["strides"])
    summary = {"gait": name, "lo_rule": rule, **{k: r[k] for k in SUMMARY_KEYS}, "mean_speed_strides": window}
    if "td_theta" in r:  # the pitching body: its pitch at the sections of the tail, peak to peak
        tail = r["td_theta"][-window:]
        summary = {"body": "pitching", **summary, "pitch_range": (max(tail) - min(tail)) if tail else None}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        lyap = "-" if r["lyapunov"] is None else f"{r['lyapunov']:.4g} per stride"
        # The mean speed is over the last strides of the run, which for a short run still include
        # the transient from the starting state.
        short = " (a run this short may still include the transient)" if r["strides"] < 2 * window else ""
        print(
            f"{name} with LO rule {rule}: {r['kind']} after {r['strides']} strides ({r['end']}); "
            f"period {r['period_strides']}, {r['distinct_states']} distinct touchdown states in the tail, "
            f"largest Lyapunov exponent {lyap}, mean speed {r['mean_speed']:.4f} m/s over the last {window} "
            f"strides{short}"
            + (f"; pitch at the sections {summary['pitch_range']:.4f} rad peak to peak (pitching body)"
               if summary.get("pitch_range") is not None else "")
        )
    if args.plot:
        from rhex_gym import plots

        out = pathlib.Path(args.plot)
        write_json(out / f"attractor_{name}_{rule}.json", {**summary, **r})
        # The (y, z) segment is the point model's section trajectory: drawn for the point body only.
        seg = _segment(args, r) if r["kind"] != "fell" and "td_theta" not in r else None
        print(f"wrote {plots.fig12(r, seg, out / f'fig12_{name}_{rule}.png')}")
    return 0


def _segment(args, r: dict):
    """Five strides of the gait in (y, z) from the run's last touchdown."""
    if len(r["last_state"]) < 3:
        return None
    return analysis.trajectory(r["last_state"], 5, args.gait, args.lo_rule, args.config)
