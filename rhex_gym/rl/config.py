"""Training configs (rl-zoo3-style YAML keyed by env id) and domain randomisation specs.

A training config has two top-level sections::

    RHexSLIP-v0:            # rl-zoo3's hyperparameters, as its own files have them
      n_envs: 32
      n_timesteps: 1.0e6
      policy: MlpPolicy
      normalize: {norm_obs: true, norm_reward: true}
      policy_kwargs: {net_arch: [64, 64], activation_fn: tanh}
      n_steps: 64           # every other key goes to the algorithm's constructor, checked first
      ...
    rhex_gym:               # what rl-zoo3 has no place for (it ignores other top-level keys)
      algo: ppo             # ppo | sac
      max_episode_steps: 200
      domain: domain_default.yaml   # relative to this file
      condition: perturbed_dr       # nominal | perturbed | perturbed_dr | strong | rough, or a list of them:
                                    # a mixture, the robots split among them (rhex_gym/rl/mixture.py)
      fall_cost: 0                  # subtracted from the reward of a stride that ends by a fall (default 0)
      env_kwargs: {target_speed: [0.3, 0.7]}   # over the condition's kwargs
      checkpoint_every: 100000      # timesteps

Nothing is eval'ed: ``policy_kwargs`` is a mapping whose ``activation_fn`` is a name (``tanh``, ``relu``,
``elu``, ``leaky_relu``), ``normalize`` is a bool or a mapping of VecNormalize kwargs, and a string that
looks like Python code (rl-zoo3's ``"dict(...)"``) is rejected with a message. The algorithm's keys,
``normalize`` and ``policy_kwargs`` are checked by name, type and range (:data:`HYPERPARAMETERS`,
:data:`POLICY_KWARGS`) before anything is built, so a bad value is a ``ConfigError`` naming the key.
"""

from __future__ import annotations

import copy
import math
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import yaml

from rhex_gym import ConfigError, ranges, schema
from rhex_gym.envs.rhex_slip import DOMAIN_KEYS, TASK_KWARGS, env_settings
from rhex_gym.envs.spaces import MAX_EPISODE_STEPS

ENV_ID = "RHexSLIP-v0"
ALGOS = ("ppo", "sac")
CONDITIONS = ("nominal", "perturbed", "perturbed_dr", "strong", "rough")
MIXTURE = "mixture"  # the condition of a config whose condition is a list of them (trained on, not evaluated)
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")
# Keys of the env-id section handled here rather than passed to the algorithm.
ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "policy_kwargs", "env_kwargs")
# Keys rl-zoo3 knows but this trainer does not implement: an error rather than a silent ignore.
UNSUPPORTED_ZOO_KEYS = ("frame_stack", "env_wrapper", "callback", "vec_env_wrapper", "normalize_kwargs")
RHEX_KEYS = ("algo", "max_episode_steps", "domain", "condition", "env_kwargs", "checkpoint_every", "num_threads",
             "residual", "fall_cost")
VECNORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")
DOMAIN_SECTIONS = ("perturbations", "strong_perturbations", "randomisation", "rough")
# The perturbation kwargs (the core's schema: the task entries under `perturbation.`).
PERTURBATION_KEYS = schema.task_kwargs("perturbation.")
# The rough-ground kwargs of the `rough` section (random_steps ground drawn per episode, docs/TERRAIN.md).
ROUGH_KEYS = schema.task_kwargs("domain.terrain_")

# The built-in domain spec: configs/domain_default.yaml is the same (checked by tests/test_train.py); the
# copy here lets an installed package run without the repository's configs/.
DEFAULT_DOMAIN: dict[str, dict[str, Any]] = {
    "perturbations": {
        "perturbation_probability": 0.1,
        "perturbation_speed": 0.4,
        "perturbation_heading": 0.4,
        "perturbation_phase": 0.04,
    },
    "strong_perturbations": {
        "perturbation_probability": 0.1,
        "perturbation_speed": 0.8,
        "perturbation_heading": 0.8,
        "perturbation_phase": 0.08,
    },
    "randomisation": {
        "c": (10.0, 25.0),
        "k": (1200.0, 1800.0),
        "mass": (6.3, 7.7),
        "supply_voltage": (22.0, 26.0),
        "lo_rule": {"vertical_force": 0.7, "leg_force": 0.3},
        "clock_jitter": (0.0, 0.02),
    },
    "rough": {
        "terrain_height_std": (0.005, 0.015),
        "terrain_patch_length": (0.15, 0.4),
    },
}


