"""Fingerprints of what the project computes, to show that a refactor changes no behaviour: run it on the
installed package before and after a change and compare the two outputs (equal lines: byte-identical).

    python scripts/identity_check.py > before.txt     # on the old commit's install
    python scripts/identity_check.py > after.txt      # on the new one
    diff before.txt after.txt

Each line is `name sha256 bytes` of a command's JSON output (the CLI as a user runs it) or of an env
fingerprint: every array `BatchSim.step_autoreset` returns over 64 envs x 60 strides, for Table 3 gaits
and for random actions across the action box, with perturbations, domain randomisation and both
autoreset modes. Wall-clock fields (`elapsed`, `wall_s`, timestamps) are dropped before hashing.
`--quick` leaves out the slow commands (claims, library, baselines)."""

from __future__ import annotations

import argparse
import hashlib
import json
import pathlib
import subprocess
import sys

import numpy as np

COMMANDS = {
    "gaits": ["gaits", "--json"],
    "analyze": ["analyze", "--gait", "all", "--json"],
    "attractor": ["attractor", "--strides", "300", "--json"],
    "terrain": ["terrain", "--gait", "jogging", "--json", "--threads", "1"],
    "atlas": ["atlas", "--x", "t_c:0.3:1.0:8", "--y", "phi_s:0.3:1.2:8", "--threads", "1", "--out", "{tmp}/atlas.json"],
}
SLOW = {
    "claims": ["claims", "--strides", "300", "--json"],
    "library": ["library", "--speeds", "0.4:0.8:3", "--json"],
    "baselines": ["baselines", "--episodes", "4", "--strides", "30", "--no-plot", "--no-progress", "--out", "{tmp}/b"],
}
VOLATILE = ("elapsed", "elapsed_s", "wall_s", "seconds", "time_s", "created", "timestamp", "date", "host")


def _clean(doc):
    if isinstance(doc, dict):
        return {k: _clean(v) for k, v in doc.items() if k not in VOLATILE}
    if isinstance(doc, list):
        return [_clean(v) for v in doc]
    return doc


def _digest(data: bytes) -> str:
    return f"{hashlib.sha256(data).hexdigest()[:20]} {len(data)}"


def command_line(name: str, argv: list[str], tmp: str) -> str:
    argv = [a.replace("{tmp}", tmp) for a in argv]
    # The console script beside this interpreter (a venv's bin/), so that no PATH is needed.
    exe = pathlib.Path(sys.executable).with_name("rhex-gym")
    out = subprocess.run([str(exe), *argv], capture_output=True, check=True).stdout
    if "--out" in argv and "--json" not in argv:
        path = argv[argv.index("--out") + 1]
        path = path if path.endswith(".json") else f"{path}/benchmark.json"
        out = open(path, "rb").read()
    doc = _clean(json.loads(out))
    return f"{name} {_digest(json.dumps(doc, sort_keys=True).encode())}"


def _feed(h, value) -> None:
    if isinstance(value, dict):
        for k in sorted(value):
            h.update(k.encode())
            _feed(h, value[k])
    elif isinstance(value, (list, tuple)):
        for v in value:
            _feed(h, v)
    else:
        h.update(np.ascontiguousarray(value).tobytes() if isinstance(value, np.ndarray) else repr(value).encode())


def env_fingerprint(name: str, task: dict, actions: str, mode: str) -> str:
    from rhex_gym import _rhex
    from rhex_gym.envs.spaces import action_bounds

    sim = _rhex.BatchSim(64, seed=7, task=task)
    h = hashlib.sha256()
    _feed(h, sim.reset(seed=11))
    rng = np.random.default_rng(3)
    jogging = next(p for p in _rhex.presets() if p["name"] == "jogging")
    jog = np.array([jogging[k] for k in _rhex.limits()["gait"]])
    low, high = action_bounds()
    ended = None
    for _ in range(60):
        a = np.tile(jog, (64, 1)) if actions == "jogging" else low + (high - low) * rng.random((64, 6))
        out = sim.step_autoreset(np.ascontiguousarray(a), mode, ended if mode == "next_step" else None)
        _feed(h, out)
        ended = list(np.logical_or(out[2], out[3]))
    return f"{name} {h.hexdigest()[:20]} 0"


ENVS = {
    "env_jogging_next": ({}, "jogging", "next_step"),
    "env_uniform_same": ({}, "uniform", "same_step"),
    "env_kicks_dr": (
        {
            "perturbation": {"probability": 0.5},
            "domain": {"c": [10.0, 25.0], "lo_rule": {"vertical_force": 1.0, "leg_force": 1.0}},
        },
        "uniform",
        "next_step",
    ),
}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="leave out claims, library and baselines")
    args = p.parse_args()
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        for name, argv in {**COMMANDS, **({} if args.quick else SLOW)}.items():
            print(command_line(name, argv, tmp), flush=True)
    for name, (task, actions, mode) in ENVS.items():
        print(env_fingerprint(name, task, actions, mode), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
