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

Needs the ``ray`` extra (``pip install 'rhex-gym[ray]'``)."""

from __future__ import annotations

import copy
import csv
import hashlib
import io
import json
import math
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import yaml

from rhex_gym import ConfigError
from rhex_gym.io import read_text, write_atomic, write_json
from rhex_gym.rl.config import ENV_ID, integer_hyperparameter, load_yaml, parse_train_config

SWEEP_KEYS = ("train", "out", "timesteps", "checkpoint_every", "seeds", "search", "num_samples", "search_seed",
              "overrides", "resources", "max_failures", "metric", "mode")
DISTRIBUTIONS = ("grid", "choice", "uniform", "loguniform", "randint")
METRICS = ("mean_episode_return", "mean_episode_length", "episodes")
RESULTS = "sweep_results.json"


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
    if isinstance(v, bool) or not isinstance(v, (int, float)) or float(v) != int(v) or int(v) < lo:
        raise ConfigError(f"{where} = {v!r} must be an integer >= {lo}")
    return int(v)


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
    if isinstance(cpus, bool) or not isinstance(cpus, (int, float)) or not 0 < cpus <= 1024:
        raise ConfigError(f"resources.cpu = {cpus!r} must be a number in (0, 1024]")
    cfg.cpus = float(cpus)
    cfg.max_failures = _int("max_failures", data.get("max_failures", 2), 0)
    cfg.metric = str(data.get("metric", cfg.metric))
    if cfg.metric not in METRICS:
        raise ConfigError(f"metric = {cfg.metric!r}; allowed: {', '.join(METRICS)}")
    cfg.mode = str(data.get("mode", "max"))
    if cfg.mode not in ("max", "min"):
        raise ConfigError(f"mode = {cfg.mode!r}; allowed: max, min")
    base.setdefault(ENV_ID, {})["n_timesteps"] = cfg.timesteps
    base.setdefault("rhex_gym", {})["checkpoint_every"] = cfg.checkpoint_every
    # The domain spec travels as text (a cluster node has no copy of the repository's configs/).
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
    _check_integer_draws(cfg)
    for point in _corners(cfg):
        _check_point(cfg, point, train_path)
    return cfg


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


def _check_point(cfg: SweepConfig, params: Mapping[str, Any], train_path: pathlib.Path) -> None:
    with tempfile.TemporaryDirectory() as d:
        if cfg.domain is not None:
            (pathlib.Path(d) / cfg.domain[0]).write_text(cfg.domain[1])
        try:
            parse_train_config(trial_config(cfg, params), base_dir=pathlib.Path(d), source=str(train_path))
        except ConfigError as e:
            raise ConfigError(f"{cfg.source}: search point {dict(params)}: {e}") from None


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


# -- the trial (runs in a Ray worker) -----------------------------------------------------------------


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """The train process gets SIGKILL when the trial's worker dies, so no orphan keeps writing."""
    import ctypes

    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


# Fault injection for the recovery tests, set in the driver's environment to a stride count N (a multiple of the
# checkpoint interval). Every trial's first attempt trains to its checkpoint at N and stops there; once that
# checkpoint is reported (and the driver has recorded it) the trial either kills its own Ray worker (KILL_AFTER)
# or waits to be stopped (HOLD_AFTER, for a test that interrupts the driver). The failure thus lands at a known
# checkpoint whatever the machine's speed: tests that acted from outside raced the trials, which on a fast
# machine ran out before the test could act.
KILL_AFTER_ENV = "RHEX_GYM_SWEEP_KILL_AFTER"
HOLD_AFTER_ENV = "RHEX_GYM_SWEEP_HOLD_AFTER"


def _fault_spec() -> dict[str, int]:
    return {"kill_after": int(os.environ.get(KILL_AFTER_ENV) or 0),
            "hold_after": int(os.environ.get(HOLD_AFTER_ENV) or 0)}


