"""The ``rhex-gym`` command line: one subcommand per job, each in its own module."""

from __future__ import annotations

import argparse
import sys

from rhex_gym import RhexError


def _add_gaits(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("gaits", help="simulate every preset gait (Table 3) and report what it is")
    p.add_argument("--lo-rule", help="liftoff rule: vertical_force, leg_force, literal_eq14, rest_length")
    p.add_argument("--config", help="plant config TOML (robot, motor, plant, initial)")
    p.add_argument("--strides", type=int, default=100, help="strides per gait (default 100)")
    p.add_argument("--json", action="store_true", help="print a JSON list instead of a table")
    p.set_defaults(run=lambda a: __import__("rhex_gym.gait_table", fromlist=["main"]).main(a))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rhex-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    _add_gaits(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except RhexError as e:
        print(f"rhex-gym {args.command}: {type(e).__name__}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
