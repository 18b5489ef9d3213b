"""Training on a mixture of conditions with a terminal fall cost (rhex_gym/rl/mixture.py, configs/ppo_mixture.yaml):
the config's list of conditions, the mixture's seeding (env j seeded s + j, as one VecEnv of n_envs robots, which
rhex-gym evaluate's seed check relies on), the fall cost on terminations only, and the state round trip of
checkpoints. Needs stable-baselines3 (the `sb3` extra)."""

import copy
import pathlib

import numpy as np
import pytest

from rhex_gym import ConfigError
from rhex_gym.rl.config import condition_kwargs, load_domain, load_train_config, parse_train_config, zoo_config

ROOT = pathlib.Path(__file__).resolve().parents[1]


def config(**rx):
    return {"RHexSLIP-v0": {"n_envs": 3, "n_timesteps": 64, "n_steps": 8, "batch_size": 8},
            "rhex_gym": {"condition": ["nominal", "strong"], "max_episode_steps": 40, **rx}}


def test_a_list_of_conditions_is_a_mixture():
    cfg = load_train_config(ROOT / "configs" / "ppo_mixture.yaml")
    assert cfg.condition == "mixture" and cfg.mixture == ["nominal", "perturbed", "perturbed_dr", "rough"]
    dom = load_domain(ROOT / "configs" / "domain_default.yaml")
    assert cfg.mixture_kwargs == [condition_kwargs(dom, c) for c in cfg.mixture]
    assert "perturbation_probability" not in cfg.env_kwargs and cfg.env_kwargs["speed_weight"] == 2.0
    assert cfg.fall_cost == 20.0
    with pytest.raises(ConfigError, match="rhex_gym.condition"):
        parse_train_config(config(condition=["nominal", "windy"]))
    with pytest.raises(ConfigError, match="rhex_gym.condition"):
        parse_train_config(config(condition=["nominal", "nominal"]))
    with pytest.raises(ConfigError, match=r"rhex_gym.fall_cost = -1 is outside the allowed range \[0, inf\)"):
        parse_train_config(config(fall_cost=-1))
    with pytest.raises(ConfigError, match="rl-zoo3"):  # its single env kwargs cannot hold a mixture
        zoo_config(cfg)


@pytest.fixture
def sb3():
    return pytest.importorskip("stable_baselines3")


def test_mixture_env_j_is_seeded_s_plus_j(sb3):
    from rhex_gym.rl.mixture import MixtureVecEnv, blocks, make_vec_env
    from rhex_gym.sb3_vec_env import RHexSLIPVecEnv

    cfg = parse_train_config(config())
    assert blocks(3, 2) == [2, 1] and blocks(32, 4) == [8, 8, 8, 8]
    mix = make_vec_env(cfg)
    assert isinstance(mix, MixtureVecEnv) and mix.num_envs == 3
    kw = {"max_episode_steps": 40, "num_threads": 1}
    a = RHexSLIPVecEnv(num_envs=2, **kw, **cfg.mixture_kwargs[0], **cfg.env_kwargs)
    b = RHexSLIPVecEnv(num_envs=1, **kw, **cfg.mixture_kwargs[1], **cfg.env_kwargs)
    mix.seed(5)
    a.seed(5)
    b.seed(7)
    np.testing.assert_array_equal(mix.reset(), np.concatenate([a.reset(), b.reset()]))
    rng = np.random.default_rng(0)
    for _ in range(30):
        act = rng.uniform(-0.3, 0.3, (3, 6)).astype(np.float32)
        o, r, d, _ = mix.step(act)
        oa, ra, da, _ = a.step(act[:2])
        ob, rb, db, _ = b.step(act[2:])
        np.testing.assert_array_equal(o, np.concatenate([oa, ob]))
        np.testing.assert_array_equal(r, np.concatenate([ra, rb]))
        np.testing.assert_array_equal(d, np.concatenate([da, db]))
    for e in (mix, a, b):
        e.close()


def test_fall_cost_applies_to_terminations_only_and_state_round_trips(sb3):
    from rhex_gym.rl.mixture import FallCost, make_vec_env

    cfg = parse_train_config(config(fall_cost=7.5))
    plain, costly = make_vec_env(cfg), FallCost(make_vec_env(cfg), cfg.fall_cost)
    for e in (plain, costly):
        e.seed(11)
        e.reset()
    act = np.tile(np.array([[0.9, -0.9, 0.9, -0.9, -0.9, -0.9]], dtype=np.float32), (3, 1))  # a bad gait: falls
    falls = limits = 0
    snap = None
    for k in range(80):
        if k == 20:
            snap = copy.deepcopy(costly.get_state())
        _, r0, d0, i0 = plain.step(act)
        _, r1, d1, _ = costly.step(act)
        fell = np.array([d and not i["TimeLimit.truncated"] for d, i in zip(d0, i0)])
        np.testing.assert_array_equal(d0, d1)
        np.testing.assert_array_equal(r1, r0 - np.float32(7.5) * fell)
        falls += int(fell.sum())
        limits += int((d0 & ~fell).sum())
    assert falls > 0  # the cost was exercised
    # A restored state continues as the original did (what a checkpoint's resume needs).
    again = FallCost(make_vec_env(cfg), cfg.fall_cost)
    again.seed(11)
    again.reset()
    again.set_state(snap)
    ref = FallCost(make_vec_env(cfg), cfg.fall_cost)
    ref.seed(11)
    ref.reset()
    for _ in range(20):
        ref.step(act)
    for _ in range(10):
        o1, r1, _, _ = again.step(act)
        o2, r2, _, _ = ref.step(act)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
