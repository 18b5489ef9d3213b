"""Eigenvalues of the closed-loop stride map of policy + plant, by finite differences at its periodic gait.

The closed-loop stride map is ``x_{k+1} = F(x_k, pi(obs(x_k)))`` on the stride-boundary section (the end
of tripod 1's slow sweep, where one env step ends). Its state is taken as

- the body and contacts at the boundary: ``z``, ``vy``, ``vz`` and each stance foot minus the COM (``y``
  itself is irrelevant: only foot offsets matter), from ``BatchSim.get_state`` in float64;
- the gait in force, i.e. the previous action (tripod 1 runs on it until this boundary), and the gait before
  it, the action two strides back (tripod 2 takes a gait half a period after tripod 1, so its recirculation
  at this boundary starts where its sweep under that gait ended, and on the walking branch its sweep at the
  coming touchdown runs on it), as the float64 physical parameters that were applied (named as the
  observation names them: ``t_c``... and ``prev_t_c``...);
- what the policy sees of the previous stride and the plant does not (``td_speed``, ``td_heading``,
  ``td_phase``, ``td_height`` from ``info`` in float64, ``td_other_foot`` from the observation,
  ``stride_mean_speed``, ``stride_duration``).

Coordinates that no perturbation moves (a flight foot's offset, ...) are dropped. Robots are settled with
the deterministic policy for ``settle`` strides with perturbations off and the nominal plant, and the period
p (1..``max_period``) of the gait is detected. Then the state at a boundary is perturbed, +-h, in each of
these directions: the action two strides earlier (each of its six entries), the body (``set_state`` of z, vy,
vz, y) one stride earlier, the previous action (each of its six entries, one stride earlier), the body at
that boundary, and each observed memory entry (policy input only). The p-stride map's Jacobian J is the
least-squares solution of ``dX_{k+p} = J dX_k`` over these central differences (more directions than
coordinates). Its eigenvalues are those of the closed loop.

For an open-loop policy J is block triangular: the memory columns and the action rows are zero, so its
nonzero eigenvalues are those of the plant's boundary map, which is conjugate to the touchdown map of
``rhex-gym analyze`` (same eigenvalues; a boundary in double stance has one more coordinate than the image
of the map, which gives one more zero eigenvalue). ``tests/test_train.py`` checks this for the gaits.

The plant's state at a boundary is complete with these coordinates near a periodic gait: the clock there
follows from the last two actions and the boundary time (docs/STRIDE_CONTROL.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from rhex_gym.envs import spaces as rspaces
from rhex_gym.envs.vector import RHexSLIPVectorEnv

OBS = {n: i for i, n in enumerate(rspaces.BatchSim.obs_names)}
MEMORY = ("td_speed", "td_heading", "td_phase", "td_height", "td_other_foot", "stride_mean_speed", "stride_duration")
INFO_MEMORY = {"td_speed": "td_speed", "td_heading": "td_heading", "td_phase": "td_phase", "td_height": "td_height",
               "stride_mean_speed": "x_velocity", "stride_duration": "stride_duration"}
GAIT = tuple(rspaces.ACTION_NAMES)
PREV_GAIT = tuple(f"prev_{n}" for n in rspaces.ACTION_NAMES)
COORDS = ("z", "vy", "vz", "foot_1", "foot_2", *MEMORY, *GAIT, *PREV_GAIT)
BODY = ("z", "vy", "vz", "y")


def _coords(env, info, obs, gaits, prev_gaits) -> np.ndarray:
    """Closed-loop state of every env, (N, len(COORDS)), float64: ``gaits`` is the gait in force (the last
    action, physical), ``prev_gaits`` the one before it."""
    st = env.sim.get_state()
    n = env.num_envs
    x = np.empty((n, len(COORDS)))
    x[:, 0], x[:, 1], x[:, 2] = st["z"], st["vy"], st["vz"]
    x[:, 3] = np.where(st["stance"][:, 0] > 0.5, st["foot"][:, 0], 0.0)
    x[:, 4] = np.where(st["stance"][:, 1] > 0.5, st["foot"][:, 1], 0.0)
    for j, name in enumerate(MEMORY):
        x[:, 5 + j] = info[INFO_MEMORY[name]] if name in INFO_MEMORY else obs[:, OBS[name]].astype(np.float64)
    g = 5 + len(MEMORY)
    x[:, g:g + 6] = gaits
    x[:, g + 6:] = prev_gaits
    return x


def _obs_of_state(env, obs) -> np.ndarray:
    """The observation after ``set_state``: its boundary-state entries recomputed from the core's state."""
    st = env.sim.get_state()
    o = obs.copy()
    o[:, OBS["vy"]], o[:, OBS["vz"]], o[:, OBS["z"]] = st["vy"], st["vz"], st["z"]
    o[:, OBS["foot_1"]] = np.where(st["stance"][:, 0] > 0.5, st["foot"][:, 0], 0.0)
    o[:, OBS["foot_2"]] = np.where(st["stance"][:, 1] > 0.5, st["foot"][:, 1], 0.0)
    return o


