"""Training checkpoints: model, optimiser, VecNormalize statistics, the envs' full state (the core's
state with its random streams) and the RNG states, written atomically so that ``--resume`` continues
exactly where the checkpoint was taken.

A run directory holds ``config.yaml`` (the config as given), ``checkpoint.json`` (the commit point: it
names the files of the last complete checkpoint and their SHA-256), ``model_<steps>.zip`` (SB3's own
format), ``state_<steps>.json`` (plain data: normalisation statistics, env and RNG state; no pickle),
``replay_<steps>.pkl`` for SAC's replay buffer, and ``log.json`` (one record per checkpoint). Files are
written first and ``checkpoint.json`` last, each with :func:`rhex_gym.io.write_atomic`, so a crash at any
point leaves the previous checkpoint intact; older files are removed only after the new
``checkpoint.json`` is in place.

Loading checks every file's checksum before anything is parsed or unpickled. The checksum guards
against a damaged or half-copied file, not against a forged one: SB3's zip and the replay buffer are
unpickled, so a checkpoint from an untrusted source is untrusted code (as with SB3 and torch). The
state file is plain data and the BatchSim state in it is checked by the core as construction is.
"""

from __future__ import annotations

import base64
import hashlib
import io
import json
import math
import pathlib
import pickle
import random
from typing import Any

import numpy as np

from rhex_gym import ConfigError, ranges
from rhex_gym.io import read_json, write_atomic, write_json
from rhex_gym.rl.config import ALGOS

CHECKPOINT = "checkpoint.json"
LOG = "log.json"
FORMAT = 2


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# -- plain data: JSON with tagged arrays, bytes and tuples (decoding never runs code) -----------------

_ARRAY_KINDS = "biuf"  # bool, int, unsigned, float: what a numeric array can hold


def encode(x: Any) -> Any:
    """``x`` as JSON-ready plain data; numpy arrays keep their dtype and bytes exactly."""
    if isinstance(x, np.ndarray):
        if x.dtype.kind not in _ARRAY_KINDS:
            raise TypeError(f"checkpoint state: arrays of dtype {x.dtype} are not plain data")
        a = np.ascontiguousarray(x)
        return {"__ndarray__": a.dtype.str, "shape": list(a.shape), "data": base64.b64encode(a.tobytes()).decode()}
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, bytes):
        return {"__bytes__": base64.b64encode(x).decode()}
    if isinstance(x, tuple):
        return {"__tuple__": [encode(v) for v in x]}
    if isinstance(x, list):
        return [encode(v) for v in x]
    if isinstance(x, dict):
        if not all(isinstance(k, str) for k in x):
            raise TypeError("checkpoint state: dict keys must be strings")
        if any(k.startswith("__") for k in x):
            raise TypeError("checkpoint state: dict keys must not start with '__'")
        return {k: encode(v) for k, v in x.items()}
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    raise TypeError(f"checkpoint state: a {type(x).__name__} is not plain data")


def decode(x: Any) -> Any:
    """The inverse of :func:`encode`; a malformed value raises ``ConfigError``."""
    if isinstance(x, list):
        return [decode(v) for v in x]
    if not isinstance(x, dict):
        return x
    try:
        if "__ndarray__" in x:
            dtype = np.dtype(x["__ndarray__"])
            if dtype.kind not in _ARRAY_KINDS:
                raise ValueError(f"dtype {dtype} is not numeric")
            raw = base64.b64decode(x["data"], validate=True)
            return np.frombuffer(raw, dtype=dtype).reshape([int(n) for n in x["shape"]]).copy()
        if "__bytes__" in x:
            return base64.b64decode(x["__bytes__"], validate=True)
        if "__tuple__" in x:
            return tuple(decode(v) for v in x["__tuple__"])
    except (ValueError, TypeError, KeyError) as e:
        raise ConfigError(f"checkpoint state: a malformed tagged value: {e}") from None
    return {k: decode(v) for k, v in x.items()}


# -- the env stack VecNormalize(VecMonitor(RHexSLIPVecEnv)) as plain data ------------------------------

_MONITOR_FIELDS = ("episode_returns", "episode_lengths", "episode_count", "t_start")
_VECNORM_FIELDS = ("training", "norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")


def _monitor(env):
    from stable_baselines3.common.vec_env import VecMonitor

    return env if isinstance(env, VecMonitor) else None


