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

__all__ = [
    "ActionError",
    "BatchSim",
    "ConfigError",
    "IntegrationError",
    "RhexError",
    "__version__",
    "load_config",
    "presets",
]