def _directions():
    """(kind, which) of every perturbation direction."""
    d = [("action_prev2", i) for i in range(6)]
    d += [("body_prev", b) for b in BODY]
    d += [("action_prev", i) for i in range(6)]
    d += [("body", b) for b in BODY]
    d += [("memory", m) for m in MEMORY]
    return d


def _jacobian(policy, env_kwargs, settle, max_period, h, seed, num_threads):
    dirs = _directions()
    m = len(dirs)
    n = 1 + 2 * m
    # A finite-difference Jacobian amplifies the stride's integration error by 1/h: it is an analysis, so it
    # runs in the analysis tier unless the caller names one (the env tier's 1e-8 moved an eigenvalue 5e-5).
    env_kwargs = {"numerics": "analysis", **env_kwargs}
    env = RHexSLIPVectorEnv(num_envs=n, max_episode_steps=None, autoreset_mode=AutoresetMode.DISABLED,
                            num_threads=num_threads, **env_kwargs)
    low, high = rspaces.action_bounds(env.action_bounds)
    obs, info = env.reset(seed=[seed] * n)
    hist = []
    # The gait in force after reset is the warm-up gait, which the observation reports.
    g_prev = np.tile(obs[:1, [OBS[name] for name in GAIT]].astype(np.float64), (n, 1))
    for _ in range(settle):
        a = np.tile(np.asarray(policy(obs[:1]), dtype=np.float64), (n, 1))  # identical robots: one action
        obs, _, term, trunc, info = env.step(a)
        if term[0]:
            return {"error": f"the policy fell while settling (reason {info['reason'][0]:.0f})"}
        g = rspaces.action_to_physical(a, (low, high))
        hist.append(_coords(env, info, obs, g, g_prev)[0])
        g_prev = g
    hist_a = np.array(hist)
    # An open-loop gait converges to rounding; a policy sees float32 observations, which leave a floor.
    period_tol = 1e-7 if getattr(policy, "open_loop", False) else 1e-5
    scale = np.maximum(np.abs(hist_a[-1]), 1e-3)
    period, residual = None, None
    for p in range(1, max_period + 1):
        r = float(np.max(np.abs(hist_a[-1] - hist_a[-1 - p]) / scale))
        if p == 1:
            residual = r
        if r < period_tol:
            period, residual = p, r
            break
    p = period or 1
    sign = np.array([0.0] + [s for _ in range(m) for s in (+1.0, -1.0)])
    which = [None] + [d for d in dirs for _ in (0, 1)]
    # Stride k-2: the action two strides early.
    a = np.tile(np.asarray(policy(obs[:1]), dtype=np.float64)[0], (n, 1))
    for i in range(1, n):
        kind, w = which[i]
        if kind == "action_prev2":
            a[i, w] += sign[i] * h
    gaits_prev2 = rspaces.action_to_physical(a, (low, high))
    obs, _, term, _, info = env.step(a)
    if term.any():
        return {"error": "a perturbed robot fell: use a smaller step h"}
    # Stride k-1: body perturbations one stride early, previous-action perturbations (the nominal action
    # of the unperturbed robot for every robot).
    a_nom = np.asarray(policy(obs[:1]), dtype=np.float64)[0]
    a = np.tile(a_nom, (n, 1))
    st = env.sim.get_state()
    for i in range(1, n):
        kind, w = which[i]
        if kind == "body_prev":
            env.sim.set_state(i, {w: float(st[w][i]) + sign[i] * h})
        elif kind == "action_prev":
            a[i, w] += sign[i] * h
    obs = _obs_of_state(env, obs)
    gaits_prev = rspaces.action_to_physical(a, (low, high))
    obs, _, term, _, info = env.step(a)
    stance0 = env.sim.get_state()["stance"].copy()
    # Boundary k: body perturbations, memory perturbations (policy input only).
    st = env.sim.get_state()
    for i in range(1, n):
        kind, w = which[i]
        if kind == "body":
            env.sim.set_state(i, {w: float(st[w][i]) + sign[i] * h})
    obs = _obs_of_state(env, obs)
    x0 = _coords(env, info, obs, gaits_prev, gaits_prev2)
    fed = obs.copy()
    for i in range(1, n):
        kind, w = which[i]
        if kind == "memory":
            j = 5 + MEMORY.index(w)
            fed[i, OBS[w]] = np.float32(fed[i, OBS[w]] + sign[i] * h)
            x0[i, j] += sign[i] * h
    stance_k = env.sim.get_state()["stance"].copy()
    o = fed
    g, g_prev = gaits_prev, gaits_prev2
    for _ in range(p):
        a = np.asarray(policy(o), dtype=np.float64)
        o, _, term, _, info = env.step(a)
        if term.any():
            return {"error": "a perturbed robot fell: use a smaller step h"}
        g, g_prev = rspaces.action_to_physical(a, (low, high)), g
    x1 = _coords(env, info, o, g, g_prev)
    stance_1 = env.sim.get_state()["stance"]
    contact_changed = bool((stance_k != stance_k[0]).any() or (stance_1 != stance_1[0]).any()
                           or (stance0 != stance0[0]).any())
    d0 = (x0[1::2] - x0[2::2]) / 2.0  # (m, coords)
    d1 = (x1[1::2] - x1[2::2]) / 2.0
    keep = (np.abs(d0).max(axis=0) > 1e-3 * h) | (np.abs(d1).max(axis=0) > 1e-3 * h)
    d0, d1 = d0[:, keep], d1[:, keep]
    # J d0_j = d1_j for every direction j: J = D1 D0^+ with columns as directions.
    rank = int(np.linalg.matrix_rank(d0.T, tol=1e-6 * h))
    jac = d1.T @ np.linalg.pinv(d0.T, rcond=1e-8)
    env.close()
    return {
        "jacobian": jac,
        "coords": [c for c, k in zip(COORDS, keep) if k],
        "rank": rank,
        "period": period,
        "residual": residual,
        "fixed_point": hist_a[-1],
        "contact_changed": contact_changed,
    }


