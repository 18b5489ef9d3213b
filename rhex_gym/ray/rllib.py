"""RLlib (new API stack) on RHexSLIP-v0: the env id, a creator for ``register_env``, a policy for
``rhex-gym evaluate``. Needs the ``ray`` extra; this module imports Ray only inside its functions.

The supported way (tested in ``tests/test_ray.py``; ``examples/rllib_ppo.py`` trains with it)::

    from ray.rllib.algorithms.ppo import PPOConfig
    import rhex_gym.ray.rllib

    config = (PPOConfig()
              .environment(rhex_gym.ray.rllib.ENV_ID, env_config={"target_speed": (0.3, 0.7)})
              .env_runners(num_env_runners=1, num_envs_per_env_runner=16,
                           gym_env_vectorize_mode=gym.VectorizeMode.VECTOR_ENTRY_POINT))  # one BatchSim each

- Plain ``"RHexSLIP-v0"`` works too, and so does ``register_env("rhex", lambda cfg: gym.make("RHexSLIP-v0",
  **cfg))``: a Ray worker imports nothing the driver did, so ``import rhex_gym`` sets Ray's
  ``RAY_RUNTIME_ENV_HOOK`` (``runtime_env_hook``), which adds ``worker_setup`` as the job's
  ``worker_process_setup_hook`` at ``ray.init`` (explicit, or the one Tune and RLlib make): every worker
  of the job imports ``rhex_gym`` first, which registers the id (so every node needs rhex_gym installed,
  as it does to run the env). ``RHEX_GYM_RAY_HOOK=0`` turns that off; a
  hook of the user's (``RAY_RUNTIME_ENV_HOOK`` or ``worker_process_setup_hook``) still runs, after ours.
  Where the hook cannot apply: Ray initialised before ``import rhex_gym`` (then the import warns in one line
  naming the fix), or a driver run by ``uv run`` (Ray then ignores ``RAY_RUNTIME_ENV_HOOK``). ``ENV_ID``,
  ``"rhex_gym:RHexSLIP-v0"``, needs none of this: Gymnasium imports ``rhex_gym`` before the look-up.
- ``env_creator`` for ``register_env``: RLlib calls it with the env config, plus ``num_envs`` when it
  wants a vector env (``VECTOR_ENTRY_POINT``); it returns a single env or the native vector env as asked.
- Autoreset: RLlib's env runners read the observation of the step that ended an episode as its last one,
  which is Gymnasium's NEXT_STEP mode. Under SAME_STEP that observation is already the next episode's
  first, so every episode's end would be wrong: ``autoreset_mode`` other than NextStep under RLlib is a
  ``ConfigError`` (raised by the vector env itself when RLlib builds it, and by ``env_creator``).
"""

from __future__ import annotations

import pathlib
import sys
from typing import Any

import numpy as np

from rhex_gym import ConfigError
from rhex_gym.envs.autoreset import check_autoreset, under_rllib  # noqa: F401  (re-exported: rllib's names)

ENV_ID = "rhex_gym:RHexSLIP-v0"
RUN_FILE = "rllib_run.json"  # marks an RLlib run directory for ``rhex-gym evaluate``
CHECKPOINT_DIR = "rllib_checkpoint"


HOOK = "rhex_gym.ray.rllib.runtime_env_hook"
SETUP_HOOK = "rhex_gym.ray.rllib.worker_setup"
# The same functions under the module's earlier path (rhex_gym.rllib, an alias): recognised as ours, not chained.
HOOKS = (HOOK, "rhex_gym.rllib.runtime_env_hook")
SETUP_HOOKS = (SETUP_HOOK, "rhex_gym.rllib.worker_setup")
CHAINED_HOOK_ENV = "RHEX_GYM_CHAINED_RUNTIME_ENV_HOOK"  # a RAY_RUNTIME_ENV_HOOK that was set before ours
OPT_OUT_ENV = "RHEX_GYM_RAY_HOOK"  # "0": leave Ray's runtime env alone


