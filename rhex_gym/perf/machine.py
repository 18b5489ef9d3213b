"""The machine a benchmark ran on and the other load on it while it ran."""

from __future__ import annotations

import os
import pathlib
import platform
import time
from typing import Any

import numpy as np

import rhex_gym


def machine() -> dict[str, Any]:
    model, mhz, phys = "unknown", None, set()
    try:
        cur: dict[str, str] = {}
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines() + [""]:
            if not line.strip():
                if cur:
                    phys.add((cur.get("physical id"), cur.get("core id")))
                cur = {}
                continue
            k, _, v = line.partition(":")
            k, v = k.strip(), v.strip()
            cur[k] = v
            if k == "model name":
                model = v
            elif k == "cpu MHz" and mhz is None:
                mhz = float(v)
    except OSError:
        model = platform.processor() or "unknown"
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count() or 1
    versions = {"python": platform.python_version(), "numpy": np.__version__, "rhex_gym": rhex_gym.__version__}
    for mod in ("scipy", "gymnasium", "stable_baselines3"):
        try:
            versions[mod] = __import__(mod).__version__
        except ImportError:
            versions[mod] = None
    return {
        "cpu_model": model,
        "cpu_mhz": mhz,
        "logical_cpus": os.cpu_count(),
        "usable_cpus": usable,
        "physical_cores": len(phys) if phys else None,
        "platform": platform.platform(),
        "versions": versions,
    }


def load_average() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


class CpuMeter:
    """CPU time the rest of the machine used while a section ran, in CPUs (from /proc/stat less this
    process's own CPU time): near 0 on a quiet machine; a thread-scaling ratio means little when not."""

    def __init__(self) -> None:
        self.t0, self.busy0, self.own0 = time.perf_counter(), self._busy(), self._own()

    @staticmethod
    def _busy() -> float | None:
        try:
            f = [float(v) for v in pathlib.Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
        except (OSError, ValueError):
            return None
        idle = f[3] + (f[4] if len(f) > 4 else 0.0)
        return (sum(f[:8]) - idle) / os.sysconf("SC_CLK_TCK")

    @staticmethod
    def _own() -> float:
        t = os.times()
        return t.user + t.system + t.children_user + t.children_system

    def others(self) -> float | None:
        busy = self._busy()
        if busy is None or self.busy0 is None:
            return None
        wall = time.perf_counter() - self.t0
        return max(0.0, (busy - self.busy0) - (self._own() - self.own0)) / max(wall, 1e-9)
