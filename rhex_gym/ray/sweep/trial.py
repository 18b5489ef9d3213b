"""One Tune trial, run in a Ray worker: a ``rhex-gym train`` process for one point, restored from the
trial's last Tune checkpoint, each checkpoint it writes staged, verified and reported to Tune."""

from __future__ import annotations

import hashlib
import io
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any

import yaml

from rhex_gym import ConfigError
from rhex_gym.io import write_atomic
from rhex_gym.ray.sweep.config import trial_config_from_spec
from rhex_gym.ray.sweep.faults import inject_fault
from rhex_gym.ray.sweep.records import record_attempt


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """The train process gets SIGKILL when the trial's worker dies, so no orphan keeps writing."""
    import ctypes

    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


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
    record_attempt(trial_dir, info)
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
                                    inject_fault(spec, trial_dir, last, proc)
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
