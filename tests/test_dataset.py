"""`rhex-gym dataset`: episodes recorded as a Minari dataset whose stored env spec rebuilds the env, and whose
episodes replay bit for bit (recorded seed + recorded actions -> recorded observations and rewards, exactly).
Needs Minari with HDF5 storage (the `dataset` extra); skipped without it. Datasets go under tmp_path only."""

import sys

import numpy as np
import pytest

from rhex_gym import ConfigError


@pytest.fixture
def minari(tmp_path, monkeypatch):
    mn = pytest.importorskip("minari")
    pytest.importorskip("h5py")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    return mn


def test_dataset_round_trip_replays_bit_for_bit(minari, tmp_path):
    from rhex_gym.cli import main
    from rhex_gym.rl import dataset as D
    from rhex_gym.rl.config import condition_kwargs, load_domain

    root = tmp_path / "datasets"
    # Kicks and a randomised plant, so that the replay depends on the seed, and doubled kicks so that some
    # episodes fall (an episode ended by termination replays as one).
    assert main(["dataset", "gait:running", "--condition", "strong", "--episodes", "6", "--strides", "60",
                 "--seed", "700", "--root", str(root), "--dataset-id", "rhex-gym/test-running-v0",
                 "--no-progress"]) == 0
    ds = minari.load_dataset("rhex-gym/test-running-v0")
    assert ds.total_episodes == 6
    env = ds.recover_environment()
    kw = env.spec.kwargs
    for k, v in condition_kwargs(load_domain(None), "strong").items():
        assert kw[k] == (list(v) if isinstance(v, tuple) else v)
    assert env.spec.max_episode_steps == 60
    env.close()
    ended = set()
    for ep in ds.iterate_episodes():
        assert D.episode_seed(ds, ep.id) == 700 + ep.id
        obs, rew = D.replay(ds, ep)
        assert obs.shape == ep.observations.shape
        assert np.array_equal(obs, ep.observations)  # exactly, not approximately
        assert np.array_equal(rew, ep.rewards)
        ended.add("fall" if ep.terminations[-1] else "limit")
    # A different seed gives a different episode: the check above can fail.
    ep = next(ds.iterate_episodes([0]))
    env = ds.recover_environment()
    obs, _ = env.reset(seed=701)
    assert not np.array_equal(obs, ep.observations[0])
    env.close()
    assert ended == {"fall", "limit"}  # both kinds of end were replayed (these seeds: one fall of six)


def test_dataset_refuses_an_existing_id(minari, tmp_path):
    from rhex_gym.rl import dataset as D

    D.record("gait:jogging", "nominal", 1, 5, 0, tmp_path / "datasets", dataset_id="rhex-gym/x-v0")
    with pytest.raises(ConfigError, match="already exists"):
        D.record("gait:jogging", "nominal", 1, 5, 0, tmp_path / "datasets", dataset_id="rhex-gym/x-v0")


def test_missing_minari_names_the_extra(monkeypatch):
    from rhex_gym.rl import dataset as D

    monkeypatch.setitem(sys.modules, "minari", None)
    with pytest.raises(ConfigError, match=r"rhex-gym\[dataset\]"):
        D.minari()