def env_state(raw_env) -> dict[str, Any]:
    """The dynamic state of ``VecMonitor(RHexSLIPVecEnv)`` (or a bare ``RHexSLIPVecEnv``)."""
    mon = _monitor(raw_env)
    inner = raw_env.venv if mon is not None else raw_env
    out: dict[str, Any] = {"vec_env": inner.get_state(), "monitor": None}
    if mon is not None:
        out["monitor"] = {k: getattr(mon, k) for k in _MONITOR_FIELDS}
    return out


def set_env_state(raw_env, state: dict[str, Any]) -> None:
    mon = _monitor(raw_env)
    inner = raw_env.venv if mon is not None else raw_env
    inner.set_state(state["vec_env"])
    if mon is not None and state["monitor"] is not None:
        for k in _MONITOR_FIELDS:
            setattr(mon, k, state["monitor"][k])


def _rms(r) -> dict[str, Any]:
    return {"mean": np.asarray(r.mean), "var": np.asarray(r.var), "count": float(r.count)}


def _set_rms(r, d: dict[str, Any]) -> None:
    r.mean, r.var, r.count = np.asarray(d["mean"]), np.asarray(d["var"]), d["count"]


def vecnorm_state(vecnorm) -> dict[str, Any] | None:
    if vecnorm is None:
        return None
    out = {k: getattr(vecnorm, k) for k in _VECNORM_FIELDS}
    out.update(obs_rms=_rms(vecnorm.obs_rms), ret_rms=_rms(vecnorm.ret_rms), returns=np.array(vecnorm.returns))
    for k in ("old_obs", "old_reward"):
        v = getattr(vecnorm, k, None)
        out[k] = v if isinstance(v, np.ndarray) else None
    return out


def set_vecnorm_state(vecnorm, state: dict[str, Any]) -> None:
    for k in _VECNORM_FIELDS:
        setattr(vecnorm, k, state[k])
    _set_rms(vecnorm.obs_rms, state["obs_rms"])
    _set_rms(vecnorm.ret_rms, state["ret_rms"])
    vecnorm.returns = state["returns"]
    for k in ("old_obs", "old_reward"):
        if state.get(k) is not None:
            setattr(vecnorm, k, state[k])


def snapshot(model, raw_env, vecnorm) -> dict[str, Any]:
    """Everything needed to continue training, as bytes (taken at a rollout boundary)."""
    import torch

    buf = io.BytesIO()
    model.save(buf)
    space_rng = model.action_space._np_random
    state = {
        "env": env_state(raw_env),
        "vecnorm": vecnorm_state(vecnorm),
        "last_obs": model._last_obs,
        "last_original_obs": getattr(model, "_last_original_obs", None),
        "last_episode_starts": model._last_episode_starts,
        "ep_info_buffer": list(model.ep_info_buffer or []),
        "ep_success_buffer": list(model.ep_success_buffer or []),
        "torch_rng": torch.get_rng_state().numpy(),
        "numpy_rng": np.random.get_state(),
        "python_rng": random.getstate(),
        "action_space_rng": None if space_rng is None else space_rng.bit_generator.state,
    }
    replay = None
    if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
        rbuf = io.BytesIO()
        pickle.dump(model.replay_buffer, rbuf)
        replay = rbuf.getvalue()
    return {
        "num_timesteps": int(model.num_timesteps),
        "model": buf.getvalue(),
        "state": json.dumps(encode(state)).encode(),
        "replay": replay,
    }


def write(run_dir: str | pathlib.Path, snap: dict[str, Any], meta: dict[str, Any]) -> dict[str, Any]:
    """Writes a snapshot as the run's new checkpoint; returns the checkpoint record."""
    run = pathlib.Path(run_dir)
    n = snap["num_timesteps"]
    files = {"model": f"model_{n}.zip", "state": f"state_{n}.json"}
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
    log = read_log(run)
    log.append({k: v for k, v in record.items() if k not in ("files", "sha256")})
    write_json(run / LOG, log)
    return record


def read_log(run_dir: str | pathlib.Path) -> list[Any]:
    """The run's ``log.json`` (empty if there is none yet); a damaged one is a ``ConfigError`` naming it."""
    p = pathlib.Path(run_dir) / LOG
    log = read_json(p) if p.exists() else []
    if not isinstance(log, list):
        raise ConfigError(f"{p}: must be a JSON list (one record per checkpoint)")
    return log


