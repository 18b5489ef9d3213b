"""Evaluation of a policy on RHexSLIP-v0: episodes on fixed seeds, per-episode metrics and their summary.

Protocol: ``n_episodes`` robots in one native vector env (autoreset off), env ``i`` reset with seed
``seed + i``, run for ``max_steps`` strides or until it falls. The target speed, the domain draw, the
starting state and the perturbation draws come from the env's own stream, so two policies evaluated on
the same seeds see the same targets, plants and starting states (perturbation draws are the same
stride for stride while both robots are alive).

Per episode:

- ``mean_speed``: mean of ``info["x_velocity"]`` (the stride's mean forward speed) over the strides
  after the first ``warmup`` (default 10; the episode starts in the jogging warm-up gait);
- ``speed_error``: mean of ``|x_velocity - target_speed|`` over the same strides; a robot that falls
  is scored over the strides it ran (its fall is counted in ``fell``);
- ``return``: sum of rewards; ``fell``: terminated (fall, impossible leg, divergence) before the limit;
- ``cot``: mean cost of transport over its strides;
- recovery: for each perturbed stride k (``info["perturbed"]``) with at least 3 unperturbed strides
  before it (after the warm-up), ``v_pre`` = their mean speed; the strides to recover are the smallest
  j >= 0 with ``|x_velocity[k + j] - v_pre| <= max(0.1 v_pre, 0.05 m/s)``. Events interrupted by
  another perturbation or by the episode's end before recovering are censored (counted in
  ``recovery_censored``); a fall before recovering counts in ``recovery_fell``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from rhex_gym.envs.vector import RHexSLIPVectorEnv

WARMUP = 10
RECOVERY_REL_TOL = 0.10
RECOVERY_ABS_TOL = 0.05
PRE_STRIDES = 3


def run_episodes(
    policy: Callable[[np.ndarray], np.ndarray],
    env_kwargs: Mapping[str, Any],
    n_episodes: int = 32,
    seed: int = 0,
    max_steps: int = 200,
    num_threads: int | None = 1,
) -> dict[str, np.ndarray]:
    """Runs ``n_episodes`` episodes; returns per-stride arrays ``(max_steps, n)`` (NaN after the end)
    for ``x_velocity``, ``reward``, ``cot``, ``perturbed``, plus ``target`` (n,), ``fell`` (n,) and
    ``length`` (n,)."""
    env = RHexSLIPVectorEnv(
        num_envs=n_episodes,
        max_episode_steps=max_steps,
        autoreset_mode=AutoresetMode.DISABLED,
        num_threads=num_threads,
        **env_kwargs,
    )
    obs, _ = env.reset(seed=seed)
    n = n_episodes
    target = obs[:, list(env.obs_names).index("target_speed")].astype(np.float64)
    shape = (max_steps, n)
    v = np.full(shape, np.nan)
    rew = np.full(shape, np.nan)
    cot = np.full(shape, np.nan)
    pert = np.zeros(shape, dtype=bool)
    alive = np.ones(n, dtype=bool)
    fell = np.zeros(n, dtype=bool)
    length = np.zeros(n, dtype=np.int64)
    for k in range(max_steps):
        actions = policy(obs)
        obs, reward, term, trunc, info = env.step(actions)
        v[k, alive] = info["x_velocity"][alive]
        rew[k, alive] = reward[alive]
        cot[k, alive] = info["cost_of_transport"][alive]
        pert[k, alive] = info["perturbed"][alive] > 0.5
        length[alive] += 1
        fell |= alive & term
        alive &= ~(term | trunc)
        if not alive.any():
            break
    env.close()
    return {"x_velocity": v, "reward": rew, "cot": cot, "perturbed": pert, "target": target, "fell": fell,
            "length": length}


def recovery_events(v: np.ndarray, pert: np.ndarray, fell: bool, warmup: int = WARMUP) -> list[dict]:
    """Recovery events of one episode (``v``, ``pert``: per-stride arrays, NaN after the end)."""
    out = []
    n = int(np.sum(~np.isnan(v)))
    for k in np.flatnonzero(pert[:n]):
        k = int(k)
        lo = k - PRE_STRIDES
        if lo < warmup or pert[lo:k].any():
            continue
        v_pre = float(np.mean(v[lo:k]))
        tol = max(RECOVERY_REL_TOL * abs(v_pre), RECOVERY_ABS_TOL)
        strides = None
        outcome = "censored"
        for j in range(0, n - k):
            if j > 0 and pert[k + j]:
                break  # another perturbation first
            if abs(v[k + j] - v_pre) <= tol:
                strides, outcome = j, "recovered"
                break
        else:
            if fell:
                outcome = "fell"
        out.append({"stride": k, "v_pre": v_pre, "strides": strides, "outcome": outcome})
    return out


def episode_metrics(res: Mapping[str, np.ndarray], warmup: int = WARMUP) -> list[dict[str, Any]]:
    rows = []
    v, n = res["x_velocity"], len(res["target"])
    for i in range(n):
        vi = v[:, i]
        steady = vi[warmup:]
        steady = steady[~np.isnan(steady)]
        if steady.size == 0:  # fell during the warm-up: score the strides it ran
            steady = vi[~np.isnan(vi)]
        tgt = float(res["target"][i])
        ev = recovery_events(vi, res["perturbed"][:, i], bool(res["fell"][i]), warmup)
        rows.append({
            "target": tgt,
            "mean_speed": float(np.mean(steady)) if steady.size else math.nan,
            "speed_error": float(np.mean(np.abs(steady - tgt))) if steady.size else math.nan,
            "return": float(np.nansum(res["reward"][:, i])),
            "fell": bool(res["fell"][i]),
            "length": int(res["length"][i]),
            "cot": float(np.nanmean(res["cot"][:, i])) if res["length"][i] else math.nan,
            "recovery": ev,
        })
    return rows


def _mean(xs):
    xs = [x for x in xs if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return float(np.mean(xs)) if xs else None


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over episodes (and over recovery events)."""
    events = [e for r in rows for e in r["recovery"]]
    rec = [e["strides"] for e in events if e["outcome"] == "recovered"]
    return {
        "episodes": len(rows),
        "mean_speed": _mean([r["mean_speed"] for r in rows]),
        "speed_error": _mean([r["speed_error"] for r in rows]),
        "return": _mean([r["return"] for r in rows]),
        "falls": int(sum(r["fell"] for r in rows)),
        "fall_rate": float(np.mean([r["fell"] for r in rows])) if rows else None,
        "mean_length": _mean([float(r["length"]) for r in rows]),
        "cot": _mean([r["cot"] for r in rows]),
        "recovery_strides": _mean([float(x) for x in rec]),
        "recovery_events": len(events),
        "recovered": len(rec),
        "recovery_fell": sum(e["outcome"] == "fell" for e in events),
        "recovery_censored": sum(e["outcome"] == "censored" for e in events),
    }


def evaluate(policy, env_kwargs, n_episodes=32, seed=0, max_steps=200, num_threads=1, warmup=WARMUP):
    """``(summary, per-episode rows)`` of a policy under one condition."""
    res = run_episodes(policy, env_kwargs, n_episodes, seed, max_steps, num_threads)
    rows = episode_metrics(res, warmup)
    return summarise(rows), rows
