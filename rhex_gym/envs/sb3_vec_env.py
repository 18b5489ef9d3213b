"""A first-party Stable-Baselines3 VecEnv of RHexSLIP-v0 over one Rust BatchSim (no subprocesses).

This is the only module of ``rhex_gym.envs`` that imports stable_baselines3 (the ``sb3`` extra; ``import
rhex_gym.envs`` does not import it)::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize
    from rhex_gym.envs.sb3_vec_env import RHexSLIPVecEnv  # or its earlier path, rhex_gym.sb3_vec_env

    env = VecNormalize(RHexSLIPVecEnv(num_envs=8, target_speed=(0.6, 1.2)))
    PPO("MlpPolicy", env).learn(100_000)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from rhex_gym._rhex import BatchSim, ConfigError
from rhex_gym.envs.spaces import MAX_EPISODE_STEPS
from rhex_gym.envs.vector import RHexSLIPVectorEnv

# env_method / get_attr / set_attr names with per-env meaning; everything else is shared by the batch.
_PER_ENV_METHODS = ("get_domain", "set_domain")
_BATCH_METHODS = ("set_task",)  # one task for the whole batch: only with every index
_SINGLE_SPACES = {"observation_space": "single_observation_space", "action_space": "single_action_space"}


class RHexSLIPVecEnv(VecEnv):
    """``num_envs`` RHexSLIP-v0 robots as an SB3 VecEnv, over :class:`RHexSLIPVectorEnv` in
    SAME_STEP autoreset mode (SB3's convention): an env that ends is reset within the step, its last
    observation in ``infos[i]["terminal_observation"]``, ``infos[i]["TimeLimit.truncated"]`` set for a
    truncation that is not also a termination, and the new episode's reset info in ``reset_infos[i]``.

    Takes every kwarg of :class:`rhex_gym.RHexSLIPEnv` plus ``max_episode_steps`` (default 200) and
    ``num_threads``. ``seed()`` and ``set_options()`` apply at the next ``reset()`` (per-env options may
    differ). ``env_method("set_domain", indices=..., mass=8.0)``, ``env_method("get_domain")`` and
    ``env_method("set_task", target_speed=1.2)`` (every index; from the next ``reset()``) change the
    domain and task; ``get_attr``/``set_attr`` reach the batch's shared attributes (``render_mode``,
    ``action_bounds``, ``task``, ...), with ``observation_space``/``action_space`` per env.
    """

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = MAX_EPISODE_STEPS,
        num_threads: int | None = None,
        **kwargs: Any,
    ):
        self.vector_env = RHexSLIPVectorEnv(
            num_envs=num_envs,
            max_episode_steps=max_episode_steps,
            autoreset_mode=AutoresetMode.SAME_STEP,
            num_threads=num_threads,
            **kwargs,
        )
        self._actions: np.ndarray | None = None
        super().__init__(num_envs, self.vector_env.single_observation_space, self.vector_env.single_action_space)
        self.metadata: dict[str, Any] = {**self.metadata, "render_fps": self.vector_env.metadata["render_fps"]}

    # -- reset and step --------------------------------------------------------------------------------

    def reset(self) -> np.ndarray:
        seeds = list(self._seeds)
        options = [dict(o) for o in self._options]
        self.vector_env.apply_pending_task()
        groups: list[tuple[dict[str, Any], np.ndarray]] = []
        for i, opt in enumerate(options):
            for known, mask in groups:
                if known == opt:
                    mask[i] = True
                    break
            else:
                mask = np.zeros(self.num_envs, dtype=np.bool_)
                mask[i] = True
                groups.append((opt, mask))
        obs = None
        for opt, mask in groups:
            # One core reset per distinct options dict; the last returns every env's observation.
            obs, info = self.vector_env.reset(seed=seeds, options={**opt, "reset_mask": mask})
            for j, d in zip(np.flatnonzero(mask).tolist(), _split(info, mask)):
                self.reset_infos[j] = d
        self._reset_seeds()
        self._reset_options()
        assert obs is not None
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        assert self._actions is not None, "step_async() first"
        actions, self._actions = self._actions, None
        env = self.vector_env
        gaits = env._physical(actions)
        if not env._core_autoreset():
            return self._step_wait_via_info(gaits)
        # One core call; the info dicts that SB3's list-of-dicts API asks for, built from its tables.
        obs, reward, terminated, truncated, table, final_mask, final_obs, final_table = env._step_tables(gaits)
        infos = [dict(zip(BatchSim.info_rows, row)) for row in table.T.tolist()]
        if final_mask.any():
            ended = np.flatnonzero(final_mask).tolist()
            for j, row in zip(ended, final_table[:, final_mask].T.tolist()):
                self.reset_infos[j] = infos[j]  # the new episode's reset info
                infos[j] = dict(zip(BatchSim.info_rows, row))
                infos[j]["terminal_observation"] = final_obs[j]
        for info, cut in zip(infos, (truncated & ~terminated).tolist()):
            info["TimeLimit.truncated"] = cut
        return obs, reward.astype(np.float32), terminated | truncated, infos

    def _step_wait_via_info(self, gaits: np.ndarray):
        """``step_wait`` through the vector env's Gymnasium info (when the core does not reset the envs
        itself: frames recorded, or a core seed to draw)."""
        obs, reward, terminated, truncated, info = self.vector_env._step_then_reset(gaits)
        dones = terminated | truncated
        everyone = np.ones(self.num_envs, dtype=np.bool_)
        step_info = {k: v for k, v in info.items() if not k.startswith("_") and not k.startswith("final_")}
        infos = _split(step_info, everyone)
        if dones.any():
            final = {k: v for k, v in info["final_info"].items() if not k.startswith("_")}
            for j, d in zip(np.flatnonzero(dones).tolist(), _split(final, dones)):
                self.reset_infos[j] = infos[j]  # the new episode's reset info
                infos[j] = d
                infos[j]["terminal_observation"] = info["final_obs"][j]
        for i in range(self.num_envs):
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.vector_env.close()

    # -- state as plain data (checkpoints) --------------------------------------------------------------

    def get_state(self) -> dict[str, Any]:
        """The VecEnv's dynamic state as plain data (see :meth:`RHexSLIPVectorEnv.get_state`)."""
        return {
            "vector_env": self.vector_env.get_state(),
            "seeds": list(self._seeds),
            "options": [dict(o) for o in self._options],
            "reset_infos": [dict(d) for d in self.reset_infos],
        }

    def set_state(self, state: dict[str, Any]) -> None:
        for key in ("seeds", "options", "reset_infos"):
            if len(state[key]) != self.num_envs:
                raise ConfigError(f"env state: {key} must have {self.num_envs} entries")
        self.vector_env.set_state(state["vector_env"])
        self._seeds = list(state["seeds"])
        self._options = [dict(o) for o in state["options"]]
        self.reset_infos = [dict(d) for d in state["reset_infos"]]

    # -- rendering -------------------------------------------------------------------------------------

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            gym.logger.warn(f"render_mode is {self.render_mode!r}; get_images() needs 'rgb_array'")
            return [None] * self.num_envs
        frames = self.vector_env.render()
        assert frames is not None
        return list(frames)

    # -- attributes and methods ------------------------------------------------------------------------

    def _all(self, indices: VecEnvIndices, what: str) -> list[int]:
        idx = list(self._get_indices(indices))
        if sorted(idx) != list(range(self.num_envs)):
            raise ConfigError(f"{what} applies to every env of the batch (one BatchSim); call it with indices=None")
        return idx

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = list(self._get_indices(indices))
        value = getattr(self.vector_env, _SINGLE_SPACES.get(attr_name, attr_name))
        return [value for _ in idx]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._all(indices, f"set_attr({attr_name!r})")
        if not hasattr(self.vector_env, attr_name):
            raise AttributeError(f"RHexSLIPVectorEnv has no attribute {attr_name!r}")
        setattr(self.vector_env, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        idx = list(self._get_indices(indices))
        if method_name == "get_domain":
            return self.vector_env.get_domain(idx)
        if method_name == "set_domain":
            self.vector_env.set_domain(idx, *method_args, **method_kwargs)
            return [None for _ in idx]
        if method_name in _BATCH_METHODS:
            self._all(indices, f"env_method({method_name!r})")
            getattr(self.vector_env, method_name)(*method_args, **method_kwargs)
            return [None for _ in idx]
        if method_name == "render":
            frames = self.vector_env.render()
            return [None if frames is None else frames[i] for i in idx]
        method = getattr(self.vector_env, method_name)
        return [method(*method_args, **method_kwargs) for _ in idx]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]  # no per-env gym.Env objects to wrap


def _split(info: dict[str, np.ndarray], mask: np.ndarray) -> list[dict[str, Any]]:
    """Per-env dicts of Python floats for the envs of ``mask``, from a dict of arrays."""
    keys = [k for k in info if not k.startswith("_")]
    if not keys:
        return [{} for _ in range(int(mask.sum()))]
    rows = np.stack([info[k][mask] for k in keys], axis=1).tolist()  # one conversion for all keys
    return [dict(zip(keys, row)) for row in rows]
