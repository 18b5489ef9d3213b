"""``rhex_gym.sb3_vec_env`` is :mod:`rhex_gym.envs.sb3_vec_env`, kept as an import path: the same module
object (``sys.modules``), so ``from rhex_gym.sb3_vec_env import RHexSLIPVecEnv``, patches and pickled class
paths behave the same under either name. Like the module itself it needs stable_baselines3 (the ``sb3``
extra): without it the import fails with the same ``ModuleNotFoundError``."""

import sys

import rhex_gym.envs.sb3_vec_env as _module

sys.modules[__name__] = _module
