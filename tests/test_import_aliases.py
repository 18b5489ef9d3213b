"""The Ray modules live in ``rhex_gym.ray`` and the SB3 VecEnv in ``rhex_gym.envs``; their earlier import paths
(``rhex_gym.rllib``, ``rhex_gym.sweep``, ``rhex_gym.cluster``, ``rhex_gym.atlas_ray``, ``rhex_gym.sb3_vec_env``)
are the same module objects, whichever is imported first, so the hook strings Ray imports by name and pickled
class paths work under either."""

from __future__ import annotations

import pickle
import subprocess
import sys

import pytest

ALIASES = {"rhex_gym.rllib": "rhex_gym.ray.rllib", "rhex_gym.sweep": "rhex_gym.ray.sweep",
           "rhex_gym.cluster": "rhex_gym.ray.cluster", "rhex_gym.atlas_ray": "rhex_gym.ray.atlas"}
SB3_ALIASES = {"rhex_gym.sb3_vec_env": "rhex_gym.envs.sb3_vec_env"}  # needs stable_baselines3 (the sb3 extra)


def _has_sb3() -> bool:
    import importlib.util

    return importlib.util.find_spec("stable_baselines3") is not None


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/")


@pytest.mark.parametrize("old_first", [True, False])
@pytest.mark.parametrize("old", sorted(ALIASES) + sorted(SB3_ALIASES))
def test_the_old_path_is_the_same_module(old, old_first):
    """In a fresh interpreter, so that the order of the two imports is the one under test."""
    if old in SB3_ALIASES and not _has_sb3():
        pytest.skip("needs stable_baselines3 (the sb3 extra)")
    new = {**ALIASES, **SB3_ALIASES}[old]
    first, second = (old, new) if old_first else (new, old)
    parent, _, leaf = old.rpartition(".")
    code = (f"import importlib, sys\n"
            f"a = importlib.import_module({first!r}); b = importlib.import_module({second!r})\n"
            f"from {parent} import {leaf} as c\n"
            f"assert a is b is c is sys.modules[{old!r}] is sys.modules[{new!r}], (a, b, c)\n"
            "print(b.__name__)")
    r = _run(code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == new


@pytest.mark.parametrize("old_first", [True, False])
def test_the_vec_env_class_imports_from_the_old_path(old_first):
    if not _has_sb3():
        pytest.skip("needs stable_baselines3 (the sb3 extra)")
    imports = ["from rhex_gym.sb3_vec_env import RHexSLIPVecEnv as A",
               "from rhex_gym.envs.sb3_vec_env import RHexSLIPVecEnv as B"]
    code = "\n".join(imports if old_first else imports[::-1]) + (
        "\nimport pickle, stable_baselines3.common.vec_env as v\n"
        "assert A is B and issubclass(A, v.VecEnv), (A, B)\n"
        "old = pickle.dumps(A, protocol=2).replace(b'rhex_gym.envs.sb3_vec_env', b'rhex_gym.sb3_vec_env')\n"
        "assert b'rhex_gym.sb3_vec_env' in old and pickle.loads(old) is A\n"
        "print(A.__module__)")
    r = _run(code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "rhex_gym.envs.sb3_vec_env"


@pytest.mark.parametrize("path", sorted(SB3_ALIASES) + sorted(SB3_ALIASES.values()))
def test_without_sb3_both_paths_fail_naming_stable_baselines3(path):
    """With stable_baselines3 hidden (a meta-path finder that refuses it), either path raises the
    ModuleNotFoundError that names it, and ``import rhex_gym`` / ``rhex_gym.envs`` still work."""
    code = ("import sys\n"
            "class Hide:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name == 'stable_baselines3' or name.startswith('stable_baselines3.'):\n"
            "            raise ModuleNotFoundError(f'No module named {name!r}', name=name)\n"
            "sys.meta_path.insert(0, Hide())\n"
            "import rhex_gym, rhex_gym.envs\n"
            "try:\n"
            f"    import {path}\n"
            "except ModuleNotFoundError as e:\n"
            "    print(e.name)\n"
            "else:\n"
            "    raise SystemExit('imported without stable_baselines3')\n")
    r = _run(code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().startswith("stable_baselines3"), r.stdout


def test_the_old_hook_strings_name_the_same_functions():
    import importlib

    from rhex_gym.ray import rllib

    for old, new in [("rhex_gym.rllib.worker_setup", rllib.SETUP_HOOK),
                     ("rhex_gym.rllib.runtime_env_hook", rllib.HOOK)]:
        resolved = [getattr(importlib.import_module(s.rpartition(".")[0]), s.rpartition(".")[2]) for s in (old, new)]
        assert resolved[0] is resolved[1]
    # A user who names our setup hook by its old path gets it once, not chained behind itself.
    env = rllib.runtime_env_hook({"worker_process_setup_hook": "rhex_gym.rllib.worker_setup"})
    assert env == {"worker_process_setup_hook": "rhex_gym.rllib.worker_setup"}


def test_a_pickle_naming_the_old_class_path_loads():
    from rhex_gym.ray import rllib

    blob = pickle.dumps(rllib.ChainedSetup("json.dumps"), protocol=2)
    old = blob.replace(b"rhex_gym.ray.rllib", b"rhex_gym.rllib")
    assert old != blob
    hook = pickle.loads(old)
    assert type(hook) is rllib.ChainedSetup and hook.user_hook == "json.dumps"
