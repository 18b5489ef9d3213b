"""Names owned once: the Python side's lists of the core's names are the core's own."""

from __future__ import annotations

import gymnasium as gym
import pytest

import rhex_gym  # noqa: F401  (registers the env)
from rhex_gym import _rhex
from rhex_gym.commands import LO_RULES

RULES = _rhex.limits()["lo_rules"]


def test_the_cli_lists_the_cores_liftoff_rules():
    assert LO_RULES.split(", ") == list(RULES)
    assert {"vertical_force", "leg_force", "literal_eq14", "rest_length"} <= set(RULES)


@pytest.mark.parametrize("index, rule", list(enumerate(RULES)))
def test_info_lo_rule_is_the_rules_index_in_the_cores_list(index, rule):
    """A rule drawn for the episode reports its own index (a rule missing from the core's list would
    report another's)."""
    env = gym.make("RHexSLIP-v0", lo_rule=rule).unwrapped
    _, info = env.reset(seed=0)
    assert info["lo_rule"] == index
    _, info = env.reset(seed=1, options={"lo_rule": rule})
    assert info["lo_rule"] == index


def test_an_unknown_rule_names_the_allowed_ones():
    with pytest.raises(rhex_gym.ConfigError) as e:
        gym.make("RHexSLIP-v0", lo_rule={"sideways": 1.0}).unwrapped.reset(seed=0)
    assert "sideways" in str(e.value) and all(r in str(e.value) for r in RULES)
