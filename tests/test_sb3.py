"""The SB3 VecEnv over one BatchSim: SB3's env checker, VecEnv behaviour (against DummyVecEnv over single
envs, step for step), VecNormalize, and a short PPO run. Needs the sb3 extra."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.vec_env import (  # noqa: E402
    DummyVecEnv,
    VecCheckNan,
    VecEnv,
    VecMonitor,
    VecNormalize,
)

import rhex_gym  # noqa: E402
from rhex_gym.sb3_vec_env import RHexSLIPVecEnv  # noqa: E402

pytestmark = pytest.mark.sb3
ENV = "RHexSLIP-v0"
N = 4


def test_sb3_check_env_passes_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(ENV).unwrapped, warn=True)


def test_vec_env_matches_dummy_vec_env_of_single_envs():
    kwargs = dict(perturbation_probability=0.5, c=(10.0, 25.0))
    ours = RHexSLIPVecEnv(num_envs=N, max_episode_steps=4, **kwargs)
    ref = DummyVecEnv([lambda: gym.make(ENV, max_episode_steps=4, **kwargs) for _ in range(N)])
    assert isinstance(ours, VecEnv)
    assert ours.observation_space == ref.observation_space and ours.action_space == ref.action_space
    assert ours.seed(21) == ref.seed(21) == [21 + i for i in range(N)]
    o1, o2 = ours.reset(), ref.reset()
    np.testing.assert_array_equal(o1, o2)
    assert o1.dtype == np.float32 and o1.shape == (N, len(rhex_gym.BatchSim.obs_names))
    assert ours.reset_infos == ref.reset_infos
    rng = np.random.default_rng(0)
    jog = ours.vector_env.physical_to_action("jogging")
    dones = truncs = 0
    for t in range(40):
        a = np.clip(jog + rng.normal(0.0, 0.4 if t % 3 else 0.02, (N, 6)), -1, 1).astype(np.float32)
        r1, r2 = ours.step(a), ref.step(a)
        np.testing.assert_array_equal(r1[0], r2[0])
        np.testing.assert_array_equal(r1[1], r2[1])
        assert r1[1].dtype == np.float32 and r1[2].dtype == np.bool_
        np.testing.assert_array_equal(r1[2], r2[2])
        for i, (d1, d2) in enumerate(zip(r1[3], r2[3])):
            assert set(d1) == set(d2), (t, i, set(d1) ^ set(d2))
            for k in d1:
                np.testing.assert_array_equal(d1[k], d2[k], err_msg=f"step {t} env {i} {k}")
        assert ours.reset_infos == ref.reset_infos
        dones += int(r1[2].sum())
        truncs += sum(d["TimeLimit.truncated"] for d in r1[3])
    assert dones > truncs > 0  # both terminations and time-limit truncations happened


def test_seed_options_attrs_and_methods():
    env = RHexSLIPVecEnv(num_envs=3, mass=(6.0, 8.0))
    assert env.get_attr("render_mode") == [None] * 3
    assert env.get_attr("observation_space", indices=[0])[0] == env.observation_space
    assert env.has_attr("action_bounds") and not env.has_attr("no_such_thing")
    assert env.env_is_wrapped(gym.Wrapper) == [False] * 3
    env.set_options([{"target_speed": 1.2}, {}, {"c": 9.0}])  # per-env options
    env.seed(0)
    obs = env.reset()
    target = list(rhex_gym.BatchSim.obs_names).index("target_speed")
    assert obs[0, target] == pytest.approx(1.2) and obs[1, target] == pytest.approx(0.55)
    assert env.reset_infos[2]["c"] == 9.0 and env.reset_infos[1]["c"] == 17.5
    env.seed(0)
    again = env.reset()  # options were used once; seeds again
    assert again[0, target] == pytest.approx(0.55)
    np.testing.assert_array_equal(again[1], obs[1])
    env.env_method("set_domain", indices=[1], mass=9.0)
    env.reset()
    assert [d["mass"] for d in env.env_method("get_domain")][1] == 9.0
    assert env.reset_infos[1]["mass"] == 9.0 and env.reset_infos[0]["mass"] != 9.0
    env.env_method("set_task", target_speed=1.4)
    assert env.reset()[:, target] == pytest.approx(1.4)
    with pytest.raises(rhex_gym.ConfigError, match="every env"):
        env.env_method("set_task", indices=[0], target_speed=1.0)
    gait = env.env_method("physical_to_action", "running", indices=[2])[0]
    np.testing.assert_allclose(env.vector_env.action_to_physical(gait)[0], 0.44, rtol=1e-5)
    env.set_attr("max_episode_steps", 2)
    env.reset()
    # Every episode ends within the 2-stride limit: by a fall in the first stride (env 1 carries 9 kg) or
    # by the time limit in the second; each end comes with its terminal observation.
    _, _, d1, i1 = env.step(np.zeros((3, 6), dtype=np.float32))
    _, _, d2, i2 = env.step(np.zeros((3, 6), dtype=np.float32))
    assert (d1 | d2).all()
    for done, infos in ((d1, i1), (d2, i2)):
        assert all("terminal_observation" in infos[k] for k in np.flatnonzero(done))


def test_vec_normalize_and_wrappers():
    env = VecNormalize(VecCheckNan(VecMonitor(RHexSLIPVecEnv(num_envs=N, max_episode_steps=20)), raise_exception=True))
    obs = env.reset()
    assert obs.shape == (N, len(rhex_gym.BatchSim.obs_names)) and np.isfinite(obs).all()
    for _ in range(30):
        obs, rew, dones, infos = env.step(np.stack([env.action_space.sample() for _ in range(N)]))
        assert np.isfinite(obs).all() and np.isfinite(rew).all()
        for d, i in zip(infos, range(N)):
            if dones[i]:
                assert np.isfinite(d["terminal_observation"]).all()
    assert env.obs_rms.count > 1
    env.close()


def test_rendering_through_sb3():
    env = RHexSLIPVecEnv(num_envs=4, render_mode="rgb_array", width=120, height=80)
    env.reset()
    big = env.render()
    assert big.shape == (160, 240, 3) and big.dtype == np.uint8


def test_ppo_smoke_run():
    """PPO learns on the VecEnv end to end, and its updates move the policy (its speed is benchmarked by
    `rhex-gym perf --workload`, not timed here)."""
    env = VecNormalize(RHexSLIPVecEnv(num_envs=8, max_episode_steps=50))
    model = PPO("MlpPolicy", env, n_steps=128, batch_size=256, n_epochs=2, seed=0, device="cpu", verbose=0)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(total_timesteps=4096)
    assert model.num_timesteps >= 4096
    assert any(not (a == b.detach()).all() for a, b in zip(before, model.policy.parameters()))
    assert np.isfinite(env.obs_rms.mean).all() and env.obs_rms.count > 4096
