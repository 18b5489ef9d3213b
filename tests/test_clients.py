"""Third-party client patterns on RHexSLIP-v0 (no SB3 needed): CleanRL's ppo_continuous_action.py env
stack on Gymnasium 1.x and ``make_vec`` in sync and async mode (video: tests/test_render.py)."""

import gymnasium as gym
import numpy as np
import pytest

import rhex_gym  # noqa: F401

ENV = "rhex_gym:RHexSLIP-v0"


def cleanrl_make_env(env_id, gamma):
    """CleanRL's ppo_continuous_action.py make_env (gymnasium-1.x branch), verbatim in its wrappers."""

    def thunk():
        env = gym.make(env_id)
        env = gym.wrappers.FlattenObservation(env)
        env = gym.wrappers.RecordEpisodeStatistics(env)
        env = gym.wrappers.ClipAction(env)
        env = gym.wrappers.NormalizeObservation(env)
        env = gym.wrappers.TransformObservation(env, lambda obs: np.clip(obs, -10, 10), env.observation_space)
        env = gym.wrappers.NormalizeReward(env, gamma=gamma)
        env = gym.wrappers.TransformReward(env, lambda reward: np.clip(reward, -10, 10))
        return env

    return thunk


def test_cleanrl_env_stack_runs_through_episode_ends():
    envs = gym.vector.SyncVectorEnv([cleanrl_make_env(ENV, 0.99) for _ in range(2)],
                                    autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP)
    assert isinstance(envs.single_action_space, gym.spaces.Box)
    obs, _ = envs.reset(seed=1)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(40):
        obs, reward, terminated, truncated, infos = envs.step(rng.normal(size=(2, 6)).astype(np.float32))
        assert np.isfinite(obs).all() and np.isfinite(reward).all()
        ends += int(np.sum(terminated | truncated))
        if "episode" in infos:
            assert np.isfinite(infos["episode"]["r"][infos["_episode"]]).all()
    assert ends > 0  # random gaits fall: the episode statistics and autoreset were exercised
    envs.close()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_sync_and_async_equal_the_single_env(mode):
    envs = gym.make_vec(ENV, num_envs=2, vectorization_mode=mode)
    single = gym.make(ENV)
    obs, _ = envs.reset(seed=[5, 6])
    one, _ = single.reset(seed=5)
    np.testing.assert_array_equal(obs[0], one)
    jog = single.unwrapped.physical_to_action("jogging")
    for _ in range(5):
        obs, reward, *_ = envs.step(np.stack([jog, jog]))
        one, r, *_ = single.step(jog)
        np.testing.assert_array_equal(obs[0], one)
        assert reward[0] == r
    envs.close()
