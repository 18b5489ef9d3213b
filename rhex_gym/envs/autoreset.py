"""Autoreset under RLlib: its env runners read the observation returned with terminated/truncated as the
episode's last one, which is Gymnasium's NEXT_STEP mode; under SAME_STEP that observation is already the
next episode's first. The vector env checks its mode here when RLlib builds it (``under_rllib``), and
``rhex_gym.ray.rllib.env_creator`` always; both names are re-exported by ``rhex_gym.ray.rllib``. On the env
side so that the vector env needs nothing of the Ray modules."""

from __future__ import annotations

import sys
from typing import Any

from rhex_gym._rhex import ConfigError


def under_rllib() -> bool:
    """True when called (directly or not) from RLlib's code, e.g. an env runner building its env."""
    frame = sys._getframe(1)
    while frame is not None:
        if str(frame.f_globals.get("__name__", "")).startswith("ray.rllib."):
            return True
        frame = frame.f_back
    return False


def check_autoreset(mode: Any, force: bool = False) -> None:
    """Raises ``ConfigError`` if ``mode`` is not NEXT_STEP and the env is being built by RLlib (or ``force``)."""
    from gymnasium.vector import AutoresetMode

    if mode is None:
        return
    try:
        m = mode if isinstance(mode, AutoresetMode) else AutoresetMode(mode)
    except ValueError:
        return  # the env itself reports an unknown mode
    if m != AutoresetMode.NEXT_STEP and (force or under_rllib()):
        raise ConfigError(
            f"env_config.autoreset_mode = {m.value!r} cannot work under RLlib: its env runners take the "
            "observation returned with terminated/truncated as the episode's last one, which only NextStep "
            "autoreset (the default) gives; remove autoreset_mode from env_config"
        )
