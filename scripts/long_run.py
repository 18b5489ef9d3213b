"""Long run: 10^6 strides or more through the native vector env, with memory and determinism checked.

    python scripts/long_run.py [--envs 1024] [--steps 1000] [--out long_run.json]

Random actions, random touchdown perturbations and domain randomisation, autoreset. Every few steps it
records three memory figures: the resident set size (RSS: everything, allocator caches included), the
Python heap (``tracemalloc``'s traced bytes) and, when the core is built with the ``alloc-count``
feature, the Rust heap's live bytes and allocation count (``_rhex.alloc_stats()``). Growth is reported
per 10^6 strides from a least-squares line through the samples after the first fifth (warm-up) and
before the snapshot (which the script then holds in memory), so a leak (live bytes that grow with the
strides) and allocator warm-up (RSS that settles while the heaps stay flat) can be told apart.

    maturin build --release --features python,alloc-count    # for the Rust heap figures

Determinism is checked twice: the run is snapshotted (pickled) late in the run and the last stretch
replayed from the snapshot must give the same bytes; and the first stretch of a fresh env with the same
seed must match the first stretch of the run.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pickle
import resource
import time
import tracemalloc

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


def rust_heap() -> tuple[float, float] | None:
    """Live MiB and allocations so far of the core's heap, if built with the alloc-count feature."""
    stats = getattr(rhex_gym._rhex, "alloc_stats", None)
    if stats is None:
        return None
    s = stats()
    return s["live_bytes"] / 2**20, float(s["allocations"])


def sample(k: int) -> dict:
    heap = rust_heap()
    return {"step": k, "rss_mib": rss_mib(), "python_heap_mib": tracemalloc.get_traced_memory()[0] / 2**20,
            "rust_heap_mib": None if heap is None else heap[0], "rust_allocations": None if heap is None else heap[1]}


def growth_per_million(samples: list[dict], key: str, envs: int, start: int, stop: int) -> float | None:
    """Slope of ``key`` against strides over steps ``[start, stop)``, per 10^6 strides."""
    pts = [(s["step"] * envs, s[key]) for s in samples if start <= s["step"] < stop and s[key] is not None]
    if len(pts) < 3:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0] * 1e6)


def run(env, actions: np.ndarray, start: int, stop: int, digest=None, rss=None, every: int = 50):
    digest = digest or hashlib.sha256()
    for k in range(start, stop):
        obs, rew, term, trunc, info = env.step(actions[k])
        digest.update(obs.tobytes())
        digest.update(rew.tobytes())
        if not (np.isfinite(obs).all() and np.isfinite(rew).all()):
            raise AssertionError(f"non-finite output at step {k}")
        if rss is not None and k % every == 0:
            rss.append(sample(k))
    return digest


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--envs", type=int, default=1024)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="long_run.json")
    a = p.parse_args()
    tracemalloc.start()
    rng = np.random.default_rng(a.seed)
    # One stretch of actions, repeated: 3000 x 1024 x 6 float32 would itself be 70 MiB.
    actions = rng.uniform(-1, 1, size=(min(a.steps, 1000), a.envs, 6)).astype(np.float32)
    actions = _Cycle(actions, a.steps)
    make = lambda: gym.make_vec("RHexSLIP-v0", num_envs=a.envs, **KWARGS)
    env = make()
    env.reset(seed=a.seed)
    rss: list[dict] = []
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
    fifth = a.steps // 5
    early = np.mean([r["rss_mib"] for r in rss if r["step"] < fifth] or [rss[0]["rss_mib"]])
    late = np.mean([r["rss_mib"] for r in rss if r["step"] >= 4 * fifth] or [rss[-1]["rss_mib"]])
    result = {
        "strides": strides,
        "envs": a.envs,
        "wall_seconds": wall,
        "strides_per_second": strides / wall,
        "rss_mib_first_fifth": early,
        "rss_mib_last_fifth": late,
        "rss_growth_mib": late - early,
        # After the warm-up (first fifth) and before the snapshot, whose bytes the script holds from then.
        "growth_window_steps": [fifth, snap_at],
        "growth_per_million_strides": {
            k: growth_per_million(rss, k, a.envs, fifth, snap_at)
            for k in ("rss_mib", "python_heap_mib", "rust_heap_mib")
        },
        "snapshot_mib": len(snapshot) / 2**20,
        "rust_allocations_per_stride": None if rss[-1]["rust_allocations"] is None else
        (rss[-1]["rust_allocations"] - rss[0]["rust_allocations"]) / ((rss[-1]["step"] - rss[0]["step"]) * a.envs),
        "rss_samples": rss,
        "replay_from_snapshot_identical": replay == tail,
        "fresh_run_identical": fresh_head == head,
    }
    rhex_gym.io.write_json(a.out, result)
    print(json.dumps({k: v for k, v in result.items() if k != "rss_samples"}, indent=2))
    if not (result["replay_from_snapshot_identical"] and result["fresh_run_identical"]):
        raise SystemExit("determinism check failed")


class _Cycle:
    """Step ``k``'s actions: row ``k mod len`` of a fixed stretch."""

    def __init__(self, actions: np.ndarray, steps: int):
        self.actions, self.steps = actions, steps

    def __getitem__(self, k: int) -> np.ndarray:
        return self.actions[k % len(self.actions)]


if __name__ == "__main__":
    main()