def _looks_like_code(value: Any) -> bool:
    return isinstance(value, str) and any(t in value for t in ("(", ")", "{", "[", "lambda", "nn."))


def _no_code(where: str, value: Any) -> None:
    if _looks_like_code(value):
        raise ConfigError(
            f"{where} = {value!r}: strings are not evaluated; write a YAML mapping/list instead "
            "(e.g. policy_kwargs: {net_arch: [64, 64], activation_fn: tanh})"
        )
    if isinstance(value, Mapping):
        for k, v in value.items():
            _no_code(f"{where}.{k}", v)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _no_code(f"{where}[{i}]", v)


def load_yaml(path: str | pathlib.Path) -> dict[str, Any]:
    """The mapping in a YAML file; a missing, unreadable or malformed file is a ``ConfigError`` naming it."""
    from rhex_gym.io import read_text

    p = pathlib.Path(path)
    text = read_text(p)
    try:
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as e:  # on one line: what is wrong, and where
        where = f" (line {e.problem_mark.line + 1}, column {e.problem_mark.column + 1})" if e.problem_mark else ""
        raise ConfigError(f"{p}: not valid YAML: {e.problem or e.context}{where}") from None
    except (yaml.YAMLError, ValueError, RecursionError) as e:  # ValueError: a date such as 2001-02-30
        raise ConfigError(f"{p}: not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: the top level must be a mapping")
    return data


def _number(where: str, v: Any, integer: bool = False, lo: float = -math.inf, hi: float = math.inf,
            lo_open: bool = False, hi_open: bool = False) -> float | int:
    """``v`` as a finite number (an int with ``integer``) in the interval from ``lo`` to ``hi``; else a
    ``ConfigError`` naming ``where``, the value (as given) and the allowed range (:mod:`rhex_gym.ranges`)."""
    given = v
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        # YAML reads 1e6 (no dot) as a string; accept numeric strings without eval.
        if isinstance(v, str):
            try:
                v = float(v)
            except ValueError:
                raise ConfigError(f"{where} = {v!r} must be a number") from None
        else:
            raise ConfigError(f"{where} = {v!r} must be a number")
    if not integer and isinstance(v, int):
        v = float(v) if abs(v) < 2**1000 else math.inf  # (an int may be too large for a float)
    if not ranges.inside(v, lo, hi, lo_open, hi_open):
        raise ConfigError(ranges.outside(where, repr(given), lo, hi, lo_open, hi_open))
    if integer:
        if isinstance(v, float) and not v.is_integer():
            raise ConfigError(f"{where} = {given!r} must be an integer")
        return int(v)
    return float(v)


# -- domain specs -------------------------------------------------------------------------------------


def load_domain(path: str | pathlib.Path | None = None) -> dict[str, dict[str, Any]]:
    """A domain spec: ``perturbations``, ``strong_perturbations`` (perturbation kwargs) and
    ``randomisation`` (domain kwargs ``c``, ``k``, ``mass``, ``supply_voltage``, ``lo_rule``,
    ``clock_jitter``) and ``rough`` (``terrain_height_std``, ``terrain_patch_length``; a file without it
    gets the built-in one). Validated against the env by building its settings."""
    data = copy.deepcopy(DEFAULT_DOMAIN) if path is None else load_yaml(path)
    unknown = [k for k in data if k not in DOMAIN_SECTIONS]
    if unknown:
        raise ConfigError(f"{path}: unknown sections {unknown}; allowed: {', '.join(DOMAIN_SECTIONS)}")
    out: dict[str, dict[str, Any]] = {}
    for sec in DOMAIN_SECTIONS:
        body = data.get(sec) or {}
        if sec == "rough" and sec not in data:
            body = dict(DEFAULT_DOMAIN["rough"])
        if not isinstance(body, dict):
            raise ConfigError(f"{path}: {sec} must be a mapping")
        allowed = {"randomisation": DOMAIN_KEYS, "rough": ROUGH_KEYS}.get(sec, PERTURBATION_KEYS)
        bad = [k for k in body if k not in allowed]
        if bad:
            raise ConfigError(f"{path}: {sec}: unknown keys {bad}; allowed: {', '.join(allowed)}")
        out[sec] = {k: (tuple(v) if isinstance(v, list) else v) for k, v in body.items()}
    try:
        from rhex_gym.envs.rhex_slip import build_sim

        for cond in CONDITIONS:
            build_sim(env_settings(**condition_kwargs(out, cond)), 1, 1)
    except (ValueError, TypeError, ConfigError) as e:
        raise ConfigError(f"{path}: {e}") from None
    return out


