"""The speed benchmark behind ``rhex-gym perf`` (alias ``rhex-gym bench``): strides per second of the
core and of every wrapper, and of the same model in SciPy at matched accuracy, measured side by side in
one run and reported as ratios (docs/BENCHMARKS.md). ``run`` measures, ``format_report`` prints.

Every case runs the jogging gait at the plant's defaults (continuous PD, `dop853` in stance at rtol
1e-10, closed-form flight) from starts near the jogging limit cycle, so that every env walks and every
step is one simulated stride. Cases are timed in interleaved rounds (each round times every case once)
and the best round of each is kept: the machine's other load hits the cases alike, and the ratios are
what the targets are about.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import pathlib
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import rhex_gym
from rhex_gym import BatchSim

JOGGING = np.array([0.53, 0.32, 0.70, 0.22, 34.2, 1.19])
# Starts near the jogging fixed point (v, delta) = (1.073, -0.747): every env settles on the limit cycle.
START = {"initial_speed": [1.0, 1.15], "initial_heading": [-0.8, -0.7]}
NO_LIMIT = 10**9
TARGETS = {
    "batch_vs_scipy_per_core": 300.0,
    "time_over_rhs_limit": 1.5,
    "vector_env_over_batch_n1024": 0.95,
    "threads_2_over_1_n1024": 1.8,
    "gym_make_overhead_us": 8.0,
    "us_per_jogging_stride": 10.0,
    "rhs_evals_per_jogging_stride": 300.0,
}
# The default numerics and the previous default (one RK4 step per 1 ms tick), compared side by side.
DEFAULT_SETTING = ("dop853", 1000.0, 1e-10)
BEFORE_SETTING = ("rk4", 1000.0, None)
AGREEMENT_TOL = 1e-6


# -- machine -----------------------------------------------------------------------------------------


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


# -- timing ------------------------------------------------------------------------------------------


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
    from rhex_gym.sb3_vec_env import RHexSLIPVecEnv  # needs stable_baselines3 (the sb3 extra)

    env = RHexSLIPVecEnv(num_envs=n, max_episode_steps=None, num_threads=threads, **START)
    acts = np.tile(env.vector_env.physical_to_action(JOGGING), (n, 1))
    env.seed(0)
    env.reset()

    def step():
        _, _, _, infos = env.step(acts)
        return n, sum(float(i["stride_duration"]) for i in infos), sum(float(i["rhs_evals"]) for i in infos)

    return Case(f"sb3_vec_env_t{threads}_n{n}", "SB3 VecEnv (RHexSLIPVecEnv)", n, threads, step)


def optional(key: str, label: str, make: Callable[[], Case]) -> Case | dict[str, Any]:
    """The case, or why it is not available (a wrapper that is not installed or not importable)."""
    try:
        return make()
    except ImportError as e:
        return {"available": False, "label": label, "reason": f"{type(e).__name__}: {e}"}
    except Exception as e:  # a wrapper that exists but fails to build: reported, not fatal
        return {"available": False, "label": label, "reason": f"{type(e).__name__}: {e}"}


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


# -- accuracy ----------------------------------------------------------------------------------------


def rust_map(x, plant: dict | None = None) -> tuple[np.ndarray, float]:
    """The core's stride map P(x) at the section state x = (v, delta, tau) (tripod 2 in flight), through
    BatchSim: reset puts the robot at that touchdown, one jogging step passes the next one."""
    task = {
        "initial_gait": "jogging",
        "initial_speed": [x[0], x[0]],
        "initial_heading": [x[1], x[1]],
        "initial_phase": [x[2], x[2]],
        "max_strides": NO_LIMIT,
    }
    sim = BatchSim(1, config={"plant": plant} if plant else None, seed=0, num_threads=1, task=task)
    sim.reset(seed=0)
    _, _, _, _, info = sim.step(JOGGING[None, :])
    p = np.array([info["td_speed"][0], info["td_heading"][0], info["td_phase"][0]])
    return p, float(info["rhs_evals"][0])


RUST_REF = {"integrator": "rk5", "control_rate": 40000.0}


def plant_of(integ: str, rate: float, rtol: float | None) -> dict[str, Any]:
    """The `[plant]` keys of a setting: an error-controlled method at `rtol` (atol = rtol / 100), or a
    fixed-step method at `rate`."""
    plant: dict[str, Any] = {"integrator": integ, "control_rate": float(rate)}
    if rtol is not None:
        plant.update(rtol=float(rtol), atol=float(rtol) * 1e-2)
    return plant


def setting_label(row: dict[str, Any]) -> str:
    if row.get("rtol") is not None:
        return f"{row['integrator']} rtol {row['rtol']:.0e}"
    return f"{row['integrator']} {row['control_rate']:.0f} Hz"


def is_setting(row: dict[str, Any], setting: tuple) -> bool:
    return (row["integrator"], row["control_rate"], row.get("rtol")) == setting


def rust_sweep(x, configs, rounds: int, block_time: float, n: int) -> tuple[list[dict], np.ndarray]:
    ref, _ = rust_map(x, RUST_REF)
    cases, rows = [], []
    for integ, rate, rtol in configs:
        plant = plant_of(integ, rate, rtol)
        p, _ = rust_map(x, plant)
        c = batch_case(n, 1, {"plant": plant})
        cases.append(c)
        rows.append(
            {
                "integrator": integ,
                "control_rate": float(rate),
                "rtol": rtol,
                "map_error": float(np.max(np.abs(p - ref))),
            }
        )
    run_rounds(cases, rounds, block_time)
    for row, c in zip(rows, cases):
        r = c.result()
        row.update(
            rhs_evals_per_stride=r["rhs_evals_per_stride"],
            us_per_stride=r["us_per_stride"],
            strides_per_second=r["strides_per_second"],
        )
    return rows, ref


def rhs_regression(rows: list[dict]) -> dict[str, Any] | None:
    """Marginal cost of one RHS evaluation: the slope of time per stride against RHS evaluations per
    stride between RK2 and RK4 at the same tick (same steps, guards and events; only the stages differ)."""
    by = {(r["integrator"], r["control_rate"]): r for r in rows}
    for rate in (1000.0, 500.0, 2000.0):
        a, b = by.get(("rk2", rate)), by.get(("rk4", rate))
        if a and b and b["rhs_evals_per_stride"] > a["rhs_evals_per_stride"]:
            slope = (b["us_per_stride"] - a["us_per_stride"]) / (b["rhs_evals_per_stride"] - a["rhs_evals_per_stride"])
            return {
                "control_rate": rate,
                "ns_per_rhs_eval": slope * 1e3,
                "intercept_us": a["us_per_stride"] - slope * a["rhs_evals_per_stride"],
            }
    return None


def criterion_rhs(folder: pathlib.Path) -> dict[str, Any] | None:
    """ns per RHS evaluation from ``cargo bench --bench core`` (group ``rhs``), if its results are there."""
    out: dict[str, Any] = {}
    for name in ("eval", "eval_stance", "rk4_step"):
        d = folder / "rhs" / name
        try:
            est = json.loads((d / "new" / "estimates.json").read_text())
            meta = json.loads((d / "new" / "benchmark.json").read_text())
            elements = meta["throughput"]["Elements"]
            out[f"ns_per_rhs_eval_{name}"] = est["mean"]["point_estimate"] / elements
            out[f"measured_at_{name}"] = time.strftime(
                "%Y-%m-%d %H:%M", time.localtime((d / "new" / "estimates.json").stat().st_mtime)
            )
        except (OSError, KeyError, ValueError, TypeError, ZeroDivisionError):
            continue
    if out:
        out["folder"] = str(folder)
    return out or None


# -- SciPy -------------------------------------------------------------------------------------------


def find_reference(arg: str | None) -> pathlib.Path | None:
    """The folder with the SciPy reference (``scipy_model.py``, ``scipy_bench.py``): ``arg``, else
    ``$RHEX_GYM_REFERENCE`` (its first name ``$RHEX_GYM_BENCHMARKS``), else ``./reference`` (the
    repository's, from its root); the package never looks for the repository by its own install path."""
    env = os.environ.get("RHEX_GYM_REFERENCE") or os.environ.get("RHEX_GYM_BENCHMARKS")
    cands = [arg, env, "reference"]
    for c in cands:
        if c and (pathlib.Path(c) / "scipy_bench.py").is_file() and (pathlib.Path(c) / "scipy_model.py").is_file():
            return pathlib.Path(c).resolve()
    return None


def load_scipy_bench(folder: pathlib.Path):
    spec = importlib.util.spec_from_file_location("rhex_scipy_bench", folder / "scipy_bench.py")
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {folder / 'scipy_bench.py'}")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def head_to_head(sb, x, method: str, rtol: float, fastest: dict, rounds: int, block: float) -> dict[str, Any]:
    def scipy_step():
        _, counts = sb.map(x, method, rtol)
        return 1, counts["stride_seconds"], float(counts["nfev"])

    plant = plant_of(fastest["integrator"], fastest["control_rate"], fastest.get("rtol"))
    cases = [
        batch_case(64, 1),
        batch_case(64, 1, {"plant": plant}),
        Case("scipy", f"SciPy {method} rtol {rtol:.0e}", 1, 1, scipy_step),
    ]
    run_rounds(cases, rounds, block)
    core, fast, sp = (c.result() for c in cases)
    return {
        "core_us": core["us_per_stride"],
        "fastest_us": fast["us_per_stride"],
        "fastest": plant,
        "scipy_us": sp["us_per_stride"],
        "scipy_method": method,
        "scipy_rtol": rtol,
        "scipy_rhs_evals_per_stride": sp["rhs_evals_per_stride"],
        "num_envs_core": 64,
    }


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


def rust_fixed_point() -> np.ndarray:
    a = json.loads(rhex_gym._rhex.analyze_json(None, gait="jogging"))
    return np.array(a["fixed_point"]["values"], float)


# -- the run -----------------------------------------------------------------------------------------


def run(quick: bool = False, reference: str | None = None, criterion: str | None = None, log=None) -> dict:
    def say(msg: str) -> None:
        if log is not None:
            print(msg, file=log, flush=True)

    t_start = time.perf_counter()
    whole = CpuMeter()
    rounds, block = (3, 0.08) if quick else (5, 0.3)
    out: dict[str, Any] = {
        "schema": "rhex-gym-bench/1",
        "quick": quick,
        "machine": machine(),
        "load_average_start": load_average(),
        "settings": {
            "gait": "jogging",
            "action": JOGGING.tolist(),
            "plant": "defaults (continuous PD, dop853 rtol 1e-10 atol 1e-12 in stance, closed-form flight, "
            "1 kHz ticks)",
            "start": START,
            "rounds": rounds,
            "block_seconds": block,
            "timing": "best of `rounds` interleaved rounds; each round runs every case for about block_seconds",
        },
    }

    # 1. Throughput of the core and of each wrapper, all interleaved.
    say("throughput: building cases")
    sizes = (1, 64, 1024)
    cases: list[Case] = [batch_case(n, t) for t in (1, 2) for n in sizes]
    n_vec, n_sync = 1024, (16 if quick else 64)
    extra: dict[str, Case | dict[str, Any]] = {
        "gym_make": optional("gym_make", "gymnasium.make", gym_make_case),
        **{
            f"vector_env_t{t}_n{n_vec}": optional(
                "vector_env", "gymnasium.make_vec (native)", lambda t=t: vector_case(n_vec, t)
            )
            for t in (1, 2)
        },
        **{
            f"sb3_vec_env_t{t}_n{n_vec}": optional("sb3", "SB3 VecEnv (RHexSLIPVecEnv)", lambda t=t: sb3_case(n_vec, t))
            for t in (1, 2)
        },
        f"sync_vector_env_n{n_sync}": optional("sync", "SyncVectorEnv of gymnasium.make", lambda: sync_case(n_sync)),
    }
    cases += [c for c in extra.values() if isinstance(c, Case)]
    say(f"throughput: {len(cases)} cases x {rounds} rounds")
    meter = CpuMeter()
    run_rounds(cases, rounds, block)
    out["other_load_cpus_during_throughput"] = meter.others()
    thr: dict[str, Any] = {c.key: c.result() for c in cases}
    for k, v in extra.items():
        if not isinstance(v, Case):
            thr[k] = v
    out["throughput"] = thr
    out["batch_step_call_us"] = call_overhead_us(rounds)
    g = extra["gym_make"]
    if isinstance(g, Case):
        raw = batch_case(1, 1)
        raw.calibrate(0.0)
        out["gym_make_paired"] = paired_overhead(g._step, raw._step, 300 if quick else 2000)

    # 2. Accuracy against speed: the core's integrators and ticks.
    say("accuracy: the core's integrators and ticks")
    x = rust_fixed_point()
    adaptive = [("dop853", 1000.0, t) for t in (1e-8, 1e-9, 1e-10, 1e-11)] + [("dopri5", 1000.0, 1e-10)]
    if quick:
        fixed = [("rk2", 1000), ("rk4", 500), ("rk4", 1000), ("rk4", 2000), ("rk5", 250), ("rk5", 500)]
    else:
        fixed = [(i, r) for i in ("rk2", "rk4", "rk5") for r in (250, 500, 1000, 2000, 4000)]
    configs = [(i, float(r), None) for i, r in fixed] + adaptive
    rust_rows, rust_ref = rust_sweep(x, configs, rounds, block, 64 if quick else 128)
    default = next(r for r in rust_rows if is_setting(r, DEFAULT_SETTING))
    before = next(r for r in rust_rows if is_setting(r, BEFORE_SETTING))
    out["accuracy"] = {
        "x": x.tolist(),
        "x_meaning": "the core's jogging fixed point (v, delta, tau) at its defaults; P is evaluated there",
        "map_error": "max over (v, delta, tau) of |P(x) - P_ref(x)|, P_ref the same code run tight",
        "rust_reference": RUST_REF,
        "rust": rust_rows,
        "default": default,
        "before": before,
        "default_over_before_speed": before["us_per_stride"] / default["us_per_stride"],
    }

    # 3. SciPy: agreement on the fixed point, then accuracy and speed per tolerance.
    folder = find_reference(reference)
    scipy: dict[str, Any] = {"available": False}
    try:
        import scipy as _  # noqa: F401

        if folder is None:
            raise ImportError("reference/scipy_model.py not found: run from the repository root or pass --reference")
        sbm = load_scipy_bench(folder)
        say("scipy: fixed point (Newton, DOP853 rtol 1e-10)")
        sb = sbm.ScipyBench("jogging")
        x_sp, res = sb.fixed_point(x)
        diff = float(np.max(np.abs(x_sp - x)))
        scipy = {
            "available": True,
            "folder": str(folder),
            "fixed_point": x_sp.tolist(),
            "fixed_point_residual": res,
            "fixed_point_difference": diff,
            "agrees": diff <= AGREEMENT_TOL,
            "agreement_tolerance": AGREEMENT_TOL,
            "reference": {"method": sbm.REF_METHOD, "rtol": sbm.REF_RTOL, "atol": sbm.REF_ATOL},
        }
        sp_ref = sb.reference(x)
        scipy["reference_difference_to_rust"] = float(np.max(np.abs(sp_ref - rust_ref)))
        say("scipy: accuracy and time per tolerance")
        # Down to 1e-12/1e-13: the default's map error (about 1e-12) needs SciPy that tight to match.
        rtols = (1e-8, 1e-10, 1e-12) if quick else tuple(sbm.RTOLS_FULL) + (1e-12, 1e-13)
        scipy["rows"] = sb.sweep(x, sp_ref, rtols, repeats=rounds, min_time=block / 2)
        scipy["matched"] = sbm.matched(scipy["rows"], default["map_error"])
    except ImportError as e:
        scipy["reason"] = f"{type(e).__name__}: {e}"
    out["scipy"] = scipy

    # 4. The RHS-evaluation limit.
    reg = rhs_regression(rust_rows)
    crit = criterion_rhs(pathlib.Path(criterion) if criterion else pathlib.Path("target") / "criterion")
    needed = min(
        (r for r in rust_rows if r["map_error"] <= default["map_error"]), key=lambda r: r["rhs_evals_per_stride"]
    )
    raw1 = thr["batch_t1_n1024"]
    if reg and reg["ns_per_rhs_eval"] > 0:
        ns, source = reg["ns_per_rhs_eval"], "rk2_rk4_regression"
    else:  # too noisy a run for the slope: the all-in cost per evaluation, an upper bound
        ns, source = raw1["ns_per_rhs_eval_all_in"], "all_in (the rk2/rk4 regression failed)"
    if crit and "ns_per_rhs_eval_eval_stance" in crit:
        # The adaptive stepper evaluates the right-hand side in stance only (flight is closed form).
        ns, source = crit["ns_per_rhs_eval_eval_stance"], "criterion rhs/eval_stance"
    elif crit and "ns_per_rhs_eval_eval" in crit:
        ns, source = crit["ns_per_rhs_eval_eval"], "criterion rhs/eval (flight and stance states)"
    limit = {
        "ns_per_rhs_eval": ns,
        "ns_per_rhs_eval_source": source,
        "regression": reg,
        "criterion": crit,
        "rhs_evals_per_stride": raw1["rhs_evals_per_stride"],
        "rhs_evals_needed_per_stride": needed["rhs_evals_per_stride"],
        "needed_by": {k: needed[k] for k in ("integrator", "control_rate", "rtol")},
        "us_per_stride": raw1["us_per_stride"],
        "floor_us_at_own_evals": raw1["rhs_evals_per_stride"] * ns * 1e-3,
        "floor_us": needed["rhs_evals_per_stride"] * ns * 1e-3,
    }
    limit["time_over_floor_at_own_evals"] = raw1["us_per_stride"] / limit["floor_us_at_own_evals"]
    # The same with the cost of an evaluation inside an RK4 step (dependent stages plus their arithmetic).
    step_ns = crit.get("ns_per_rhs_eval_rk4_step") if crit else None
    step_ns = step_ns if step_ns is not None else (reg["ns_per_rhs_eval"] if reg else None)
    step_ns = step_ns if step_ns is not None and step_ns > 0 else None
    if step_ns:
        limit["ns_per_rhs_eval_in_rk4_step"] = step_ns
        limit["time_over_floor_in_rk4_step"] = raw1["us_per_stride"] / (needed["rhs_evals_per_stride"] * step_ns * 1e-3)
        limit["time_over_floor_in_rk4_step_at_own_evals"] = raw1["us_per_stride"] / (
            raw1["rhs_evals_per_stride"] * step_ns * 1e-3
        )
    limit["time_over_floor"] = raw1["us_per_stride"] / limit["floor_us"]
    out["rhs_limit"] = limit

    # 5. Ratios and targets.
    t1, t2 = thr["batch_t1_n1024"], thr["batch_t2_n1024"]
    ratios: dict[str, Any] = {
        "threads_2_over_1_n1024": t2["strides_per_second"] / t1["strides_per_second"],
        "threads_2_over_1_n64": thr["batch_t2_n64"]["strides_per_second"] / thr["batch_t1_n64"]["strides_per_second"],
        "time_over_rhs_limit": limit["time_over_floor"],
        "time_over_rhs_limit_at_own_evals": limit["time_over_floor_at_own_evals"],
    }
    # Wrapper against raw batch at the same thread count; the target is judged on one thread, where the
    # wrapper's (serial) Python cost shows and the other load of a shared machine hits both alike.
    for name, prefix in (("vector_env", "vector_env"), ("sb3", "sb3_vec_env")):
        for t, raw in ((1, t1), (2, t2)):
            row = thr.get(f"{prefix}_t{t}_n{n_vec}", {})
            if row.get("available"):
                ratios[f"{name}_over_batch_t{t}_n1024"] = row["strides_per_second"] / raw["strides_per_second"]
    if "vector_env_over_batch_t1_n1024" in ratios:
        ratios["vector_env_over_batch_n1024"] = ratios["vector_env_over_batch_t1_n1024"]
    gm = thr.get("gym_make", {})
    call = out["batch_step_call_us"]
    if gm.get("available"):
        # The stride's own simulation: raw BatchSim(1) less its per-call cost (measured on a finished env);
        # env and raw steps alternate call by call (medians).
        pp = out["gym_make_paired"]
        python_layers = pp["env_us"] - pp["raw_us"]
        ratios["gym_make_overhead_us"] = python_layers + call
        ratios["gym_make_python_layers_us"] = python_layers
        ratios["gym_make_overhead_vs_batch_n1024_us"] = gm["us_per_stride"] - t1["us_per_stride"]
    sync = thr.get(f"sync_vector_env_n{n_sync}", {})
    if sync.get("available"):
        ratios["sync_vector_env_over_batch_t1_n64"] = (
            sync["strides_per_second"] / thr["batch_t1_n64"]["strides_per_second"]
        )
    if scipy.get("available"):
        m = {k: v for k, v in scipy["matched"].items() if v is not None}
        if m:
            method, best = min(m.items(), key=lambda kv: kv[1]["us_per_stride"])
            fastest = min(
                (r for r in rust_rows if r["map_error"] <= default["map_error"]), key=lambda r: r["us_per_stride"]
            )
            # Head to head, interleaved: the core at its defaults, the fastest core setting as accurate, and
            # SciPy at the matched tolerance, one core each.
            say("head to head: core vs SciPy at matched accuracy")
            h2h = head_to_head(sb, x, method, best["rtol"], fastest, rounds, block)
            scipy["head_to_head"] = h2h
            interp = best["us_per_stride_interpolated"] / best["us_per_stride"]
            ratios["scipy_matched"] = {"method": method, "rtol": best["rtol"], "map_error": best["map_error"]}
            ratios["batch_vs_scipy_per_core"] = h2h["scipy_us"] / h2h["core_us"]
            ratios["batch_vs_scipy_per_core_interpolated"] = interp * h2h["scipy_us"] / h2h["core_us"]
            ratios["fastest_rust_config_vs_scipy_per_core"] = {
                "setting": setting_label(fastest),
                "ratio": h2h["scipy_us"] / h2h["fastest_us"],
            }
            if not scipy["agrees"]:
                ratios["batch_vs_scipy_note"] = (
                    "the fixed points disagree beyond 1e-6: the speed ratio compares different models"
                )
    ratios["us_per_jogging_stride"] = t1["us_per_stride"]
    ratios["rhs_evals_per_jogging_stride"] = t1["rhs_evals_per_stride"]
    out["ratios"] = ratios
    out["targets"] = targets(ratios)
    out["load_average_end"] = load_average()
    out["other_load_cpus"] = whole.others()
    out["wall_seconds"] = time.perf_counter() - t_start
    return out


def targets(r: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    spec = [
        ("batch_vs_scipy_per_core", ">=", "raw batch (1 thread, N=1024) vs SciPy at matched accuracy, per core"),
        ("time_over_rhs_limit", "<=", "time per stride / (RHS evaluations the accuracy needs x ns per RHS)"),
        ("vector_env_over_batch_n1024", ">=", "Gymnasium vector env vs raw BatchSim, N=1024, 1 thread each"),
        ("threads_2_over_1_n1024", ">=", "raw BatchSim N=1024: 2 threads vs 1"),
        ("gym_make_overhead_us", "<=", "gymnasium.make env: us per step beyond the stride's simulation"),
        ("us_per_jogging_stride", "<=", "raw BatchSim N=1024, 1 thread: us per jogging stride"),
        ("rhs_evals_per_jogging_stride", "<=", "RHS evaluations per jogging stride at the defaults"),
    ]
    for key, op, what in spec:
        target = TARGETS[key]
        v = r.get(key)
        if v is None:
            rows.append({"name": key, "what": what, "target": f"{op} {target:g}", "measured": None, "met": None})
            continue
        met = v >= target if op == ">=" else v <= target
        by = v / target if op == ">=" else target / v if v > 0 else math.inf
        rows.append({"name": key, "what": what, "target": f"{op} {target:g}", "measured": v, "met": met, "factor": by})
    return rows


# -- text output -------------------------------------------------------------------------------------


def _f(v: Any, spec: str = ".3g") -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def format_report(r: dict) -> str:
    m = r["machine"]
    lines = [
        f"machine: {m['cpu_model']}, {m['logical_cpus']} logical CPUs ({m['usable_cpus']} usable), {m['platform']}",
        f"load average: {r['load_average_start']} at start, {r['load_average_end']} at end; other processes used "
        f"{_f(r['other_load_cpus'], '.2f')} CPUs on average ({_f(r['other_load_cpus_during_throughput'], '.2f')} "
        "during the throughput cases)",
        f"timing: {r['settings']['timing']} ({r['settings']['rounds']} rounds)",
        "",
        "== Throughput: jogging, defaults (one step = one stride of every env)",
        f"{'case':<34}{'N':>6}{'thr':>4}{'strides/s':>12}{'sim s/s':>10}{'us/stride':>11}"
        f"{'RHS/stride':>11}{'ns/RHS':>8}",
    ]
    for c in r["throughput"].values():
        if not c.get("available"):
            lines.append(f"{c['label']:<34}  not available ({c['reason']})")
            continue
        lines.append(
            f"{c['label']:<34}{c['num_envs']:>6}{c['threads']:>4}{c['strides_per_second']:>12.0f}"
            f"{c['sim_seconds_per_second']:>10.0f}{c['us_per_stride']:>11.1f}{c['rhs_evals_per_stride']:>11.0f}"
            f"{c['ns_per_rhs_eval_all_in']:>8.1f}"
        )
    sp = r["scipy"]
    if sp.get("available") and r["ratios"].get("scipy_matched"):
        sm = r["ratios"]["scipy_matched"]
        row = next(x for x in sp["rows"] if x["method"] == sm["method"] and x["rtol"] == sm["rtol"])
        us = sp["head_to_head"]["scipy_us"]
        lines.append(
            f"{'SciPy solve_ivp ' + sm['method'] + ' rtol ' + format(sm['rtol'], '.0e'):<34}{1:>6}{1:>4}"
            f"{1e6 / us:>12.0f}{row['sim_seconds_per_second'] * row['us_per_stride'] / us:>10.1f}{us:>11.1f}"
            f"{row['rhs_evals_per_stride']:>11}{us / row['rhs_evals_per_stride'] * 1e3:>8.0f}"
        )
    elif not sp.get("available"):
        lines.append(f"{'SciPy solve_ivp':<34}  not available ({sp.get('reason')})")
    acc = r["accuracy"]
    lines += [
        "",
        "== Accuracy vs speed: stride-map error at the jogging fixed point vs a tight run of the same code",
        f"{'implementation':<16}{'setting':<22}{'map error':>11}{'RHS/stride':>12}{'us/stride':>11}",
    ]
    for x in acc["rust"]:
        setting = setting_label(x) + (" (default)" if x is acc["default"] or x == acc["default"] else "")
        lines.append(
            f"{'core (1 thread)':<16}{setting:<22}{x['map_error']:>11.2e}{x['rhs_evals_per_stride']:>12.0f}"
            f"{x['us_per_stride']:>11.1f}"
        )
    if sp.get("available"):
        for x in sp["rows"]:
            setting = f"{x['method']} rtol {x['rtol']:.0e}"
            lines.append(
                f"{'SciPy':<16}{setting:<22}{x['map_error']:>11.2e}{x['rhs_evals_per_stride']:>12}"
                f"{x['us_per_stride']:>11.1f}"
            )
        lines += [
            "",
            f"== Agreement: jogging fixed point, core (defaults) vs SciPy (DOP853 rtol 1e-10): max difference "
            f"{sp['fixed_point_difference']:.2e} ({'agree' if sp['agrees'] else 'DISAGREE'}"
            f" to {sp['agreement_tolerance']:g});"
            f" tight references differ by {sp['reference_difference_to_rust']:.1e}",
        ]
    lim = r["rhs_limit"]
    lines += [
        "",
        "== RHS-evaluation limit (raw batch, 1 thread, N=1024)",
        f"ns per RHS evaluation: {_f(lim['ns_per_rhs_eval'], '.1f')} ({lim['ns_per_rhs_eval_source']})"
        + (f"; rk2/rk4 regression {lim['regression']['ns_per_rhs_eval']:.1f}" if lim["regression"] else ""),
        f"RHS evaluations per stride: {lim['rhs_evals_per_stride']:.0f} used (defaults), "
        f"{lim['rhs_evals_needed_per_stride']:.0f} needed for the same error "
        f"({setting_label(lim['needed_by'])})",
        f"time per stride {lim['us_per_stride']:.1f} us = {lim['time_over_floor']:.2f} x the floor "
        f"{lim['floor_us']:.1f} us ({lim['time_over_floor_at_own_evals']:.2f} x {lim['floor_us_at_own_evals']:.1f} us "
        f"at the evaluations used)",
        f"with the cost of an evaluation inside an RK4 step ({_f(lim.get('ns_per_rhs_eval_in_rk4_step'), '.1f')} ns):"
        f" {_f(lim.get('time_over_floor_in_rk4_step'), '.2f')} x"
        f" ({_f(lim.get('time_over_floor_in_rk4_step_at_own_evals'), '.2f')} x at the evaluations used)",
        "",
        "== Ratios (same run)",
    ]
    for k, v in r["ratios"].items():
        if isinstance(v, dict):
            v = ", ".join(f"{a}={b:.3g}" if isinstance(b, float) else f"{a}={b}" for a, b in v.items())
        elif isinstance(v, float):
            v = f"{v:.3g}"
        lines.append(f"  {k:<40}{v}")
    lines += [f"  {'batch_step_call_us':<40}{r['batch_step_call_us']:.3g}", "", "== Targets"]
    for t in r["targets"]:
        if t["measured"] is None:
            lines.append(f"  n/a   {t['name']:<30} target {t['target']:<8} (not measured)")
            continue
        verdict = "MET " if t["met"] else "MISS"
        lines.append(
            f"  {verdict}  {t['name']:<30} target {t['target']:<8} measured {t['measured']:.3g}"
            f"  ({'x' + format(t['factor'], '.2f') + ' of target' if not t['met'] else 'ok'})"
        )
    busy = r["other_load_cpus_during_throughput"]
    if busy is not None and busy > 0.2:
        lines.append(
            f"  note: other processes used {busy:.2f} CPUs during the throughput cases; the thread-scaling ratio"
            " is not meaningful on a busy machine (re-run when it is quiet)"
        )
    lines.append(f"\nwall time {r['wall_seconds']:.0f} s")
    return "\n".join(lines)