def _sorted_eig(jac):
    ev = np.linalg.eigvals(jac)
    return ev[np.argsort(-np.abs(ev), kind="stable")]


def closed_loop_eigenvalues(policy, env_kwargs: dict[str, Any] | None = None, settle: int = 300, max_period: int = 8,
                            h: float | None = None, seed: int = 0, num_threads: int | None = 1,
                            tol: float = 1e-4) -> dict[str, Any]:
    """Eigenvalues of the (p-stride) closed-loop map at the policy's periodic gait.

    ``env_kwargs`` should be a nominal task with a fixed ``target_speed`` (perturbations off); the default is
    the paper's plant at 0.55 m/s. ``h`` defaults to 1e-6 for an open-loop policy and 1e-4 otherwise (the
    policy sees float32 observations). Returns ``eigenvalues`` ([re, im], largest first), ``eigenvalues_abs``,
    ``nontrivial_abs`` (those above ``tol``), ``precision`` (largest change of the nontrivial ones when
    the step is halved) and ``precision_abs`` (that change for each), ``period``, ``residual``, ``coords``,
    ``rank`` and ``stable``.
    """
    kw = {"target_speed": 0.55, **(env_kwargs or {})}
    kw["perturbation_probability"] = 0.0
    if h is None:
        h = 1e-6 if getattr(policy, "open_loop", False) else 1e-4
    r1 = _jacobian(policy, kw, settle, max_period, h, seed, num_threads)
    if "error" in r1:
        return {"error": r1["error"], "period": None}
    r2 = _jacobian(policy, kw, settle, max_period, h / 2, seed, num_threads)
    e1, e2 = _sorted_eig(r1["jacobian"]), _sorted_eig(r2["jacobian"])
    nontriv = [float(abs(v)) for v in e1 if abs(v) > tol]
    k = len(nontriv)
    each = [float(abs(abs(a) - abs(b))) for a, b in zip(e1[:k], e2[:k])] if "jacobian" in r2 else None
    prec = max(each) if each else None
    return {
        # Without a periodic gait (period None) the linearisation is at a point of a non-periodic orbit:
        # its eigenvalues say nothing about stability and are reported for completeness only.
        "periodic": r1["period"] is not None,
        "period": r1["period"],
        "residual": r1["residual"],
        "h": h,
        "coords": r1["coords"],
        "rank": r1["rank"],
        "contact_changed": r1["contact_changed"],
        "eigenvalues": [[float(v.real), float(v.imag)] for v in e1],
        "eigenvalues_abs": [float(abs(v)) for v in e1],
        "nontrivial_abs": nontriv,
        "precision": prec,
        # Per nontrivial eigenvalue, largest first: the slow modes are measured far better than the fast.
        "precision_abs": each,
        "stable": bool(abs(e1[0]) < 1.0) if len(e1) and r1["period"] is not None else None,
        "fixed_point": dict(zip(COORDS, map(float, r1["fixed_point"]))),
    }
