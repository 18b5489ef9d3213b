"""The sweep config: parsing and checking it (every point's training config is checked up front, naming the
key), and the training config of one point of the search space. The format is in :mod:`rhex_gym.ray.sweep`."""

from __future__ import annotations

import copy
import math
import pathlib
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from rhex_gym import ConfigError, ranges
from rhex_gym.io import read_text
from rhex_gym.rl.config import ENV_ID, integer_hyperparameter, load_yaml, parse_train_config

SWEEP_KEYS = ("train", "out", "timesteps", "checkpoint_every", "seeds", "search", "num_samples", "search_seed",
              "overrides", "resources", "max_failures", "metric", "mode")

DISTRIBUTIONS = ("grid", "choice", "uniform", "loguniform", "randint")

METRICS = ("mean_episode_return", "mean_episode_length", "episodes")


@dataclass
class SweepConfig:
    """A parsed sweep config (see the module docstring)."""

    base: dict[str, Any]  # the training config with overrides, timesteps and checkpoint_every applied
    domain: tuple[str, str] | None  # (file name, text) of the base config's domain spec, shipped to trials
    out: str = "runs/sweep"
    timesteps: int = 4096
    checkpoint_every: int = 1024
    seeds: list[int] = field(default_factory=lambda: [0])
    search: dict[str, dict[str, Any]] = field(default_factory=dict)
    num_samples: int = 1
    search_seed: int = 0
    cpus: float = 1.0
    max_failures: int = 2
    metric: str = "mean_episode_return"
    mode: str = "max"
    source: str = ""


def _int(where: str, v: Any, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or float(v) != int(v):
        raise ConfigError(f"{where} = {v!r} must be an integer")
    return ranges.check(where, int(v), lo, shown=repr(v))


def _set_path(cfg: dict[str, Any], key: str, value: Any) -> None:
    """Sets a search key in a training config: a plain name is a key of the env-id section, a dotted
    path starts at the top (``rhex_gym.env_kwargs.speed_weight``)."""
    parts = key.split(".") if "." in key else [ENV_ID, key]
    node = cfg
    for p in parts[:-1]:
        nxt = node.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise ConfigError(f"search.{key}: {p} is not a mapping in the training config")
        node = nxt
    node[parts[-1]] = value


def _merge(dst: dict[str, Any], src: Mapping[str, Any]) -> None:
    for k, v in src.items():
        if isinstance(v, Mapping) and isinstance(dst.get(k), dict):
            _merge(dst[k], v)
        else:
            dst[k] = copy.deepcopy(v)


def _check_search(search: Any) -> dict[str, dict[str, Any]]:
    if not isinstance(search, Mapping):
        raise ConfigError("search must be a mapping of key: {grid|choice|uniform|loguniform|randint: ...}")
    out = {}
    for key, spec in search.items():
        if not isinstance(spec, Mapping) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
            raise ConfigError(f"search.{key} = {spec!r} must be one of {{{' | '.join(DISTRIBUTIONS)}: ...}}")
        kind, arg = next(iter(spec.items()))
        if not isinstance(arg, list) or not arg:
            raise ConfigError(f"search.{key}.{kind} = {arg!r} must be a non-empty list")
        if kind in ("uniform", "loguniform", "randint"):
            if len(arg) != 2 or not all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in arg) \
                    or not arg[0] < arg[1] or (kind == "loguniform" and arg[0] <= 0):
                raise ConfigError(f"search.{key}.{kind} = {arg!r} must be [lo, hi] with lo < hi"
                                  + (" and lo > 0" if kind == "loguniform" else ""))
        out[str(key)] = {kind: list(arg)}
    return out


def load_sweep_config(path: str | pathlib.Path) -> SweepConfig:
    """Parses and checks a sweep config, including every point's training config (a bad value is an
    error here, before any trial starts, naming the key)."""
    p = pathlib.Path(path)
    data = load_yaml(p)
    bad = [k for k in data if k not in SWEEP_KEYS]
    if bad:
        raise ConfigError(f"{p}: unknown keys {bad}; allowed: {', '.join(SWEEP_KEYS)}")
    if "train" not in data:
        raise ConfigError(f"{p}: train (the base training config) is missing")
    train_path = pathlib.Path(data["train"])
    if not train_path.is_absolute():
        train_path = p.parent / train_path
    base = load_yaml(train_path)
    overrides = data.get("overrides") or {}
    if not isinstance(overrides, Mapping):
        raise ConfigError(f"{p}: overrides must be a mapping of training-config sections")
    _merge(base, overrides)
    cfg = SweepConfig(base=base, domain=None, source=str(p))
    _read_fields(cfg, data, p)
    base.setdefault(ENV_ID, {})["n_timesteps"] = cfg.timesteps
    base.setdefault("rhex_gym", {})["checkpoint_every"] = cfg.checkpoint_every
    _ship_domain(cfg, train_path)
    _check_integer_draws(cfg)
    for point in _corners(cfg):
        _check_point(cfg, point, train_path)
    return cfg


