"""Gymnasium environments over the RHex-SLIP core; importing this registers ``RHexSLIP-v0``."""

import gymnasium as gym

from rhex_gym.envs.rhex_slip import RHexSLIPEnv
from rhex_gym.envs.spaces import (
    ACTION_NAMES,
    DEFAULT_ACTION_BOUNDS,
    MAX_EPISODE_STEPS,
    action_to_physical,
    physical_to_action,
)
from rhex_gym.envs.vector import RHexSLIPVectorEnv
from rhex_gym.envs.video import RecordVideo

ENV_ID = "RHexSLIP-v0"

# Guarded so that re-importing (importlib.reload, test collection) does not warn about overriding.
if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="rhex_gym.envs.rhex_slip:RHexSLIPEnv",
        vector_entry_point="rhex_gym.envs.vector:RHexSLIPVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )

__all__ = [
    "ACTION_NAMES",
    "DEFAULT_ACTION_BOUNDS",
    "ENV_ID",
    "RecordVideo",
    "RHexSLIPEnv",
    "RHexSLIPVectorEnv",
    "action_to_physical",
    "physical_to_action",
]
