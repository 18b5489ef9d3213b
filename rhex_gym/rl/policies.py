"""Policies as callables ``obs (N, 22) -> actions (N, 6)`` in the env's normalised action space:
open-loop gaits (a constant action), a gait schedule that picks, per episode, the Table 3 gait whose
speed is nearest the commanded one, a random policy, and a trained SB3 model."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from rhex_gym._rhex import ConfigError
from rhex_gym.envs import spaces as rspaces

TABLE3_GAITS = ("slow_walking", "medium_walking", "jogging", "running")
TARGET = list(rspaces.BatchSim.obs_names).index("target_speed")
# The env's default start is a jogging warm-up from a touchdown at 0.6-1.0 m/s; a walking gait switched
# on there falls in its first strides, so a walking gait starts in its own warm-up at 0.3-0.4 m/s (the
# only difference between the benchmark's policies: seeds, targets, plants and perturbations are shared).
WALKING_START = {"initial_speed": (0.3, 0.4)}


class ConstantGait:
    """A Table 3 gait (or any physical gait) as a constant action: open loop."""

    open_loop = True

    def __init__(self, gait, bounds=None, name: str | None = None):
        self.name = name or (gait if isinstance(gait, str) else "constant")
        self.gait = rspaces.physical_gait(gait)
        self.action = rspaces.physical_to_action(self.gait, bounds)
        self.start_kwargs: dict = {}
        if isinstance(gait, str) and "walking" in gait:
            self.start_kwargs = {"initial_gait": gait, **WALKING_START}

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.tile(self.action, (len(obs), 1))


class GaitSchedule:
    """Open loop per episode: the gait whose measured nominal speed is nearest the episode's target speed
    (read from the observation's ``target_speed``), held constant for the whole episode."""

    open_loop = True

    def __init__(self, speeds: Mapping[str, float], bounds=None, name: str = "best_gait"):
        if not speeds:
            raise ConfigError("GaitSchedule needs at least one gait with a measured speed")
        self.name = name
        self.names = list(speeds)
        self.speeds = np.array([float(speeds[n]) for n in self.names])
        self.actions = np.stack([rspaces.physical_to_action(n, bounds) for n in self.names])

    def choose(self, target: np.ndarray) -> np.ndarray:
        return np.argmin(np.abs(np.asarray(target)[:, None] - self.speeds[None, :]), axis=1)

    def gait_for(self, target: float) -> str:
        return self.names[int(self.choose(np.array([target]))[0])]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.actions[self.choose(obs[:, TARGET])]


class RandomPolicy:
    """Uniform random actions in [-1, 1]^6 (its own seeded stream)."""

    open_loop = False

    def __init__(self, seed: int = 0, name: str = "random"):
        self.name = name
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, (len(obs), 6)).astype(np.float32)


class SB3Policy:
    """A trained SB3 model with its frozen VecNormalize observation statistics; deterministic actions."""

    open_loop = False

    def __init__(self, model, vecnorm=None, name: str = "ppo"):
        self.name = name
        self.model = model
        self.vecnorm = vecnorm

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float32)
        # A model trained before the terrain entries (`td_ground_change`, `ground_ahead`) were appended
        # to the observation sees the entries it was trained on: the leading ones, in the same order.
        n = self.model.observation_space.shape[-1]
        if o.shape[-1] > n:
            o = o[..., :n]
        if self.vecnorm is not None and self.vecnorm.norm_obs:
            o = self.vecnorm.normalize_obs(o)
        a, _ = self.model.predict(o, deterministic=True)
        return np.clip(a, -1.0, 1.0)


CONTROL_SPEEDS = tuple(round(0.3 + 0.025 * i, 3) for i in range(37))  # 0.3-1.2 m/s, the library's grid


def from_spec(spec: str, config=None):
    """A baseline policy by name: ``gait:NAME`` (a Table 3 gait held), ``control:lqr`` (the linear
    stride-to-stride controller over the gait library, ``rhex_gym.control``) or ``control:library``
    (the library gait for the target speed held, the controller's feed-forward alone)."""
    from rhex_gym import ConfigError

    if spec.startswith("gait:"):
        return ConstantGait(spec[5:])
    if spec in ("control:lqr", "lqr"):
        from rhex_gym.control import LinearStridePolicy

        return LinearStridePolicy.build(CONTROL_SPEEDS, config, name="lqr")
    if spec == "control:library":
        from rhex_gym.control import OpenLoopLibraryPolicy

        return OpenLoopLibraryPolicy.build(CONTROL_SPEEDS, config, name="library_gait")
    raise ConfigError(f"policy {spec!r} is unknown; allowed: gait:NAME, control:lqr (alias lqr), control:library")