def condition_kwargs(domain: Mapping[str, Mapping[str, Any]], condition: str) -> dict[str, Any]:
    """Env kwargs of a named condition of a domain spec."""
    if condition == "nominal":
        return {}
    if condition == "perturbed":
        return dict(domain["perturbations"])
    if condition == "perturbed_dr":
        return {**domain["perturbations"], **domain["randomisation"]}
    if condition == "strong":
        return {**domain["strong_perturbations"], **domain["randomisation"]}
    if condition == "rough":
        return dict(domain["rough"])
    raise ConfigError(f"condition {condition!r} is unknown; allowed: {', '.join(CONDITIONS)}")


# -- training configs ---------------------------------------------------------------------------------


@dataclass
class TrainConfig:
    """A parsed training config (see the module docstring)."""

    algo: str = "ppo"
    n_envs: int = 32
    n_timesteps: int = 1_000_000
    policy: str = "MlpPolicy"
    normalize: dict[str, Any] | None = None  # VecNormalize kwargs, or None for no normalisation
    policy_kwargs: dict[str, Any] = field(default_factory=dict)  # activation_fn still a name
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    env_kwargs: dict[str, Any] = field(default_factory=dict)  # condition + overrides, ready for the env
    max_episode_steps: int = MAX_EPISODE_STEPS
    checkpoint_every: int = 100_000
    num_threads: int | None = 1
    condition: str = "perturbed_dr"
    # PPO as a residual on a baseline controller ({"base": spec, "scale": s}, rhex_gym.rl.residual), or None.
    residual: dict[str, Any] | None = None
    # A mixture of conditions (condition "mixture"): their names and kwargs, env_kwargs then holding only
    # the task's own (rhex_gym.rl.mixture); None for one condition.
    mixture: list[str] | None = None
    mixture_kwargs: list[dict[str, Any]] = field(default_factory=list)
    fall_cost: float = 0.0
    source: str = ""
    raw: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "algo": self.algo,
            "n_envs": self.n_envs,
            "n_timesteps": self.n_timesteps,
            "policy": self.policy,
            "normalize": self.normalize,
            "policy_kwargs": self.policy_kwargs,
            "algo_kwargs": self.algo_kwargs,
            "env_kwargs": {k: list(v) if isinstance(v, tuple) else v for k, v in self.env_kwargs.items()},
            "max_episode_steps": self.max_episode_steps,
            "checkpoint_every": self.checkpoint_every,
            "num_threads": self.num_threads,
            "condition": self.condition,
            "residual": self.residual,
            "mixture": self.mixture,
            "fall_cost": self.fall_cost,
            "source": self.source,
        }


RESIDUAL_SCALE = 0.3  # default scale of a residual's action on its baseline's (rhex_gym.rl.residual)


def parse_residual(spec: Any) -> dict[str, Any] | None:
    """``rhex_gym.residual`` of a training config, checked: ``{"base": str, "scale": float}`` or None."""
    if spec is None:
        return None
    if not isinstance(spec, Mapping) or set(spec) - {"base", "scale"} or "base" not in spec:
        raise ConfigError(f"rhex_gym.residual = {spec!r} must be a mapping with base (e.g. control:lqr) and "
                          "optionally scale")
    scale = spec.get("scale", RESIDUAL_SCALE)
    number = not isinstance(scale, bool) and isinstance(scale, (int, float))
    if not number or not ranges.inside(scale, 0.0, 2.0, lo_open=True):
        raise ConfigError(ranges.outside("rhex_gym.residual.scale", repr(scale), 0.0, 2.0, lo_open=True))
    base = str(spec["base"])
    if not (base.startswith(("control:", "gait:")) or base == "lqr"):
        raise ConfigError(f"rhex_gym.residual.base = {base!r}; allowed: control:lqr, control:library, gait:NAME")
    return {"base": base, "scale": float(scale)}


