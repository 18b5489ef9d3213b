"""argparse types for the commands' flags: a bad value is argparse's error (usage, then ``argument --flag:
VALUE is outside the allowed range [lo, hi]``, exit code 2, as a ``ConfigError`` is) before any work starts.

The ranges are the core's where the value goes to the core (tests/test_cli_errors.py checks them against
it): a value the core would reject, or could not even convert (a negative or 20-digit thread count), is
refused here with the flag's name rather than the core's name for it."""

from __future__ import annotations

import argparse
import math
import pathlib

from rhex_gym import ranges, schema

# src/batch.rs, check_sizes: threads of a BatchSim, analysis or atlas pool; envs of a batch (an episode each).
MAX_THREADS = 1024
MAX_ENVS = 1 << 20
MAX_SEED = 2**64 - 1  # the core's seeds are u64 (episode i: seed + i)
MAX_TRAIN_SEED = 2**32 - 1  # SB3 seeds NumPy's global RNG, which takes 32 bits
MAX_EPISODE_STRIDES = 10**9  # task.max_strides (rhex_gym.envs.settings.CORE_MAX_STRIDES)
GAITS_STRIDES = (1, 1_000_000)  # src/python/functions.rs, gait_table_json
ATTRACTOR_STRIDES = (10, 10_000_000)  # src/python/analysis.rs, attractor_json
TARGET_SPEED = schema.closed_range("task", "target_speed")  # m/s, the core's (src/task.rs TASK_LIMITS)


def _shown(text: str) -> str:
    """A value as given, cut short if it is long (a thousand-digit number is not read)."""
    return text if len(text) <= 40 else text[:40] + "..."


def int_in(lo: int, hi: float = math.inf):
    """An integer flag in [lo, hi]."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            if text.strip().lstrip("+-").isdigit():  # too many digits for int(): out of any range here
                raise argparse.ArgumentTypeError(ranges.unnamed(_shown(text.strip()), lo, hi)) from None
            raise argparse.ArgumentTypeError(f"{_shown(text)!r} is not an integer") from None
        if not ranges.inside(v, lo, hi):
            raise argparse.ArgumentTypeError(ranges.unnamed(_shown(text.strip()), lo, hi))
        return v

    return parse


THREADS = int_in(1, MAX_THREADS)
THREADS_HELP = f"1-{MAX_THREADS}"


def add_episode_options(p, episodes: int, per: str, seed: int, seed_note: str) -> None:
    """``--episodes``, ``--strides`` and ``--seed`` of the commands that evaluate policies on episodes."""
    p.add_argument("--episodes", type=int_in(1, MAX_ENVS), default=episodes,
                   help=f"episodes per {per}, 1-{MAX_ENVS} (default {episodes})")
    p.add_argument("--strides", type=int_in(1, MAX_EPISODE_STRIDES), default=200,
                   help="strides per episode, >= 1 (default 200)")
    p.add_argument("--seed", type=int_in(0, MAX_SEED), default=seed,
                   help=f"first episode seed, >= 0 ({seed_note})")


def names(allowed: tuple[str, ...], what: str):
    """A comma-separated list of at least one of ``allowed`` (spaces around the commas ignored)."""

    def parse(text: str) -> list[str]:
        out = [c.strip() for c in text.split(",") if c.strip()]
        if not out:
            raise argparse.ArgumentTypeError(f"{text!r} names no {what}; allowed: {', '.join(allowed)}")
        bad = [c for c in out if c not in allowed]
        if bad:
            raise argparse.ArgumentTypeError(f"unknown {what} {bad}; allowed: {', '.join(allowed)}")
        return out

    return parse


def floats_in(lo: float, hi: float):
    """A comma-separated list of finite numbers in [lo, hi]; '' is the empty list."""

    def parse(text: str) -> list[float]:
        out = []
        for part in (t.strip() for t in text.split(",")):
            if not part:
                continue
            try:
                v = float(part)
            except ValueError:
                raise argparse.ArgumentTypeError(f"{_shown(part)!r} is not a number") from None
            if not ranges.inside(v, lo, hi):
                raise argparse.ArgumentTypeError(ranges.unnamed(_shown(part), lo, hi))
            out.append(v)
        return out

    return parse


def _under_a_file(p: pathlib.Path) -> pathlib.Path | None:
    """The first existing folder-or-file above ``p``, if it is a file (nothing can be created under it)."""
    for a in p.parents:
        if a.exists():
            return None if a.is_dir() else a
    return None


def out_dir(text: str) -> str:
    """A folder to write into (created if missing): not an existing file, nor under one."""
    p = pathlib.Path(text)
    if p.exists() and not p.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file, not a folder")
    f = _under_a_file(p)
    if f is not None:
        raise argparse.ArgumentTypeError(f"{text!r} cannot be created: {str(f)!r} is a file")
    return text


def out_file(text: str) -> str:
    """A file to write (its folder created if missing): not an existing folder, nor under a file."""
    p = pathlib.Path(text)
    if p.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file")
    f = _under_a_file(p)
    if f is not None:
        raise argparse.ArgumentTypeError(f"{text!r} cannot be created: {str(f)!r} is a file")
    return text
