"""The sweep driver: Tune's search space, and running (or continuing) a sweep on a Ray cluster."""

from __future__ import annotations

import os
import pathlib
from typing import Any

from rhex_gym import ConfigError
from rhex_gym.ray.sweep.config import SweepConfig
from rhex_gym.ray.sweep.faults import fault_spec
from rhex_gym.ray.sweep.results import summarise
from rhex_gym.ray.sweep.trial import run_trial


def param_space(cfg: SweepConfig) -> dict[str, Any]:
    """Tune's search space: the search keys and the seed (a grid)."""
    from ray import tune

    space: dict[str, Any] = {}
    for key, spec in cfg.search.items():
        kind, arg = next(iter(spec.items()))
        space[key] = {"grid": tune.grid_search, "choice": tune.choice}[kind](arg) if kind in ("grid", "choice") \
            else {"uniform": tune.uniform, "loguniform": tune.loguniform, "randint": tune.randint}[kind](*arg)
    space["seed"] = tune.grid_search(cfg.seeds)
    return space


def run_sweep(cfg: SweepConfig, out: str | pathlib.Path | None = None, address: str | None = None,
              resume: bool = False, verbose: int = 1) -> dict[str, Any]:
    """Runs (or with ``resume`` continues) the sweep; writes ``sweep_results.json``, ``sweep_results.csv``
    and ``curves.png`` into the experiment folder and returns the results."""
    from ray import tune

    exp = pathlib.Path(out or cfg.out).resolve()
    # Each reported checkpoint forces an experiment snapshot (what makes --resume exact); Tune warns about
    # their rate, which for these small files is no bottleneck.
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    from rhex_gym.ray.cluster import connect

    connect(address)
    trainable = tune.with_resources(
        tune.with_parameters(run_trial, spec={"base": cfg.base, "domain": cfg.domain, "cpus": cfg.cpus,
                                              "timesteps": cfg.timesteps, **fault_spec()}),
        {"cpu": cfg.cpus},
    )
    if resume:
        if not tune.Tuner.can_restore(str(exp)):
            raise ConfigError(f"--resume: {exp} holds no Tune experiment to continue")
        tuner = tune.Tuner.restore(str(exp), trainable, resume_unfinished=True, resume_errored=True)
    else:
        if exp.exists() and tune.Tuner.can_restore(str(exp)):
            raise ConfigError(f"{exp} already holds a sweep: use --resume, or another out")
        from ray.tune.search import BasicVariantGenerator

        tuner = tune.Tuner(
            trainable,
            param_space=param_space(cfg),
            tune_config=tune.TuneConfig(num_samples=cfg.num_samples,
                                        search_alg=BasicVariantGenerator(random_state=cfg.search_seed)),
            run_config=tune.RunConfig(
                name=exp.name, storage_path=str(exp.parent), verbose=verbose,
                failure_config=tune.FailureConfig(max_failures=cfg.max_failures),
                checkpoint_config=tune.CheckpointConfig(num_to_keep=2),
            ),
        )
    grid = tuner.fit()
    return summarise(grid, cfg, exp)
