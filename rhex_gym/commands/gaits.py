"""``rhex-gym gaits``: every preset gait simulated from a nearby start and reported as what it is."""

from __future__ import annotations

import json

from rhex_gym.analysis import gait_table
from rhex_gym.commands import add_plant_options
from rhex_gym.commands.flags import GAITS_STRIDES, int_in

HELP = "simulate every preset gait (Table 3) from a nearby start and report what it is"


def add_parser(sub) -> None:
    p = sub.add_parser("gaits", help=HELP, description=HELP)
    add_plant_options(p)
    p.add_argument("--strides", type=int_in(*GAITS_STRIDES), default=100,
                   help=f"strides per gait, {GAITS_STRIDES[0]}-{GAITS_STRIDES[1]} (default 100)")
    p.add_argument("--json", action="store_true", help="print a JSON list instead of a table")
    p.set_defaults(run=main)


def format_table(table: list[dict]) -> str:
    """The table; rows of the pitching body (``body_model`` = "pitching") add a pitch amplitude column."""
    pitching = any(r.get("body_model") == "pitching" for r in table)
    pitch_head = f"{'pitch pp':>10}" if pitching else ""
    head = (
        f"{'gait':<16}{'LO rule':<16}{'periodic':>9}{'period':>7}{'mean v':>9}{'robot v':>9}"
        f"{'stride T':>10}{'flight':>8}{'single':>8}{'double':>8}{pitch_head}  end"
    )
    lines = [head, "-" * len(head)]
    for r in table:
        period = "-" if r["period_strides"] is None else str(r["period_strides"])
        robot = "-" if r["robot_speed"] is None else f"{r['robot_speed']:.2f}"
        f = r["fractions"]
        pitch = f"{r['pitch_amplitude']:>10.4f}" if pitching else ""
        lines.append(
            f"{r['gait']:<16}{r['lo_rule']:<16}{('yes' if r['periodic'] else 'no'):>9}{period:>7}"
            f"{r['mean_speed']:>9.3f}{robot:>9}{r['stride_period']:>10.3f}"
            f"{f['flight']:>8.2f}{f['single']:>8.2f}{f['double']:>8.2f}{pitch}  {r['end']} ({r['strides']} strides)"
        )
    lines.append("speeds in m/s, stride period in s; fractions of the stride time (last period, or last quarter).")
    if pitching:
        b = table[0]["body"]
        locked = ", pitch locked" if b["lock_pitch"] else ""
        lines.append(
            f"pitching body (I = {b['inertia']} kg m^2, d = {b['hip_spacing']} m{locked}): pitch pp = peak-to-peak"
            " pitch over those strides, rad; single/double = 1-3/4-6 legs in stance."
        )
    return "\n".join(lines)


def main(args) -> int:
    table = gait_table(args.config, args.strides, args.lo_rule)
    print(json.dumps(table, indent=2) if args.json else format_table(table))
    return 0
