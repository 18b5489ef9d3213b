"""Fault injection for the recovery tests (environment variables set in the sweep driver): a trial's first
attempt fails, or holds, at a known checkpoint."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import time
from typing import Any

from rhex_gym.ray.sweep.records import reported_timesteps

# Fault injection for the recovery tests, set in the driver's environment to a stride count N (a multiple of the
# checkpoint interval). Every trial's first attempt trains to its checkpoint at N and stops there; once that
# checkpoint is reported (and the driver has recorded it) the trial either kills its own Ray worker (KILL_AFTER)
# or waits to be stopped (HOLD_AFTER, for a test that interrupts the driver). The failure thus lands at a known
# checkpoint whatever the machine's speed: tests that acted from outside raced the trials, which on a fast
# machine ran out before the test could act.
KILL_AFTER_ENV = "RHEX_GYM_SWEEP_KILL_AFTER"
HOLD_AFTER_ENV = "RHEX_GYM_SWEEP_HOLD_AFTER"


def fault_spec() -> dict[str, int]:
    """The faults asked for in this (the driver's) environment, shipped to the trials in their spec."""
    return {"kill_after": int(os.environ.get(KILL_AFTER_ENV) or 0),
            "hold_after": int(os.environ.get(HOLD_AFTER_ENV) or 0)}


def inject_fault(spec: dict[str, Any], trial_dir: pathlib.Path, num_timesteps: int,
                 proc: subprocess.Popen) -> None:
    """After the checkpoint at ``num_timesteps`` is reported: kills this Ray worker, or stops the train process
    and waits to be stopped, if ``spec`` asks for it there."""
    kill, hold = spec.get("kill_after", 0), spec.get("hold_after", 0)
    if not ((kill and num_timesteps >= kill) or (hold and num_timesteps >= hold)):
        return
    deadline = time.monotonic() + 60.0  # the driver records the checkpoint, so a retry has one to resume
    while time.monotonic() < deadline:
        results = trial_dir / "result.json"
        if results.exists() and num_timesteps in reported_timesteps(results.read_text()):
            break
        time.sleep(0.1)
    if kill and num_timesteps >= kill:
        os.kill(os.getpid(), signal.SIGKILL)  # the train process follows by PDEATHSIG
    proc.send_signal(signal.SIGSTOP)
    while True:  # until the driver stops this trial
        time.sleep(1.0)
