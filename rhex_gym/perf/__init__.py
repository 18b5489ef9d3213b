"""The speed benchmark behind ``rhex-gym perf`` (alias ``rhex-gym bench``), measured side by side in one
run and reported as ratios (docs/BENCHMARKS.md). ``run`` measures, ``format_report`` prints.

Two parts, each selectable: the *stride* part (strides per second of the core and of every wrapper on
the jogging gait, and of the same model in SciPy at matched accuracy) and the *workload* part (what
training spends: PPO with ``configs/ppo.yaml`` against a zero-cost VecEnv, the stride's cost under the
actions a learning policy sends, resets). Cases are timed in interleaved rounds (each round times every
case once) and the best round of each is kept: the machine's other load hits the cases alike, and the
ratios are what the targets are about.

Modules: ``machine`` (the machine and its other load), ``timing`` (cases and rounds), ``cases`` (the
jogging throughput cases), ``accuracy`` (map error against speed), ``scipy_ref`` (the SciPy reference),
``workload`` (the training workload), ``report`` (targets and text), ``run`` (the sections in order).
"""

from rhex_gym.perf.accuracy import plant_of, rust_map, rust_sweep, setting_label
from rhex_gym.perf.cases import JOGGING, NO_LIMIT, START, batch_case, call_overhead_us
from rhex_gym.perf.machine import CpuMeter, load_average, machine
from rhex_gym.perf.report import TARGETS, format_report, targets
from rhex_gym.perf.run import run
from rhex_gym.perf.scipy_ref import find_reference, load_scipy_bench
from rhex_gym.perf.timing import Case, run_rounds

__all__ = [
    "JOGGING",
    "NO_LIMIT",
    "START",
    "TARGETS",
    "Case",
    "CpuMeter",
    "batch_case",
    "call_overhead_us",
    "find_reference",
    "format_report",
    "load_average",
    "load_scipy_bench",
    "machine",
    "plant_of",
    "run",
    "run_rounds",
    "rust_map",
    "rust_sweep",
    "setting_label",
    "targets",
]
