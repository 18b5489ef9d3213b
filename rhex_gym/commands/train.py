"""``rhex-gym train``: SB3 PPO or SAC on the native SB3 VecEnv, from an rl-zoo3-style YAML config, with
atomic checkpoints (model, optimiser, VecNormalize statistics, env and RNG state) at intervals and on
interrupt, and ``--resume`` that continues exactly where the last checkpoint was taken.

Needs the ``sb3`` extra (``pip install 'rhex-gym[sb3]'``); TensorBoard is optional."""

from __future__ import annotations

import pathlib
import signal
import sys
import time

from rhex_gym import ConfigError
from rhex_gym.io import write_atomic

HELP = "train a PPO/SAC stride controller on RHexSLIP-v0 from a YAML config (needs the sb3 extra)"


def add_parser(sub) -> None:
    p = sub.add_parser("train", help=HELP, description=HELP)
    p.add_argument("--config", help="rl-zoo3-style YAML keyed by env id (e.g. configs/ppo.yaml)")
    p.add_argument("--out", help="run directory (default runs/<config name>-seed<seed>)")
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    p.add_argument("--resume", action="store_true", help="continue from the run directory's last checkpoint")
    p.add_argument("--timesteps", type=int, help="override n_timesteps (the total, counted across resumes)")
    p.add_argument("--checkpoint-every", type=int, help="override rhex_gym.checkpoint_every (timesteps)")
    p.add_argument("--tensorboard", metavar="DIR", help="TensorBoard log dir (needs tensorboard installed)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--export-zoo", metavar="FILE", help="write the config as an rl-zoo3 hyperparameter file "
                   "(env kwargs expanded) and exit")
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


