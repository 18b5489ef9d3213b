"""Plain "RHexSLIP-v0" in Ray workers (RLlib's remote env runners, a ``register_env`` creator): ``import
rhex_gym`` sets Ray's runtime-env hook so that every worker imports rhex_gym first (rhex_gym/ray/rllib.py). The
unit tests need no Ray; the last test starts a local one-CPU Ray (marked ``ray``, run by ``make test-ray``)."""

import os
import pickle
import subprocess
import sys
import types
import warnings

import pytest

from rhex_gym.ray import rllib


def _fresh(code: str, **env: str) -> subprocess.CompletedProcess:
    clean = {k: v for k, v in os.environ.items() if k not in ("RAY_RUNTIME_ENV_HOOK", rllib.CHAINED_HOOK_ENV)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd="/",
                          env={**clean, **env})


def test_import_sets_rays_runtime_env_hook():
    r = _fresh("import os, rhex_gym; print(os.environ.get('RAY_RUNTIME_ENV_HOOK'))")
    assert r.stdout.strip() == rllib.HOOK, r.stderr
    off = _fresh("import os, rhex_gym; print(os.environ.get('RAY_RUNTIME_ENV_HOOK'))", RHEX_GYM_RAY_HOOK="0")
    assert off.stdout.strip() == "None", off.stderr
    mine = _fresh("import os, rhex_gym; print(os.environ['RAY_RUNTIME_ENV_HOOK'], os.environ['"
                  + rllib.CHAINED_HOOK_ENV + "'])", RAY_RUNTIME_ENV_HOOK="my.hook")
    assert mine.stdout.split() == [rllib.HOOK, "my.hook"], mine.stderr


def test_hook_adds_the_worker_setup_and_keeps_the_users():
    assert rllib.runtime_env_hook(None) == {"worker_process_setup_hook": rllib.SETUP_HOOK}
    env = rllib.runtime_env_hook({"env_vars": {"A": "1"}, "worker_process_setup_hook": "json.dumps"})
    assert env["env_vars"] == {"A": "1"} and isinstance(env["worker_process_setup_hook"], rllib.ChainedSetup)
    assert env["worker_process_setup_hook"].user_hook == "json.dumps"
    assert rllib.runtime_env_hook(env) == env  # applied twice: one chain


def test_a_previous_runtime_env_hook_runs_first(monkeypatch):
    mod = types.ModuleType("previous_hook")
    mod.hook = lambda env: {**(env or {}), "env_vars": {"SEEN": "1"}}
    monkeypatch.setitem(sys.modules, "previous_hook", mod)
    monkeypatch.setenv(rllib.CHAINED_HOOK_ENV, "previous_hook.hook")
    assert rllib.runtime_env_hook(None) == {"env_vars": {"SEEN": "1"}, "worker_process_setup_hook": rllib.SETUP_HOOK}


def test_chained_setup_pickles_and_runs_both(monkeypatch):
    calls = []
    mod = types.ModuleType("user_setup")
    mod.setup = lambda: calls.append("user")
    monkeypatch.setitem(sys.modules, "user_setup", mod)
    hook = pickle.loads(pickle.dumps(rllib.ChainedSetup("user_setup.setup")))
    hook()
    assert calls == ["user"]


def test_the_setup_hook_registers_the_env_in_a_fresh_interpreter():
    # What a Ray worker does with the hook's string: import it and call it, with nothing of the driver's imported.
    code = ("import gymnasium, importlib\n"
            "assert 'RHexSLIP-v0' not in gymnasium.registry\n"
            f"module, name = {rllib.SETUP_HOOK!r}.rsplit('.', 1)\n"
            "getattr(importlib.import_module(module), name)()\n"
            "print(gymnasium.make('RHexSLIP-v0').spec.id)")
    r = _fresh(code)
    assert r.stdout.strip() == "RHexSLIP-v0", r.stderr


def test_import_after_ray_init_warns_with_the_fix(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", types.SimpleNamespace(is_initialized=lambda: True))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rllib.install_ray_hook()
    (w,) = [c for c in caught if "ray.init" in str(c.message)]
    assert "rhex_gym:RHexSLIP-v0" in str(w.message) and "worker_process_setup_hook" in str(w.message)
    assert "\n" not in str(w.message)


DRIVER = """
import gymnasium
import rhex_gym  # noqa: F401 (the only thing the user does)
import ray

ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)  # never a running cluster

@ray.remote
def plain_id():
    return gymnasium.make("RHexSLIP-v0").spec.id

@ray.remote
class Runner:  # an RLlib env runner is an actor calling the registered creator
    def make(self, creator, cfg):
        return type(creator(cfg).unwrapped).__name__

creator = lambda cfg: gymnasium.make("RHexSLIP-v0", **cfg)  # tune.register_env("rhex", creator)
try:
    print(ray.get(plain_id.remote()), ray.get(Runner.remote().make.remote(creator, {"target_speed": 0.5})))
except Exception as e:
    print("failed:", type(e).__name__)
ray.shutdown()
"""


@pytest.mark.ray
def test_plain_id_resolves_in_ray_workers():
    pytest.importorskip("ray")
    r = _fresh(DRIVER)
    assert r.stdout.split()[-2:] == ["RHexSLIP-v0", "RHexSLIPEnv"], r.stdout + r.stderr[-2000:]
    # Without the hook the same driver fails in the workers, so the check above can fail.
    off = _fresh(DRIVER, RHEX_GYM_RAY_HOOK="0")
    assert "failed: RayTaskError(NameNotFound)" in off.stdout, off.stdout + off.stderr[-2000:]


RLLIB_DRIVER = """
import sys
import gymnasium
import rhex_gym  # noqa: F401
import ray
from ray import tune
from ray.rllib.algorithms.ppo import PPOConfig

ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
tune.register_env("rhex", lambda cfg: gymnasium.make("RHexSLIP-v0", **cfg))
for env in ("RHexSLIP-v0", "rhex"):  # the plain id, and a creator over it
    algo = (PPOConfig().environment(env, env_config={"target_speed": 0.5})
            .env_runners(num_env_runners=1, num_envs_per_env_runner=2, rollout_fragment_length=64)
            .training(train_batch_size_per_learner=128, minibatch_size=64, num_epochs=1)
            .learners(num_learners=0)).build_algo()
    print(env, int(algo.train()["env_runners"]["num_env_steps_sampled_lifetime"]))
    algo.stop()
ray.shutdown()
"""


@pytest.mark.ray
def test_rllib_trains_on_the_plain_id_with_a_remote_env_runner():
    """The issue's two failing forms, `.environment("RHexSLIP-v0")` and a `register_env` lambda over it, with one
    remote env runner: each samples its batch (without the hook: NameNotFound in the runner, IndexError)."""
    pytest.importorskip("ray.rllib")
    pytest.importorskip("torch")
    r = _fresh(RLLIB_DRIVER)
    sampled = dict(ln.split() for ln in r.stdout.splitlines() if ln.startswith(("RHexSLIP-v0 ", "rhex ")))
    assert sampled.keys() == {"RHexSLIP-v0", "rhex"}, r.stdout + r.stderr[-3000:]
    assert all(int(n) >= 128 for n in sampled.values()), sampled  # a train batch each, from the remote runner
