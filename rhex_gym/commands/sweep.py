"""``rhex-gym sweep``: Ray Tune over ``rhex-gym train`` (the library is :mod:`rhex_gym.ray.sweep`).

Needs the ``ray`` extra (``pip install 'rhex-gym[ray]'``)."""

from __future__ import annotations

import pathlib
import sys

from rhex_gym import ConfigError
from rhex_gym.commands.flags import out_dir

HELP = "Ray Tune sweep over train: hyperparameters x seeds, retried and resumable trials (needs the ray extra)"


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help=HELP, description=HELP)
    p.add_argument("--config", required=True, help="sweep YAML (e.g. configs/sweep_ppo.yaml)")
    p.add_argument("--address", help="join a running Ray cluster (HOST:PORT); default: start a local Ray "
                   "sized to the CPUs this process may use")
    p.add_argument("--out", type=out_dir, help="experiment folder (default: the config's out)")
    p.add_argument("--resume", action="store_true", help="continue the sweep in the experiment folder: finished "
                   "trials stay, the others restart from their last checkpoint")
    p.add_argument("--quiet", action="store_true", help="no Tune status table while running")
    p.set_defaults(run=main)


def main(args) -> int:
    try:
        import ray  # noqa: F401
        import stable_baselines3  # noqa: F401
    except ImportError:
        raise ConfigError("rhex-gym sweep needs Ray Tune and stable-baselines3: pip install 'rhex-gym[ray]'") from None
    from rhex_gym.ray import sweep

    cfg = sweep.load_sweep_config(args.config)
    res = sweep.run_sweep(cfg, out=args.out, address=args.address, resume=args.resume, verbose=0 if args.quiet else 1)
    return report(res, pathlib.Path(args.out or cfg.out), args)


def report(res, exp: pathlib.Path, args) -> int:
    """Prints the results table; the exit code: 0 when every trial finished, 130 when the sweep was
    interrupted (Ctrl-C: Tune stops the trials and returns what they reported), 1 when a trial failed."""
    from rhex_gym.ray import sweep

    print(sweep.format_table(res))
    print(f"wrote {exp / sweep.RESULTS}, {exp / 'sweep_results.csv'}" + (f", {res['plot']}" if "plot" in res else ""))
    if sweep.interrupted(res):
        left = sum(t["status"] != "done" for t in res["trials"])
        print(f"rhex-gym sweep: interrupted with {left} of {len(res['trials'])} trials unfinished; continue with "
              f"rhex-gym sweep --config {args.config} --out {exp} --resume", file=sys.stderr)
        return 130
    failed = [t for t in res["trials"] if t["status"] != "done"]
    return 1 if failed else 0
