"""PPO as a residual on top of a baseline stride controller: the env sees
``clip(base(obs) + scale * a, -1, 1)`` for the learner's action ``a``, so a zero residual is the baseline.

Configured in a training config as ``rhex_gym.residual: {base: control:lqr, scale: 0.3}``. ``base`` is a
policy spec of :func:`rhex_gym.rl.policies.from_spec`. The wrapper sits directly on the SB3 VecEnv (below
VecMonitor and VecNormalize), so the baseline reads the raw observation; its only state, the last
observation, is part of the checkpoint (JSON) so that a resumed run continues bit-identically.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper


def combine(base_action: np.ndarray, residual: np.ndarray, scale: float) -> np.ndarray:
    return np.clip(np.asarray(base_action, dtype=np.float32) + np.float32(scale) * np.asarray(residual, np.float32),
                   -1.0, 1.0).astype(np.float32)


class ResidualVecEnv(VecEnvWrapper):
    """The SB3 VecEnv seen through a baseline: the learner's action is a correction to the baseline's."""

    def __init__(self, venv, base, scale: float):
        super().__init__(venv)
        self.base, self.scale = base, float(scale)
        self._last_obs: np.ndarray | None = None

    def reset(self):
        obs = self.venv.reset()
        self._last_obs = np.asarray(obs)
        return obs

    def step_async(self, actions):
        self.venv.step_async(combine(self.base(self._last_obs), actions, self.scale))

    def step_wait(self):
        obs, rew, done, infos = self.venv.step_wait()
        self._last_obs = np.asarray(obs)  # after an autoreset, the new episode's first observation
        return obs, rew, done, infos

    def get_state(self) -> dict[str, Any]:
        return {"inner": self.venv.get_state(), "last_obs": None if self._last_obs is None else self._last_obs.tolist()}

    def set_state(self, state: dict[str, Any]) -> None:
        self.venv.set_state(state["inner"])
        lo = state.get("last_obs")
        self._last_obs = None if lo is None else np.asarray(lo, dtype=np.float32)


class ResidualPolicy:
    """A trained residual (an SB3 policy) on its baseline, as one policy for evaluation."""

    open_loop = False

    def __init__(self, base, residual, scale: float, name: str):
        self.base, self.residual, self.scale, self.name = base, residual, float(scale), name
        self.start_kwargs = getattr(base, "start_kwargs", {})

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return combine(self.base(obs), self.residual(obs), self.scale)
