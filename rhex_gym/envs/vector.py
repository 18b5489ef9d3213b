"""The native vector env of RHexSLIP-v0: N robots in one Rust BatchSim, stepped together without the GIL."""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from rhex_gym._rhex import ActionError, BatchSim, ConfigError
from rhex_gym.envs import inputs
from rhex_gym.envs import spaces as rspaces
from rhex_gym.envs.front import EnvFront, check_render_body
from rhex_gym.envs.render import Frames, RobotRenderer, pose_from_state, render_size, stride_rate
from rhex_gym.envs.rhex_slip import (
    CORE_MAX_STRIDES,
    RHexSLIPEnv,
    build_sim,
    domain_override,
    env_settings,
    leg_length,
)


def _episode_limit(value: int | None) -> int | None:
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"max_episode_steps = {value!r} must be None or an int in [1, {CORE_MAX_STRIDES}]")
    if not (1 <= int(value) <= CORE_MAX_STRIDES):
        raise ConfigError(f"max_episode_steps = {value} must be None or in [1, {CORE_MAX_STRIDES}]")
    return int(value)


def _autoreset_mode(value: Any) -> AutoresetMode:
    if isinstance(value, AutoresetMode):
        return value
    try:
        return AutoresetMode(value)
    except ValueError:
        allowed = ", ".join(f"{m.value!r} (AutoresetMode.{m.name})" for m in AutoresetMode)
        raise ConfigError(f"autoreset_mode = {value!r}; allowed: {allowed}") from None


