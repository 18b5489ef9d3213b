"""The settings of RHexSLIP-v0 shared by its single and vector envs: the task kwargs, their translation
into the core's task dict, and the BatchSim built from them."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from rhex_gym._rhex import BatchSim, ConfigError, config_json, limits
from rhex_gym import schema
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


def task_dict(settings: Mapping[str, Any], max_strides: int = CORE_MAX_STRIDES) -> dict[str, Any]:
    """The core's task dict (``BatchSim(task=...)``) for the task kwargs of :class:`RHexSLIPEnv`."""
    s = settings
    domain: dict[str, Any] = {}
    for key in schema.task_kwargs("domain."):
        if key != "lo_rule" and s[key] is not None:
            domain[key] = inputs.number_or_pair(key, s[key])
    rule = _lo_rule_weights(s["lo_rule"])
    if rule is not None:
        domain["lo_rule"] = rule
    # The terrain options go to the core only when set (its defaults: the plant's ground, no sensor).
    terrain: dict[str, Any] = {}
    if s["terrain"] is not None:
        terrain["terrain"] = _terrain(s["terrain"])
    if inputs.flag("terrain_sensor", s["terrain_sensor"]):
        terrain["terrain_sensor"] = True
    return {
        "target_speed": inputs.number_or_pair("target_speed", s["target_speed"]),
        "speed_weight": inputs.number("speed_weight", s["speed_weight"]),
        "stability_weight": inputs.number("stability_weight", s["stability_weight"]),
        "energy_weight": inputs.number("energy_weight", s["energy_weight"]),
        "survive_bonus": inputs.number("survive_bonus", s["survive_bonus"]),
        "fall_height": inputs.number("fall_height", s["fall_height"]),
        "max_strides": int(max_strides),
        "perturbation": {
            "probability": inputs.number("perturbation_probability", s["perturbation_probability"]),
            "speed": inputs.number_or_pair("perturbation_speed", s["perturbation_speed"], symmetric=True),
            "heading": inputs.number_or_pair("perturbation_heading", s["perturbation_heading"], symmetric=True),
            "phase": inputs.number_or_pair("perturbation_phase", s["perturbation_phase"], symmetric=True),
        },
        "domain": domain,
        "initial_gait": _gait_name(s["initial_gait"]),
        "initial_speed": inputs.number_or_pair("initial_speed", s["initial_speed"]),
        "initial_heading": inputs.number_or_pair("initial_heading", s["initial_heading"]),
        "initial_phase": inputs.number_or_pair("initial_phase", s["initial_phase"]),
        **terrain,
    }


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
