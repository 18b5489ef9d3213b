"""``rhex-gym dataset POLICY``: episodes of a policy (``gait:NAME``, ``control:lqr``, ``control:library``, a run
directory of ``rhex-gym train``) under one condition recorded as a Minari dataset for offline RL, with the env
spec, so that ``minari.load_dataset(ID).recover_environment()`` rebuilds the env (the ``dataset`` extra;
docs/RL.md, "Datasets")."""

from __future__ import annotations

import time

from rhex_gym.commands.flags import add_episode_options, out_dir
from rhex_gym.rl.config import CONDITIONS

HELP = "record episodes of a policy under a condition as a Minari dataset (offline RL)"


def add_parser(sub) -> None:
    p = sub.add_parser("dataset", help=HELP, description=HELP)
    p.add_argument("policy", metavar="POLICY", help="gait:NAME, control:lqr, control:library or a run directory")
    p.add_argument("--condition", choices=CONDITIONS, default="nominal", help="default nominal")
    add_episode_options(p, 100, "dataset", 30_000, "default 30000, apart from training's and evaluate's")
    p.add_argument("--root", type=out_dir, default="datasets",
                   help="folder of the Minari datasets (MINARI_DATASETS_PATH of minari.load_dataset; default "
                   "./datasets)")
    p.add_argument("--dataset-id", default=None,
                   help="Minari dataset id (default rhex-gym/<condition>-<policy>-v0)")
    p.add_argument("--domain", help="domain spec (default: the run's own, else configs/domain_default.yaml)")
    p.add_argument("--target-speed", default=None, help="lo:hi (default: the run's training range, else 0.3:0.7)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(run=main)


def main(args) -> int:
    import numpy as np

    from rhex_gym.rl.baselines import domain_path, parse_range
    from rhex_gym.rl.dataset import datasets_root, default_dataset_id, record

    t0 = time.monotonic()
    target = parse_range(args.target_speed) if args.target_speed else None
    domain = args.domain or (None if not args.policy.startswith(("gait:", "control:")) else domain_path(None))
    ds = record(args.policy, args.condition, args.episodes, args.strides, args.seed, args.root,
                dataset_id=args.dataset_id, domain=domain, target=target, progress=not args.no_progress)
    eps = list(ds.iterate_episodes())
    returns = np.array([float(np.sum(e.rewards)) for e in eps])
    falls = sum(bool(e.terminations[-1]) for e in eps)
    dsid = args.dataset_id or default_dataset_id(args.policy, args.condition)
    with datasets_root(args.root) as root:
        print(f"dataset {dsid}: {ds.total_episodes} episodes, {ds.total_steps} strides, mean return "
              f"{returns.mean():.2f}, {falls} ended by a fall; seeds {args.seed}..{args.seed + args.episodes - 1}")
        print(f"under {root} ({time.monotonic() - t0:.0f} s); load it with MINARI_DATASETS_PATH={root} and "
              f"minari.load_dataset({dsid!r}), the env with .recover_environment()")
    return 0