def _read_fields(cfg: SweepConfig, data: Mapping[str, Any], p: pathlib.Path) -> None:
    """The sweep's own keys (all but train and overrides), checked, into ``cfg``."""
    cfg.out = str(data.get("out", f"runs/{p.stem}"))
    cfg.timesteps = _int("timesteps", data.get("timesteps", cfg.timesteps), 1)
    cfg.checkpoint_every = _int("checkpoint_every", data.get("checkpoint_every", cfg.checkpoint_every), 1)
    seeds = data.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds:
        raise ConfigError(f"seeds = {seeds!r} must be a non-empty list of integers")
    cfg.seeds = [_int(f"seeds[{i}]", s, 0) for i, s in enumerate(seeds)]
    if len(set(cfg.seeds)) != len(cfg.seeds):
        raise ConfigError(f"seeds = {cfg.seeds} has duplicates")
    cfg.search = _check_search(data.get("search") or {})
    cfg.num_samples = _int("num_samples", data.get("num_samples", 1), 1)
    cfg.search_seed = _int("search_seed", data.get("search_seed", 0), 0)
    res = data.get("resources") or {}
    if not isinstance(res, Mapping) or any(k != "cpu" for k in res):
        raise ConfigError(f"resources = {res!r}: only {{cpu: N}} (CPUs per trial)")
    cpus = res.get("cpu", 1)
    if isinstance(cpus, bool) or not isinstance(cpus, (int, float)):
        raise ConfigError(f"resources.cpu = {cpus!r} must be a number")
    cfg.cpus = float(ranges.check("resources.cpu", cpus, 0, 1024, lo_open=True, shown=repr(cpus)))
    cfg.max_failures = _int("max_failures", data.get("max_failures", 2), 0)
    cfg.metric = str(data.get("metric", cfg.metric))
    if cfg.metric not in METRICS:
        raise ConfigError(f"metric = {cfg.metric!r}; allowed: {', '.join(METRICS)}")
    cfg.mode = str(data.get("mode", "max"))
    if cfg.mode not in ("max", "min"):
        raise ConfigError(f"mode = {cfg.mode!r}; allowed: max, min")


def _ship_domain(cfg: SweepConfig, train_path: pathlib.Path) -> None:
    """The domain spec travels as text (a cluster node has no copy of the repository's configs/): read into
    ``cfg.domain``, and the base config names it by its file name, which each trial writes beside it."""
    base = cfg.base
    dom = (base.get("rhex_gym") or {}).get("domain")
    if dom:
        dp = pathlib.Path(dom)
        if not dp.is_absolute():
            dp = train_path.parent / dp
        try:
            cfg.domain = (dp.name, read_text(dp))
        except ConfigError as e:
            raise ConfigError(f"{train_path}: rhex_gym.domain = {dom!r}: {e}") from None
        base["rhex_gym"]["domain"] = dp.name


def _check_integer_draws(cfg: SweepConfig) -> None:
    """A continuous draw (uniform, loguniform) of an integer hyperparameter would fail in its trial, not at
    the corners checked up front: refused here (randint, grid or choice draw integers)."""
    algo = str((cfg.base.get("rhex_gym") or {}).get("algo", "ppo")).lower()
    for key, spec in cfg.search.items():
        kind = next(iter(spec))
        if kind in ("uniform", "loguniform") and integer_hyperparameter(algo, key):
            raise ConfigError(f"{cfg.source}: search.{key}.{kind}: {key} is an integer; draw it with randint "
                              "(or grid, choice)")


def _corners(cfg: SweepConfig) -> list[dict[str, Any]]:
    """Points covering every grid/choice value and both ends of every range (for checking up front)."""
    points: list[dict[str, Any]] = [{}]
    for key, spec in cfg.search.items():
        kind, arg = next(iter(spec.items()))
        values = arg if kind in ("grid", "choice") else [arg[0], arg[1] - 1 if kind == "randint" else arg[1]]
        points = [{**p, key: v} for p in points for v in values]
    return points


def trial_config(cfg: SweepConfig, params: Mapping[str, Any]) -> dict[str, Any]:
    """The training config of one point of the search space."""
    return trial_config_from_spec({"base": cfg.base}, {k: v for k, v in params.items() if k != "seed"})


def trial_config_from_spec(spec: dict[str, Any], params: Mapping[str, Any]) -> dict[str, Any]:
    """The base training config of ``spec`` with the search keys ``params`` set (``_set_path``)."""
    out = copy.deepcopy(spec["base"])
    for key, value in params.items():
        _set_path(out, key, value)
    return out


def _check_point(cfg: SweepConfig, params: Mapping[str, Any], train_path: pathlib.Path) -> None:
    with tempfile.TemporaryDirectory() as d:
        if cfg.domain is not None:
            (pathlib.Path(d) / cfg.domain[0]).write_text(cfg.domain[1])
        try:
            parse_train_config(trial_config(cfg, params), base_dir=pathlib.Path(d), source=str(train_path))
        except ConfigError as e:
            raise ConfigError(f"{cfg.source}: search point {dict(params)}: {e}") from None
