"""``rhex-gym claims``: every checkable claim of the paper, judged on the model (and on each reading)."""

from __future__ import annotations

import json
import sys

from rhex_gym import claims, claims_pitching
from rhex_gym.commands.flags import ATTRACTOR_STRIDES, int_in, out_file
from rhex_gym.io import write_json

HELP = "the paper's checkable claims, each judged reproduced / partly / not on the model"


def add_parser(sub) -> None:
    p = sub.add_parser("claims", help=HELP, description=HELP)
    p.add_argument("--config", help="plant config TOML (default: the paper's values and this project's defaults)")
    p.add_argument(
        "--jogging",
        default="jogging",
        choices=("jogging", "jogging_table3"),
        help="preset for Table 3's jogging row (default jogging, t_c = 0.53 s)",
    )
    p.add_argument(
        "--readings",
        action="store_true",
        help="judge every reading of rhex_gym.readings on top of --config, and print the table (under plant.body "
        "= \"pitching\" both bodies' verdicts per reading, schema rhex-gym.readings.pitching/1)",
    )
    p.add_argument("--strides", type=int_in(*ATTRACTOR_STRIDES), default=6000,
                   help="strides of the Sec. 3.2 long run, {}-{} (default 6000)".format(*ATTRACTOR_STRIDES))
    p.add_argument("--json", action="store_true",
                   help="print JSON (schema rhex-gym.claims/1; rhex-gym.claims.pitching/1 under plant.body = "
                        "\"pitching\", both bodies' verdicts)")
    p.add_argument("--out", type=out_file, help="also write the JSON to this file (atomically)")
    p.set_defaults(run=main)


def main(args) -> int:
    progress = lambda n, s: print(f"  {n}: {s}", file=sys.stderr)  # noqa: E731
    if args.readings and claims_pitching.is_pitching(args.config):
        doc = claims_pitching.judge_readings(args.config, strides=args.strides, progress=progress)
        text = claims_pitching.readings_text(doc)
    elif args.readings:
        rows = claims.judge_readings(args.config, strides=args.strides, progress=progress)
        doc = {"schema": "rhex-gym.readings/1", "readings": rows}
        text = claims.readings_table(rows)
    elif claims_pitching.is_pitching(args.config):
        doc = claims_pitching.run(args.config, args.jogging, args.strides)
        text = claims_pitching.format_text(doc)
    else:
        doc = claims.run(args.config, args.jogging, args.strides)
        text = claims.format_text(doc)
    if args.out:
        write_json(args.out, doc)
    print(json.dumps(doc, indent=2) if args.json else text)
    return 0
