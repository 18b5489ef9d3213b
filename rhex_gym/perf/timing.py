"""Timing: cases run in interleaved rounds (each round times every case once), the best round of each
kept, so that the machine's other load hits the cases alike and the ratios hold."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np


class Case:
    """A thing that simulates strides: ``step()`` runs one step and returns (strides, simulated seconds,
    RHS evaluations) of that step."""

    def __init__(self, key: str, label: str, num_envs: int, threads: int, step: Callable[[], tuple[int, float, float]]):
        self.key, self.label, self.num_envs, self.threads, self._step = key, label, num_envs, threads, step
        self.per_block = 1
        self.best = math.inf  # seconds per stride
        self.sim_per_stride = 0.0
        self.rhs_per_stride = 0.0

    def calibrate(self, block_time: float) -> None:
        self._step()  # warm-up
        t0 = time.perf_counter()
        self._step()
        dt = time.perf_counter() - t0
        self.per_block = max(1, math.ceil(block_time / max(dt, 1e-9)))

    def round(self) -> None:
        strides, sim, rhs = 0, 0.0, 0.0
        t0 = time.perf_counter()
        for _ in range(self.per_block):
            n, s, r = self._step()
            strides, sim, rhs = strides + n, sim + s, rhs + r
        dt = time.perf_counter() - t0
        self.best = min(self.best, dt / strides)
        self.sim_per_stride, self.rhs_per_stride = sim / strides, rhs / strides

    def result(self) -> dict[str, Any]:
        sps = 1.0 / self.best
        return {
            "available": True,
            "label": self.label,
            "num_envs": self.num_envs,
            "threads": self.threads,
            "strides_per_second": sps,
            "sim_seconds_per_second": sps * self.sim_per_stride,
            "us_per_stride": self.best * 1e6,
            "rhs_evals_per_stride": self.rhs_per_stride,
            "ns_per_rhs_eval_all_in": self.best / max(self.rhs_per_stride, 1.0) * 1e9,
            "steps_per_round": self.per_block,
        }


def run_rounds(cases: list[Case], rounds: int, block_time: float) -> None:
    for c in cases:
        c.calibrate(block_time)
    for _ in range(rounds):
        for c in cases:
            c.round()


def optional(key: str, label: str, make: Callable[[], Case]) -> Case | dict[str, Any]:
    """The case, or why it is not available (a wrapper that is not installed or not importable)."""
    try:
        return make()
    except ImportError as e:
        return {"available": False, "label": label, "reason": f"{type(e).__name__}: {e}"}
    except Exception as e:  # a wrapper that exists but fails to build: reported, not fatal
        return {"available": False, "label": label, "reason": f"{type(e).__name__}: {e}"}


def paired_overhead(env_step: Callable[[], Any], raw_step: Callable[[], Any], pairs: int) -> dict[str, float]:
    """Median time of one call of each, alternating call by call: the medians shrug off the preemptions
    that a busy machine puts into a few calls."""
    a, b = np.empty(pairs), np.empty(pairs)
    clock = time.perf_counter_ns
    for i in range(pairs):
        t0 = clock()
        env_step()
        t1 = clock()
        raw_step()
        a[i], b[i] = t1 - t0, clock() - t1
    return {"env_us": float(np.median(a)) / 1e3, "raw_us": float(np.median(b)) / 1e3}
