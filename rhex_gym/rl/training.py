"""Training: the env stack, the run directory and its config, and the training loop with its checkpoints
(``train``), as ``rhex-gym train`` runs it; the checkpoint loader (evaluation) shares the env stack.
Needs the ``sb3`` extra."""

from __future__ import annotations

import io
import pathlib
import signal
import sys
import time

import yaml


def build_env(cfg, seed: int):
    """VecNormalize(VecMonitor(RHexSLIPVecEnv)) per the config (no VecNormalize if normalize is off; with
    ``rhex_gym.residual``, a ResidualVecEnv between RHexSLIPVecEnv and VecMonitor, with ``fall_cost`` a
    FallCost; a list of conditions is a MixtureVecEnv in place of the RHexSLIPVecEnv)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from rhex_gym.rl.mixture import FallCost, make_vec_env

    venv = make_vec_env(cfg)  # RHexSLIPVecEnv, or a MixtureVecEnv of them for a list of conditions
    venv.seed(seed)
    if cfg.residual is not None:
        from rhex_gym.rl.policies import from_spec
        from rhex_gym.rl.residual import ResidualVecEnv

        venv = ResidualVecEnv(venv, from_spec(cfg.residual["base"]), cfg.residual["scale"])
    if cfg.fall_cost:
        venv = FallCost(venv, cfg.fall_cost)
    env = VecMonitor(venv)
    if cfg.normalize is not None:
        kw = dict(cfg.normalize)
        kw.setdefault("gamma", cfg.algo_kwargs.get("gamma", 0.99))
        env = VecNormalize(env, **kw)
    return env


def run_config(run_dir: str | pathlib.Path):
    """The training config a run directory was started with (its ``config.yaml``); a missing or damaged
    file is a ``ConfigError`` naming it."""
    from rhex_gym.rl.config import load_yaml, parse_train_config_of

    path = pathlib.Path(run_dir) / "config.yaml"
    return parse_train_config_of(path, load_yaml(path), base_dir=pathlib.Path(run_dir))


def new_run(config: str, seed: int, out: str | None = None):
    """``(cfg, run_dir)`` of a new run: the config loaded and written into the run directory as given,
    with a domain file it names copied beside it (so the directory is self-contained). A directory
    that already has a checkpoint is refused."""
    from rhex_gym import ConfigError
    from rhex_gym.io import write_atomic
    from rhex_gym.rl import checkpoint as ck
    from rhex_gym.rl.config import load_train_config

    cfg = load_train_config(config)
    run_dir = pathlib.Path(out or f"runs/{pathlib.Path(config).stem}-seed{seed}")
    if (run_dir / ck.CHECKPOINT).exists():
        raise ConfigError(f"{run_dir} already has a checkpoint: use --resume, or another --out")
    run_dir.mkdir(parents=True, exist_ok=True)
    raw = dict(cfg.raw)
    rx = dict(raw.get("rhex_gym") or {})
    if rx.get("domain"):
        src = pathlib.Path(rx["domain"])
        if not src.is_absolute():
            src = pathlib.Path(config).parent / src
        write_atomic(run_dir / src.name, src.read_bytes())
        rx["domain"] = src.name
    raw["rhex_gym"] = rx
    write_atomic(run_dir / "config.yaml", yaml.safe_dump(raw, sort_keys=False))
    return cfg, run_dir


def existing_run(run_dir: str | pathlib.Path):
    """``(cfg, rec)`` of a run directory to resume: its config and its last checkpoint's record (its
    files, checked now rather than at the first checkpoint of the resumed run)."""
    from rhex_gym.rl import checkpoint as ck

    rec = ck.read(pathlib.Path(run_dir))
    ck.read_log(run_dir)
    return run_config(run_dir), rec


def train(cfg, run_dir, seed: int, rec=None, tensorboard: str | None = None, progress: bool = True,
          interrupt_at: int | None = None, log=None) -> dict:
    """Trains (or, with the record ``rec`` of a checkpoint, resumes) SB3 PPO or SAC per ``cfg`` to
    ``cfg.n_timesteps``, checkpointing into ``run_dir`` every ``cfg.checkpoint_every`` timesteps and on
    an interrupt (Ctrl-C or SIGTERM). Returns ``interrupted``, ``record`` (the last checkpoint's),
    ``num_timesteps``, ``resumed_from`` and ``elapsed_s``."""
    from stable_baselines3 import PPO, SAC

    from rhex_gym.rl import checkpoint as ck
    from rhex_gym.rl.config import sb3_policy_kwargs

    log = log or sys.stderr
    run_dir = pathlib.Path(run_dir)
    algo_cls = PPO if cfg.algo == "ppo" else SAC
    meta = {"algo": cfg.algo, "seed": seed, "config": cfg.source, "n_timesteps_target": cfg.n_timesteps}
    if rec is not None:
        model, rec = ck.restore(run_dir, algo_cls, build_env(cfg, seed), tensorboard_log=tensorboard)
        meta["wall_time_prev_s"] = float(rec.get("wall_time_s", 0.0))
        meta["resumed_from"] = int(rec["num_timesteps"])
        print(f"resuming {run_dir} at {model.num_timesteps} timesteps", file=log)
    else:
        env = build_env(cfg, seed)
        model = algo_cls(
            cfg.policy,
            env,
            seed=seed,
            device="cpu",
            verbose=0,
            tensorboard_log=tensorboard,
            policy_kwargs=sb3_policy_kwargs(cfg),
            **cfg.algo_kwargs,
        )
    remaining = cfg.n_timesteps - model.num_timesteps
    t0 = time.monotonic()
    cb = checkpointer(run_dir, cfg, meta, cfg.n_timesteps, progress, interrupt_at, t0)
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
    # A run resumed at its end saves nothing: its final checkpoint is on disk (see Checkpointer.save).
    rec = cb.save() if interrupted else cb.save(ck.snapshot(model, raw_env(model), vecnorm(model)))
    return {"interrupted": interrupted, "record": rec, "num_timesteps": model.num_timesteps,
            "resumed_from": meta.get("resumed_from", 0), "elapsed_s": time.monotonic() - t0}


def checkpointer(run_dir, cfg, meta, total, progress, interrupt_at, t0):
    """The SB3 callback that snapshots and writes the checkpoints (and drives the progress bar)."""
    from stable_baselines3.common.callbacks import BaseCallback

    from rhex_gym.rl import checkpoint as ck

    class Checkpointer(BaseCallback):
        """Snapshots at every rollout start (a consistent point: the last update is done, no partial
        rollout); writes one every ``checkpoint_every`` timesteps; the trainer writes the last one on
        interrupt. Also drives the progress bar and the test hook ``--interrupt-at``."""

        def __init__(self):
            super().__init__()
            self.last = None
            self.next_at = None
            self.bar = None
            self.saved_at = meta.get("resumed_from")  # timesteps of the checkpoint on disk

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
            if snap["num_timesteps"] == self.saved_at:
                # Already on disk (an interrupt right after a checkpoint, a run resumed at its end): rewriting
                # it would change nothing but its log entry, and a kill between its files could leave them
                # unlike its checksums.
                return ck.read(run_dir)
            self.saved_at = snap["num_timesteps"]
            m = dict(meta, wall_time_s=round(time.monotonic() - t0, 2) + meta.get("wall_time_prev_s", 0.0))
            m["episodes"] = len(self.model.ep_info_buffer or [])
            ep = list(self.model.ep_info_buffer or [])
            # In float64 whatever the entries' type: VecMonitor's are float32 scalars, a restored buffer's
            # (from the JSON state) floats, and a float32 sum over a mix of both would not be the same number
            # as the uninterrupted run's.
            m["mean_episode_return"] = sum(float(e["r"]) for e in ep) / len(ep) if ep else None
            m["mean_episode_length"] = sum(float(e["l"]) for e in ep) / len(ep) if ep else None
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


def raw_env(model):
    """The model's env below VecNormalize: VecMonitor(RHexSLIPVecEnv)."""
    from stable_baselines3.common.vec_env import VecNormalize

    env = model.get_env()
    return env.venv if isinstance(env, VecNormalize) else env


def vecnorm(model):
    """The model's VecNormalize, or None."""
    from stable_baselines3.common.vec_env import VecNormalize

    env = model.get_env()
    return env if isinstance(env, VecNormalize) else None


def load_policy(run_dir: str | pathlib.Path, device: str = "cpu"):
    """``(model, vecnorm, record)`` of a run's checkpoint for evaluation (VecNormalize frozen)."""
    from rhex_gym.rl import checkpoint as ck

    rec = ck.read(run_dir)
    data = ck.load_bytes(run_dir, rec)
    state = ck.load_state(data["state"])
    algo = rec.get("algo", "ppo")
    if algo == "sac":
        from stable_baselines3 import SAC as cls
    else:
        from stable_baselines3 import PPO as cls
    model = cls.load(io.BytesIO(data["model"]), device=device)
    vecnorm = None
    if state["vecnorm"] is not None:
        vecnorm = build_env(run_config(run_dir), int(rec.get("seed", 0)))
        ck.set_vecnorm_state(vecnorm, state["vecnorm"])
        vecnorm.training = False
        vecnorm.norm_reward = False
    return model, vecnorm, rec
