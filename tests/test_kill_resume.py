"""Killing ``rhex-gym train`` at a random moment (SIGKILL: no handler runs) loses nothing that was
checkpointed and never leaves a corrupt checkpoint; ``--resume`` then finishes the run (needs the sb3
extra)."""

import json
import os
import pathlib
import random
import signal
import subprocess
import sys
import time

import pytest
import yaml

RUN = {
    "RHexSLIP-v0": {
        "n_envs": 4, "n_timesteps": 8192, "policy": "MlpPolicy", "normalize": True, "n_steps": 64,
        "batch_size": 128, "n_epochs": 2, "policy_kwargs": {"net_arch": [16, 16]},
    },
    "rhex_gym": {"condition": "perturbed_dr", "checkpoint_every": 256, "max_episode_steps": 50},
}


def test_sigkill_at_random_moments_then_resume(tmp_path):
    pytest.importorskip("stable_baselines3")
    from rhex_gym.rl import checkpoint as ck
    from rhex_gym.rl import training

    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump(RUN))
    run = tmp_path / "run"
    exe = str(pathlib.Path(sys.executable).parent / "rhex-gym")
    rng = random.Random(20261213)
    seen = 0
    for attempt in range(2):
        args = [exe, "train", "--no-progress", "--out", str(run)]
        args += ["--resume"] if attempt else ["--config", str(cfg)]
        proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=tmp_path)
        deadline = time.time() + 120
        # Wait for a checkpoint newer than the last one seen, then kill at a random moment after it.
        while time.time() < deadline and proc.poll() is None:
            if (run / ck.CHECKPOINT).exists() and ck.read(run)["num_timesteps"] > seen:
                break
            time.sleep(0.05)
        time.sleep(rng.uniform(0.0, 1.0))
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        rec = ck.read(run)  # verifies the checksums: a kill never leaves a corrupt checkpoint
        training.load_policy(run)
        assert rec["num_timesteps"] >= seen, "a kill never loses a finished checkpoint"
        seen = rec["num_timesteps"]
    assert seen < 8192, "the kills came before the end of the run"
    out = subprocess.run([exe, "train", "--no-progress", "--resume", "--out", str(run)], capture_output=True,
                         text=True, cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr
    assert ck.read(run)["num_timesteps"] == 8192
    steps = [r["num_timesteps"] for r in json.loads((run / "log.json").read_text())]
    assert steps == sorted(steps) and steps[-1] == 8192
