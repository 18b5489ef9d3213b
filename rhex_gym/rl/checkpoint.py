"""Training checkpoints: model, optimiser, VecNormalize statistics, the envs' full state (the core
pickles with its random streams) and the RNG states, written atomically so that ``--resume`` continues
exactly where the checkpoint was taken.

A run directory holds ``config.yaml`` (the config as given), ``checkpoint.json`` (the commit point: it
names the files of the last complete checkpoint and their SHA-256), ``model_<steps>.zip`` and
``state_<steps>.pkl``, and ``log.json`` (one record per checkpoint). Files are written first and
``checkpoint.json`` last, each with :func:`rhex_gym.io.write_atomic`, so a crash at any point leaves the
previous checkpoint intact; older files are removed only after the new ``checkpoint.json`` is in place.
"""

from __future__ import annotations

import hashlib
import io
import json
import pathlib
import pickle
import random
from typing import Any

import numpy as np

from rhex_gym import ConfigError
from rhex_gym.io import write_atomic, write_json

CHECKPOINT = "checkpoint.json"
FORMAT = 1


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _pack_env(env) -> dict[str, Any]:
    """VecMonitor(RHexSLIPVecEnv) as picklable parts (a VecEnvWrapper's class_attributes are not)."""
    from stable_baselines3.common.vec_env import VecMonitor

    if isinstance(env, VecMonitor):
        fields = {k: v for k, v in env.__dict__.items() if k not in ("venv", "class_attributes")}
        return {"inner": env.venv, "monitor": fields}
    return {"inner": env, "monitor": None}


def _unpack_env(packed: dict[str, Any]):
    from stable_baselines3.common.vec_env import VecMonitor

    if packed["monitor"] is None:
        return packed["inner"]
    env = VecMonitor(packed["inner"])
    env.__dict__.update(packed["monitor"])
    return env


def snapshot(model, raw_env, vecnorm) -> dict[str, Any]:
    """Everything needed to continue training, as bytes (taken at a rollout boundary)."""
    import torch

    buf = io.BytesIO()
    model.save(buf)
    state = {
        "raw_env": _pack_env(raw_env),  # VecMonitor(RHexSLIPVecEnv): BatchSim state, episode stats
        "vecnorm": vecnorm,  # VecNormalize without its venv (its own __getstate__)
        "vecnorm_returns": None if vecnorm is None else np.array(vecnorm.returns),
        "last_obs": model._last_obs,
        "last_original_obs": getattr(model, "_last_original_obs", None),
        "last_episode_starts": model._last_episode_starts,
        "ep_info_buffer": list(model.ep_info_buffer or []),
        "ep_success_buffer": list(model.ep_success_buffer or []),
        "torch_rng": torch.get_rng_state(),
        "numpy_rng": np.random.get_state(),
        "python_rng": random.getstate(),
        "action_space_rng": model.action_space.np_random.bit_generator.state
        if model.action_space._np_random is not None
        else None,
    }
    replay = None
    if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
        rbuf = io.BytesIO()
        pickle.dump(model.replay_buffer, rbuf)
        replay = rbuf.getvalue()
    return {
        "num_timesteps": int(model.num_timesteps),
        "model": buf.getvalue(),
        "state": pickle.dumps(state),
        "replay": replay,
    }


def write(run_dir: str | pathlib.Path, snap: dict[str, Any], meta: dict[str, Any]) -> dict[str, Any]:
    """Writes a snapshot as the run's new checkpoint; returns the checkpoint record."""
    run = pathlib.Path(run_dir)
    n = snap["num_timesteps"]
    files = {"model": f"model_{n}.zip", "state": f"state_{n}.pkl"}
    if snap.get("replay") is not None:
        files["replay"] = f"replay_{n}.pkl"
    old = read(run) if (run / CHECKPOINT).exists() else None
    for key, name in files.items():
        write_atomic(run / name, snap[key])
    record = {
        "format": FORMAT,
        "num_timesteps": n,
        "files": files,
        "sha256": {k: _sha(snap[k]) for k in files},
        **meta,
    }
    write_json(run / CHECKPOINT, record)
    if old is not None:
        for name in old["files"].values():
            if name not in files.values():
                (run / name).unlink(missing_ok=True)
    log_path = run / "log.json"
    log = json.loads(log_path.read_text()) if log_path.exists() else []
    log.append({k: v for k, v in record.items() if k not in ("files", "sha256")})
    write_json(log_path, log)
    return record


def read(run_dir: str | pathlib.Path) -> dict[str, Any]:
    p = pathlib.Path(run_dir) / CHECKPOINT
    if not p.exists():
        raise ConfigError(f"{run_dir}: no checkpoint ({CHECKPOINT}) to resume from")
    rec = json.loads(p.read_text())
    if rec.get("format") != FORMAT:
        raise ConfigError(f"{p}: checkpoint format {rec.get('format')} is not {FORMAT}")
    return rec


def load_bytes(run_dir: str | pathlib.Path, rec: dict[str, Any]) -> dict[str, bytes]:
    run = pathlib.Path(run_dir)
    out = {}
    for key, name in rec["files"].items():
        data = (run / name).read_bytes()
        if _sha(data) != rec["sha256"][key]:
            raise ConfigError(f"{run / name}: checksum does not match {CHECKPOINT}")
        out[key] = data
    return out


def restore(run_dir: str | pathlib.Path, algo_cls, device: str = "cpu", tensorboard_log: str | None = None):
    """``(model, raw_env, vecnorm, record)`` from a run's checkpoint, ready to ``learn`` on."""
    import torch

    rec = read(run_dir)
    data = load_bytes(run_dir, rec)
    state = pickle.loads(data["state"])
    raw_env = _unpack_env(state["raw_env"])
    vecnorm = state["vecnorm"]
    env = raw_env
    if vecnorm is not None:
        vecnorm.set_venv(raw_env)
        vecnorm.returns = state["vecnorm_returns"]
        env = vecnorm
    model = algo_cls.load(io.BytesIO(data["model"]), env=env, device=device, tensorboard_log=tensorboard_log)
    if "replay" in data:
        model.replay_buffer = pickle.loads(data["replay"])
    model._last_obs = state["last_obs"]
    if state["last_original_obs"] is not None:
        model._last_original_obs = state["last_original_obs"]
    model._last_episode_starts = state["last_episode_starts"]
    model.ep_info_buffer.extend(state["ep_info_buffer"])
    model.ep_success_buffer.extend(state["ep_success_buffer"])
    torch.set_rng_state(state["torch_rng"])
    np.random.set_state(state["numpy_rng"])
    random.setstate(state["python_rng"])
    if state["action_space_rng"] is not None:
        model.action_space.np_random.bit_generator.state = state["action_space_rng"]
    return model, raw_env, vecnorm, rec


def load_policy(run_dir: str | pathlib.Path, device: str = "cpu"):
    """``(model, vecnorm, record)`` of a run's checkpoint for evaluation (VecNormalize frozen)."""
    rec = read(run_dir)
    data = load_bytes(run_dir, rec)
    state = pickle.loads(data["state"])
    algo = rec.get("algo", "ppo")
    if algo == "sac":
        from stable_baselines3 import SAC as cls
    else:
        from stable_baselines3 import PPO as cls
    model = cls.load(io.BytesIO(data["model"]), device=device)
    vecnorm = state["vecnorm"]
    if vecnorm is not None:
        vecnorm.training = False
        vecnorm.norm_reward = False
    return model, vecnorm, rec
