"""The JSON-lines files a trial folder holds and that a writer may still be appending to: the attempt log
(one line per attempt of the trial) and Tune's ``result.json``."""

from __future__ import annotations

import json
import os
import pathlib
import time
from typing import Any

# Each attempt of a trial appends a line (pid, node, the stride it resumed from) to this file in the trial
# folder. The results count attempts and nodes from it, not from Tune's result.json: when Tune restarts a
# failed trial it copies result.json back from the storage folder, which can be older than the driver's copy
# (it syncs in the background), so the lines a killed attempt reported can be lost there.
ATTEMPTS = "attempts.jsonl"


def record_attempt(trial_dir: pathlib.Path, info: dict[str, Any]) -> None:
    """Appends an attempt (``info`` and its start time) to the trial's attempt log, durably."""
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


def reported_timesteps(text: str) -> set[int]:
    """The strides of the complete lines of a result.json that the driver may still be writing."""
    out = set()
    for rec in _json_lines(text):
        try:
            out.add(int(rec["num_timesteps"]))
        except (ValueError, KeyError, TypeError):
            pass  # a line without the metric
    return out
