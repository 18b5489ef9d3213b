"""PPO through RLlib (new API stack) on RHexSLIP-v0's native vector env, saved as an RLlib checkpoint that
``rhex-gym evaluate`` compares with the best open-loop gait.

    python examples/rllib_ppo.py --timesteps 100000 --out runs/rllib_ppo      # a local Ray sized to the machine
    python examples/rllib_ppo.py --address HOST:6379 --env-runners 8           # on a running cluster
    rhex-gym evaluate runs/rllib_ppo

The task (commanded speed, reward weights, perturbations, domain randomisation) is that of
configs/ppo.yaml, so the run is comparable with ``rhex-gym train --config configs/ppo.yaml``; the PPO
hyperparameters follow it where RLlib has them (see ``rhex_gym.ray.rllib.ppo_config``). Needs the ray extra.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default=str(ROOT / "configs" / "ppo.yaml"), help="training config for the task")
    p.add_argument("--timesteps", type=int, default=100_000, help="env steps (strides) to train (default 100000)")
    p.add_argument("--out", default="runs/rllib_ppo", help="run directory (RLlib checkpoint + rllib_run.json)")
    p.add_argument("--address", help="Ray cluster to join (default: start a local Ray)")
    p.add_argument("--env-runners", type=int, default=1, help="remote env runners (default 1; 0: in the driver)")
    p.add_argument("--envs-per-runner", type=int, default=16, help="envs in each runner's BatchSim (default 16)")
    p.add_argument("--train-batch", type=int, default=2048, help="env steps per PPO update (default 2048)")
    p.add_argument("--minibatch", type=int, default=512)
    p.add_argument("--epochs", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)

    import ray
    import torch

    import rhex_gym.ray.rllib as rr
    from rhex_gym.envs.rhex_slip import DOMAIN_KEYS
    from rhex_gym.ray.cluster import connect
    from rhex_gym.rl.config import PERTURBATION_KEYS, load_train_config

    torch.set_num_threads(1)
    cfg = load_train_config(args.config)
    env_config = {**cfg.env_kwargs, "max_episode_steps": cfg.max_episode_steps}
    connect(args.address)
    config = rr.ppo_config(env_config, num_env_runners=args.env_runners, num_envs_per_env_runner=args.envs_per_runner,
                           seed=args.seed, train_batch_size=args.train_batch, minibatch_size=args.minibatch,
                           num_epochs=args.epochs)
    algo = config.build_algo()
    steps, it, t0, ret = 0, 0, time.monotonic(), float("nan")
    while steps < args.timesteps:
        r = algo.train()
        it += 1
        er = r["env_runners"]
        steps = int(er["num_env_steps_sampled_lifetime"])
        ret = float(er.get("episode_return_mean", float("nan")))
        print(f"iter {it:3d}  steps {steps:7d}  episode_return_mean {ret:8.2f}  "
              f"{steps / (time.monotonic() - t0):6.0f} strides/s", file=sys.stderr)
    wall = time.monotonic() - t0
    task = {k: list(v) if isinstance(v, tuple) else v for k, v in cfg.env_kwargs.items()
            if k not in DOMAIN_KEYS and k not in PERTURBATION_KEYS}
    run = rr.save_run(algo, args.out, {
        "num_timesteps": steps, "iterations": it, "seed": args.seed, "wall_time_s": round(wall, 2),
        "strides_per_s": round(steps / wall, 1), "episode_return_mean": ret, "task_kwargs": task,
        "train_config": args.config, "env_runners": args.env_runners, "envs_per_runner": args.envs_per_runner,
        "ray": ray.__version__,
    })
    algo.stop()
    ray.shutdown()
    print(f"trained {steps} strides in {wall:.0f} s ({steps / wall:.0f} strides/s), {it} iterations; "
          f"episode_return_mean {ret:.2f}; checkpoint {run}\nevaluate: rhex-gym evaluate {run}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