class RHexSLIPVectorEnv(EnvFront, VectorEnv):
    """``num_envs`` independent RHexSLIP-v0 robots over one :class:`rhex_gym.BatchSim`.

    ``gymnasium.make_vec("RHexSLIP-v0", num_envs=N, **kwargs)`` builds it. Every kwarg of
    :class:`RHexSLIPEnv` is accepted with the same meaning and default (``numerics="env"`` or
    ``"analysis"``, the accuracy tier, default the config's or else ``"env"``), plus:

    - ``max_episode_steps`` (default 200; None for no limit): strides before an episode is truncated.
      The core decides it (``task.max_strides``) by Gymnasium's TimeLimit rule, which truncates the
      single env: ``truncated`` at that stride even if the episode also terminated there, and
      ``info["reason"]`` 0 for a time limit; this env passes the core's flags on unchanged.
    - ``autoreset_mode``: ``AutoresetMode.NEXT_STEP`` (default: an env that ended is reset by the next
      ``step``, whose action for it is ignored and which returns its reset observation with reward 0),
      ``SAME_STEP`` (reset within the step that ended it; the last observation and info are in
      ``info["final_obs"]`` and ``info["final_info"]``) or ``DISABLED`` (reset with
      ``reset(options={"reset_mask": mask})``).
    - ``num_threads`` (default: the CPUs this process may use: affinity mask, ``OMP_NUM_THREADS``, a Ray
      allotment): threads of the BatchSim's pool. Results never depend on it.

    Env ``i`` of ``reset(seed=s)`` equals ``RHexSLIPEnv`` reset with ``seed=s + i``, step for step; a list
    (tuple, array) of ``num_envs`` seeds seeds each env (None: not reseeded). Seeds are ints >= 0
    (NumPy's too); ``num_envs``, ``max_episode_steps`` and ``num_threads`` are ints; anything else
    raises ``rhex_gym.ConfigError`` naming it. ``info`` is a dict of ``(num_envs,)`` arrays with Gymnasium's
    ``_key`` masks. ``reset(options=...)`` takes the single env's options and ``reset_mask``.
    """

    metadata = {
        "render_modes": ["rgb_array", "rgb_array_list"],
        "render_fps": RHexSLIPEnv.metadata["render_fps"],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = rspaces.MAX_EPISODE_STEPS,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        num_threads: int | None = None,
        **kwargs: Any,
    ):
        self._settings = env_settings(**kwargs)
        mode = _autoreset_mode(autoreset_mode)
        if mode != AutoresetMode.NEXT_STEP:
            from rhex_gym.envs.autoreset import check_autoreset

            check_autoreset(mode)  # RLlib needs NEXT_STEP: an error there, not corrupted episode ends
        self.num_envs = inputs.integer("num_envs", num_envs)  # the core checks the range
        self._max_episode_steps = _episode_limit(max_episode_steps)
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.render_mode = self._settings["render_mode"]
        if self.render_mode == "rgb_array":  # one frame a step: real time at the initial gait's stride rate
            self.metadata["render_fps"] = stride_rate(self._settings["initial_gait"])
        if self.render_mode is not None and self.render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode = {self.render_mode!r}; allowed: {self.metadata['render_modes']}")
        self._num_threads = None if num_threads is None else inputs.integer("num_threads", num_threads)
        render_size(self._settings["width"], self._settings["height"])
        self._low, self._high = rspaces.action_bounds(self._settings["action_bounds"])
        self._sim = build_sim(self._settings, self.num_envs, self._num_threads, self._max_strides())
        self._leg_length = leg_length(self._sim)
        self.single_action_space = rspaces.action_space()
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        check_render_body(self.render_mode, self._sim)
        obs_space = rspaces.observation_space(self._low, self._high, self._leg_length, self._sim)
        self._obs_low, self._obs_high = obs_space.low, obs_space.high
        self.single_observation_space = obs_space
        self.observation_space = batch_space(obs_space, self.num_envs)
        self.obs_names: tuple[str, ...] = tuple(self._sim.observation_names)
        n = self.num_envs
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._core_seeded = np.zeros(n, dtype=np.bool_)
        self._pending_task: dict[str, Any] | None = None
        self._domain_override: list[dict[str, Any] | None] = [None] * n
        self._frames: list[Frames] | None = None
        if self.render_mode is not None:
            renderer = RobotRenderer(self._settings["width"], self._settings["height"], self._leg_length)
            self._frames = [Frames(renderer, type(self).metadata["render_fps"]) for _ in range(n)]

    def _max_strides(self) -> int:
        # The core cuts episodes at the time limit itself, so that an env that ended stays where it
        # ended until it is reset (a finished core env does not move), as Gymnasium's TimeLimit has it.
        return CORE_MAX_STRIDES if self._max_episode_steps is None else self._max_episode_steps

    @property
    def max_episode_steps(self) -> int | None:
        """Strides before an episode is truncated (None: no limit). Setting it takes effect from the next
        ``reset()`` of the whole batch, like :meth:`set_task`."""
        return self._max_episode_steps

    @max_episode_steps.setter
    def max_episode_steps(self, value: int | None) -> None:
        self._max_episode_steps = _episode_limit(value)
        self._pending_task = self._pending_task or {}

    # -- Gymnasium API ---------------------------------------------------------------------------------

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        options = dict(inputs.reset_options(options) or {})
        mask = options.pop("reset_mask", None)
        if mask is not None:
            if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                raise ConfigError(f"options['reset_mask'] must be a bool numpy array of shape ({self.num_envs},)")
            if not mask.any():
                raise ConfigError("options['reset_mask'] must select at least one env")
        if seed is None or isinstance(seed, (numbers.Integral, np.bool_)):
            seed = inputs.seed("seed", seed)
            super().reset(seed=seed)
            seeds: list[int | None] = [None if seed is None else seed + i for i in range(self.num_envs)]
        else:
            seeds = inputs.seed_list(seed, self.num_envs)
        if mask is None:
            self.apply_pending_task()
        obs, info = self._reset_envs(seeds, mask, options)
        return obs, self._vector_info(info, mask)

    def step(self, actions):
        gaits = self._physical(actions)
        if not self._core_autoreset():
            return self._step_then_reset(gaits)
        obs, reward, terminated, truncated, table, final_mask, final_obs, final_table = self._step_tables(gaits)
        out = self._vector_info(dict(zip(BatchSim.info_rows, table)), None)
        if self.autoreset_mode == AutoresetMode.SAME_STEP and final_mask.any():
            out.update(self._final_entries(final_mask, final_obs, final_table))
        return obs, reward, terminated, truncated, out

    def _physical(self, actions: Any) -> np.ndarray:
        """The physical gaits of a step's normalised actions (checked); in NEXT_STEP, the rows of the envs
        that reset instead of stepping are ignored (zeros)."""
        a = rspaces.float_actions(actions, "actions")
        if a.shape != (self.num_envs, 6):
            raise ActionError(f"actions must have shape ({self.num_envs}, 6); got shape {a.shape}")
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            a = np.where(self._autoreset[:, None], 0.0, a)
        return rspaces.action_to_physical(a, (self._low, self._high))

    def _core_autoreset(self) -> bool:
        """Whether the core resets the envs that end within its step (one call): in NEXT_STEP and
        SAME_STEP, unless frames are recorded (a reset restarts an env's capture, which the step's
        stride must be read before) or an env's next reset must draw its core seed from ``np_random``
        (none has been reset since construction or since ``set_task`` took effect)."""
        return (
            self.autoreset_mode != AutoresetMode.DISABLED and self._frames is None and bool(self._core_seeded.all())
        )

    def _step_tables(self, gaits: np.ndarray):
        """The core's autoreset step of physical ``gaits`` (:meth:`BatchSim.step_autoreset`), observations
        clipped to the space, the autoreset bookkeeping updated; returns its eight arrays."""
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            ended = self._autoreset
            pending = ended.tolist() if ended.any() else None
            res = self._sim.step_autoreset(gaits, "next_step", pending)
        else:
            res = self._sim.step_autoreset(gaits, "same_step")
        obs, _, terminated, truncated, _, final_mask, final_obs, _ = res
        self._clip(obs)
        if final_mask.any():
            self._clip(final_obs)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._autoreset = terminated | truncated
        return res

    @staticmethod
    def _final_entries(done: np.ndarray, final_obs: np.ndarray, final_table: np.ndarray) -> dict[str, Any]:
        """SAME_STEP's ``final_obs`` and ``final_info`` entries (Gymnasium's layout) for the envs of ``done``."""
        obs = np.full(len(done), None, dtype=object)
        for i in np.flatnonzero(done):
            obs[i] = final_obs[i]
        final_info: dict[str, Any] = {}
        for key, v in zip(BatchSim.info_rows, final_table):
            final_info[key] = v
            final_info[f"_{key}"] = done.copy()
        return {"final_obs": obs, "_final_obs": done.copy(), "final_info": final_info, "_final_info": done.copy()}

    def _step_then_reset(self, gaits: np.ndarray):
        """The step with the ended envs reset by a second call to the core (frames recorded, a core seed to
        draw, or DISABLED): the same results as the core's autoreset."""
        ended = self._autoreset.copy() if self.autoreset_mode == AutoresetMode.NEXT_STEP else None
        obs, reward, terminated, truncated, info = self._sim.step(gaits)
        self._clip(obs)
        self._collect_strides()
        done = terminated | truncated
        extra: dict[str, Any] = {}
        if ended is not None and ended.any():
            r_obs, r_info = self._reset_envs([None] * self.num_envs, ended, {})
            obs[ended] = r_obs[ended]
            for key, v in info.items():
                v[ended] = r_info[key][ended]
            reward[ended] = 0.0
            terminated[ended] = False
            truncated[ended] = False
            done = terminated | truncated
        elif self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            final_table = np.stack([np.where(done, v, 0.0) for v in info.values()])
            extra = self._final_entries(done, obs.copy(), final_table)
            r_obs, r_info = self._reset_envs([None] * self.num_envs, done, {})
            obs[done] = r_obs[done]
            for key, v in info.items():
                v[done] = r_info[key][done]
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._autoreset = done
        out = self._vector_info(info, None)
        out.update(extra)
        return obs, reward, terminated, truncated, out

    def render(self) -> tuple[Any, ...] | None:
        if self.render_mode is None:
            self._warn_no_render_mode("gym.make_vec")
            return None
        assert self._frames is not None
        if self.render_mode == "rgb_array_list":
            return tuple(f.stride_frames() for f in self._frames)
        return tuple(f.frame() for f in self._frames)

    # -- state as plain data (checkpoints) --------------------------------------------------------------

    def get_state(self) -> dict[str, Any]:
        """The env's dynamic state as plain data (numbers, strings, arrays, bytes; no pickle): the core's
        state (JSON bytes) and the Python front's episode bookkeeping and random stream."""
        rng = self._np_random
        return {
            "sim": self._sim.__getstate__(),
            "settings": dict(self._settings),
            "pending_task": self._pending_task,
            "domain_override": list(self._domain_override),
            "max_episode_steps": self._max_episode_steps,
            "autoreset": self._autoreset.copy(),
            "core_seeded": self._core_seeded.copy(),
            "np_random": None if rng is None else rng.bit_generator.state,
            "np_random_seed": self._np_random_seed,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restores :meth:`get_state`; the core checks its part as construction checks its arguments."""
        n = self.num_envs
        for key in ("autoreset", "core_seeded"):
            v = state[key]
            if not (isinstance(v, np.ndarray) and v.dtype == np.bool_ and v.shape == (n,)):
                raise ConfigError(f"env state: {key} must be a bool array of shape ({n},)")
        sim = BatchSim(1, seed=0)
        sim.__setstate__(state["sim"])
        if sim.num_envs != n:
            raise ConfigError(f"env state: the BatchSim has {sim.num_envs} envs; this env has {n}")
        rng = None
        if state["np_random"] is not None:
            if state["np_random"].get("bit_generator") != "PCG64":
                raise ConfigError("env state: np_random must be a PCG64 state")
            rng = np.random.Generator(np.random.PCG64())
            rng.bit_generator.state = state["np_random"]
        self._sim = sim
        self._settings = dict(state["settings"])
        self._pending_task = state["pending_task"]
        self._domain_override = list(state["domain_override"])
        self._max_episode_steps = _episode_limit(state["max_episode_steps"])
        self._autoreset = state["autoreset"].copy()
        self._core_seeded = state["core_seeded"].copy()
        self._np_random = rng
        self._np_random_seed = state["np_random_seed"]

    # -- internals -------------------------------------------------------------------------------------

    def apply_pending_task(self) -> None:
        """Applies the task changes of :meth:`set_task` now (a reset of the whole batch does it)."""
        if self._pending_task is None:
            return
        self._apply_task()
        self._core_seeded[:] = False

    def _reset_envs(self, seeds: list[int | None], mask: np.ndarray | None, options: dict[str, Any]):
        """Resets the envs of ``mask`` (all if None) with per-env seeds; returns the core's (obs, info)."""
        selected = np.ones(self.num_envs, dtype=np.bool_) if mask is None else mask
        core: list[int | None] = [None] * self.num_envs
        for i in np.flatnonzero(selected):
            s = seeds[i]
            if s is not None:
                core[i] = int(s) % 2**64
            elif not self._core_seeded[i]:
                core[i] = int(self.np_random.integers(2**63))  # first reset: follow np_random's seed
        self._core_seeded[selected] = True
        obs, info = self._sim.reset(
            seed=core,
            mask=None if mask is None else mask.tolist(),
            options=options or None,
        )
        self._clip(obs)
        self._autoreset[selected] = False
        if self._frames is not None:
            idx = [int(j) for j in np.flatnonzero(selected)]
            self._sim.capture(idx)  # a reset starts a new simulation, which records nothing yet
            state = self._sim.get_state()
            for j in idx:
                gait = obs[j, rspaces.GAIT_IN_OBS].astype(np.float64)
                y = float(state["y"][j])
                pose = pose_from_state(state, j, gait, self._leg_length)
                self._frames[j].start(pose, self._sim.ground(j, y - 2, y + 98))
        return obs, info

    def _clip(self, obs: np.ndarray) -> None:
        np.clip(obs, self._obs_low, self._obs_high, out=obs)

    def _collect_strides(self) -> None:
        if self._frames is not None:
            for i, frames in enumerate(self._frames):
                frames.add_stride(self._sim.trajectory(i))

    def _vector_info(self, info: dict[str, np.ndarray], mask: np.ndarray | None) -> dict[str, Any]:
        """The core's info as Gymnasium's vector info: arrays with ``_key`` masks; envs outside ``mask``
        hold zeros, as SyncVectorEnv leaves them."""
        m = np.ones(self.num_envs, dtype=np.bool_) if mask is None else mask.copy()
        out: dict[str, Any] = {}
        for key, v in info.items():
            out[key] = v if mask is None else np.where(m, v, 0.0)
            out[f"_{key}"] = m.copy()
        return out

    # -- Domain (actions in physical units and the task: EnvFront) --------------------------------------

    def _indices(self, indices: Any, method: str) -> list[int]:
        n = self.num_envs
        if indices is None:
            return list(range(n))
        many = isinstance(indices, (Sequence, np.ndarray)) and not isinstance(indices, (str, bytes))
        if not many and not isinstance(indices, numbers.Integral):
            raise ConfigError(f"{method}: indices = {indices!r} must be None, an env index or a list of them")
        return [
            inputs.integer(f"{method}: env index", i, 0, n - 1) for i in (list(indices) if many else [indices])
        ]

    def get_domain(self, indices: Any = None) -> list[dict[str, Any]]:
        """The domain parameters in force in each env of ``indices`` (all if None)."""
        return [dict(self._sim.get_domain(i)) for i in self._indices(indices, "get_domain")]

    def set_domain(self, indices: Any = None, **params: Any) -> None:
        """Fixes domain parameters of the envs of ``indices`` (all if None) for their following episodes:
        those given to their values, the others to those of each env's current episode.
        ``set_domain()`` restores the per-episode randomisation."""
        for i in self._indices(indices, "set_domain"):
            if not params:
                self._domain_override[i] = None
                self._sim.set_domain(i, None)
                continue
            full = domain_override(self._domain_override[i] or self._sim.get_domain(i), params)
            self._sim.set_domain(i, full)
            self._domain_override[i] = full
