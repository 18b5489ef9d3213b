"""The training workload: where a user's time goes when they train, rather than the converged jogging
stride. Three measurements, each in one run so that their ratios hold on a noisy machine:

- ``ppo``: PPO with ``configs/ppo.yaml``'s settings (the env stack ``rhex-gym train`` builds, torch on
  one thread) beside the same PPO on a zero-cost VecEnv of the same spaces (zeros, a fixed episode
  length): the env's share of PPO's wall time and the training strides/s. Skipped when SB3 is absent.
- ``actions``: us, RHS evaluations and events per stride by action distribution (uniform over the
  action box, its centre, each Table 3 gait held, a trained run's policy), at two batch sizes, through
  the raw BatchSim (resetting ended envs itself, as a user loop would), the Gymnasium vector env and
  the SB3 VecEnv; one thread each. Only the env's step is timed, not the choice of the actions.
- ``reset``: the cost of a reset of every env against a stride, and of steps in which every env ends
  and is reset (episodes of one stride) against steps in which none does.
"""

from __future__ import annotations

import math
import pathlib
import time
from collections.abc import Callable
from typing import Any

import numpy as np

Say = Callable[[str], None]
PAPER_GAITS = ("slow_walking", "medium_walking", "jogging", "running")
PPO_CONFIG = pathlib.Path("configs") / "ppo.yaml"
MAX_EPISODE_STEPS = 200


def _now() -> float:
    """CPU time of the calling thread. Every case here runs on one thread, and the core's batch of one
    thread runs on the caller's thread (no pool), so this is the work done, whatever the other load of
    a shared machine preempts: wall time there measures the neighbours."""
    return time.thread_time()


def _process_cpu() -> float:
    """CPU time of the process (PPO: torch on one thread, its other threads idle), beside the wall time."""
    return time.process_time()


# -- action distributions -----------------------------------------------------------------------------


class Actions:
    """Normalised actions ``(N, 6)`` for a step, given the observation: a named distribution."""

    def __init__(self, name: str, n: int, choose: Callable[[np.ndarray], np.ndarray]):
        self.name, self.n, self._choose = name, n, choose

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self._choose(obs)


def distributions(n: int, seed: int, policy: Any | None) -> list[Callable[[], Actions]]:
    """Makers of each distribution for ``n`` envs (each with its own seeded stream)."""
    from rhex_gym.envs import spaces as rspaces

    def uniform() -> Actions:
        rng = np.random.default_rng(seed)
        return Actions("uniform", n, lambda obs: rng.uniform(-1.0, 1.0, (n, 6)))

    def centre() -> Actions:
        a = np.zeros((n, 6))
        return Actions("centre", n, lambda obs: a)

    def gait(name: str) -> Callable[[], Actions]:
        def make() -> Actions:
            a = np.tile(rspaces.physical_to_action(name), (n, 1))
            return Actions(f"gait:{name}", n, lambda obs: a)

        return make

    makers = [uniform, centre] + [gait(g) for g in PAPER_GAITS]
    if policy is not None:
        makers.append(lambda: Actions("policy", n, lambda obs: np.asarray(policy(obs), dtype=np.float64)))
    return makers


# -- the three layers ---------------------------------------------------------------------------------


class Layer:
    """One env layer under one action distribution: ``step()`` chooses the actions (untimed), steps the
    env (timed) and returns (seconds, strides, RHS evaluations, events, episodes ended)."""

    def __init__(self, key: str, layer: str, actions: Actions, step: Callable[[Actions], tuple]):
        self.key, self.layer, self.actions, self._step = key, layer, actions, step
        self.per_block = 1
        self.best = math.inf
        self.totals = np.zeros(4)  # strides, rhs, events, ended
        self.steps = 0

    def _block(self) -> float:
        dt_total = 0.0
        for _ in range(self.per_block):
            dt, strides, rhs, events, ended = self._step(self.actions)
            dt_total += dt
            self.totals += (strides, rhs, events, ended)
            self.steps += 1
        return dt_total

    def calibrate(self, block_time: float) -> None:
        self._step(self.actions)
        dt = self._step(self.actions)[0]
        self.per_block = max(1, math.ceil(block_time / max(dt, 1e-9)))

    def round(self) -> None:
        dt = self._block()
        self.best = min(self.best, dt / (self.per_block * self.actions.n))

    def result(self) -> dict[str, Any]:
        strides, rhs, events, ended = self.totals
        return {
            "layer": self.layer,
            "actions": self.actions.name,
            "num_envs": self.actions.n,
            "us_per_stride": self.best * 1e6,
            "rhs_evals_per_stride": rhs / max(strides, 1.0),
            "events_per_stride": events / max(strides, 1.0),
            "episodes_ended_per_env_step": ended / max(strides, 1.0),
            "steps_timed": self.steps,
        }