# -- algorithm hyperparameters -----------------------------------------------------------------------
# Every other key of the env-id section is a keyword argument of SB3's PPO or SAC constructor. Each is
# checked here, by name, type and range, before anything is built (a sweep checks its points the same way),
# so that a typo or a bad value is a ConfigError naming the key rather than SB3's TypeError or assert deep
# inside training. tests/test_cli_errors.py checks the tables against SB3's constructor signatures.


def _real(lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False, hi_open: bool = False,
          none: bool = False):
    def check(where: str, v: Any) -> float | None:
        return None if v is None and none else _number(where, v, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open)

    return check


def _whole(lo: int, hi: float = math.inf):
    def check(where: str, v: Any) -> int:
        return _number(where, v, integer=True, lo=lo, hi=hi)  # type: ignore[return-value]

    check.integer = True  # type: ignore[attr-defined]  # (a sweep draws it with randint, not uniform)
    return check


def integer_hyperparameter(algo: str, key: str) -> bool:
    """Whether ``key`` is one of the algorithm's integer hyperparameters."""
    return getattr(HYPERPARAMETERS.get(algo, {}).get(key), "integer", False)


def _flag(where: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise ConfigError(f"{where} = {v!r} must be true or false")
    return v


def _auto_or(number, initial: bool = False):
    """SAC's ``ent_coef`` and ``target_entropy``: ``auto`` or a number; ``ent_coef`` also ``auto_<initial
    value>`` (learned from that value, > 0)."""

    def check(where: str, v: Any) -> float | str:
        if v == "auto":
            return v
        if initial and isinstance(v, str) and v.startswith("auto_"):
            _number(f"{where} (initial value of {v!r})", v[5:], lo=0.0, lo_open=True)
            return v
        try:
            return number(where, v)
        except ConfigError as e:
            if not isinstance(v, str):
                raise
            allowed = "auto, auto_<initial value > 0> or a number" if initial else "auto or a number"
            raise ConfigError(f"{where} = {v!r}; allowed: {allowed}") from e

    return check


def _train_freq(where: str, v: Any) -> int | tuple[int, str]:
    """SAC's ``train_freq``: an int (steps) or ``[n, step|episode]``."""
    if isinstance(v, list):
        if len(v) != 2 or v[1] not in ("step", "episode"):
            raise ConfigError(f"{where} = {v!r} must be an integer or [n, step|episode]")
        return (_number(f"{where}[0]", v[0], integer=True, lo=1), v[1])  # type: ignore[return-value]
    return _number(where, v, integer=True, lo=1)  # type: ignore[return-value]


def _replay_buffer_kwargs(where: str, v: Any) -> dict[str, Any] | None:
    if v is None:
        return None
    if not isinstance(v, Mapping) or any(k != "handle_timeout_termination" for k in v):
        raise ConfigError(f"{where} = {v!r}: only {{handle_timeout_termination: true|false}} (SB3 sets the rest)")
    return {k: _flag(f"{where}.{k}", x) for k, x in v.items()}


_COMMON_HYPERPARAMETERS = {
    "learning_rate": _real(0.0, lo_open=True),
    "gamma": _real(0.0, 1.0),
    "batch_size": _whole(1),
    "use_sde": _flag,
    "sde_sample_freq": _whole(-1),
    "stats_window_size": _whole(1),
}
HYPERPARAMETERS: dict[str, dict[str, Any]] = {
    "ppo": {
        **_COMMON_HYPERPARAMETERS,
        "n_steps": _whole(1),
        "n_epochs": _whole(1),
        "gae_lambda": _real(0.0, 1.0),
        "clip_range": _real(0.0, lo_open=True),
        "clip_range_vf": _real(0.0, lo_open=True, none=True),
        "normalize_advantage": _flag,
        "ent_coef": _real(),
        "vf_coef": _real(0.0),
        "max_grad_norm": _real(0.0, lo_open=True),
        "target_kl": _real(0.0, lo_open=True, none=True),
    },
    "sac": {
        **_COMMON_HYPERPARAMETERS,
        "buffer_size": _whole(1),
        "learning_starts": _whole(0),
        "tau": _real(0.0, 1.0),
        "train_freq": _train_freq,
        "gradient_steps": _whole(-1),
        "replay_buffer_kwargs": _replay_buffer_kwargs,
        "optimize_memory_usage": _flag,
        "n_steps": _whole(1),
        "ent_coef": _auto_or(_real(0.0), initial=True),
        "target_update_interval": _whole(1),
        "target_entropy": _auto_or(_real()),
        "use_sde_at_warmup": _flag,
    },
}
# SB3 constructor arguments a config does not set: the trainer sets them (or the keys of ZOO_KEYS), or they
# take Python objects (classes, noise processes) that a YAML file cannot hold.
NOT_HYPERPARAMETERS = ("policy", "env", "seed", "device", "verbose", "tensorboard_log", "policy_kwargs",
                       "_init_setup_model", "rollout_buffer_class", "rollout_buffer_kwargs", "replay_buffer_class",
                       "action_noise")


def _net_arch(heads: tuple[str, str]):
    """``net_arch``: hidden layer widths (a list; [] for none), or a mapping of the two heads' lists."""

    def layers(where: str, v: Any) -> list[int]:
        if not isinstance(v, list):
            raise ConfigError(f"{where} = {v!r} must be a list of layer widths (e.g. [64, 64])")
        return [_number(f"{where}[{i}]", n, integer=True, lo=1) for i, n in enumerate(v)]  # type: ignore[misc]

    def check(where: str, v: Any) -> list[int] | dict[str, list[int]]:
        if isinstance(v, Mapping):
            bad = [k for k in v if k not in heads]
            if bad:
                raise ConfigError(f"{where}: unknown keys {bad}; allowed: {', '.join(heads)}")
            return {k: layers(f"{where}.{k}", x) for k, x in v.items()}
        return layers(where, v)

    return check


def _betas(where: str, v: Any) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2:
        raise ConfigError(f"{where} = {v!r} must be [beta1, beta2]")
    return tuple(_number(f"{where}[{i}]", b, lo=0.0, hi=1.0, hi_open=True) for i, b in enumerate(v))  # type: ignore[return-value]


def _mapping_of(checks: Mapping[str, Any], note: str = ""):
    def check(where: str, v: Any) -> dict[str, Any]:
        if not isinstance(v, Mapping):
            raise ConfigError(f"{where} = {v!r} must be a mapping")
        bad = [k for k in v if k not in checks]
        if bad:
            raise ConfigError(f"{where}: unknown keys {bad}; allowed: {', '.join(checks)}{note}")
        return {k: checks[k](f"{where}.{k}", x) for k, x in v.items()}

    return check


def _activation(where: str, v: Any) -> str:
    if v not in ACTIVATIONS:
        raise ConfigError(f"{where} = {v!r}; allowed: {', '.join(ACTIVATIONS)}")
    return v


# Adam's keyword arguments (SB3's default optimiser) in policy_kwargs.optimizer_kwargs.
_ADAM = {"betas": _betas, "eps": _real(0.0, lo_open=True), "weight_decay": _real(0.0), "amsgrad": _flag}
_COMMON_POLICY_KWARGS = {"activation_fn": _activation, "log_std_init": _real(), "use_expln": _flag,
                         "share_features_extractor": _flag, "normalize_images": _flag,
                         "optimizer_kwargs": _mapping_of(_ADAM, " (Adam's)")}
# policy_kwargs of each algorithm's MlpPolicy (SB3's ActorCriticPolicy, SACPolicy), checked as the
# hyperparameters are; the policy's other arguments are the algorithm's (spaces, schedule, use_sde) or
# Python classes (features extractor, optimiser).
POLICY_KWARGS: dict[str, dict[str, Any]] = {
    "ppo": {**_COMMON_POLICY_KWARGS, "net_arch": _net_arch(("pi", "vf")), "ortho_init": _flag, "full_std": _flag,
            "squash_output": _flag},
    "sac": {**_COMMON_POLICY_KWARGS, "net_arch": _net_arch(("pi", "qf")), "clip_mean": _real(0.0, lo_open=True),
            "n_critics": _whole(1)},
}
NOT_POLICY_KWARGS = ("observation_space", "action_space", "lr_schedule", "use_sde", "features_extractor_class",
                     "features_extractor_kwargs", "optimizer_class")


# VecNormalize's keyword arguments (``normalize: {...}``), checked as the algorithm's are.
VECNORMALIZE_CHECKS = {"norm_obs": _flag, "norm_reward": _flag, "clip_obs": _real(0.0, lo_open=True),
                       "clip_reward": _real(0.0, lo_open=True), "gamma": _real(0.0, 1.0),
                       "epsilon": _real(0.0, lo_open=True)}


def parse_hyperparameters(algo: str, given: Mapping[str, Any], n_envs: int, where: str = ENV_ID) -> dict[str, Any]:
    """The algorithm's keyword arguments of a config's env-id section (its keys outside ZOO_KEYS), each
    checked by name, type and range; errors name the key, the value and what is allowed."""
    table = HYPERPARAMETERS[algo]
    out: dict[str, Any] = {}
    for k, v in given.items():
        if k in NOT_HYPERPARAMETERS:
            raise ConfigError(f"{where}.{k}: not a hyperparameter a config sets (rhex-gym train sets it, or it "
                              "takes a Python object)")
        if k not in table:
            raise ConfigError(f"{where}: unknown hyperparameter {k!r} for {algo}; allowed: "
                              f"{', '.join(sorted(table))} (and {', '.join(ZOO_KEYS)})")
        out[k] = table[k](f"{where}.{k}", v)
    # What SB3 asserts on construction, checked here so that it is an error naming the keys.
    if algo == "ppo" and out.get("normalize_advantage", True):
        if out.get("batch_size", 64) < 2:
            raise ConfigError(ranges.outside(f"{where}.batch_size", str(out["batch_size"]), 2, math.inf)
                              + " (advantage normalisation needs 2 samples; normalize_advantage: false allows 1)")
        if out.get("n_steps", 2048) * n_envs < 2:
            raise ConfigError(f"{where}.n_steps = {out['n_steps']} with n_envs = {n_envs}: n_steps * n_envs must be "
                              ">= 2 (advantage normalisation needs 2 samples)")
    if algo == "sac":
        tf = out.get("train_freq")
        if isinstance(tf, tuple) and tf[1] == "episode" and n_envs != 1:
            raise ConfigError(f"{where}.train_freq = {list(tf)} counts episodes, which needs n_envs = 1 (not {n_envs})")
        handle = (out.get("replay_buffer_kwargs") or {}).get("handle_timeout_termination", True)
        if out.get("optimize_memory_usage") and handle:
            raise ConfigError(f"{where}.optimize_memory_usage = true needs "
                              "replay_buffer_kwargs: {handle_timeout_termination: false} (SB3's replay buffer)")
    return out


def parse_train_config(data: Mapping[str, Any], env_id: str = ENV_ID, base_dir: pathlib.Path | None = None,
                       source: str = "") -> TrainConfig:
    """Parses the mapping of a training config file (already loaded); errors name the key."""
    if env_id not in data:
        raise ConfigError(f"{source or 'config'}: no section {env_id!r} (hyperparameters are keyed by env id)")
    zoo = data[env_id]
    if not isinstance(zoo, Mapping):
        raise ConfigError(f"{env_id} must be a mapping")
    rx = data.get("rhex_gym") or {}
    if not isinstance(rx, Mapping):
        raise ConfigError("rhex_gym must be a mapping")
    bad = [k for k in rx if k not in RHEX_KEYS]
    if bad:
        raise ConfigError(f"rhex_gym: unknown keys {bad}; allowed: {', '.join(RHEX_KEYS)}")
    bad = [k for k in zoo if k in UNSUPPORTED_ZOO_KEYS]
    if bad:
        raise ConfigError(f"{env_id}: keys {bad} are not supported by rhex-gym train")
    _no_code(env_id, dict(zoo))
    cfg = TrainConfig(source=source, raw=copy.deepcopy(dict(data)))
    cfg.algo = str(rx.get("algo", "ppo")).lower()
    cfg.residual = parse_residual(rx.get("residual"))
    if cfg.algo not in ALGOS:
        raise ConfigError(f"rhex_gym.algo = {cfg.algo!r}; allowed: {', '.join(ALGOS)}")
    cfg.n_envs = _number(f"{env_id}.n_envs", zoo.get("n_envs", 1), integer=True, lo=1)  # type: ignore[assignment]
    cfg.n_timesteps = _number(f"{env_id}.n_timesteps", zoo.get("n_timesteps", 1_000_000), integer=True, lo=1)  # type: ignore[assignment]
    cfg.policy = str(zoo.get("policy", "MlpPolicy"))
    if cfg.policy != "MlpPolicy":
        raise ConfigError(f"{env_id}.policy = {cfg.policy!r}: only MlpPolicy (the observation is a vector)")
    norm = zoo.get("normalize", False)
    if isinstance(norm, bool):
        cfg.normalize = {} if norm else None
    elif isinstance(norm, Mapping):
        bad = [k for k in norm if k not in VECNORMALIZE_KEYS]
        if bad:
            raise ConfigError(f"{env_id}.normalize: unknown keys {bad}; allowed: {', '.join(VECNORMALIZE_KEYS)}")
        cfg.normalize = {k: VECNORMALIZE_CHECKS[k](f"{env_id}.normalize.{k}", v) for k, v in norm.items()}
    else:
        raise ConfigError(f"{env_id}.normalize = {norm!r} must be true/false or a mapping of VecNormalize kwargs")
    pk = zoo.get("policy_kwargs") or {}
    if not isinstance(pk, Mapping):
        raise ConfigError(f"{env_id}.policy_kwargs = {pk!r} must be a mapping")
    bad = [k for k in pk if k in NOT_POLICY_KWARGS]
    if bad:
        raise ConfigError(f"{env_id}.policy_kwargs: {bad} are not set by a config (the algorithm sets them, or "
                          "they take Python classes)")
    cfg.policy_kwargs = _mapping_of(POLICY_KWARGS[cfg.algo], f" for {cfg.algo}'s MlpPolicy")(
        f"{env_id}.policy_kwargs", pk)
    cfg.algo_kwargs = parse_hyperparameters(cfg.algo, {k: v for k, v in zoo.items() if k not in ZOO_KEYS},
                                            cfg.n_envs, env_id)
    steps = rx.get("max_episode_steps", MAX_EPISODE_STEPS)
    cfg.max_episode_steps = _number("rhex_gym.max_episode_steps", steps, True, 1)  # type: ignore[assignment]
    cfg.checkpoint_every = _number("rhex_gym.checkpoint_every", rx.get("checkpoint_every", 100_000), True, 1)  # type: ignore[assignment]
    nt = rx.get("num_threads", 1)
    cfg.num_threads = None if nt is None else _number("rhex_gym.num_threads", nt, True, 1)  # type: ignore[assignment]
    cond = rx.get("condition", "perturbed_dr")
    if isinstance(cond, list):
        bad = [c for c in cond if c not in CONDITIONS]
        if not cond or bad or len(set(cond)) != len(cond):
            raise ConfigError(f"rhex_gym.condition = {cond!r}: a mixture is a list of distinct conditions, each one "
                              f"of {', '.join(CONDITIONS)}")
        cfg.condition, cfg.mixture = MIXTURE, [str(c) for c in cond]
    else:
        cfg.condition = str(cond)
    cfg.fall_cost = _number("rhex_gym.fall_cost", rx.get("fall_cost", 0.0), lo=0.0)  # type: ignore[assignment]
    dom_path = rx.get("domain")
    if dom_path is not None:
        p = pathlib.Path(dom_path)
        if not p.is_absolute() and base_dir is not None:
            p = base_dir / p
        domain = load_domain(p)
    else:
        domain = load_domain(None)
    env_kwargs = {} if cfg.mixture else condition_kwargs(domain, cfg.condition)
    cfg.mixture_kwargs = [condition_kwargs(domain, c) for c in cfg.mixture or ()]
    extra = rx.get("env_kwargs") or {}
    if not isinstance(extra, Mapping):
        raise ConfigError("rhex_gym.env_kwargs must be a mapping")
    bad = [k for k in extra if k not in TASK_KWARGS and k not in ("config", "action_bounds")]
    if bad:
        raise ConfigError(f"rhex_gym.env_kwargs: unknown keys {bad}")
    env_kwargs.update({k: (tuple(v) if isinstance(v, list) else v) for k, v in extra.items()})
    zoo_env = zoo.get("env_kwargs") or {}  # rl-zoo3 also reads env_kwargs here; it wins
    if not isinstance(zoo_env, Mapping):
        raise ConfigError(f"{env_id}.env_kwargs must be a mapping")
    bad = [k for k in zoo_env if k not in TASK_KWARGS and k not in ("config", "action_bounds")]
    if bad:
        raise ConfigError(f"{env_id}.env_kwargs: unknown keys {bad}")
    env_kwargs.update({k: (tuple(v) if isinstance(v, list) else v) for k, v in zoo_env.items()})
    try:
        from rhex_gym.envs.rhex_slip import build_sim

        for kw in cfg.mixture_kwargs or [{}]:
            build_sim(env_settings(**{**kw, **env_kwargs}), 1, 1)
    except (ValueError, TypeError, ConfigError) as e:
        raise ConfigError(f"rhex_gym.env_kwargs: {e}") from None
    cfg.env_kwargs = env_kwargs
    return cfg


def load_train_config(path: str | pathlib.Path, env_id: str = ENV_ID) -> TrainConfig:
    """The training config in a YAML file; an error names the file and the key."""
    p = pathlib.Path(path)
    return parse_train_config_of(p, load_yaml(p), env_id, base_dir=p.parent)


def parse_train_config_of(path: pathlib.Path, data: Mapping[str, Any], env_id: str = ENV_ID,
                          base_dir: pathlib.Path | None = None) -> TrainConfig:
    """:func:`parse_train_config` of the contents of file ``path``, its errors prefixed with the file."""
    try:
        return parse_train_config(data, env_id, base_dir=base_dir, source=str(path))
    except ConfigError as e:
        raise (e if str(e).startswith(f"{path}:") else ConfigError(f"{path}: {e}")) from None


def zoo_config(cfg: TrainConfig, env_id: str = ENV_ID) -> dict[str, Any]:
    """The config as an rl-zoo3 hyperparameter file: the env-id section with every env kwarg expanded
    (condition, domain randomisation, task), for ``python -m rl_zoo3.train --conf-file``. rl-zoo3 evaluates
    a string ``policy_kwargs``; an ``activation_fn`` name is written in its form (``nn.Tanh``), which only
    rl-zoo3 evaluates."""
    if cfg.mixture or cfg.fall_cost:
        raise ConfigError(f"{cfg.source or 'config'}: a mixture of conditions and fall_cost are rhex-gym train's "
                          "(rhex_gym/rl/mixture.py); rl-zoo3's single env kwargs cannot hold them")
    zoo = {k: v for k, v in cfg.raw[env_id].items() if k != "env_kwargs"}
    zoo["n_timesteps"] = cfg.n_timesteps
    pk = dict(cfg.policy_kwargs)
    if "activation_fn" in pk:
        names = {"tanh": "nn.Tanh", "relu": "nn.ReLU", "elu": "nn.ELU", "leaky_relu": "nn.LeakyReLU"}
        items = [f"{k}={names[v] if k == 'activation_fn' else repr(v)}" for k, v in pk.items()]
        zoo["policy_kwargs"] = "dict(" + ", ".join(items) + ")"
    zoo["env_kwargs"] = {k: list(v) if isinstance(v, tuple) else v for k, v in cfg.env_kwargs.items()}
    return {env_id: zoo}


def activation(name: str):
    import torch.nn as nn

    return {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}[name]


def sb3_policy_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    pk = dict(cfg.policy_kwargs)
    if "activation_fn" in pk:
        pk["activation_fn"] = activation(pk["activation_fn"])
    return pk
