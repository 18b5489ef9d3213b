"""Training on a mixture of conditions and with a terminal cost for falls (``rhex_gym.condition: [a, b, ...]``
and ``rhex_gym.fall_cost`` of a training config, rhex_gym/rl/config.py).

:class:`MixtureVecEnv` is one SB3 VecEnv over one :class:`~rhex_gym.envs.sb3_vec_env.RHexSLIPVecEnv` per condition,
the ``n_envs`` robots split into contiguous blocks as evenly as the count allows (the first blocks one robot
larger): env ``j`` of the mixture is env ``j - offset`` of its block's VecEnv, and ``seed(s)`` seeds it with
``s + j``, so its training seeds are those of one VecEnv of ``n_envs`` robots (``[s, s + n_envs)``, what
``rhex-gym evaluate`` checks against).

:class:`FallCost` subtracts ``cost`` from the reward of a stride that ends its episode by termination (a fall,
an impossible leg, a divergence: the env's ``terminated``), not by the time limit. A fall already forgoes the
survival bonus of the strides it did not run; the cost makes it dearer than the loss of a few strides' speed
reward, which PPO otherwise trades for it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from rhex_gym import ConfigError


def blocks(n_envs: int, k: int) -> list[int]:
    """Sizes of ``k`` contiguous blocks of ``n_envs`` robots, as even as possible (the first ones larger)."""
    if n_envs < k:
        raise ConfigError(f"n_envs = {n_envs} is smaller than the {k} conditions of the mixture: each needs a robot")
    return [n_envs // k + (1 if i < n_envs % k else 0) for i in range(k)]


class MixtureVecEnv(VecEnv):
    """Several RHexSLIPVecEnv (one per condition) as one SB3 VecEnv (see the module docstring)."""

    def __init__(self, parts: Sequence[VecEnv], names: Sequence[str]):
        self.parts = list(parts)
        self.names = list(names)
        self.sizes = [p.num_envs for p in self.parts]
        self.offsets = np.cumsum([0, *self.sizes]).tolist()
        super().__init__(sum(self.sizes), self.parts[0].observation_space, self.parts[0].action_space)
        self._actions: np.ndarray | None = None

    def _slices(self):
        for p, lo, hi in zip(self.parts, self.offsets[:-1], self.offsets[1:]):
            yield p, slice(lo, hi)

    def seed(self, seed: int | None = None):
        for p, sl in self._slices():
            p.seed(None if seed is None else seed + sl.start)
        return [None if seed is None else seed + j for j in range(self.num_envs)]

    def reset(self) -> np.ndarray:
        obs = [p.reset() for p in self.parts]
        self.reset_infos = [d for p in self.parts for d in p.reset_infos]
        return np.concatenate(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        assert self._actions is not None, "step_async() first"
        out = []
        for p, sl in self._slices():
            p.step_async(self._actions[sl])
            out.append(p.step_wait())
        self._actions = None
        self.reset_infos = [d for p in self.parts for d in p.reset_infos]
        obs, rew, done, infos = zip(*out)
        return np.concatenate(obs), np.concatenate(rew), np.concatenate(done), [d for i in infos for d in i]

    def close(self) -> None:
        for p in self.parts:
            p.close()

    def get_state(self) -> dict[str, Any]:
        return {"mixture": self.names, "parts": [p.get_state() for p in self.parts]}

    def set_state(self, state: dict[str, Any]) -> None:
        if state.get("mixture") != self.names:
            raise ConfigError(f"env state: a mixture of {state.get('mixture')}, this env is one of {self.names}")
        for p, s in zip(self.parts, state["parts"]):
            p.set_state(s)

    def get_images(self):
        return [im for p in self.parts for im in p.get_images()]

    def _where(self, indices) -> list[tuple[VecEnv, list[int]]]:
        idx = list(self._get_indices(indices))
        out = []
        for p, sl in self._slices():
            mine = [j - sl.start for j in idx if sl.start <= j < sl.stop]
            if mine:
                out.append((p, mine))
        return out

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [v for p, ix in self._where(indices) for v in p.get_attr(attr_name, ix)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for p, ix in self._where(indices):
            p.set_attr(attr_name, value, None if len(ix) == p.num_envs else ix)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [v for p, ix in self._where(indices)
                for v in p.env_method(method_name, *method_args, indices=None if len(ix) == p.num_envs else ix,
                                      **method_kwargs)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


class FallCost(VecEnvWrapper):
    """``cost`` subtracted from the reward of a stride that ends its episode by termination (module docstring)."""

    def __init__(self, venv: VecEnv, cost: float):
        super().__init__(venv)
        self.cost = float(cost)

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_wait(self):
        obs, rew, done, infos = self.venv.step_wait()
        fell = np.array([bool(d) and not i.get("TimeLimit.truncated", False) for d, i in zip(done, infos)])
        return obs, rew - np.float32(self.cost) * fell, done, infos

    def get_state(self) -> dict[str, Any]:
        return self.venv.get_state()

    def set_state(self, state: dict[str, Any]) -> None:
        self.venv.set_state(state)


def make_vec_env(cfg) -> VecEnv:
    """The training VecEnv of a config: one RHexSLIPVecEnv, or a MixtureVecEnv for a list of conditions."""
    from rhex_gym.envs.sb3_vec_env import RHexSLIPVecEnv

    common = {"max_episode_steps": cfg.max_episode_steps, "num_threads": cfg.num_threads}
    if not cfg.mixture:
        return RHexSLIPVecEnv(num_envs=cfg.n_envs, **common, **cfg.env_kwargs)
    parts = [RHexSLIPVecEnv(num_envs=n, **common, **{**kw, **cfg.env_kwargs})
             for n, kw in zip(blocks(cfg.n_envs, len(cfg.mixture)), cfg.mixture_kwargs)]
    return MixtureVecEnv(parts, cfg.mixture)