def raw_layer(actions: Actions, seed: int) -> Layer:
    """The BatchSim of a vector env built with the env's defaults, driven directly: physical actions in,
    the ended envs reset by a second call, as a loop over the raw batch does it."""
    import gymnasium as gym

    env = gym.make_vec("RHexSLIP-v0", num_envs=actions.n, num_threads=1).unwrapped
    sim, bounds = env.sim, (env._low, env._high)
    from rhex_gym.envs import spaces as rspaces

    obs, _ = sim.reset(seed=seed)
    state = {"obs": obs}

    def step(acts: Actions) -> tuple:
        gaits = rspaces.action_to_physical(acts(state["obs"]), bounds)
        t0 = _now()
        obs, _, term, trunc, info = sim.step(gaits)
        done = term | trunc
        if done.any():
            r_obs, _ = sim.reset(mask=done.tolist())
            obs[done] = r_obs[done]
        dt = _now() - t0
        state["obs"] = obs
        return dt, actions.n, float(info["rhs_evals"].sum()), float(info["events"].sum()), int(done.sum())

    return Layer(f"batch_n{actions.n}_{actions.name}", "BatchSim (raw)", actions, step)


def vector_layer(actions: Actions, seed: int) -> Layer:
    import gymnasium as gym

    env = gym.make_vec("RHexSLIP-v0", num_envs=actions.n, num_threads=1)
    obs, _ = env.reset(seed=seed)
    state = {"obs": obs}

    def step(acts: Actions) -> tuple:
        a = acts(state["obs"])
        t0 = _now()
        obs, _, term, trunc, info = env.step(a)
        dt = _now() - t0
        state["obs"] = obs
        # NEXT_STEP: a reset step's row is the reset (reward 0, its info the warm-up's); counted as a stride.
        return dt, actions.n, float(info["rhs_evals"].sum()), float(info["events"].sum()), int((term | trunc).sum())

    return Layer(f"vector_env_n{actions.n}_{actions.name}", "gymnasium vector env", actions, step)


def sb3_layer(actions: Actions, seed: int) -> Layer:
    from rhex_gym.envs.sb3_vec_env import RHexSLIPVecEnv

    env = RHexSLIPVecEnv(num_envs=actions.n, num_threads=1)
    env.seed(seed)
    state = {"obs": env.reset()}

    def step(acts: Actions) -> tuple:
        a = acts(state["obs"])
        t0 = _now()
        obs, _, dones, infos = env.step(a)
        dt = _now() - t0
        state["obs"] = obs
        rhs = sum(i["rhs_evals"] for i in infos)
        events = sum(i["events"] for i in infos)
        return dt, actions.n, float(rhs), float(events), int(dones.sum())

    return Layer(f"sb3_vec_env_n{actions.n}_{actions.name}", "SB3 VecEnv", actions, step)


def action_costs(sizes: tuple[int, ...], rounds: int, block: float, policy: Any | None, say: Say) -> dict[str, Any]:
    """Each (layer, distribution, N), interleaved in rounds; best round per case."""
    makers: list[Callable[[Actions, int], Layer]] = [raw_layer, vector_layer]
    unavailable: dict[str, str] = {}
    try:
        import stable_baselines3  # noqa: F401

        makers.append(sb3_layer)
    except ImportError as e:
        unavailable["sb3_vec_env"] = f"{type(e).__name__}: {e}"
    cases: list[Layer] = []
    for n in sizes:
        for make_actions in distributions(n, 0, policy):
            for make in makers:
                cases.append(make(make_actions(), 0))
    say(f"workload: {len(cases)} action-distribution cases x {rounds} rounds")
    for c in cases:
        c.calibrate(block)
    for _ in range(rounds):
        for c in cases:
            c.round()
    rows = {c.key: c.result() for c in cases}
    ratios: dict[str, float] = {}
    for c in cases:
        if c.layer == "BatchSim (raw)":
            continue
        raw = rows[f"batch_n{c.actions.n}_{c.actions.name}"]
        prefix = "vector_env" if c.layer.startswith("gymnasium") else "sb3"
        key = f"{prefix}_over_batch_n{c.actions.n}_{c.actions.name}"
        ratios[key] = rows[c.key]["us_per_stride"] / raw["us_per_stride"]
    for n in sizes:
        jog = rows.get(f"batch_n{n}_gait:jogging")
        if jog:
            for name in ("uniform", "centre"):
                us = rows[f"batch_n{n}_{name}"]["us_per_stride"]
                ratios[f"batch_{name}_over_jogging_n{n}"] = us / jog["us_per_stride"]
    return {"cases": rows, "ratios": ratios, "unavailable": unavailable, "sizes": list(sizes)}


