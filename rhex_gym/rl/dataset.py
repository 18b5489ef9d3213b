"""Offline-RL datasets: episodes of a policy under a condition recorded as a Minari dataset (the ``dataset``
extra), the work of ``rhex-gym dataset``.

Episode i is reset with seed ``seed + i`` (the protocol of :mod:`rhex_gym.rl.eval`) on the single env
``gym.make(spec)`` of the env spec stored in the dataset, so that ``minari.load_dataset(id)
.recover_environment()`` builds the same env (condition, task, episode limit) and replaying an episode's
recorded actions from its recorded seed reproduces its recorded observations exactly. Actions are
recorded as the float32 the env's action space holds and stepped as recorded (a policy's float64 action
is rounded first), so the replay steps the env with the same numbers.

The env kwargs go into the spec as JSON (a range as a list, which the env takes as it takes a tuple).
Datasets are written under ``root`` (Minari's ``MINARI_DATASETS_PATH``, set for the call and restored)."""

from __future__ import annotations

import contextlib
import os
import pathlib
import re
import sys
import warnings
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from rhex_gym import ConfigError

DEFAULT_TARGET = (0.3, 0.7)  # m/s, the training range of configs/ppo.yaml (as rhex-gym evaluate)


def minari():
    """The ``minari`` module with its HDF5 storage, or a ConfigError naming the extra that installs them."""
    try:
        import h5py  # noqa: F401  (Minari's default storage)
        import minari as mn
    except ImportError:
        raise ConfigError("rhex-gym dataset needs Minari with its HDF5 storage: pip install 'rhex-gym[dataset]' "
                          "(or pip install 'minari[hdf5]>=0.5')") from None
    return mn


@contextlib.contextmanager
def datasets_root(root: str | os.PathLike) -> Iterator[pathlib.Path]:
    """``MINARI_DATASETS_PATH`` set to ``root`` (created) for the block, the caller's value restored."""
    path = pathlib.Path(root).resolve()
    path.mkdir(parents=True, exist_ok=True)
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(path)
    try:
        yield path
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _plain(v: Any) -> Any:
    """A value as JSON holds it (tuples as lists), so the recording env and the recovered one get the same."""
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, np.generic):
        return v.item()
    return v


def default_dataset_id(policy: str, condition: str) -> str:
    """``rhex-gym/<condition>-<policy>-v0``, the policy spec's name with anything but letters, digits and
    underscores as ``_`` (a run directory by its last component)."""
    name = pathlib.Path(policy).name if not policy.startswith(("gait:", "control:")) else policy
    return f"rhex-gym/{condition}-{re.sub(r'[^A-Za-z0-9_]+', '_', name).strip('_')}-v0"


def env_spec_kwargs(info: Mapping[str, Any], policy, condition: str, domain, target) -> dict[str, Any]:
    """The env kwargs of a recording: the policy's task (a trained run's reward weights) with the target
    range, the condition's kwargs and the policy's own start (a walking gait's warm-up)."""
    from rhex_gym.rl.compare import task_for
    from rhex_gym.rl.config import condition_kwargs

    kw = {**task_for(info.get("env_kwargs") or {}, target), **condition_kwargs(domain, condition),
          **getattr(policy, "start_kwargs", {})}
    return {k: _plain(v) for k, v in kw.items()}


def record(policy_spec: str, condition: str, episodes: int, strides: int, seed: int, root: str | os.PathLike,
           dataset_id: str | None = None, domain=None, target=None, progress: bool = False):
    """Records ``episodes`` episodes (at most ``strides`` strides each) of the policy ``policy_spec`` (a
    MODEL of ``rhex-gym evaluate``: ``gait:NAME``, ``control:lqr``, a run directory) under ``condition``
    as the Minari dataset ``dataset_id`` under ``root``; returns the loaded ``MinariDataset``."""
    import gymnasium as gym
    from tqdm import tqdm

    from rhex_gym.envs import ENV_ID
    from rhex_gym.rl.compare import check_conditions, load_model
    from rhex_gym.rl.config import load_domain

    mn = minari()
    from minari.data_collector import EpisodeBuffer

    check_conditions([condition])
    policy, info = load_model(policy_spec)
    dom = domain if isinstance(domain, Mapping) else load_domain(domain or info.get("domain"))
    if target is None:
        ts = (info.get("env_kwargs") or {}).get("target_speed", DEFAULT_TARGET)
        target = (float(ts), float(ts)) if isinstance(ts, (int, float)) else tuple(float(x) for x in ts)
    kwargs = env_spec_kwargs(info, policy, condition, dom, target)
    dataset_id = dataset_id or default_dataset_id(policy_spec, condition)
    with datasets_root(root):
        if dataset_id in mn.list_local_datasets():
            raise ConfigError(f"dataset {dataset_id!r} already exists under {root}; choose another --dataset-id "
                              "or --root")
    env = gym.make(ENV_ID, max_episode_steps=strides, **kwargs)
    dtype = env.action_space.dtype
    buffers = []
    for i in tqdm(range(episodes), desc="dataset", unit="episode", file=sys.stderr, disable=not progress):
        obs, _ = env.reset(seed=seed + i)
        observations, actions, rewards, terms, truncs = [obs], [], [], [], []
        while True:
            a = np.asarray(policy(obs[None]), dtype=dtype)[0]
            obs, r, term, trunc, _ = env.step(a)
            observations.append(obs)
            actions.append(a)
            rewards.append(float(r))
            terms.append(bool(term))
            truncs.append(bool(trunc))
            if term or trunc:
                break
        buffers.append(EpisodeBuffer(id=i, seed=seed + i, observations=np.stack(observations),
                                     actions=np.stack(actions), rewards=rewards, terminations=terms,
                                     truncations=truncs))
    description = (f"rhex-gym: {len(buffers)} episodes of {policy_spec} ({getattr(policy, 'name', policy_spec)}) "
                   f"under the condition {condition!r}, episode i reset with seed {seed} + i, at most {strides} "
                   f"strides; env kwargs {kwargs}")
    with datasets_root(root):
        try:
            with warnings.catch_warnings():  # Minari's advice to set a permalink and an e-mail address
                warnings.filterwarnings("ignore", "`(code_permalink|author_email)` is set to None", UserWarning)
                ds = mn.create_dataset_from_buffers(
                    dataset_id, buffers, env=env.spec, eval_env=env.spec,
                    algorithm_name=str(getattr(policy, "name", policy_spec)), author="rhex-gym",
                    description=description, data_format="hdf5", requirements=[f"rhex-gym=={_version()}"])
        except ValueError as e:  # a malformed dataset id
            raise ConfigError(f"dataset id {dataset_id!r}: {e}") from None
    env.close()
    return ds


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rhex-gym")
    except PackageNotFoundError:
        return "0.1.0"


def replay(dataset, episode) -> tuple[np.ndarray, np.ndarray]:
    """``(observations, rewards)`` of the dataset's recovered env reset with the episode's recorded seed
    and stepped with its recorded actions (the check that a dataset reproduces itself)."""
    env = dataset.recover_environment()
    seed = episode_seed(dataset, episode.id)
    obs, _ = env.reset(seed=seed)
    out, rew = [obs], []
    for a in episode.actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        rew.append(r)
        if term or trunc:
            break
    env.close()
    return np.stack(out), np.asarray(rew)


def episode_seed(dataset, episode_id: int) -> int:
    """The reset seed recorded with an episode."""
    meta = list(dataset.storage.get_episode_metadata([int(episode_id)]))[0]
    return int(meta["seed"])
