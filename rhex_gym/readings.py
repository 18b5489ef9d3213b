"""Readings of the paper: the conventions its text leaves open, each a config value, and every reading
judged against every claim (``rhex-gym claims --readings``; the table in docs/READINGS.md).

A reading is a set of ``[plant]`` values plus the preset used for Table 3's jogging row. Only
conventions that the text leaves open are readings; docs/READINGS.md lists the ones the text fixes.
"""

from __future__ import annotations

import copy
import pathlib
import sys
from dataclasses import dataclass, field
from typing import Any

from rhex_gym import _rhex

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

# The plant keys that are readings, in the order the table shows them.
READING_KEYS = ("phi_o_positive", "sweep_anchor", "pd_sign", "lo_rule")


@dataclass(frozen=True)
class Reading:
    name: str
    description: str
    plant: dict[str, str] = field(default_factory=dict)
    jogging: str = "jogging"


READINGS: tuple[Reading, ...] = (
    Reading(
        "default",
        "the defaults: phi_o > 0 moves the sweep ahead, sweep centred on phi_o, restoring PD, "
        "vertical-force LO, jogging t_c = 0.53 s",
    ),
    Reading(
        "phi_o_behind", "phi_o > 0 moves the sweep behind the hip (the earlier default)", {"phi_o_positive": "behind"}
    ),
    Reading("start_anchor", "phi_o is the start of the slow sweep", {"sweep_anchor": "start"}),
    Reading("phi_o_behind+start_anchor", "both", {"phi_o_positive": "behind", "sweep_anchor": "start"}),
    Reading("jogging_t_c_printed", "Table 3's jogging t_c = 0.23 s as printed", jogging="jogging_table3"),
    Reading("phi_o_behind+jogging_t_c_printed", "both", {"phi_o_positive": "behind"}, jogging="jogging_table3"),
    Reading("pd_as_printed", "eq. (8)'s printed sign", {"pd_sign": "as_printed"}),
    Reading("lo_leg_force", "LO at f_k = 0 for every gait", {"lo_rule": "leg_force"}),
    Reading("lo_literal_eq14", "LO at F_z = m g (eq. 14 as printed)", {"lo_rule": "literal_eq14"}),
    Reading("lo_rest_length", "LO at zeta = zeta_0", {"lo_rule": "rest_length"}),
    Reading("phi_o_behind+lo_leg_force", "both", {"phi_o_positive": "behind", "lo_rule": "leg_force"}),
)


def config_dict(config: Any = None) -> dict:
    """The config as a dict of tables (a TOML path, a dict, or None for the defaults), copied."""
    if config is None:
        return {}
    if isinstance(config, dict):
        return copy.deepcopy(config)
    path = pathlib.Path(config)
    try:
        return tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise _rhex.ConfigError(f"config {str(path)!r}: {e}") from None


def apply(reading: Reading, config: Any = None) -> dict:
    """``config`` with the reading's plant values set over it."""
    cfg = config_dict(config)
    cfg.setdefault("plant", {}).update(reading.plant)
    return cfg


def resolved(config: Any = None) -> dict:
    """The config validated by the core, every default filled in."""
    return tomllib.loads(_rhex.load_config(config))


def reading_of(config: Any = None, jogging: str = "jogging") -> dict:
    """The reading a config is under: its values of ``READING_KEYS`` (defaults filled in) and jogging's preset."""
    plant = resolved(config)["plant"]
    out = {k: plant[k] for k in READING_KEYS}
    out["jogging"] = jogging
    return out