def _inject_fault(spec: dict[str, Any], trial_dir: pathlib.Path, num_timesteps: int,
                  proc: subprocess.Popen) -> None:
    kill, hold = spec.get("kill_after", 0), spec.get("hold_after", 0)
    if not ((kill and num_timesteps >= kill) or (hold and num_timesteps >= hold)):
        return
    deadline = time.monotonic() + 60.0  # the driver records the checkpoint, so a retry has one to resume
    while time.monotonic() < deadline:
        results = trial_dir / "result.json"
        if results.exists() and num_timesteps in _reported_timesteps(results.read_text()):
            break
        time.sleep(0.1)
    if kill and num_timesteps >= kill:
        os.kill(os.getpid(), signal.SIGKILL)  # the train process follows by PDEATHSIG
    proc.send_signal(signal.SIGSTOP)
    while True:  # until the driver stops this trial
        time.sleep(1.0)


# Each attempt of a trial appends a line (pid, node, the stride it resumed from) to this file in the trial
# folder. The results count attempts and nodes from it, not from Tune's result.json: when Tune restarts a
# failed trial it copies result.json back from the storage folder, which can be older than the driver's copy
# (it syncs in the background), so the lines a killed attempt reported can be lost there.
ATTEMPTS = "attempts.jsonl"


