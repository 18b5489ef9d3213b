"""The settings of RHexSLIP-v0 shared by its single and vector envs: the task kwargs, their translation
into the core's task dict, and the BatchSim built from them."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from rhex_gym import schema
from rhex_gym._rhex import BatchSim, ConfigError, config_json, limits
from rhex_gym.envs import inputs

# The single env leaves truncation to Gymnasium's TimeLimit, which gymnasium.make adds with its own
# max_episode_steps (an env cannot see it); its core's stride limit is set to the maximum so that it
# never cuts an episode first. The vector envs give the core their max_episode_steps, and the core
# truncates by TimeLimit's rule.
CORE_MAX_STRIDES = 10**9

#: Keyword arguments that make up the core's task (the others are the plant, the action map and
#: rendering), in the env's signature order: the core's schema (`src/schema.rs` `TASK_FIELDS`).
TASK_KWARGS: tuple[str, ...] = schema.task_kwargs()
#: The domain parameters (`set_domain`, `get_domain`), the core's (`DomainOverride::KEYS`).
DOMAIN_KEYS: tuple[str, ...] = tuple(limits()["domain_keys"])


def _lo_rule_weights(value: Any) -> dict[str, float] | None:
    if value is None:
        return None
    if isinstance(value, str):
        return {value: 1.0}
    if isinstance(value, Mapping):
        return {str(k): inputs.number(f"lo_rule[{k!r}]", v) for k, v in value.items()}
    raise ConfigError(f"lo_rule = {value!r} must be None, a rule name or a dict of weights by rule name")


def _terrain(value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(
            f"terrain = {value!r} must be None or a dict (a [terrain] table: kind = flat, step, stairs or "
            "random_steps, and its keys)"
        )
    return dict(value)


def _gait_name(value: Any) -> str:
    if not isinstance(value, str):
        raise ConfigError(f"initial_gait = {value!r} must be a preset name (a str)")
    return value


def _core_value(entry: Mapping[str, Any], value: Any) -> Any:
    """One task kwarg as the core's task dict takes it, by the kind of its schema entry."""
    name, path = entry["name"], entry["path"]
    if path == "domain.lo_rule":
        return _lo_rule_weights(value)
    if path == "terrain":
        return None if value is None else _terrain(value)
    if path == "terrain_sensor":
        return True if inputs.flag(name, value) else None  # sent only when set (the core's default: off)
    if path == "initial_gait":
        return _gait_name(value)
    if path.startswith("domain."):  # None keeps the config's value
        return None if value is None else inputs.number_or_pair(name, value)
    if isinstance(entry["default"], list):  # a range: a number fixes it (a kick's x means (-x, x))
        return inputs.number_or_pair(name, value, symmetric=path.startswith("perturbation."))
    return inputs.number(name, value)


def task_dict(settings: Mapping[str, Any], max_strides: int = CORE_MAX_STRIDES) -> dict[str, Any]:
    """The core's task dict (``BatchSim(task=...)``) for the task kwargs of :class:`RHexSLIPEnv`: each kwarg
    at its path in the core's schema (``rhex_gym.schema``), so a new task field needs no edit here."""
    out: dict[str, Any] = {"max_strides": int(max_strides), "perturbation": {}, "domain": {}}
    for entry in schema.fields("task"):
        if not entry["kwarg"]:
            continue
        value = _core_value(entry, settings[entry["name"]])
        if value is None and (entry["path"].startswith("domain.") or entry["path"].startswith("terrain")):
            continue
        *parents, key = entry["path"].split(".")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
        node[key] = value
    return out


def leg_length(sim: BatchSim) -> float:
    """``robot.leg_length`` of the core's config."""
    return sim.leg_length


#: The numerics tiers (`[plant] numerics`, src/params.rs `Numerics`).
NUMERICS = ("env", "analysis")


def plant_config(config: Any, numerics: Any) -> Any:
    """The plant config with the ``numerics`` kwarg as its ``[plant] numerics`` (the kwarg wins over the
    config's); the config unchanged when the kwarg is None."""
    if numerics is None:
        return config
    if numerics not in NUMERICS:
        raise ConfigError(f"numerics = {numerics!r}; allowed: None, {', '.join(repr(n) for n in NUMERICS)}")
    cfg = json.loads(config_json(config))  # the core reads a path or a dict and names a bad one
    cfg["plant"]["numerics"] = numerics
    return cfg


def build_sim(
    settings: Mapping[str, Any],
    num_envs: int,
    num_threads: int | None,
    max_strides: int = CORE_MAX_STRIDES,
) -> BatchSim:
    """A BatchSim for these settings. Seeded 0: the real seeds come with reset; a fixed seed keeps the
    construction (whose domain draw is the base of the first reset's one-shot options) deterministic."""
    return BatchSim(
        num_envs,
        config=plant_config(settings["config"], settings.get("numerics")),
        seed=0,
        num_threads=num_threads,
        task=task_dict(settings, max_strides),
    )


def check_task_changes(changes: Mapping[str, Any]) -> None:
    unknown = [k for k in changes if k not in TASK_KWARGS]
    if unknown:
        raise ConfigError(f"set_task: not task kwargs: {unknown}; allowed: {', '.join(TASK_KWARGS)}")


def domain_override(current: Mapping[str, Any], params: Mapping[str, Any]) -> dict[str, Any]:
    """All six domain parameters for a persistent override: ``params`` over the ``current`` ones (the
    core names an unknown one)."""
    return {**{k: current[k] for k in DOMAIN_KEYS}, **params}
