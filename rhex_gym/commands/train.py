"""``rhex-gym train``: SB3 PPO or SAC on the native SB3 VecEnv, from an rl-zoo3-style YAML config, with
atomic checkpoints (model, optimiser, VecNormalize statistics, env and RNG state) at intervals and on
interrupt, and ``--resume`` that continues exactly where the last checkpoint was taken.

Needs the ``sb3`` extra (``pip install 'rhex-gym[sb3]'``); TensorBoard is optional."""

from __future__ import annotations

import pathlib
import sys

from rhex_gym import ConfigError
from rhex_gym.commands.flags import MAX_TRAIN_SEED, THREADS, THREADS_HELP, int_in, out_dir, out_file
from rhex_gym.io import write_atomic

HELP = "train a PPO/SAC stride controller on RHexSLIP-v0 from a YAML config (needs the sb3 extra)"


def add_parser(sub) -> None:
    p = sub.add_parser("train", help=HELP, description=HELP)
    p.add_argument("--config", help="rl-zoo3-style YAML keyed by env id (e.g. configs/ppo.yaml)")
    p.add_argument("--out", type=out_dir, help="run directory (default runs/<config name>-seed<seed>)")
    p.add_argument("--seed", type=int_in(0, MAX_TRAIN_SEED), default=0,
                   help=f"training seed, 0-{MAX_TRAIN_SEED} (default 0)")
    p.add_argument("--resume", action="store_true", help="continue from the run directory's last checkpoint")
    p.add_argument("--timesteps", type=int_in(1), help="override n_timesteps, >= 1 (the total, counted across resumes)")
    p.add_argument("--checkpoint-every", type=int_in(1), help="override rhex_gym.checkpoint_every (timesteps, >= 1)")
    p.add_argument("--tensorboard", type=out_dir, metavar="DIR",
                   help="TensorBoard log dir (needs tensorboard installed)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--threads", type=THREADS, default=1, help=f"torch threads, {THREADS_HELP} (default 1)")
    p.add_argument("--export-zoo", type=out_file, metavar="FILE",
                   help="write the config as an rl-zoo3 hyperparameter file (env kwargs expanded) and exit")
    p.add_argument("--interrupt-at", type=int, help=argparse_suppress())
    p.set_defaults(run=main)


def argparse_suppress():
    import argparse

    return argparse.SUPPRESS  # --interrupt-at N: raise KeyboardInterrupt at N timesteps (for tests)


def _require_sb3():
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        raise ConfigError("rhex-gym train needs stable-baselines3: pip install 'rhex-gym[sb3]'") from None


def main(args) -> int:
    if args.export_zoo:
        import yaml

        from rhex_gym.rl.config import load_train_config, zoo_config

        if not args.config:
            raise ConfigError("--export-zoo needs --config FILE")
        text = yaml.safe_dump(zoo_config(load_train_config(args.config)), sort_keys=False)
        write_atomic(args.export_zoo, f"# rl-zoo3 hyperparameters exported from {args.config}\n" + text)
        print(f"wrote {args.export_zoo}")
        return 0
    _require_sb3()
    import torch

    from rhex_gym.rl import checkpoint as ck
    from rhex_gym.rl.training import existing_run, new_run, train

    torch.set_num_threads(args.threads)
    if args.resume:
        if not args.out:
            if not args.config:
                raise ConfigError("--resume needs --out RUN_DIR (or the --config and --seed of the run)")
        run_dir = pathlib.Path(args.out or f"runs/{pathlib.Path(args.config).stem}-seed{args.seed}")
        cfg, rec = existing_run(run_dir)
        seed = int(rec["seed"])
    else:
        if not args.config:
            raise ConfigError("rhex-gym train needs --config FILE (or --resume --out RUN_DIR)")
        seed = args.seed
        cfg, run_dir = new_run(args.config, seed, args.out)
        rec = None
    if args.timesteps is not None:
        cfg.n_timesteps = int(args.timesteps)
    if args.checkpoint_every is not None:
        cfg.checkpoint_every = int(args.checkpoint_every)
    tb = None
    if args.tensorboard:
        try:
            import tensorboard  # noqa: F401

            tb = args.tensorboard
        except ImportError:
            print("rhex-gym train: tensorboard is not installed; --tensorboard ignored", file=sys.stderr)
    r = train(cfg, run_dir, seed, rec, tensorboard=tb, progress=not args.no_progress, interrupt_at=args.interrupt_at)
    if r["interrupted"]:
        where = r["record"]["num_timesteps"] if r["record"] else "nothing yet"
        print(f"rhex-gym train: interrupted; checkpoint at {where} timesteps in {run_dir} "
              f"(continue with --resume --out {run_dir})", file=sys.stderr)
        return 130
    elapsed = r["elapsed_s"]
    print(f"trained {r['num_timesteps']} timesteps in {elapsed:.0f} s "
          f"({(r['num_timesteps'] - r['resumed_from']) / max(elapsed, 1e-9):.0f} strides/s); "
          f"checkpoint {run_dir / ck.CHECKPOINT}")
    return 0