# -- the layers' own cost ---------------------------------------------------------------------------------


def _raw_twin(n: int, same_step: bool) -> Callable[[np.ndarray], np.ndarray]:
    """The raw BatchSim stepping the strides a layer steps, resetting ended envs by a second call as the
    Python autoreset did (SAME_STEP: step, then reset the ended envs; NEXT_STEP: step, then reset the envs
    that ended at the previous step). Returns a step function giving the rewards."""
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    from rhex_gym.envs import spaces as rspaces

    sim = gym.make_vec("RHexSLIP-v0", num_envs=n, num_threads=1, autoreset_mode=AutoresetMode.DISABLED).unwrapped
    sim_core, bounds = sim.sim, (sim._low, sim._high)
    sim_core.reset(seed=0)
    pending = np.zeros(n, dtype=np.bool_)

    def step(a):
        nonlocal pending
        a = np.where(pending[:, None], 0.0, a) if not same_step else a
        gaits = rspaces.action_to_physical(a, bounds)
        _, reward, term, trunc, _ = sim_core.step(gaits)
        done = term | trunc
        if same_step and done.any():
            sim_core.reset(mask=done.tolist())
        elif not same_step and pending.any():
            sim_core.reset(mask=pending.tolist())
            reward[pending] = 0.0
            done = done & ~pending
        pending = done
        return reward

    return step


def _vector_layer(n: int, mode) -> Callable[[np.ndarray], np.ndarray]:
    import gymnasium as gym

    env = gym.make_vec("RHexSLIP-v0", num_envs=n, num_threads=1, autoreset_mode=mode)
    env.reset(seed=0)
    return lambda a: env.step(a)[1]


def _sb3_layer(n: int) -> Callable[[np.ndarray], np.ndarray]:
    from rhex_gym.envs.sb3_vec_env import RHexSLIPVecEnv

    env = RHexSLIPVecEnv(num_envs=n, num_threads=1)
    env.seed(0)
    env.reset()
    return lambda a: env.step(a)[1]


def _paired_times(layer, raw, n: int, steps: int) -> dict[str, Any]:
    """The layer and its twin stepped alternately under the same uniform actions, so the machine's load
    hits both alike; the rewards of every step are compared."""
    rng = np.random.default_rng(1)
    t_layer, t_raw = np.empty(steps), np.empty(steps)
    same = True
    for i in range(steps):
        a = rng.uniform(-1.0, 1.0, (n, 6)).astype(np.float32)
        t0 = _now()
        r1 = layer(a)
        t1 = _now()
        r2 = raw(a)
        t_layer[i], t_raw[i] = t1 - t0, _now() - t1
        same = same and np.array_equal(np.asarray(r1, np.float32), np.asarray(r2, np.float32))
    # The median of the step-by-step differences: the two steps of a pair simulate the same strides, and
    # the median shrugs off the preemptions a busy machine puts into a few steps.
    own = float(np.median(t_layer - t_raw))
    return {
        "us_per_step": float(t_layer.mean()) * 1e6,
        "twin_us_per_step": float(t_raw.mean()) * 1e6,
        "overhead_us_per_step": own * 1e6,
        "overhead_share": own / float(np.median(t_layer)),
        "over_raw": float(t_layer.sum() / t_raw.sum()),
        "same_strides_as_twin": bool(same),
    }


