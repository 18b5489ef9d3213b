"""``rhex-gym terrain``: the stride map with a ground-height input (issue 16): dP/dh at each periodic gait,
the largest single step down and up each gait survives, and the recovery after a step down. Under the pitching
body (``[plant] body = "pitching"``, src/pitching/terrain.rs) the largest steps from each gait's period-1 gait,
beside the point model's (schema ``rhex-gym.terrain.pitching/1``)."""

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


def format_pitching_report(r: dict) -> str:
    b = r["body"]
    lines = [
        f"pitching body (I = {b['inertia']} kg m^2, d = {b['hip_spacing']} m, L = {b['length']} m"
        f"{', pitch locked' if b['lock_pitch'] else ''}): largest single step survived ({r['survive_strides']} "
        f"strides after it, no fall) from each gait's period-1 gait, cm; bisection to {100 * r['tolerance']:.3g} cm",
        f"{'gait':<16}{'down':>8}{'(half)':>9}{'up':>8}{'(half)':>9}   {'point down':>10}{'point up':>9}   gait",
    ]
    for g in r["gaits"]:
        point = (f"{_cm(g['point_max_step_down']):>10}{_cm(g['point_max_step_up']):>9}" if g["point_periodic"]
                 else f"{'none':>10}{'':>9}")
        if not g["periodic"]:
            lines.append(f"{g['gait']:<16}{'':>34}   {point}   no period-1 gait: {g['note'][:80]}")
            continue
        eig = g["max_abs_eigenvalue"]
        gait = (f"{g['mean_speed']:.3f} m/s, pitch {g['pitch_amplitude']:.3f} rad, "
                f"max|eig| {eig:.3f}" if eig is not None else f"{g['mean_speed']:.3f} m/s")
        if not g["survives_flat"]:
            lines.append(f"{g['gait']:<16}{'falls on flat ground':>34}   {point}   {gait}")
            continue
        lines.append(
            f"{g['gait']:<16}{_cm(g['max_step_down']):>8}{_cm(g['max_step_down_half_tol']):>9}"
            f"{_cm(g['max_step_up']):>8}{_cm(g['max_step_up_half_tol']):>9}   {point}   {gait}"
        )
    return "\n".join(lines)


def main(args) -> int:
    gaits = list(analysis.PAPER_GAITS) if args.gait == "all" else [args.gait]
    if analysis.is_pitching(args.config):
        from rhex_gym import _rhex

        r = json.loads(_rhex.pitching_terrain_json(gaits, args.config, args.lo_rule, args.tolerance, args.threads))
        print(json.dumps(r, indent=2) if args.json else format_pitching_report(r))
        if args.plot:
            print("no recovery figure under the pitching body (the point model's: omit --config's pitching body)")
        return 0
    r = analysis.terrain(gaits, args.lo_rule, args.config, args.tolerance, args.recovery_step, args.threads)
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        print(format_report(r))
    if args.plot:
        from rhex_gym import plots

        print(f"wrote {plots.terrain_recovery(r, pathlib.Path(args.plot) / 'terrain_recovery.png')}")
    return 0
