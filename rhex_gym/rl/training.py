"""The training env stack and the run directory's config, shared by ``rhex-gym train`` (building and
resuming) and the checkpoint loader (evaluation). Needs the ``sb3`` extra."""

from __future__ import annotations

import pathlib

import yaml


def build_env(cfg, seed: int):
    """VecNormalize(VecMonitor(RHexSLIPVecEnv)) per the config (no VecNormalize if normalize is off; with
    ``rhex_gym.residual``, a ResidualVecEnv between RHexSLIPVecEnv and VecMonitor)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from rhex_gym.sb3_vec_env import RHexSLIPVecEnv

    venv = RHexSLIPVecEnv(
        num_envs=cfg.n_envs, max_episode_steps=cfg.max_episode_steps, num_threads=cfg.num_threads, **cfg.env_kwargs
    )
    venv.seed(seed)
    if cfg.residual is not None:
        from rhex_gym.rl.policies import from_spec
        from rhex_gym.rl.residual import ResidualVecEnv

        venv = ResidualVecEnv(venv, from_spec(cfg.residual["base"]), cfg.residual["scale"])
    env = VecMonitor(venv)
    if cfg.normalize is not None:
        kw = dict(cfg.normalize)
        kw.setdefault("gamma", cfg.algo_kwargs.get("gamma", 0.99))
        env = VecNormalize(env, **kw)
    return env


def run_config(run_dir: str | pathlib.Path):
    """The training config a run directory was started with (its ``config.yaml``)."""
    from rhex_gym.rl.config import parse_train_config

    path = pathlib.Path(run_dir) / "config.yaml"
    return parse_train_config(yaml.safe_load(path.read_text()), base_dir=run_dir, source=str(path))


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
