"""Trained (or linear) policies against the best open-loop gait on the same seeds and conditions, and the
closed-loop stride-map eigenvalues of policy + plant beside the open-loop gait's: the work of
``rhex-gym evaluate``, callable from Python.

A model spec is a run directory of ``rhex-gym train`` (its last checkpoint), of ``examples/rllib_ppo.py``
(its RLlib checkpoint), ``gait:NAME`` for a Table 3 gait as an open-loop policy, or ``control:lqr`` /
``control:library``."""

from __future__ import annotations

import math
import pathlib
import sys

from rhex_gym import ConfigError
from rhex_gym.rl.config import CONDITIONS

METRICS = ("mean_speed", "speed_error", "return", "fall_rate", "recovery_strides", "cot")


def load_model(spec: str):
    """``(policy, info)`` for a MODEL argument."""
    from rhex_gym.rl.policies import ConstantGait

    if spec.startswith("gait:"):
        pol = ConstantGait(spec[5:])
        return pol, {"kind": "open_loop", "gait": spec[5:], "env_kwargs": {}, "domain": None}
    if spec.startswith("control:") or spec == "lqr":
        from rhex_gym.rl.policies import from_spec

        pol = from_spec(spec)
        return pol, {"kind": "linear" if not pol.open_loop else "open_loop", "spec": spec, "env_kwargs": {},
                     "domain": None}
    run = pathlib.Path(spec)
    if (run / "rllib_run.json").exists():  # an RLlib checkpoint (examples/rllib_ppo.py)
        from rhex_gym.rllib import load_run

        return load_run(run)
    if not (run / "checkpoint.json").exists():
        raise ConfigError(f"{spec}: neither gait:NAME nor a run directory with checkpoint.json")
    try:
        import torch
    except ImportError:
        raise ConfigError("evaluating a trained model needs the sb3 extra: pip install 'rhex-gym[sb3]'") from None
    from rhex_gym.rl import checkpoint as ck
    from rhex_gym.rl.config import CONDITIONS as ALL_CONDITIONS
    from rhex_gym.rl.config import DOMAIN_KEYS, PERTURBATION_KEYS, ROUGH_KEYS
    from rhex_gym.rl.policies import SB3Policy
    from rhex_gym.rl.training import run_config

    torch.set_num_threads(1)
    model, vecnorm, rec = ck.load_policy(run)
    cfg = run_config(run)
    # The task of training without its condition: evaluation sets the condition.
    skip = (*DOMAIN_KEYS, *PERTURBATION_KEYS, *ROUGH_KEYS)
    env_kwargs = {k: v for k, v in cfg.env_kwargs.items() if k not in skip}
    dom = (cfg.raw.get("rhex_gym") or {}).get("domain")
    assert cfg.condition in ALL_CONDITIONS
    info = {"kind": "sb3", "run": str(run), "num_timesteps": rec["num_timesteps"], "seed": rec.get("seed"),
            "algo": rec.get("algo"), "env_kwargs": env_kwargs, "domain": str(run / dom) if dom else None,
            "wall_time_s": rec.get("wall_time_s")}
    pol = SB3Policy(model, vecnorm, name=f"{rec.get('algo', 'ppo')}[{run.name}]")
    if cfg.residual is not None:
        from rhex_gym.rl.policies import from_spec
        from rhex_gym.rl.residual import ResidualPolicy

        info["residual"] = cfg.residual
        base = from_spec(cfg.residual["base"])
        pol = ResidualPolicy(base, pol, cfg.residual["scale"], name=f"{pol.name}+{base.name}")
    return pol, info


def task_for(env_kwargs, target):
    """Task kwargs of the comparison: the run's (reward weights, ...) with the target range."""
    kw = {k: v for k, v in env_kwargs.items() if k != "target_speed"}
    kw["target_speed"] = target
    return kw


def mean_spread(values):
    xs = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    if not xs:
        return None, None
    m = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1)) if len(xs) > 1 else 0.0
    return m, sd


def paired(a, b):
    """Fraction of the episodes in which ``b`` fell that ``a`` survived (None if ``b`` never fell)."""
    idx = [i for i, f in enumerate(b["fell_by_episode"]) if f]
    return sum(not a["fell_by_episode"][i] for i in idx) / len(idx) if idx else None


def load_models(specs) -> list[tuple[str, object, dict]]:
    """``(spec, policy, info)`` for each model spec."""
    return [(spec, *load_model(spec)) for spec in specs]


