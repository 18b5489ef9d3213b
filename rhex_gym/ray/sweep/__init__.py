"""Ray Tune sweeps over ``rhex-gym train``: a search space over a training config's hyperparameters and
seeds, one Tune trial per point, each trial a ``rhex-gym train`` process with its own atomic checkpoints.

Why a trial is a process: ``train`` installs signal handlers (main thread only) and owns the global RNGs;
a process per attempt keeps trials apart, and a process that dies is what ``FailureConfig`` retries.

Checkpoints: the trial reports each checkpoint ``train`` writes (model, optimiser, VecNormalize statistics,
env and RNG state, checksummed) to Tune as a Tune checkpoint. A retried trial, or one continued by
``--resume`` after the driver stopped, restores the last reported one and runs ``train --resume`` from it;
since ``train --resume`` continues bit-identically, such a trial ends bit-identical to an uninterrupted one
(``policy_sha256`` in the results fingerprints the final policy and normalisation statistics).

The sweep config (``configs/sweep_ppo.yaml``) is YAML::

    train: ppo.yaml          # base training config (relative to the sweep file)
    out: runs/sweep_ppo      # Tune experiment folder
    timesteps: 4096          # per trial
    checkpoint_every: 1024   # checkpoint and report interval
    seeds: [0, 1]
    search: {learning_rate: {grid: [1e-4, 3e-4]}, gamma: {uniform: [0.95, 0.99]}}
    num_samples: 1           # draws of the distributions
    search_seed: 0
    overrides: {RHexSLIP-v0: {n_envs: 8}, rhex_gym: {max_episode_steps: 50}}
    resources: {cpu: 1}
    max_failures: 2
    metric: mean_episode_return
    mode: max

The modules, one concern each: ``config`` (parsing and checking the sweep config), ``runner`` (the driver:
Tune's search space, ``run_sweep``), ``trial`` (one trial in a Ray worker), ``records`` (the attempt log and
Tune's result lines in a trial folder), ``faults`` (fault injection for the recovery tests), ``results``
(the results table, JSON and CSV), ``plots`` (the learning curves). This package re-exports their names.

Needs the ``ray`` extra (``pip install 'rhex-gym[ray]'``)."""

from rhex_gym.ray.sweep.config import (
    DISTRIBUTIONS,
    METRICS,
    SWEEP_KEYS,
    SweepConfig,
    load_sweep_config,
    trial_config,
    trial_config_from_spec,
)
from rhex_gym.ray.sweep.faults import HOLD_AFTER_ENV, KILL_AFTER_ENV, fault_spec, inject_fault
from rhex_gym.ray.sweep.plots import plot_curves
from rhex_gym.ray.sweep.records import ATTEMPTS, attempt_log, record_attempt, reported_timesteps
from rhex_gym.ray.sweep.results import (
    NOT_STARTED,
    RESULTS,
    format_table,
    interrupted,
    summarise,
    trial_row,
)
from rhex_gym.ray.sweep.results import _attempts_from_history as _attempts_from_history
from rhex_gym.ray.sweep.results import _row_order as _row_order
from rhex_gym.ray.sweep.runner import param_space, run_sweep
from rhex_gym.ray.sweep.trial import fingerprint, run_trial

# The names these had when the sweep was one module (the tests use them).
_record_attempt = record_attempt
_reported_timesteps = reported_timesteps

__all__ = [
    "ATTEMPTS",
    "DISTRIBUTIONS",
    "HOLD_AFTER_ENV",
    "KILL_AFTER_ENV",
    "METRICS",
    "NOT_STARTED",
    "RESULTS",
    "SWEEP_KEYS",
    "SweepConfig",
    "attempt_log",
    "fault_spec",
    "fingerprint",
    "format_table",
    "inject_fault",
    "interrupted",
    "load_sweep_config",
    "param_space",
    "plot_curves",
    "record_attempt",
    "reported_timesteps",
    "run_sweep",
    "run_trial",
    "summarise",
    "trial_config",
    "trial_config_from_spec",
    "trial_row",
]
