"""The core's schema (src/schema.rs, rhex_gym.schema) against every place the Python side names the same
things: the env's signature and docstring tables, the fronts' name lists, the CLI's choices and ranges.
A name added to the core without its Python counterpart (or the other way round) fails here."""

from __future__ import annotations

import inspect
import json
import re

import gymnasium as gym
import pytest

import rhex_gym  # noqa: F401  (registers the env)
from rhex_gym import ConfigError, _rhex, schema
from rhex_gym.commands import LO_RULES, flags
from rhex_gym.envs import inputs, settings
from rhex_gym.envs import spaces as rspaces
from rhex_gym.envs.rhex_slip import RHexSLIPEnv
from rhex_gym.rl import config as rl_config

# The env's kwargs that are not the task's: the plant, the action map, rendering, the numerics tier.
NOT_TASK = ("config", "action_bounds", "render_mode", "width", "height", "numerics")


def _table(doc: str, heading: str) -> list[list[str]]:
    """The rows of the first Markdown table after ``heading`` in a docstring, cells stripped."""
    text = doc[doc.index(heading):]
    rows = []
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("|"):
            rows.append([c.strip() for c in line.strip("|").split("|")])
        elif rows:
            break
    return rows[2:]  # past the header and the rule


def _shown(default) -> str:
    """A default as the docstring's Default column writes it."""
    if default is None:
        return "`None`"
    if isinstance(default, bool):
        return f"`{default}`"
    if isinstance(default, list):
        lo, hi = default
        return f"`{lo}`" if lo == hi else f"`({lo}, {hi})`"
    if isinstance(default, str):
        return f'`"{default}"`'
    return f"`{default}`"


def test_the_task_kwargs_are_the_schemas_in_the_env_signature_order():
    params = [p for p in inspect.signature(RHexSLIPEnv.__init__).parameters if p != "self"]
    assert tuple(p for p in params if p not in NOT_TASK) == schema.task_kwargs() == settings.TASK_KWARGS


def test_the_docstring_argument_table_has_every_task_kwarg_with_the_schemas_default():
    rows = {r[0].strip("`"): r for r in _table(RHexSLIPEnv.__doc__, "## Arguments")}
    for f in schema.fields("task"):
        if not f["kwarg"]:
            continue
        assert f["name"] in rows, f"{f['name']} is missing from the docstring's Arguments table"
        assert rows[f["name"]][2] == _shown(f["default"]), f["name"]


def test_the_docstring_observation_table_is_the_schemas_observation():
    rows = _table(RHexSLIPEnv.__doc__, "## Observation Space")
    entries = schema.fields("observation")
    assert [r[1].strip("`") for r in rows] == [f["name"] for f in entries]
    assert [int(r[0]) for r in rows] == list(range(len(entries)))
    for r, f in zip(rows, entries):
        assert r[-1] == (f["unit"] or "1"), f["name"]


def test_the_docstring_action_table_is_the_schemas_action():
    rows = _table(RHexSLIPEnv.__doc__, "## Action Space")
    assert [r[3].strip("`") for r in rows] == list(schema.names("action"))
    for r, f in zip(rows, schema.fields("action")):
        assert r[4] == (f["unit"] or "1"), f["name"]
        assert rspaces.ACTION_UNITS[f["name"]] == (f["unit"] or "1")


def test_the_fronts_name_lists_are_the_schemas():
    assert rspaces.ACTION_NAMES == schema.names("action")
    assert settings.DOMAIN_KEYS == schema.names("domain")
    assert tuple(_rhex.BatchSim.obs_names) == schema.names("observation")
    assert tuple(_rhex.BatchSim.reward_names) == schema.names("rewards")
    assert tuple(LO_RULES.split(", ")) == schema.names("lo_rules")
    assert set(inputs.NUMERIC_OPTIONS) | {"lo_rule"} == {"target_speed", *schema.names("domain")}
    assert rl_config.PERTURBATION_KEYS == tuple(n for n in schema.task_kwargs() if n.startswith("perturbation_"))
    assert rl_config.ROUGH_KEYS == ("terrain_height_std", "terrain_patch_length")
    assert flags.TARGET_SPEED == tuple(_rhex.limits()["task"]["target_speed"])


def test_the_schemas_defaults_are_the_cores_task_defaults():
    # The core leaves the two optional ground settings out at their defaults (no terrain, no sensor).
    defaults = {"terrain": None, "terrain_sensor": False, **json.loads(_rhex.task_defaults_json())}
    for f in schema.fields("task"):
        node = defaults
        for key in f["path"].split("."):
            node = node.get(key) if isinstance(node, dict) else None
        assert node == f["default"], f["path"]


@pytest.mark.parametrize("entry", [f for f in schema.fields("task") if f["kwarg"] and "range" in f],
                         ids=lambda f: f["name"])
def test_a_kwarg_just_outside_its_schema_range_is_refused_by_name(entry):
    """The front hands each kwarg to the core where the schema says; past its range, the core names it."""
    r = entry["range"]
    above = r["hi"] if r["hi_open"] else r["hi"] + max(1.0, abs(r["hi"]))
    with pytest.raises(ConfigError) as e:
        gym.make("RHexSLIP-v0", **{entry["name"]: above}).unwrapped.reset(seed=0)
    assert entry["path"].split(".")[-1] in str(e.value), str(e.value)


def test_every_choice_list_is_the_cores():
    task = {f["name"]: f for f in schema.fields("task")}
    assert task["lo_rule"]["choices"] == list(schema.names("lo_rules"))
    assert task["initial_gait"]["choices"] == [p["name"] for p in _rhex.presets()]
    assert [f["name"] for f in schema.fields("lo_rules") if f["default"]] == ["vertical_force"]


def test_every_entry_has_a_one_line_doc():
    for section in ("task", "domain", "action", "lo_rules", "observation", "rewards", "diagnostics"):
        for f in schema.fields(section):
            assert f["doc"] and "\n" not in f["doc"], (section, f["name"])
    assert re.search(r"\bm/s\b", schema.field("observation", "td_speed")["doc"])


def test_the_docstrings_counts_and_lists_are_the_schemas():
    """The prose around the tables: the observation's shape, the number of reward terms, the liftoff rules."""
    doc = " ".join(RHexSLIPEnv.__doc__.split())
    (shape,) = re.search(r"`Box\(low, high, \((\d+),\), float32\)`", doc).groups()
    assert int(shape) == len(schema.names("observation"))
    words = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six"}
    assert f"the sum of {words[len(schema.names('rewards'))]} terms" in doc
    for name in schema.names("rewards"):
        assert f"`{name}`" in doc, name
    (rules,) = re.search(r"\(c\) ((?:`\w+`,? )+)e\.g\.", doc).groups()
    assert re.findall(r"`(\w+)`", rules) == list(schema.names("lo_rules"))