def layer_overhead(n: int, steps: int, say: Say) -> dict[str, Any]:
    """What each layer adds to the raw batch per step, measured against a twin that simulates exactly the
    same strides (`_raw_twin`), the two alternating step by step (`_paired_times`): the rewards of every
    step are checked equal, so the difference is the layer's Python and crossing cost alone. Uniform
    actions over the box (episodes end often); one thread."""
    from gymnasium.vector import AutoresetMode

    say(f"workload: the layers' own cost at N = {n}, {steps} steps")
    out: dict[str, Any] = {"num_envs": n, "steps": steps, "actions": "uniform"}
    layers: list[tuple[str, Callable[[], Any], bool]] = [
        ("vector_env_same_step", lambda: _vector_layer(n, AutoresetMode.SAME_STEP), True),
        ("vector_env_next_step", lambda: _vector_layer(n, AutoresetMode.NEXT_STEP), False),
    ]
    try:
        import stable_baselines3  # noqa: F401

        layers.append(("sb3_vec_env", lambda: _sb3_layer(n), True))
    except ImportError:
        pass
    for name, make, same_step in layers:
        out[name] = _paired_times(make(), _raw_twin(n, same_step), n, steps)
    return out


# -- resets ---------------------------------------------------------------------------------------------


def reset_costs(n: int, rounds: int, say: Say) -> dict[str, Any]:
    """A reset of all ``n`` envs against a step of all of them (jogging, defaults), and a vector-env step
    in which every env ends and is reset (one-stride episodes, SAME_STEP and NEXT_STEP) against one in
    which none ends; us per env."""
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    from rhex_gym import BatchSim
    from rhex_gym.envs import spaces as rspaces

    say(f"workload: reset costs at N = {n}")
    jog = np.tile(rspaces.physical_to_action("jogging"), (n, 1))
    sim = BatchSim(n, seed=0, num_threads=1, task={"max_strides": 10**9})
    gaits = np.tile(rspaces.physical_gait("jogging"), (n, 1))
    best_reset, best_step = math.inf, math.inf
    for _ in range(rounds):
        t0 = _now()
        sim.reset()
        t1 = _now()
        sim.step(gaits)
        t2 = _now()
        best_reset, best_step = min(best_reset, t1 - t0), min(best_step, t2 - t1)
    out: dict[str, Any] = {
        "num_envs": n,
        "batch_reset_us_per_env": best_reset / n * 1e6,
        "batch_step_us_per_env": best_step / n * 1e6,
        "reset_over_step": best_reset / best_step,
    }
    for mode, am in (("same_step", AutoresetMode.SAME_STEP), ("next_step", AutoresetMode.NEXT_STEP)):
        for limit in (1, None):
            env = gym.make_vec("RHexSLIP-v0", num_envs=n, num_threads=1, max_episode_steps=limit, autoreset_mode=am)
            env.reset(seed=0)
            env.step(jog)
            best = math.inf
            for _ in range(rounds):
                t0 = _now()
                steps = 2  # NEXT_STEP alternates an ending step and a reset step: time both
                for _ in range(steps):
                    env.step(jog)
                best = min(best, (_now() - t0) / (steps * n))
            key = "all_end" if limit == 1 else "none_end"
            out[f"vector_env_{mode}_{key}_us_per_env_step"] = best * 1e6
        out[f"vector_env_{mode}_end_and_reset_over_plain"] = (
            out[f"vector_env_{mode}_all_end_us_per_env_step"] / out[f"vector_env_{mode}_none_end_us_per_env_step"]
        )
    return out


# -- PPO -------------------------------------------------------------------------------------------------


