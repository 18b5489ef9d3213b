"""Long run: 10^6 strides through the native vector env, with memory and determinism checked.

    python benchmarks/long_run.py [--envs 1024] [--steps 1000] [--out long_run.json]

Random actions, random touchdown perturbations and domain randomisation, autoreset. It records the
resident set size (RSS) every few steps, and checks determinism twice: the run is snapshotted
(pickled) late in the run and the last stretch replayed from the snapshot must give the same bytes;
and the first stretch of a fresh env with the same seed must match the first stretch of the run.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pickle
import resource
import time

import gymnasium as gym
import numpy as np

import rhex_gym  # registers RHexSLIP-v0
import rhex_gym.io

KWARGS = {
    "target_speed": (0.4, 1.0),
    "perturbation_probability": 0.2,
    "c": (12.0, 22.0),
    "lo_rule": {"vertical_force": 0.7, "leg_force": 0.3},
}


def rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run(env, actions: np.ndarray, start: int, stop: int, digest=None, rss=None, every: int = 50):
    digest = digest or hashlib.sha256()
    for k in range(start, stop):
        obs, rew, term, trunc, info = env.step(actions[k])
        digest.update(obs.tobytes())
        digest.update(rew.tobytes())
        if not (np.isfinite(obs).all() and np.isfinite(rew).all()):
            raise AssertionError(f"non-finite output at step {k}")
        if rss is not None and k % every == 0:
            rss.append((k, rss_mib()))
    return digest


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--envs", type=int, default=1024)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="long_run.json")
    a = p.parse_args()
    rng = np.random.default_rng(a.seed)
    actions = rng.uniform(-1, 1, size=(a.steps, a.envs, 6)).astype(np.float32)
    make = lambda: gym.make_vec("RHexSLIP-v0", num_envs=a.envs, **KWARGS)
    env = make()
    env.reset(seed=a.seed)
    rss: list[tuple[int, float]] = []
    snap_at = int(a.steps * 0.9)
    t0 = time.perf_counter()
    head = run(env, actions, 0, 20).hexdigest()
    run(env, actions, 20, snap_at, rss=rss)
    snapshot = pickle.dumps(env)
    tail = run(env, actions, snap_at, a.steps, rss=rss).hexdigest()
    wall = time.perf_counter() - t0
    replay = run(pickle.loads(snapshot), actions, snap_at, a.steps).hexdigest()
    fresh = make()
    fresh.reset(seed=a.seed)
    fresh_head = run(fresh, actions, 0, 20).hexdigest()
    strides = a.envs * a.steps
    early = np.mean([r for k, r in rss if k < a.steps // 5] or [rss[0][1]])
    late = np.mean([r for k, r in rss if k >= 4 * a.steps // 5] or [rss[-1][1]])
    result = {
        "strides": strides,
        "envs": a.envs,
        "wall_seconds": wall,
        "strides_per_second": strides / wall,
        "rss_mib_first_fifth": early,
        "rss_mib_last_fifth": late,
        "rss_growth_mib": late - early,
        "rss_samples": rss,
        "replay_from_snapshot_identical": replay == tail,
        "fresh_run_identical": fresh_head == head,
    }
    rhex_gym.io.write_json(a.out, result)
    print(json.dumps({k: v for k, v in result.items() if k != "rss_samples"}, indent=2))
    if not (result["replay_from_snapshot_identical"] and result["fresh_run_identical"]):
        raise SystemExit("determinism check failed")


if __name__ == "__main__":
    main()
