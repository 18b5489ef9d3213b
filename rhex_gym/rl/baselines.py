"""The open-loop baselines on RHexSLIP-v0 (the work of ``rhex-gym baselines``, callable from Python):
each Table 3 gait as a constant action, the best of them per target speed, and a random policy, under
the conditions of :mod:`rhex_gym.rl.config` (nominal, perturbed, perturbed_dr, strong, rough)."""

from __future__ import annotations

import math
import pathlib
import sys


def domain_path(arg: str | None) -> str | None:
    if arg:
        return arg
    p = pathlib.Path("configs/domain_default.yaml")
    return str(p) if p.exists() else None


def parse_range(text: str) -> tuple[float, float]:
    from rhex_gym import ConfigError

    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise ConfigError(f"target speed range {text!r} must be lo:hi, e.g. 0.3:0.7") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
        raise ConfigError(f"target speed range {text!r}: need 0 <= lo <= hi")
    return lo, hi


def measure_gait_speeds(gaits, episodes: int, strides: int, seed: int, target, threads) -> dict[str, dict]:
    """Nominal mean speed and falls of each gait (the data the best-gait schedule chooses from)."""
    from rhex_gym.rl import eval as E
    from rhex_gym.rl.policies import ConstantGait

    out = {}
    for g in gaits:
        pol = ConstantGait(g)
        s, _ = E.evaluate(pol, {"target_speed": target, **pol.start_kwargs}, episodes, seed, strides, threads)
        out[g] = s
    return out


def best_schedule(nominal: dict[str, dict]):
    """The gait schedule over the gaits that run nominally (no falls) with their measured speeds."""
    from rhex_gym.rl.policies import GaitSchedule

    ok = {g: s["mean_speed"] for g, s in nominal.items() if s["falls"] == 0 and s["mean_speed"] is not None}
    if not ok:
        ok = {g: s["mean_speed"] for g, s in nominal.items() if s["mean_speed"] is not None}
    return GaitSchedule(ok)


def run(conditions, domain, episodes, strides, seed, target, threads, progress=True, extra_policies=()):
    """Results: ``{"rows": [{policy, condition, **summary}], "schedule": {...}}``."""
    from tqdm import tqdm

    from rhex_gym.rl import eval as E
    from rhex_gym.rl.config import condition_kwargs
    from rhex_gym.rl.policies import TABLE3_GAITS, ConstantGait, RandomPolicy

    policies = [ConstantGait(g) for g in TABLE3_GAITS]
    total = len(conditions) * (len(policies) + 2 + len(extra_policies))
    bar = tqdm(total=total, desc="baselines", unit="run", file=sys.stderr, disable=not progress, dynamic_ncols=True)
    rows = []
    nominal: dict[str, dict] = {}
    schedule = None
    for cond in conditions:
        kw = {**condition_kwargs(domain, cond), "target_speed": target}
        for pol in policies:
            s, _ = E.evaluate(pol, {**kw, **pol.start_kwargs}, episodes, seed, strides, threads)
            rows.append({"policy": pol.name, "condition": cond, **s})
            if cond == "nominal":
                nominal[pol.name] = s
            bar.update()
        if schedule is None:
            if not nominal:  # nominal not among the conditions: measure the gait speeds nominally
                nominal = measure_gait_speeds(TABLE3_GAITS, episodes, strides, seed, target, threads)
            schedule = best_schedule(nominal)
        for pol in [schedule, RandomPolicy(seed), *extra_policies]:
            s, _ = E.evaluate(pol, kw, episodes, seed, strides, threads)
            rows.append({"policy": pol.name, "condition": cond, **s})
            bar.update()
    bar.close()
    sched = {"gaits": dict(zip(schedule.names, schedule.speeds.tolist())),
             "by_target": {f"{t:.2f}": schedule.gait_for(t) for t in _grid(target)}}
    return {"rows": rows, "schedule": sched}


def _grid(target):
    lo, hi = target
    return [lo + (hi - lo) * i / 6 for i in range(7)] if hi > lo else [lo]
