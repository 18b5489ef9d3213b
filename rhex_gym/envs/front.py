"""What the single env and the vector env share: the physical action map, the task kwargs in force and
their deferred change, and the warning of a render call without a render mode. Both hold their
settings in ``self._settings``, their action bounds in ``self._low``/``self._high`` and give the core
its stride limit through ``self._max_strides()``."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from rhex_gym._rhex import ConfigError
from rhex_gym.envs import spaces as rspaces
from rhex_gym.envs.settings import TASK_KWARGS, check_task_changes, task_dict


def check_render_body(render_mode: str | None, sim: Any) -> None:
    """The renderer draws the point model's two legs from its trajectory capture, which the pitching body
    does not record: a render mode with ``plant.body = "pitching"`` is refused by name."""
    if render_mode is not None and sim.body != "point":
        raise ConfigError(
            f'render_mode = {render_mode!r} with plant.body = "{sim.body}": the renderer draws the point body '
            'only (allowed: render_mode = None, or plant.body = "point")'
        )


class EnvFront:
    _settings: dict[str, Any]
    _sim: Any
    _pending_task: dict[str, Any] | None
    _low: np.ndarray
    _high: np.ndarray

    def _max_strides(self) -> int:  # pragma: no cover - each env defines it
        raise NotImplementedError

    def _core_task(self, settings: dict[str, Any]) -> dict[str, Any]:
        """The core's task dict for these settings and this env's stride limit."""
        return task_dict(settings, self._max_strides())

    def _apply_task(self) -> None:
        """Hands the pending task changes to the core (before a reset of every env); the core's seeds
        are then drawn from ``np_random`` again, and domain parameters fixed by ``set_domain`` stay."""
        self._settings = {**self._settings, **(self._pending_task or {})}
        self._pending_task = None
        self._sim.set_task(self._core_task(self._settings))

    @property
    def sim(self) -> Any:
        """The :class:`rhex_gym.BatchSim` underneath (for its state accessors: ``get_state``,
        ``set_state``, ``trajectory``)."""
        return self._sim

    @property
    def action_bounds(self) -> dict[str, tuple[float, float]]:
        """Physical range of each action field."""
        return {n: (float(lo), float(hi)) for n, lo, hi in zip(rspaces.ACTION_NAMES, self._low, self._high)}

    def action_to_physical(self, action: Any) -> np.ndarray:
        """The physical gait(s) ``(t_c, duty, phi_s, phi_o, k_p, k_d)`` of normalised actions, ``(6,)`` or
        ``(N, 6)`` (clipped to [-1, 1])."""
        return rspaces.action_to_physical(action, (self._low, self._high))

    def physical_to_action(self, gait: rspaces.GaitLike) -> np.ndarray:
        """The normalised action(s) of a physical gait: a preset name, a dict with the six fields, or an
        array ``(6,)``/``(N, 6)``."""
        return rspaces.physical_to_action(gait, (self._low, self._high))

    @property
    def task(self) -> dict[str, Any]:
        """The task kwargs in force (those of a pending :meth:`set_task` apply from the next reset)."""
        return {k: self._settings[k] for k in TASK_KWARGS}

    def set_task(self, **changes: Any) -> None:
        """Changes task kwargs (those of the constructor from ``target_speed`` to ``initial_phase``) from
        the next reset on (of the whole batch, for the vector env: one BatchSim shares one task). The
        core takes the new task then (``BatchSim.set_task``), and a reset without a seed draws the
        core's new seed from ``np_random``; domain parameters fixed by ``set_domain`` stay fixed."""
        check_task_changes(changes)
        pending = {**(self._pending_task or {}), **changes}
        self._sim.check_task(self._core_task({**self._settings, **pending}))  # raises now, not at the reset
        self._pending_task = pending

    def _warn_no_render_mode(self, maker: str) -> None:
        gym.logger.warn(
            "You are calling render method without specifying any render mode. "
            f'You can specify the render_mode at initialization, e.g. {maker}("RHexSLIP-v0", '
            'render_mode="rgb_array")'
        )
