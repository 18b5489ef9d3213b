"""The Ray modules live in ``rhex_gym.ray``; their earlier import paths (``rhex_gym.rllib``, ``rhex_gym.sweep``,
``rhex_gym.cluster``, ``rhex_gym.atlas_ray``) are the same module objects, whichever is imported first, so
the hook strings Ray imports by name and pickled class paths work under either."""

from __future__ import annotations

import pickle
import subprocess
import sys

import pytest

ALIASES = {"rhex_gym.rllib": "rhex_gym.ray.rllib", "rhex_gym.sweep": "rhex_gym.ray.sweep",
           "rhex_gym.cluster": "rhex_gym.ray.cluster", "rhex_gym.atlas_ray": "rhex_gym.ray.atlas"}


@pytest.mark.parametrize("old_first", [True, False])
@pytest.mark.parametrize("old", sorted(ALIASES))
def test_the_old_path_is_the_same_module(old, old_first):
    """In a fresh interpreter, so that the order of the two imports is the one under test."""
    new = ALIASES[old]
    first, second = (old, new) if old_first else (new, old)
    parent, _, leaf = old.rpartition(".")
    code = (f"import importlib, sys\n"
            f"a = importlib.import_module({first!r}); b = importlib.import_module({second!r})\n"
            f"from {parent} import {leaf} as c\n"
            f"assert a is b is c is sys.modules[{old!r}] is sys.modules[{new!r}], (a, b, c)\n"
            "print(b.__name__)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == new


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