def check_conditions(conditions) -> list[str]:
    bad = [c for c in conditions if c not in CONDITIONS]
    if bad:
        raise ConfigError(f"unknown conditions {bad}; allowed: {', '.join(CONDITIONS)}")
    return list(conditions)


def compare(models, conditions, target, domain, episodes: int, strides: int, seed: int, threads: int = 1,
            progress: bool = True) -> tuple[object, list[dict], dict]:
    """``(schedule, rows, summary)``: each model (``(spec, policy, info)`` of :func:`load_models`) and the best
    open-loop gait schedule for ``target`` evaluated in each condition on the same seeds; ``summary``
    per condition: mean and spread across the models, the best gait's values and the paired fall
    comparison."""
    from tqdm import tqdm

    from rhex_gym.rl import eval as E
    from rhex_gym.rl.baselines import best_schedule, measure_gait_speeds
    from rhex_gym.rl.config import condition_kwargs
    from rhex_gym.rl.policies import TABLE3_GAITS

    check_conditions(conditions)
    info0 = models[0][2]
    task = task_for(info0["env_kwargs"], target)
    nominal = measure_gait_speeds(TABLE3_GAITS, episodes, strides, seed, target, threads)
    schedule = best_schedule(nominal)
    bar = tqdm(total=len(conditions) * (len(models) + 1), desc="evaluate", unit="run", file=sys.stderr,
               disable=not progress, dynamic_ncols=True)
    rows = []
    for c in conditions:
        kw = {**task, **condition_kwargs(domain, c)}
        s, ep = E.evaluate(schedule, kw, episodes, seed, strides, threads)
        rows.append({"policy": "best_gait", "condition": c, **s, "fell_by_episode": [e["fell"] for e in ep]})
        bar.update()
        for spec, pol, _inf in models:
            s, ep = E.evaluate(pol, {**kw, **getattr(pol, "start_kwargs", {})}, episodes, seed, strides, threads)
            rows.append({"policy": pol.name, "condition": c, "model": spec, **s,
                         "fell_by_episode": [e["fell"] for e in ep]})
            bar.update()
    bar.close()
    summary = {}
    for c in conditions:
        pol_rows = [r for r in rows if r["condition"] == c and r["policy"] != "best_gait"]
        gait_row = next(r for r in rows if r["condition"] == c and r["policy"] == "best_gait")
        summary[c] = {
            "policy": {m: mean_spread([r[m] for r in pol_rows]) for m in METRICS},
            "best_gait": {m: (gait_row[m], 0.0) for m in METRICS},
            "per_model": {r["model"]: {m: r[m] for m in METRICS} for r in pol_rows},
            # Paired on the same seeds: of the episodes in which the best gait fell, the fraction the policy
            # survived (and the reverse), per model.
            "survived_where_gait_fell": mean_spread([paired(r, gait_row) for r in pol_rows]),
            "fell_where_gait_survived": mean_spread([paired(gait_row, r) for r in pol_rows]),
        }
    return schedule, rows, summary


def eigen_comparison(models, schedule, targets, threads: int = 1) -> list[dict]:
    """Per target speed and model: the closed-loop stride-map eigenvalues of policy + plant, beside the
    open-loop gait's, ``rhex-gym analyze``'s and, for a linear design, its prediction eig(A - B K)."""
    from rhex_gym import analysis
    from rhex_gym.rl.eigen import closed_loop_eigenvalues
    from rhex_gym.rl.policies import ConstantGait

    info0 = models[0][2]
    eig = []
    for t in targets:
        gait = schedule.gait_for(t)
        gp = ConstantGait(gait)
        ol = closed_loop_eigenvalues(gp, {**task_for(info0["env_kwargs"], t), **gp.start_kwargs}, num_threads=threads)
        an = analysis.analyze(gait)["eigenvalues_abs"]
        for _spec, pol, _inf in models:
            cl = closed_loop_eigenvalues(pol, {**task_for(_inf["env_kwargs"], t), **getattr(pol, "start_kwargs", {})},
                                         num_threads=threads)
            e = {"target": t, "policy": pol.name, "gait": gait, "closed_loop": cl, "open_loop": ol, "analyze_abs": an}
            if hasattr(pol, "design_for") and not pol.open_loop:
                # The linear design's prediction, eig(A - B K) of the augmented map at the scheduled gait.
                d = pol.design_for(t)
                e["predicted_abs"] = sorted((math.hypot(*c) for c in d["closed_loop"]), reverse=True)
                e["design_speed"] = d["speed"]
            eig.append(e)
    return eig