def _record_attempt(trial_dir: pathlib.Path, info: dict[str, Any]) -> None:
    line = (json.dumps({**info, "started": time.time()}) + "\n").encode()
    fd = os.open(trial_dir / ATTEMPTS, os.O_RDWR | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        end = os.lseek(fd, 0, os.SEEK_END)
        if end and os.pread(fd, 1, end - 1) != b"\n":
            line = b"\n" + line  # after a torn last line, this one still starts on its own
        os.write(fd, line)  # one short O_APPEND write: whole, or (after a crash) a partial last line
        os.fsync(fd)
    finally:
        os.close(fd)


def _json_lines(text: str) -> list[Any]:
    """The complete lines of a JSON-lines file that a writer may still be appending to (a partly written
    last line, or a torn one after a crash, is skipped)."""
    out = []
    for line in text.splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            pass
    return out


def attempt_log(trial_dir: str | pathlib.Path) -> list[dict[str, Any]]:
    """The attempts a trial has started, oldest first."""
    p = pathlib.Path(trial_dir) / ATTEMPTS
    return _json_lines(p.read_text()) if p.exists() else []


def _reported_timesteps(text: str) -> set[int]:
    """The strides of the complete lines of a result.json that the driver may still be writing."""
    out = set()
    for rec in _json_lines(text):
        try:
            out.add(int(rec["num_timesteps"]))
        except (ValueError, KeyError, TypeError):
            pass  # a line without the metric
    return out


def _stage(run: pathlib.Path, rec: dict[str, Any], dest: pathlib.Path) -> bool:
    """Copies a complete checkpoint of ``run`` (the files ``rec`` names, verified, plus the config, the
    domain file and the log) into ``dest``; False if ``train`` replaced it meanwhile (try again)."""
    from rhex_gym.rl import checkpoint as ck

    try:
        data = ck.load_bytes(run, rec)
    except (FileNotFoundError, ConfigError):
        return False
    for key, name in rec["files"].items():
        (dest / name).write_bytes(data[key])
    for p in run.iterdir():
        if p.suffix in (".yaml", ".json") and p.name != ck.CHECKPOINT:
            shutil.copy2(p, dest / p.name)
    (dest / ck.CHECKPOINT).write_text(json.dumps(rec))
    log = json.loads((dest / "log.json").read_text()) if (dest / "log.json").exists() else []
    if not log or log[-1].get("num_timesteps") != rec["num_timesteps"]:
        return False  # the log already has a newer record, or not yet this one
    return True


def fingerprint(run: str | pathlib.Path) -> str:
    """SHA-256 of a run's final policy parameters and VecNormalize statistics (equal iff bit-identical)."""
    import numpy as np
    from stable_baselines3.common.save_util import load_from_zip_file

    from rhex_gym.rl import checkpoint as ck

    run = pathlib.Path(run)
    rec = ck.read(run)
    data = ck.load_bytes(run, rec)
    _, params, _ = load_from_zip_file(io.BytesIO(data["model"]), device="cpu")
    h = hashlib.sha256()
    for name, t in sorted(params["policy"].items()):
        h.update(name.encode())
        h.update(t.detach().cpu().numpy().tobytes())
    vn = ck.load_state(data["state"])["vecnorm"]  # plain JSON since checkpoint format 2, never a pickle
    if vn is not None:
        for arr in (vn["obs_rms"]["mean"], vn["obs_rms"]["var"], vn["ret_rms"]["mean"], vn["ret_rms"]["var"]):
            h.update(np.asarray(arr, dtype=np.float64).tobytes())
    return h.hexdigest()


def _metrics(rec: dict[str, Any], **extra: Any) -> dict[str, Any]:
    nan = float("nan")
    return {
        "num_timesteps": int(rec["num_timesteps"]),
        "mean_episode_return": nan if rec.get("mean_episode_return") is None else float(rec["mean_episode_return"]),
        "mean_episode_length": nan if rec.get("mean_episode_length") is None else float(rec["mean_episode_length"]),
        "episodes": int(rec.get("episodes") or 0),
        **extra,
    }


def run_trial(config: dict[str, Any], spec: dict[str, Any]) -> None:
    """One Tune trial: ``rhex-gym train`` for one point, restored from the trial's last Tune checkpoint."""
    import ray
    from ray import tune

    from rhex_gym.rl import checkpoint as ck

    ctx = tune.get_context()
    trial_dir = pathlib.Path(ctx.get_trial_dir())
    run = trial_dir / "run"  # this attempt's working copy; the Tune checkpoints are the durable state
    shutil.rmtree(run, ignore_errors=True)
    run.mkdir(parents=True)
    restored = tune.get_checkpoint()
    resumed_from = None
    if restored is not None:
        with restored.as_directory() as d:
            for p in pathlib.Path(d).iterdir():
                shutil.copy2(p, run / p.name)
        resumed_from = int(ck.read(run)["num_timesteps"])
    seed = int(config["seed"])
    params = {k: v for k, v in config.items() if k != "seed"}
    train_cfg = trial_dir / "train.yaml"
    write_atomic(train_cfg, yaml.safe_dump(trial_config_from_spec(spec, params), sort_keys=False))
    if spec["domain"] is not None:
        write_atomic(trial_dir / spec["domain"][0], spec["domain"][1])
    cpus = max(1, int(spec["cpus"]))
    info = {"node_id": ray.get_runtime_context().get_node_id(), "pid": os.getpid(),
            "resumed_from": -1 if resumed_from is None else resumed_from}
    _record_attempt(trial_dir, info)
    cmd = [sys.executable, "-m", "rhex_gym.cli", "train", "--out", str(run), "--no-progress", "--threads", str(cpus)]
    cmd += ["--resume"] if resumed_from is not None else ["--config", str(train_cfg), "--seed", str(seed)]
    fault_at = max(spec.get("kill_after", 0), spec.get("hold_after", 0))
    if resumed_from is None and fault_at:
        # The first attempt stops training right after its checkpoint at fault_at (train's test hook), so
        # the fault lands there before the trial can end, however fast the machine.
        cmd += ["--interrupt-at", str(fault_at + 1)]
    env = dict(os.environ, OMP_NUM_THREADS=str(cpus))  # the BatchSim's default follows it
    log_path = trial_dir / "train.log"
    last = resumed_from
    with open(log_path, "ab") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=trial_dir,
                                preexec_fn=_die_with_parent)
        try:
            while True:
                rc = proc.poll()
                if (run / ck.CHECKPOINT).exists():
                    rec = ck.read(run)
                    final = rec["num_timesteps"] >= spec["timesteps"]
                    # The final checkpoint is reported once train has exited cleanly, with its fingerprint.
                    if rec["num_timesteps"] != last and (not final or rc == 0):
                        with tempfile.TemporaryDirectory(dir=trial_dir) as stage:
                            if _stage(run, rec, pathlib.Path(stage)):
                                last = rec["num_timesteps"]
                                extra = {"policy_sha256": fingerprint(stage) if final else "", **info}
                                tune.report(_metrics(rec, **extra), checkpoint=tune.Checkpoint.from_directory(stage))
                                if resumed_from is None:
                                    _inject_fault(spec, trial_dir, last, proc)
                                continue
                if rc is not None:
                    break
                time.sleep(0.5)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    if rc != 0:
        tail = log_path.read_text(errors="replace")[-2000:]
        raise RuntimeError(f"rhex-gym train exited with {rc} (log {log_path}):\n{tail}")