def zero_cost_vec_env(num_envs: int, episode_length: int):
    """An SB3 VecEnv of RHexSLIP-v0's spaces that costs nothing: zero observations and rewards, episodes of
    a fixed length, the info keys SB3's callbacks read."""
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    from rhex_gym import BatchSim
    from rhex_gym.envs import spaces as rspaces

    low, high = rspaces.action_bounds(None)
    obs_space = rspaces.observation_space(low, high, BatchSim(1, seed=0).leg_length)

    class ZeroCostVecEnv(VecEnv):
        def __init__(self) -> None:
            super().__init__(num_envs, obs_space, rspaces.action_space())
            self._t = 0
            self._obs = np.zeros((num_envs, *obs_space.shape), dtype=np.float32)

        def reset(self):
            self._t = 0
            return self._obs.copy()

        def step_async(self, actions) -> None:
            pass

        def step_wait(self):
            self._t += 1
            done = self._t % episode_length == 0
            dones = np.full(num_envs, done)
            infos: list[dict[str, Any]] = [{} for _ in range(num_envs)]
            if done:
                for info in infos:
                    info["terminal_observation"] = self._obs[0].copy()
                    info["TimeLimit.truncated"] = True
            return self._obs.copy(), np.zeros(num_envs, dtype=np.float32), dones, infos

        def close(self) -> None:
            pass

        def get_attr(self, attr_name, indices=None):
            return [getattr(self, attr_name) for _ in self._get_indices(indices)]

        def set_attr(self, attr_name, value, indices=None) -> None:
            setattr(self, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [None for _ in self._get_indices(indices)]

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False for _ in self._get_indices(indices)]

    return ZeroCostVecEnv()


def ppo_costs(timesteps: int, config: str | None, say: Say) -> dict[str, Any]:
    """PPO learn() for ``timesteps`` strides on the training env stack and on the zero-cost VecEnv under
    the same wrappers (VecMonitor, VecNormalize), torch on one thread."""
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
    except ImportError as e:
        return {"available": False, "reason": f"{type(e).__name__}: {e}"}
    from rhex_gym.rl.config import load_train_config, sb3_policy_kwargs
    from rhex_gym.rl.training import build_env

    path = pathlib.Path(config) if config else PPO_CONFIG
    if not path.is_file():
        return {"available": False, "reason": f"{path} not found: run from the repository root or pass --ppo-config"}
    cfg = load_train_config(str(path))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:

        def learn(env) -> tuple[float, float]:
            model = PPO(cfg.policy, env, seed=0, device="cpu", verbose=0, policy_kwargs=sb3_policy_kwargs(cfg),
                        **cfg.algo_kwargs)
            t0, c0 = time.perf_counter(), _process_cpu()
            model.learn(timesteps)
            return time.perf_counter() - t0, _process_cpu() - c0

        def zero():
            env = VecMonitor(zero_cost_vec_env(cfg.n_envs, cfg.max_episode_steps or MAX_EPISODE_STEPS))
            if cfg.normalize is not None:
                kw = dict(cfg.normalize)
                kw.setdefault("gamma", cfg.algo_kwargs.get("gamma", 0.99))
                env = VecNormalize(env, **kw)
            return env

        say(f"workload: PPO on the zero-cost VecEnv, {timesteps} strides")
        t_zero = learn(zero())
        say(f"workload: PPO on RHexSLIPVecEnv ({path}), {timesteps} strides")
        t_env = learn(build_env(cfg, 0))
    finally:
        torch.set_num_threads(threads)
    return {
        "available": True,
        "config": str(path),
        "num_envs": cfg.n_envs,
        "env_threads": cfg.num_threads,
        "torch_threads": 1,
        "timesteps": timesteps,
        "clock": "process CPU time (wall time beside it: *_wall)",
        "zero_cost_us_per_stride": t_zero[1] / timesteps * 1e6,
        "env_us_per_stride": t_env[1] / timesteps * 1e6,
        "training_strides_per_second": timesteps / t_env[1],
        "zero_cost_strides_per_second": timesteps / t_zero[1],
        "env_share_of_wall_time": max(0.0, 1.0 - t_zero[1] / t_env[1]),
        "zero_cost_us_per_stride_wall": t_zero[0] / timesteps * 1e6,
        "env_us_per_stride_wall": t_env[0] / timesteps * 1e6,
        "env_share_of_wall_time_wall": max(0.0, 1.0 - t_zero[0] / t_env[0]),
    }


def load_run_policy(run: str | None):
    """The deterministic policy of a training run directory (``--policy RUN``), or None."""
    if run is None:
        return None
    from rhex_gym.rl.checkpoint import load_policy
    from rhex_gym.rl.policies import SB3Policy

    model, vecnorm, _ = load_policy(run)
    return SB3Policy(model, vecnorm)


