"""rhex-gym: the RHex-SLIP hexapod model (Seipel, Lin & Holmes) for analysis and RL."""

from __future__ import annotations

import argparse
import importlib
import sys

from rhex_gym import RhexError

# Subcommand -> module in rhex_gym.commands (imported when used, so `gaits` never loads matplotlib).
# `perf` (speed; alias `bench`) and `baselines` (RL baselines; alias `benchmark`) are different commands.
COMMANDS = ("gaits", "analyze", "attractor", "atlas", "claims", "library", "perf", "baselines", "train", "evaluate",
            "sweep", "terrain", "render", "dataset")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rhex-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        importlib.import_module(f"rhex_gym.commands.{name}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs a command; returns the exit code: 0, 2 for bad input (a flag argparse refuses, with its usage,
    or a ``RhexError``, on one line), 130 on Ctrl-C."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # argparse's error (code 2) or --help (0), as a code like a ConfigError's
        return e.code if isinstance(e.code, int) else 2
    try:
        return int(args.run(args) or 0)
    except RhexError as e:
        print(f"rhex-gym {args.command}: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rhex-gym {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