def worker_setup() -> None:
    """``worker_process_setup_hook``: registers ``RHexSLIP-v0`` in a Ray worker (by importing rhex_gym)."""
    import rhex_gym.envs  # noqa: F401


class ChainedSetup:
    """A worker setup hook that runs ``worker_setup`` and then the user's own hook (a callable or a
    ``module.function`` string); picklable, as Ray ships it to the workers."""

    def __init__(self, user_hook: Any):
        self.user_hook = user_hook

    def __call__(self) -> None:
        worker_setup()
        hook = self.user_hook
        if isinstance(hook, str):
            import importlib

            module, _, name = hook.rpartition(".")
            hook = getattr(importlib.import_module(module), name)
        hook()


def runtime_env_hook(runtime_env: dict[str, Any] | None) -> dict[str, Any]:
    """Ray's ``RAY_RUNTIME_ENV_HOOK`` (set by ``import rhex_gym``): the job's runtime env with
    ``worker_setup`` as its ``worker_process_setup_hook``, so that every worker knows ``RHexSLIP-v0``.
    A hook that was set before ours runs first; a setup hook of the user's runs after ``worker_setup``."""
    import os

    chained = os.environ.get(CHAINED_HOOK_ENV)
    if chained:
        import importlib

        module, _, name = chained.rpartition(".")
        runtime_env = getattr(importlib.import_module(module), name)(runtime_env)
    env = dict(runtime_env or {})
    user = env.get("worker_process_setup_hook")
    if user is None:
        env["worker_process_setup_hook"] = SETUP_HOOK
    elif user not in SETUP_HOOKS and not isinstance(user, ChainedSetup):
        env["worker_process_setup_hook"] = ChainedSetup(user)
    return env


def install_ray_hook() -> None:
    """Called by ``import rhex_gym``: makes the Ray jobs started after it import rhex_gym in their workers
    (``runtime_env_hook``), or warns in one line where that cannot work."""
    import os

    if os.environ.get(OPT_OUT_ENV, "1") == "0":
        return
    current = os.environ.get("RAY_RUNTIME_ENV_HOOK")
    if current not in HOOKS:
        if current:
            os.environ[CHAINED_HOOK_ENV] = current
        os.environ["RAY_RUNTIME_ENV_HOOK"] = HOOK
    ray = sys.modules.get("ray")
    if ray is not None and getattr(ray, "is_initialized", lambda: False)():
        import warnings

        warnings.warn(
            "rhex_gym was imported after ray.init(), so Ray workers will not know 'RHexSLIP-v0': import rhex_gym "
            "before ray.init(), or use the id 'rhex_gym:RHexSLIP-v0', or ray.init(runtime_env="
            "{'worker_process_setup_hook': 'rhex_gym.ray.rllib.worker_setup'})",
            stacklevel=3,
        )


def env_creator(config: Any = None):
    """For ``ray.tune.registry.register_env(name, env_creator)``: a single ``RHexSLIP-v0`` (with its
    200-stride time limit) or, when RLlib passes ``num_envs`` (``VECTOR_ENTRY_POINT``), the native vector
    env over one BatchSim. Every other key is an env kwarg."""
    import gymnasium as gym

    from rhex_gym.envs.vector import RHexSLIPVectorEnv

    kwargs = dict(config or {})  # an EnvContext is a dict; worker_index etc. are attributes
    num_envs = kwargs.pop("num_envs", None)
    check_autoreset(kwargs.get("autoreset_mode"), force=True)
    if num_envs is None:
        kwargs.pop("autoreset_mode", None)
        return gym.make(ENV_ID, **kwargs)
    return RHexSLIPVectorEnv(num_envs=int(num_envs), **kwargs)