def _make_callback(run_dir, cfg, meta, total, progress, interrupt_at, t0):
    from stable_baselines3.common.callbacks import BaseCallback

    from rhex_gym.rl import checkpoint as ck
    from rhex_gym.rl.training import raw_env, vecnorm

    class Checkpointer(BaseCallback):
        """Snapshots at every rollout start (a consistent point: the last update is done, no partial
        rollout); writes one every ``checkpoint_every`` timesteps; the trainer writes the last one on
        interrupt. Also drives the progress bar and the test hook ``--interrupt-at``."""

        def __init__(self):
            super().__init__()
            self.last = None
            self.next_at = None
            self.bar = None

        def _on_training_start(self):
            n = self.model.num_timesteps
            self.next_at = (n // cfg.checkpoint_every + 1) * cfg.checkpoint_every
            if progress:
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=n, unit="stride", desc="train", dynamic_ncols=True,
                                file=sys.stderr, smoothing=0.05)

        def _on_rollout_start(self):
            self.last = ck.snapshot(self.model, raw_env(self.model), vecnorm(self.model))
            if self.model.num_timesteps >= self.next_at:
                self.save()
                self.next_at = (self.model.num_timesteps // cfg.checkpoint_every + 1) * cfg.checkpoint_every

        def save(self, snap=None):
            snap = snap or self.last
            if snap is None:
                return None
            m = dict(meta, wall_time_s=round(time.monotonic() - t0, 2) + meta.get("wall_time_prev_s", 0.0))
            m["episodes"] = len(self.model.ep_info_buffer or [])
            ep = list(self.model.ep_info_buffer or [])
            m["mean_episode_return"] = float(sum(e["r"] for e in ep) / len(ep)) if ep else None
            m["mean_episode_length"] = float(sum(e["l"] for e in ep) / len(ep)) if ep else None
            return ck.write(run_dir, snap, m)

        def _on_step(self):
            if self.bar is not None:
                self.bar.n = min(self.model.num_timesteps, total)
                if self.n_calls % 20 == 0:
                    ep = list(self.model.ep_info_buffer or [])
                    if ep:
                        self.bar.set_postfix(ret=f"{sum(e['r'] for e in ep) / len(ep):.1f}",
                                             len=f"{sum(e['l'] for e in ep) / len(ep):.0f}", refresh=False)
                    self.bar.refresh()
            if interrupt_at is not None and self.model.num_timesteps >= interrupt_at:
                raise KeyboardInterrupt
            return True

        def close(self):
            if self.bar is not None:
                self.bar.close()

    return Checkpointer()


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
    import yaml

    from rhex_gym.rl import checkpoint as ck
    from rhex_gym.rl.config import load_train_config, sb3_policy_kwargs
    from rhex_gym.rl.training import build_env, raw_env, run_config, vecnorm

    torch.set_num_threads(max(1, args.threads))
    if args.resume:
        if not args.out:
            if not args.config:
                raise ConfigError("--resume needs --out RUN_DIR (or the --config and --seed of the run)")
        run_dir = pathlib.Path(args.out or f"runs/{pathlib.Path(args.config).stem}-seed{args.seed}")
        rec = ck.read(run_dir)
        cfg = run_config(run_dir)
        seed = int(rec["seed"])
    else:
        if not args.config:
            raise ConfigError("rhex-gym train needs --config FILE (or --resume --out RUN_DIR)")
        cfg = load_train_config(args.config)
        seed = args.seed
        run_dir = pathlib.Path(args.out or f"runs/{pathlib.Path(args.config).stem}-seed{seed}")
        if (run_dir / ck.CHECKPOINT).exists():
            raise ConfigError(f"{run_dir} already has a checkpoint: use --resume, or another --out")
        run_dir.mkdir(parents=True, exist_ok=True)
        # The config as given, with a domain file copied beside it so the run directory is self-contained.
        raw = dict(cfg.raw)
        rx = dict(raw.get("rhex_gym") or {})
        if rx.get("domain"):
            src = pathlib.Path(rx["domain"])
            if not src.is_absolute():
                src = pathlib.Path(args.config).parent / src
            write_atomic(run_dir / src.name, src.read_bytes())
            rx["domain"] = src.name
        raw["rhex_gym"] = rx
        write_atomic(run_dir / "config.yaml", yaml.safe_dump(raw, sort_keys=False))
        rec = None
    if args.timesteps is not None:
        cfg.n_timesteps = int(args.timesteps)
    if args.checkpoint_every is not None:
        cfg.checkpoint_every = int(args.checkpoint_every)

    from stable_baselines3 import PPO, SAC

    algo_cls = PPO if cfg.algo == "ppo" else SAC
    tb = None
    if args.tensorboard:
        try:
            import tensorboard  # noqa: F401

            tb = args.tensorboard
        except ImportError:
            print("rhex-gym train: tensorboard is not installed; --tensorboard ignored", file=sys.stderr)

    meta = {"algo": cfg.algo, "seed": seed, "config": cfg.source, "n_timesteps_target": cfg.n_timesteps}
    if rec is not None:
        model, rec = ck.restore(run_dir, algo_cls, build_env(cfg, seed), tensorboard_log=tb)
        meta["wall_time_prev_s"] = float(rec.get("wall_time_s", 0.0))
        meta["resumed_from"] = int(rec["num_timesteps"])
        print(f"resuming {run_dir} at {model.num_timesteps} timesteps", file=sys.stderr)
    else:
        env = build_env(cfg, seed)
        model = algo_cls(
            cfg.policy,
            env,
            seed=seed,
            device="cpu",
            verbose=0,
            tensorboard_log=tb,
            policy_kwargs=sb3_policy_kwargs(cfg),
            **cfg.algo_kwargs,
        )
    remaining = cfg.n_timesteps - model.num_timesteps
    t0 = time.monotonic()
    cb = _make_callback(run_dir, cfg, meta, cfg.n_timesteps, not args.no_progress, args.interrupt_at, t0)
    interrupted = False

    def _term(signum, frame):  # SIGTERM (a scheduler's stop) is handled like Ctrl-C: checkpoint, then exit
        raise KeyboardInterrupt

    old_term = signal.signal(signal.SIGTERM, _term)
    try:
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=cb, reset_num_timesteps=False,
                        tb_log_name=f"{cfg.algo}-seed{seed}")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        signal.signal(signal.SIGTERM, old_term)
        cb.close()
    if interrupted:
        rec = cb.save()
        where = rec["num_timesteps"] if rec else "nothing yet"
        print(f"rhex-gym train: interrupted; checkpoint at {where} timesteps in {run_dir} "
              f"(continue with --resume --out {run_dir})", file=sys.stderr)
        return 130
    snap = ck.snapshot(model, raw_env(model), vecnorm(model))
    rec = cb.save(snap)
    elapsed = time.monotonic() - t0
    print(f"trained {model.num_timesteps} timesteps in {elapsed:.0f} s "
          f"({(model.num_timesteps - meta.get('resumed_from', 0)) / max(elapsed, 1e-9):.0f} strides/s); "
          f"checkpoint {run_dir / ck.CHECKPOINT}")
    return 0

