"""The throughput cases: the jogging stride through the raw BatchSim and through every wrapper."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from rhex_gym import BatchSim
from rhex_gym.perf.timing import Case

JOGGING = np.array([0.53, 0.32, 0.70, 0.22, 34.2, 1.19])
# Starts near the jogging fixed point (v, delta) = (1.073, -0.747): every env settles on the limit cycle.
START = {"initial_speed": [1.0, 1.15], "initial_heading": [-0.8, -0.7]}
NO_LIMIT = 10**9


def _sum(v: Any) -> float:
    return float(np.sum(v))


def batch_case(n: int, threads: int, config: dict | None = None) -> Case:
    sim = BatchSim(n, config=config, seed=0, num_threads=threads, task={**START, "max_strides": NO_LIMIT})
    sim.reset()
    acts = np.tile(JOGGING, (n, 1))

    def step():
        _, _, term, trunc, info = sim.step(acts)
        done = term | trunc
        if done.any():  # a fallen env does not move: restart it (counted as one stride)
            sim.reset(mask=done.tolist())
        return n, _sum(info["stride_duration"]), _sum(info["rhs_evals"])

    return Case(f"batch_t{threads}_n{n}", "BatchSim (raw)", n, threads, step)


def gym_make_case() -> Case:
    import gymnasium as gym

    env = gym.make("RHexSLIP-v0", max_episode_steps=NO_LIMIT, **START)
    a = env.unwrapped.physical_to_action(JOGGING)
    env.reset(seed=0)

    def step():
        _, _, term, trunc, info = env.step(a)
        if term or trunc:
            env.reset()
        return 1, float(info["stride_duration"]), float(info["rhs_evals"])

    return Case("gym_make", "gymnasium.make", 1, 1, step)


def vector_case(n: int, threads: int) -> Case:
    import gymnasium as gym

    env = gym.make_vec("RHexSLIP-v0", num_envs=n, max_episode_steps=None, num_threads=threads, **START)
    acts = np.tile(env.physical_to_action(JOGGING), (n, 1))
    env.reset(seed=0)

    def step():
        _, _, _, _, info = env.step(acts)
        return n, _sum(info["stride_duration"]), _sum(info["rhs_evals"])

    return Case(f"vector_env_t{threads}_n{n}", "gymnasium.make_vec (native)", n, threads, step)


def sync_case(n: int) -> Case:
    import gymnasium as gym

    env = gym.make_vec("RHexSLIP-v0", num_envs=n, vectorization_mode="sync", max_episode_steps=NO_LIMIT, **START)
    one = env.envs[0].unwrapped.physical_to_action(JOGGING)
    acts = np.tile(one, (n, 1))
    env.reset(seed=0)

    def step():
        _, _, _, _, info = env.step(acts)
        return n, _sum(info["stride_duration"]), _sum(info["rhs_evals"])

    return Case(f"sync_vector_env_n{n}", "SyncVectorEnv of gymnasium.make", n, 1, step)


def sb3_case(n: int, threads: int) -> Case:
    from rhex_gym.envs.sb3_vec_env import RHexSLIPVecEnv  # needs stable_baselines3 (the sb3 extra)

    env = RHexSLIPVecEnv(num_envs=n, max_episode_steps=None, num_threads=threads, **START)
    acts = np.tile(env.vector_env.physical_to_action(JOGGING), (n, 1))
    env.seed(0)
    env.reset()

    def step():
        _, _, _, infos = env.step(acts)
        return n, sum(float(i["stride_duration"]) for i in infos), sum(float(i["rhs_evals"]) for i in infos)

    return Case(f"sb3_vec_env_t{threads}_n{n}", "SB3 VecEnv (RHexSLIPVecEnv)", n, threads, step)


def call_overhead_us(rounds: int, calls: int = 2000) -> float:
    """Cost of one ``BatchSim.step`` call of one env that does not simulate (a finished episode repeats
    its last result): actions in, validation, results packed into numpy arrays and the info dict."""
    sim = BatchSim(1, seed=0, num_threads=1, task={**START, "max_strides": 1})
    sim.reset()
    acts = JOGGING[None, :].copy()
    sim.step(acts)
    best = math.inf
    for _ in range(max(rounds, 3)):
        t0 = time.perf_counter()
        for _ in range(calls):
            sim.step(acts)
        best = min(best, (time.perf_counter() - t0) / calls)
    return best * 1e6