def ppo_config(env_config: dict[str, Any] | None = None, num_env_runners: int = 1, num_envs_per_env_runner: int = 16,
               seed: int = 0, train_batch_size: int = 2048, minibatch_size: int = 512, num_epochs: int = 5):
    """PPOConfig over the native vector env, with configs/ppo.yaml's hyperparameters where RLlib has them
    (gamma 0.97, GAE lambda 0.95, lr 3e-4, clip 0.2, 64x64 tanh MLP; no observation or reward
    normalisation, which SB3's run has through VecNormalize)."""
    import gymnasium as gym
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    return (
        PPOConfig()
        .environment(ENV_ID, env_config=dict(env_config or {}))
        .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=num_envs_per_env_runner,
                     gym_env_vectorize_mode=gym.VectorizeMode.VECTOR_ENTRY_POINT, num_cpus_per_env_runner=1,
                     rollout_fragment_length="auto")
        .learners(num_learners=0)
        .training(lr=3e-4, gamma=0.97, lambda_=0.95, clip_param=0.2, train_batch_size_per_learner=train_batch_size,
                  minibatch_size=minibatch_size, num_epochs=num_epochs, vf_clip_param=1e4)
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[64, 64], fcnet_activation="tanh"))
        .debugging(seed=seed)
    )


def save_run(algo, run_dir: str | pathlib.Path, meta: dict[str, Any]) -> pathlib.Path:
    """Saves an RLlib algorithm's checkpoint into ``run_dir`` with ``rllib_run.json`` (env kwargs, steps),
    which ``rhex-gym evaluate RUN_DIR`` reads."""
    from rhex_gym.io import write_json

    run = pathlib.Path(run_dir).resolve()
    run.mkdir(parents=True, exist_ok=True)
    algo.save_to_path(str(run / CHECKPOINT_DIR))
    write_json(run / RUN_FILE, {"checkpoint": CHECKPOINT_DIR, **meta})
    return run


class RLlibPolicy:
    """An RLlib RLModule from a checkpoint as ``obs (N, 22) -> actions (N, 6)``: deterministic (the
    mean of its Gaussian), clipped to the action box."""

    open_loop = False

    def __init__(self, module, name: str = "rllib-ppo"):
        self.module = module
        self.name = name

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        import torch
        from ray.rllib.core.columns import Columns

        with torch.no_grad():
            out = self.module.forward_inference({Columns.OBS: torch.as_tensor(np.asarray(obs, dtype=np.float32))})
            dist = self.module.get_inference_action_dist_cls().from_logits(out[Columns.ACTION_DIST_INPUTS])
            a = dist.to_deterministic().sample().numpy()
        return np.clip(a, -1.0, 1.0)


def load_run(run_dir: str | pathlib.Path):
    """``(policy, info)`` of an RLlib run directory for ``rhex-gym evaluate``."""
    try:
        import torch
        from ray.rllib.core import COMPONENT_LEARNER, COMPONENT_LEARNER_GROUP, COMPONENT_RL_MODULE, DEFAULT_MODULE_ID
        from ray.rllib.core.rl_module.rl_module import RLModule
    except ImportError:
        raise ConfigError("evaluating an RLlib checkpoint needs the ray extra: pip install 'rhex-gym[ray]'") from None
    run = pathlib.Path(run_dir).resolve()  # RLModule.from_checkpoint reads a relative path as a bad URI
    from rhex_gym.io import read_json

    meta = read_json(run / RUN_FILE)
    if not isinstance(meta, dict) or not isinstance(meta.get("checkpoint"), str):
        raise ConfigError(f"{run / RUN_FILE}: must be a JSON object whose checkpoint is a folder name")
    path = run / meta["checkpoint"] / COMPONENT_LEARNER_GROUP / COMPONENT_LEARNER / COMPONENT_RL_MODULE
    path = path / DEFAULT_MODULE_ID
    if not path.exists():
        raise ConfigError(f"{run}: no RLModule checkpoint at {path}")
    torch.set_num_threads(1)
    module = RLModule.from_checkpoint(str(path))
    env_kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in (meta.get("task_kwargs") or {}).items()}
    info = {"kind": "rllib", "run": str(run), "num_timesteps": meta.get("num_timesteps"), "seed": meta.get("seed"),
            "algo": "rllib-ppo", "env_kwargs": env_kwargs, "domain": None, "wall_time_s": meta.get("wall_time_s")}
    return RLlibPolicy(module, name=f"rllib-ppo[{run.name}]"), info