def read(run_dir: str | pathlib.Path) -> dict[str, Any]:
    """The run's checkpoint record (``checkpoint.json``), its fields checked: the file has no checksum
    of its own, so a damaged one is a ``ConfigError`` naming it and the field."""
    p = pathlib.Path(run_dir) / CHECKPOINT
    if not p.exists():
        raise ConfigError(f"{run_dir}: no checkpoint ({CHECKPOINT}) to resume from")
    rec = read_json(p)
    if not isinstance(rec, dict):
        raise ConfigError(f"{p}: must be a JSON object (the checkpoint record)")
    if rec.get("format") != FORMAT:
        raise ConfigError(f"{p}: checkpoint format {rec.get('format')!r} is not {FORMAT}")
    n = rec.get("num_timesteps")
    if isinstance(n, bool) or not isinstance(n, int):
        raise ConfigError(f"{p}: num_timesteps = {n!r} must be an integer >= 0")
    if not ranges.inside(n, 0, math.inf):
        raise ConfigError(f"{p}: {ranges.outside('num_timesteps', repr(n), 0, math.inf)}")
    files, sums = rec.get("files"), rec.get("sha256")
    if not isinstance(files, dict) or not {"model", "state"} <= set(files) <= {"model", "state", "replay"} \
            or not all(isinstance(v, str) for v in files.values()):
        raise ConfigError(f"{p}: files = {files!r} must map model, state (and replay) to file names")
    if not isinstance(sums, dict) or set(sums) != set(files) or not all(
            isinstance(v, str) and len(v) == 64 and all(c in "0123456789abcdef" for c in v) for v in sums.values()):
        raise ConfigError(f"{p}: sha256 = {sums!r} must map each of files' keys to a SHA-256 (64 hex digits)")
    seed = rec.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not ranges.inside(seed, 0, 2**32 - 1):
        raise ConfigError(f"{p}: {ranges.outside('seed', repr(seed), 0, 2**32 - 1)}")
    if rec.get("algo", "ppo") not in ALGOS:
        raise ConfigError(f"{p}: algo = {rec.get('algo')!r}; allowed: {', '.join(ALGOS)}")
    return rec


def load_bytes(run_dir: str | pathlib.Path, rec: dict[str, Any]) -> dict[str, bytes]:
    """The checkpoint's files, each checked against its checksum before anything reads it."""
    run = pathlib.Path(run_dir)
    out = {}
    for key, name in rec["files"].items():
        if pathlib.Path(name).name != name:
            raise ConfigError(f"{run / CHECKPOINT}: file name {name!r} must not leave the run directory")
        try:
            data = (run / name).read_bytes()
        except OSError as e:
            raise ConfigError(f"{run / name} (named by {CHECKPOINT}): cannot be read: {e.strerror or e}") from None
        if _sha(data) != rec["sha256"][key]:
            raise ConfigError(f"{run / name}: checksum does not match {CHECKPOINT}")
        out[key] = data
    return out


def load_state(data: bytes) -> dict[str, Any]:
    try:
        return decode(json.loads(data))
    except (ValueError, UnicodeDecodeError) as e:
        raise ConfigError(f"checkpoint state: not valid JSON: {e}") from None


def restore(run_dir: str | pathlib.Path, algo_cls, env, device: str = "cpu", tensorboard_log: str | None = None):
    """``(model, record)`` from a run's checkpoint, ready to ``learn`` on ``env``: a freshly built
    ``[VecNormalize(]VecMonitor(RHexSLIPVecEnv)[)]`` of the run's config, whose state is restored here."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    rec = read(run_dir)
    data = load_bytes(run_dir, rec)
    state = load_state(data["state"])
    vecnorm = env if isinstance(env, VecNormalize) else None
    set_env_state(vecnorm.venv if vecnorm is not None else env, state["env"])
    if vecnorm is not None and state["vecnorm"] is not None:
        set_vecnorm_state(vecnorm, state["vecnorm"])
    model = algo_cls.load(io.BytesIO(data["model"]), env=env, device=device, tensorboard_log=tensorboard_log)
    if "replay" in data:
        model.replay_buffer = pickle.loads(data["replay"])
    model._last_obs = state["last_obs"]
    if state["last_original_obs"] is not None:
        model._last_original_obs = state["last_original_obs"]
    model._last_episode_starts = state["last_episode_starts"]
    model.ep_info_buffer.extend(state["ep_info_buffer"])
    model.ep_success_buffer.extend(state["ep_success_buffer"])
    torch.set_rng_state(torch.from_numpy(state["torch_rng"]))
    np.random.set_state(state["numpy_rng"])
    random.setstate(state["python_rng"])
    if state["action_space_rng"] is not None:
        model.action_space.np_random.bit_generator.state = state["action_space_rng"]
    return model, rec
