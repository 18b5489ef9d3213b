"""rhex-gym: the RHex-SLIP hexapod model (Seipel, Lin & Holmes) as a Gymnasium environment.

The physics runs in a Rust core (``rhex_gym._rhex``); this package re-exports its public names.
"""

from rhex_gym._rhex import (
    ActionError,
    BatchSim,
    ConfigError,
    IntegrationError,
    RhexError,
    __version__,
    load_config,
    presets,
)
from rhex_gym.envs import RHexSLIPEnv, RHexSLIPVectorEnv, action_to_physical, physical_to_action
from rhex_gym.ray.rllib import install_ray_hook

# Ray workers import nothing the driver did: this makes the Ray jobs started after `import rhex_gym` import it
# in their workers too, so plain "RHexSLIP-v0" resolves there (rhex_gym.ray.rllib; RHEX_GYM_RAY_HOOK=0: off).
install_ray_hook()

__all__ = [
    "ActionError",
    "BatchSim",
    "ConfigError",
    "IntegrationError",
    "RHexSLIPEnv",
    "RHexSLIPVectorEnv",
    "RhexError",
    "__version__",
    "action_to_physical",
    "load_config",
    "physical_to_action",
    "presets",
]
