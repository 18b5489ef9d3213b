"""The native vector env: it equals N single envs (Gymnasium's SyncVectorEnv over gymnasium.make) step for
step in both autoreset modes, and follows Gymnasium's vector API."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import rhex_gym
from rhex_gym import ActionError, RHexSLIPVectorEnv

ENV = "RHexSLIP-v0"
N = 4
TARGET = list(rhex_gym.BatchSim.obs_names).index("target_speed")


def assert_same(a, b, path="info"):
    """Exact equality of nested info dicts / arrays / object arrays (final_obs)."""
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{k}]")
    elif isinstance(a, dict):
        assert isinstance(b, dict), path
        assert set(a) == set(b), (path, sorted(set(a) ^ set(b)))
        for k in a:
            assert_same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert b.dtype == object and a.shape == b.shape, path
        for i, (x, y) in enumerate(zip(a, b)):
            if x is None:
                assert y is None, f"{path}[{i}]"
            else:
                assert_same(x, y, f"{path}[{i}]")
    else:
        a, b = np.asarray(a), np.asarray(b)
        assert a.shape == b.shape, (path, a.shape, b.shape)
        assert a.dtype == b.dtype, (path, a.dtype, b.dtype)
        np.testing.assert_array_equal(a, b, err_msg=path)


def pair(mode, max_episode_steps, **kwargs):
    native = gym.make_vec(ENV, num_envs=N, max_episode_steps=max_episode_steps, autoreset_mode=mode, **kwargs)
    sync = SyncVectorEnv(
        [lambda: gym.make(ENV, max_episode_steps=max_episode_steps, **kwargs) for _ in range(N)],
        autoreset_mode=mode,
    )
    return native, sync


def actions_for(env, rng, steps):
    """Half random actions (which fall within a few strides) and half near jogging (which runs on)."""
    jog = env.physical_to_action("jogging")
    out = []
    for t in range(steps):
        a = rng.uniform(-1.0, 1.0, (N, 6)).astype(np.float32)
        a[N // 2 :] = np.clip(jog + rng.normal(0.0, 0.05, (N - N // 2, 6)), -1, 1)
        if t % 7 == 3:
            a[0] = 3.0  # clipped to +1
        out.append(a)
    return out


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_equals_single_envs_step_for_step(mode):
    # perturbations and randomisation exercise every random draw; max_episode_steps=5 many truncations
    kwargs = dict(perturbation_probability=0.5, mass=(6.0, 8.0), lo_rule={"vertical_force": 1, "leg_force": 1})
    native, sync = pair(mode, 5, **kwargs)
    assert isinstance(native.unwrapped, RHexSLIPVectorEnv)
    assert native.metadata["autoreset_mode"] == mode
    assert native.single_observation_space == sync.single_observation_space
    assert native.observation_space == sync.observation_space
    assert native.action_space == sync.action_space
    o1, i1 = native.reset(seed=11)
    o2, i2 = sync.reset(seed=11)
    assert_same(o1, o2, "obs")
    assert_same(i1, i2, "reset info")
    seen = {"term": 0, "trunc": 0, "final": 0}
    for t, a in enumerate(actions_for(native.unwrapped, np.random.default_rng(0), 60)):
        r1 = native.step(a)
        r2 = sync.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated", "info"), r1, r2):
            assert_same(x, y, f"step {t} {name}")
        assert r1[0] in native.observation_space
        seen["term"] += int(r1[2].sum())
        seen["trunc"] += int(r1[3].sum())
        seen["final"] += int("final_obs" in r1[4])
    assert seen["term"] > 0 and seen["trunc"] > 0
    assert (seen["final"] > 0) == (mode == AutoresetMode.SAME_STEP)
    # A reseed mid-run with a list (None: not reseeded) still matches.
    seeds = [3, None, 5, None]
    assert_same(native.reset(seed=seeds), sync.reset(seed=seeds), "reseed")
    a = actions_for(native.unwrapped, np.random.default_rng(1), 1)[0]
    assert_same(native.step(a), sync.step(a), "after reseed")
    native.close()
    sync.close()


def test_the_cores_time_limit_is_gymnasiums_time_limit():
    # The core truncates the vector env's episodes (task.max_strides) by TimeLimit's rule, which
    # truncates the single env's: at the limit, also where the episode terminates there, reason 0 for
    # a time limit. A one-stride limit also checks that the reset's warm-up stride does not count.
    weak = np.array([1.0, 0.8, 1.2, 0.4, 5.0, 0.1])  # falls within a stride
    for limit in (1, 2):
        native = gym.make_vec(ENV, num_envs=2, max_episode_steps=limit, autoreset_mode=AutoresetMode.DISABLED)
        singles = [gym.make(ENV, max_episode_steps=limit) for _ in range(2)]
        native.reset(seed=3)
        for i, e in enumerate(singles):
            e.reset(seed=3 + i)
        jog = native.unwrapped.physical_to_action("jogging")
        for t in range(limit):
            # Env 1 runs on the weak gait in the last stride only, so that it falls exactly at the limit.
            acts = np.stack([jog, native.unwrapped.physical_to_action(weak) if t == limit - 1 else jog])
            _, reward, term, trunc, info = native.step(acts)
            for i, e in enumerate(singles):
                _, r, te, tr, inf = e.step(acts[i])
                assert (r, te, tr, inf["reason"]) == (reward[i], term[i], trunc[i], info["reason"][i]), (limit, t, i)
        assert trunc.all() and list(term) == [False, True] and list(info["reason"]) == [0.0, 1.0]
        assert reward[0] != 0.0 and info["strides"][0] == limit


def test_next_step_autoreset_semantics():
    env = gym.make_vec(ENV, num_envs=2, max_episode_steps=3)
    obs, _ = env.reset(seed=0)
    jog = np.repeat(env.unwrapped.physical_to_action("jogging")[None], 2, axis=0)
    for _ in range(3):
        obs, rew, term, trunc, info = env.step(jog)
    assert trunc.all() and not term.any()
    assert (info["reason"] == 0).all() and (info["strides"] == 3).all()
    # The next step resets instead of stepping: its action is ignored (even NaN), reward 0, new episode.
    bad = jog.copy()
    bad[:] = np.nan
    obs, rew, term, trunc, info = env.step(bad)
    assert (rew == 0).all() and not term.any() and not trunc.any()
    assert (info["strides"] == 0).all()
    obs, rew, term, trunc, info = env.step(jog)
    assert (info["strides"] == 1).all() and (rew != 0).all()
    with pytest.raises(ActionError, match="finite"):
        env.step(bad)


def test_same_step_autoreset_semantics():
    env = gym.make_vec(ENV, num_envs=3, max_episode_steps=2, autoreset_mode=AutoresetMode.SAME_STEP)
    env.reset(seed=0)
    jog = np.repeat(env.unwrapped.physical_to_action("jogging")[None], 3, axis=0)
    _, _, _, trunc, info = env.step(jog)
    assert not trunc.any() and "final_obs" not in info
    obs, rew, term, trunc, info = env.step(jog)
    assert trunc.all()
    assert info["_final_obs"].all() and info["_final_info"].all()
    assert all(o in env.single_observation_space for o in info["final_obs"])
    assert (info["final_info"]["strides"] == 2).all() and info["final_info"]["_strides"].all()
    assert (info["strides"] == 0).all()  # obs and info are those of the new episode
    assert not np.array_equal(obs, np.stack(info["final_obs"]))
    _, _, _, _, info = env.step(jog)
    assert (info["strides"] == 1).all()


def test_info_is_dict_of_arrays_with_masks():
    env = gym.make_vec(ENV, num_envs=N)
    _, info = env.reset(seed=0)
    for names in (rhex_gym.BatchSim.reward_names, rhex_gym.BatchSim.info_names):
        for k in names:
            assert info[k].shape == (N,) and info[f"_{k}"].dtype == np.bool_ and info[f"_{k}"].all()
    _, reward, _, _, info = env.step(env.action_space.sample())
    terms = sum(info[k] for k in rhex_gym.BatchSim.reward_names)
    np.testing.assert_allclose(terms, reward, rtol=0, atol=1e-12)


def test_reset_mask_and_disabled_mode():
    env = gym.make_vec(ENV, num_envs=3, max_episode_steps=None, autoreset_mode=AutoresetMode.DISABLED)
    obs0, _ = env.reset(seed=7)
    jog = np.repeat(env.unwrapped.physical_to_action("jogging")[None], 3, axis=0)
    obs1, *_ = env.step(jog)
    mask = np.array([False, True, False])
    obs2, info = env.reset(seed=7, options={"reset_mask": mask})
    np.testing.assert_array_equal(obs2[1], obs0[1])  # env 1 back at its seeded start
    np.testing.assert_array_equal(obs2[[0, 2]], obs1[[0, 2]])  # the others untouched
    np.testing.assert_array_equal(info["_x_position"], mask)
    assert info["x_position"][0] == 0.0  # outside the mask: zeros, as SyncVectorEnv leaves them
    with pytest.raises(rhex_gym.ConfigError, match="reset_mask"):
        env.reset(options={"reset_mask": [True, False, True]})
    with pytest.raises(rhex_gym.ConfigError, match="reset_mask"):
        env.reset(options={"reset_mask": np.zeros(3, dtype=bool)})


def test_seeding_follows_gymnasium():
    env = gym.make_vec(ENV, num_envs=2)
    a, _ = env.reset(seed=5)
    b, _ = env.reset()
    c, _ = env.reset(seed=5)
    d, _ = env.reset()
    np.testing.assert_array_equal(a, c)
    np.testing.assert_array_equal(b, d)
    assert not np.array_equal(a, b)
    single = gym.make(ENV)
    np.testing.assert_array_equal(single.reset(seed=6)[0], a[1])  # env i is seeded seed + i
    # An unseeded first reset draws the core's seeds from np_random: reproducible from it.
    e1 = gym.make_vec(ENV, num_envs=2)
    e2 = gym.make_vec(ENV, num_envs=2)
    e2.unwrapped.np_random = np.random.default_rng(1)
    e1.unwrapped.np_random = np.random.default_rng(1)
    np.testing.assert_array_equal(e1.reset()[0], e2.reset()[0])


def test_results_do_not_depend_on_threads():
    runs = []
    for threads in (1, 2):
        env = gym.make_vec(ENV, num_envs=6, num_threads=threads, perturbation_probability=0.3)
        env.reset(seed=1)
        rng = np.random.default_rng(2)
        runs.append([env.step(rng.uniform(-0.3, 0.3, (6, 6)).astype(np.float32))[:4] for _ in range(10)])
    for x, y in zip(*runs):
        for u, v in zip(x, y):
            np.testing.assert_array_equal(u, v)


def test_pickle_round_trip_continues_identically():
    env = gym.make_vec(ENV, num_envs=3, max_episode_steps=4, perturbation_probability=0.5).unwrapped
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(5):
        env.step(rng.uniform(-0.2, 0.2, (3, 6)).astype(np.float32))
    copy = pickle.loads(pickle.dumps(env))
    for _ in range(6):
        a = rng.uniform(-0.2, 0.2, (3, 6)).astype(np.float32)
        assert_same(env.step(a), copy.step(a), "step")
    assert_same(env.reset(), copy.reset(), "reset")


def test_domain_and_task_methods():
    env = gym.make_vec(ENV, num_envs=3, mass=(6.0, 8.0)).unwrapped
    env.reset(seed=0)
    env.set_domain(indices=[1], mass=9.5, c=10.0)
    _, info = env.reset()
    assert info["mass"][1] == 9.5 and info["c"][1] == 10.0
    assert info["mass"][0] != 9.5 and info["c"][0] == 17.5
    assert env.get_domain(1)[0]["mass"] == 9.5
    env.set_domain(indices=[1])
    _, info = env.reset()
    assert info["mass"][1] != 9.5
    _, info = env.reset(options={"target_speed": 1.3})
    assert (info["c"] == 17.5).all()
    env.set_task(target_speed=1.1, perturbation_probability=1.0)
    obs, _ = env.reset(seed=0)
    assert env.task["target_speed"] == 1.1
    np.testing.assert_allclose(obs[:, TARGET], 1.1, rtol=1e-6)
    _, _, _, _, info = env.step(np.zeros((3, 6), dtype=np.float32))
    assert (info["perturbed"] == 1).all()
    env.max_episode_steps = 2  # from the next reset, like set_task
    env.step(np.zeros((3, 6), dtype=np.float32))
    assert not env.step(np.zeros((3, 6), dtype=np.float32))[3].any()
    env.reset()
    env.step(np.zeros((3, 6), dtype=np.float32))
    assert env.step(np.zeros((3, 6), dtype=np.float32))[3].all()
    with pytest.raises(rhex_gym.ConfigError, match="width"):
        env.set_task(width=100)
    with pytest.raises(rhex_gym.ConfigError):
        env.set_task(target_speed=-1.0)


def test_render_frames():
    env = gym.make_vec(ENV, num_envs=2, render_mode="rgb_array")
    env.reset(seed=0)
    frames = env.render()
    assert len(frames) == 2 and frames[0].shape == (320, 480, 3) and frames[0].dtype == np.uint8
    env.step(np.repeat(env.unwrapped.physical_to_action("jogging")[None], 2, axis=0))
    after = env.render()
    assert not np.array_equal(frames[0], after[0])
    lists = gym.make_vec(ENV, num_envs=2, render_mode="rgb_array_list")
    lists.reset(seed=0)
    lists.step(np.zeros((2, 6), dtype=np.float32))
    assert all(len(f) > 5 for f in lists.render())