def trial_config_from_spec(spec: dict[str, Any], params: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(spec["base"])
    for key, value in params.items():
        _set_path(out, key, value)
    return out


# -- the driver ---------------------------------------------------------------------------------------


def run_sweep(cfg: SweepConfig, out: str | pathlib.Path | None = None, address: str | None = None,
              resume: bool = False, verbose: int = 1) -> dict[str, Any]:
    """Runs (or with ``resume`` continues) the sweep; writes ``sweep_results.json``, ``sweep_results.csv``
    and ``curves.png`` into the experiment folder and returns the results."""
    from ray import tune

    exp = pathlib.Path(out or cfg.out).resolve()
    # Each reported checkpoint forces an experiment snapshot (what makes --resume exact); Tune warns about
    # their rate, which for these small files is no bottleneck.
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    from rhex_gym.cluster import connect

    connect(address)
    trainable = tune.with_resources(
        tune.with_parameters(run_trial, spec={"base": cfg.base, "domain": cfg.domain, "cpus": cfg.cpus,
                                              "timesteps": cfg.timesteps, **_fault_spec()}),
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


def _history(result) -> list[dict[str, Any]]:
    df = result.metrics_dataframe
    return [] if df is None else df.to_dict("records")


def _attempts_from_history(history: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Attempts as the distinct pids of the reported results: the fallback where there is no attempt log (a
    trial folder on remote storage). It misses attempts whose lines Tune's restore lost."""
    out: dict[int, dict[str, Any]] = {}
    for h in history:
        if h.get("pid") is not None and math.isfinite(h["pid"]) and int(h["pid"]) not in out:
            rf = h.get("resumed_from")
            node = h.get("node_id")
            out[int(h["pid"])] = {"pid": int(h["pid"]), "node_id": node if isinstance(node, str) else None,
                                  "resumed_from": int(rf) if rf is not None and math.isfinite(rf) else None}
    return list(out.values())


def summarise(grid, cfg: SweepConfig, exp: pathlib.Path) -> dict[str, Any]:
    """The results table (one row per trial), the best config and the learning curves."""
    rows, curves = [], {}
    for result in grid:
        m = result.metrics or {}
        conf = dict(result.config or {})
        history = _history(result)
        attempts = attempt_log(result.path) or _attempts_from_history(history)
        row = {
            "trial": pathlib.Path(result.path).name,
            "params": {k: v for k, v in conf.items() if k != "seed"},
            "seed": conf.get("seed"),
            "status": "error" if result.error else ("done" if m.get("num_timesteps", 0) >= cfg.timesteps
                                                    else "unfinished"),
            "num_timesteps": m.get("num_timesteps"),
            "mean_episode_return": _finite(m.get("mean_episode_return")),
            "mean_episode_length": _finite(m.get("mean_episode_length")),
            "episodes": m.get("episodes"),
            "attempts": len(attempts),
            "nodes": sorted({a["node_id"] for a in attempts if a.get("node_id")}
                            | {h["node_id"] for h in history if h.get("node_id")}),
            "resumed_from": [a.get("resumed_from") for a in attempts],
            "policy_sha256": m.get("policy_sha256") or None,
            "error": str(result.error).splitlines()[0] if result.error else None,
        }
        rows.append(row)
        if result.checkpoint is not None:
            with result.checkpoint.as_directory() as d:
                log = json.loads((pathlib.Path(d) / "log.json").read_text())
            curves[row["trial"]] = {
                "label": _label(row),
                "num_timesteps": [r["num_timesteps"] for r in log],
                "mean_episode_return": [r.get("mean_episode_return") for r in log],
            }
    rows.sort(key=lambda r: (json.dumps(r["params"], sort_keys=True), r["seed"]))
    best = _best(rows, cfg)
    out = {"config": cfg.source, "metric": cfg.metric, "mode": cfg.mode, "timesteps": cfg.timesteps,
           "trials": rows, "best": best, "curves": curves}
    write_json(exp / RESULTS, out)
    _write_csv(exp / "sweep_results.csv", rows)
    if curves:
        out["plot"] = str(plot_curves(curves, exp / "curves.png"))
    return out


def _finite(v: Any) -> float | None:
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def _label(row: dict[str, Any]) -> str:
    p = ", ".join(f"{k}={_short(v)}" for k, v in sorted(row["params"].items()))
    return f"{p}{', ' if p else ''}seed={row['seed']}"


def _short(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def _best(rows: list[dict[str, Any]], cfg: SweepConfig) -> dict[str, Any] | None:
    """The best point by the metric averaged over its seeds (finished trials only)."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        if r["status"] == "done" and r.get(cfg.metric) is not None:
            groups.setdefault(json.dumps(r["params"], sort_keys=True), []).append(r)
    if not groups:
        return None
    scored = [(sum(r[cfg.metric] for r in g) / len(g), k, g) for k, g in groups.items()]
    score, key, g = (max if cfg.mode == "max" else min)(scored, key=lambda t: t[0])
    return {"params": json.loads(key), cfg.metric: score, "seeds": sorted(r["seed"] for r in g)}


def _write_csv(path: pathlib.Path, rows: list[dict[str, Any]]) -> None:
    keys = sorted({k for r in rows for k in r["params"]})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["trial", *keys, "seed", "status", "num_timesteps", "mean_episode_return", "mean_episode_length",
                "episodes", "attempts", "nodes", "policy_sha256", "resumed_from"])
    for r in rows:
        w.writerow([r["trial"], *[r["params"].get(k) for k in keys], r["seed"], r["status"], r["num_timesteps"],
                    r["mean_episode_return"], r["mean_episode_length"], r["episodes"], r["attempts"],
                    " ".join(r["nodes"]), r["policy_sha256"], " ".join(map(str, r["resumed_from"]))])
    write_atomic(path, buf.getvalue())


def plot_curves(curves: dict[str, dict[str, Any]], out: pathlib.Path) -> pathlib.Path:
    """One panel per trial: mean episode return (VecMonitor, last 100 episodes) against timesteps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rhex_gym.plots import _save

    names = sorted(curves, key=lambda k: curves[k]["label"])
    cols = min(4, len(names))
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False, sharey=True,
                             constrained_layout=True)
    for ax in axes.flat[len(names):]:
        ax.axis("off")
    for ax, name in zip(axes.flat, names):
        c = curves[name]
        ys = [math.nan if y is None else y for y in c["mean_episode_return"]]
        ax.plot(c["num_timesteps"], ys, "o-", ms=3)
        ax.set_title(c["label"], fontsize=8)
        ax.set_xlabel("timesteps (strides)", fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("mean episode return", fontsize=8)
    return _save(fig, out)


def format_table(res: dict[str, Any]) -> str:
    rows = res["trials"]
    keys = sorted({k for r in rows for k in r["params"]})
    head = "".join(f"{k:>15}" for k in keys) + f"{'seed':>6}{'status':>11}{'steps':>7}{'return':>10}" \
        f"{'ep len':>8}{'tries':>6}  node     policy sha256"
    lines = [head, "-" * len(head)]
    for r in rows:
        ret = "-" if r["mean_episode_return"] is None else f"{r['mean_episode_return']:.2f}"
        ln = "-" if r["mean_episode_length"] is None else f"{r['mean_episode_length']:.1f}"
        nodes = ",".join(n[:6] for n in r["nodes"]) or "-"
        lines.append("".join(f"{_short(r['params'].get(k)):>15}" for k in keys)
                     + f"{r['seed']:>6}{r['status']:>11}{r['num_timesteps'] or 0:>7}{ret:>10}{ln:>8}"
                     f"{r['attempts']:>6}  {nodes:<8} {(r['policy_sha256'] or '-')[:12]}")
    b = res["best"]
    if b is not None:
        lines.append(f"best ({res['metric']}, {res['mode']}, mean over seeds {b['seeds']}): "
                     f"{b['params']} -> {b[res['metric']]:.3f}")
    else:
        lines.append("best: no trial finished")
    return "\n".join(lines)