def run_workload(quick: bool = False, policy: str | None = None, ppo_config: str | None = None,
                 say: Say | None = None) -> dict[str, Any]:
    """The workload section of ``rhex-gym perf`` (keys in docs/BENCHMARKS.md)."""
    say = say or (lambda msg: None)
    if quick:
        sizes, rounds, block, timesteps, reset_n, overhead_steps = (4, 16), 2, 0.02, 2**11, 16, 30
    else:
        sizes, rounds, block, timesteps, reset_n, overhead_steps = (32, 1024), 3, 0.3, 2**16, 1024, 400
    t0 = time.perf_counter()
    out: dict[str, Any] = {
        "quick": quick,
        "threads": 1,
        "max_episode_steps": MAX_EPISODE_STEPS,
        "clock": "CPU time of the calling thread (one thread: the work itself, whatever preempts it)",
    }
    out["ppo"] = ppo_costs(timesteps, ppo_config, say)
    out["actions"] = action_costs(sizes, rounds, block, load_run_policy(policy), say)
    out["reset"] = reset_costs(reset_n, rounds, say)
    out["layer_overhead"] = layer_overhead(32 if not quick else 8, overhead_steps, say)
    out["wall_seconds"] = time.perf_counter() - t0
    return out


def format_workload(w: dict[str, Any]) -> list[str]:
    """The workload section as text lines."""
    lines = ["", "== Training workload (one thread, CPU time; ratios from this run)"]
    p = w["ppo"]
    if p.get("available"):
        lines += [
            f"PPO ({p['config']}, {p['num_envs']} envs, {p['timesteps']} strides, torch 1 thread):",
            f"  zero-cost VecEnv {p['zero_cost_us_per_stride']:.1f} us/stride, RHexSLIPVecEnv "
            f"{p['env_us_per_stride']:.1f} us/stride ({p['training_strides_per_second']:.0f} strides/s); "
            f"env's share of PPO's time {100 * p['env_share_of_wall_time']:.0f}% (by wall time "
            f"{100 * p['env_share_of_wall_time_wall']:.0f}%)",
        ]
    else:
        lines.append(f"PPO: not available ({p.get('reason')})")
    a = w["actions"]
    lines.append(f"{'layer':<22}{'actions':<22}{'N':>6}{'us/stride':>11}{'RHS/stride':>11}{'events':>8}{'ended/step':>11}")
    for c in a["cases"].values():
        lines.append(
            f"{c['layer']:<22}{c['actions']:<22}{c['num_envs']:>6}{c['us_per_stride']:>11.1f}"
            f"{c['rhs_evals_per_stride']:>11.0f}{c['events_per_stride']:>8.1f}{c['episodes_ended_per_env_step']:>11.3f}"
        )
    for k, v in a["unavailable"].items():
        lines.append(f"{k}: not available ({v})")
    lines.append("ratios (us per stride, layer over raw batch, same distribution and N):")
    for k, v in a["ratios"].items():
        lines.append(f"  {k:<52}{v:.3g}")
    r = w["reset"]
    lines += [
        f"reset (N = {r['num_envs']}): {r['batch_reset_us_per_env']:.1f} us per env, a jogging step "
        f"{r['batch_step_us_per_env']:.1f} us per env (reset/step {r['reset_over_step']:.2f})",
    ]
    for mode in ("same_step", "next_step"):
        lines.append(
            f"  vector env {mode}: every env ends and is reset {r[f'vector_env_{mode}_all_end_us_per_env_step']:.1f}"
            f" us per env-step, none ends {r[f'vector_env_{mode}_none_end_us_per_env_step']:.1f}"
            f" (x{r[f'vector_env_{mode}_end_and_reset_over_plain']:.2f})"
        )
    o = w.get("layer_overhead")
    if o:
        lines.append(
            f"each layer's own cost per step, against a raw-batch twin simulating the same strides "
            f"(N = {o['num_envs']}, {o['steps']} steps, uniform actions):"
        )
        for k in ("vector_env_same_step", "vector_env_next_step", "sb3_vec_env"):
            if k in o:
                v = o[k]
                lines.append(
                    f"  {k:<22}{v['us_per_step']:>9.0f} us/step, twin {v['twin_us_per_step']:.0f}, own cost "
                    f"{v['overhead_us_per_step']:.0f} us ({100 * v['overhead_share']:.1f}%), layer/raw "
                    f"{v['over_raw']:.3f}, same strides: {v['same_strides_as_twin']}"
                )
    lines.append(f"workload wall time {w['wall_seconds']:.0f} s")
    return lines
