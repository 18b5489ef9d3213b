"""RHexSLIP-v0, the single env: registration, Gymnasium's env checker, spaces and the action map,
rewards and info, seeding, options, task and domain methods, rendering and pickling."""

import copy
import json
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import rhex_gym
from rhex_gym import ActionError, BatchSim, ConfigError, RHexSLIPEnv, RHexSLIPVectorEnv
from rhex_gym.envs import spaces as rspaces
from rhex_gym.envs.render import TRIPOD

OBS = list(BatchSim.obs_names)
GAIT_COLS = [OBS.index(n) for n in rspaces.ACTION_NAMES]
TARGET = OBS.index("target_speed")

ENV = "RHexSLIP-v0"
GAIT_NAMES = ("t_c", "duty", "phi_s", "phi_o", "k_p", "k_d")


def jog(env):
    return env.unwrapped.physical_to_action("jogging")


def test_registered_with_native_vector_entry_point():
    env = gym.make(ENV)
    assert isinstance(env.unwrapped, RHexSLIPEnv)
    assert env.spec.max_episode_steps == 200
    assert gym.spec(ENV).vector_entry_point == "rhex_gym.envs.vector:RHexSLIPVectorEnv"
    venv = gym.make_vec(ENV, num_envs=3)
    assert type(venv) is RHexSLIPVectorEnv and venv.num_envs == 3
    assert venv.max_episode_steps == 200


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"render_mode": "rgb_array"},
        {
            "perturbation_probability": 1.0,
            "clock_jitter": (0.0, 0.2),
            "mass": (5.0, 9.0),
            "lo_rule": {"leg_force": 1, "rest_length": 1},
        },
    ],
)
def test_gymnasium_env_checker_passes_without_warnings(kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(ENV, **kwargs).unwrapped, skip_render_check=False)


def test_spaces():
    env = gym.make(ENV).unwrapped
    assert env.action_space == gym.spaces.Box(-1, 1, (6,), np.float32)
    space = env.observation_space
    assert space.dtype == np.float32 and space.shape == (len(OBS),)
    assert np.isfinite(space.low).all() and np.isfinite(space.high).all()
    assert env.obs_names == tuple(BatchSim.obs_names)
    b = rspaces.observation_bounds(*rspaces.action_bounds(), 0.17)
    for name, (lo, hi) in b.items():
        i = env.obs_names.index(name)
        assert space.low[i] == np.float32(lo) and space.high[i] == np.float32(hi)
    assert b["duty"] == (0.2, 0.8) and b["td_height"] == (0.0, 0.17)


def test_observations_stay_inside_the_space_under_randomisation():
    env = gym.make(
        ENV,
        perturbation_probability=0.5,
        perturbation_speed=1.0,
        clock_jitter=0.2,
        c=(0.0, 40.0),
        k=(800.0, 3000.0),
        supply_voltage=(15.0, 35.0),
        lo_rule={"vertical_force": 1, "leg_force": 1, "literal_eq14": 1, "rest_length": 1},
    ).unwrapped
    rng = np.random.default_rng(0)
    for episode in range(40):
        obs, _ = env.reset(seed=episode)
        assert obs in env.observation_space
        for _ in range(30):
            a = np.clip(jog(env) + rng.normal(0, 0.3, 6), -1, 1).astype(np.float32)
            obs, _, term, trunc, info = env.step(a)
            assert obs in env.observation_space, dict(zip(env.obs_names, obs))
            if term or trunc:
                break


def test_reward_terms_sum_to_the_reward_and_info_is_scalar():
    env = gym.make(ENV, perturbation_probability=0.5)
    _, info = env.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(20):
        _, reward, term, trunc, info = env.step(np.clip(jog(env) + rng.normal(0, 0.2, 6), -1, 1))
        terms = [info[k] for k in BatchSim.reward_names]
        assert reward == pytest.approx(sum(terms), abs=1e-12)
        assert info["reward_survive"] == (0.0 if term else 1.0)
        if term or trunc:
            break
    assert set(BatchSim.info_names) <= set(info)
    assert set(BatchSim.reward_names) <= set(info)
    assert all(type(v) is float for v in info.values())


def test_reward_weights_are_kwargs():
    base = gym.make(ENV)
    weighted = gym.make(ENV, speed_weight=2.0, stability_weight=0.0, energy_weight=0.1, survive_bonus=0.5)
    base.reset(seed=0)
    weighted.reset(seed=0)
    for _ in range(3):
        _, _, _, _, a = base.step(jog(base))
        _, _, _, _, b = weighted.step(jog(weighted))
    assert b["reward_speed"] == pytest.approx(2.0 * a["reward_speed"])
    assert b["reward_stability"] == 0.0
    assert b["reward_energy"] == pytest.approx(2.0 * a["reward_energy"])
    assert b["reward_survive"] == 0.5


def test_actions_are_clipped_and_non_finite_raises():
    env = gym.make(ENV).unwrapped
    low, high = rspaces.action_bounds()
    np.testing.assert_array_equal(env.action_to_physical(np.full(6, 7.5)), high)
    np.testing.assert_array_equal(env.action_to_physical(-np.ones(6)), low)
    env.reset(seed=0)
    obs_clipped = env.step(np.full(6, 4.0, dtype=np.float32))[0]
    env.reset(seed=0)
    obs_edge = env.step(np.ones(6, dtype=np.float32))[0]
    np.testing.assert_array_equal(obs_clipped, obs_edge)
    np.testing.assert_allclose(obs_edge[GAIT_COLS], high, rtol=1e-6)
    for bad in (np.nan, np.inf, -np.inf):
        a = np.zeros(6, dtype=np.float32)
        a[2] = bad
        with pytest.raises(ActionError, match="phi_s"):
            env.step(a)
    with pytest.raises(ActionError, match="shape"):
        env.step(np.zeros(5))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6))
def test_action_map_is_affine_clipped_and_inverted(values):
    a = np.array(values)
    low, high = rspaces.action_bounds()
    g = rhex_gym.action_to_physical(a)
    assert np.all(g >= low) and np.all(g <= high)
    np.testing.assert_allclose(g, low + (np.clip(a, -1, 1) + 1) / 2 * (high - low), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rhex_gym.physical_to_action(g), np.clip(a, -1, 1), atol=1e-6)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.one_of(st.floats(-3.0, 3.0), st.sampled_from([-1.0, 1.0, -0.0, 0.0, float("nan"), float("inf")])),
        min_size=6,
        max_size=6,
    )
)
def test_the_single_env_action_map_is_the_array_map_bit_for_bit(values):
    # The single env maps its action in plain Python (rspaces.single_action_to_physical): the same gait as
    # action_to_physical to the bit, and the same error for a non-finite field.
    low, high = rspaces.action_bounds({"t_c": (0.25, 0.9), "k_d": (0.3, 2.0)})
    try:
        expected = rspaces.action_to_physical(np.array(values), (low, high))
    except ActionError as e:
        with pytest.raises(ActionError) as got:
            rspaces.single_action_to_physical(values, low.tolist(), high.tolist())
        assert str(got.value) == str(e)
        return
    got = np.array(rspaces.single_action_to_physical(values, low.tolist(), high.tolist()))
    assert got.tobytes() == expected.tobytes(), (got, expected)


def test_physical_action_helpers_round_trip_table3():
    env = gym.make(ENV).unwrapped
    for p in rhex_gym.presets():
        physical = np.array([p[k] for k in GAIT_NAMES])
        for gait in (p["name"], p, physical, list(physical)):
            a = env.physical_to_action(gait)
            assert a.dtype == np.float32 and a in env.action_space
            np.testing.assert_allclose(env.action_to_physical(a), physical, rtol=1e-6, atol=1e-6)
    batch = rhex_gym.physical_to_action(np.stack([np.array([p[k] for k in GAIT_NAMES]) for p in rhex_gym.presets()]))
    assert batch.shape == (5, 6)
    env.reset(seed=0)
    obs = env.step(env.physical_to_action("running"))[0]
    np.testing.assert_allclose(obs[GAIT_COLS], [0.44, 0.39, 0.84, 0.10, 18.4, 0.42], rtol=1e-6)
    with pytest.raises(ActionError, match="t_c"):
        env.physical_to_action([1.5, 0.3, 0.7, 0.2, 30.0, 1.0])
    with pytest.raises(ActionError, match="unknown preset"):
        env.physical_to_action("moonwalk")
    with pytest.raises(ActionError, match="missing"):
        env.physical_to_action({"t_c": 0.5})


def test_action_bounds_kwarg():
    env = gym.make(ENV, action_bounds={"t_c": (0.4, 0.6), "k_p": (10, 40)}).unwrapped
    assert env.action_bounds["t_c"] == (0.4, 0.6) and env.action_bounds["duty"] == (0.2, 0.8)
    assert env.action_to_physical(np.zeros(6))[0] == pytest.approx(0.5)
    with pytest.raises(ConfigError, match="duty"):
        gym.make(ENV, action_bounds={"duty": (0.5, 1.0)})  # the core needs duty < 1
    with pytest.raises(ConfigError, match="unknown"):
        gym.make(ENV, action_bounds={"period": (0.4, 0.6)})


def test_seeding_follows_gymnasium_and_matches_the_core():
    env = gym.make(ENV, perturbation_probability=0.5)
    runs = []
    for seed in (4, 4, 5):
        obs = [env.reset(seed=seed)[0]]
        obs += [env.step(jog(env))[0] for _ in range(5)]
        obs.append(env.reset()[0])  # an unseeded reset continues the seeded stream
        runs.append(np.stack(obs))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])
    core = BatchSim(1, seed=4, task={"perturbation": {"probability": 0.5}})
    np.testing.assert_array_equal(core.reset(seed=4)[0][0], runs[0][0])
    # An unseeded first reset draws the core's seed from np_random, so np_random decides everything.
    a, b = gym.make(ENV).unwrapped, gym.make(ENV).unwrapped
    a.np_random = np.random.default_rng(9)
    b.np_random = np.random.default_rng(9)
    np.testing.assert_array_equal(a.reset()[0], b.reset()[0])


def test_time_limit_is_gymnasium_s():
    env = gym.make(ENV, max_episode_steps=3)
    env.reset(seed=0)
    flags = [env.step(jog(env))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    raw = RHexSLIPEnv()  # no TimeLimit: the core never truncates a steady gait
    raw.reset(seed=0)
    for _ in range(210):
        _, _, term, trunc, info = raw.step(jog(raw))
        assert not (term or trunc)
    assert info["strides"] == 210


def test_a_terminated_episode_repeats_its_last_result():
    env = gym.make(ENV).unwrapped
    env.reset(seed=0)
    # A slow clock with weak gains cannot carry the robot: it falls in its first stride.
    weak = env.physical_to_action(np.array([1.0, 0.8, 1.2, 0.4, 5.0, 0.1]))
    for _ in range(20):
        last = env.step(weak)
        if last[2]:
            break
    assert last[2] and last[4]["reason"] == 1.0  # a fall
    again = env.step(np.zeros(6, dtype=np.float32))
    np.testing.assert_array_equal(again[0], last[0])
    assert again[1:4] == last[1:4]


def test_reset_options_are_one_shot():
    env = gym.make(ENV)
    _, info = env.reset(seed=0, options={"c": 9.0, "lo_rule": "leg_force", "target_speed": 1.25})
    assert info["c"] == 9.0 and info["lo_rule"] == 1.0
    obs, _, _, _, info = env.step(jog(env))
    assert obs[TARGET] == pytest.approx(1.25) and info["c"] == 9.0
    obs, info = env.reset()
    assert info["c"] == 17.5 and info["lo_rule"] == 0.0 and obs[TARGET] == pytest.approx(0.55)
    with pytest.raises(ConfigError):
        env.reset(options={"leg_stiffness": 1.0})


def test_domain_randomisation_and_set_domain():
    env = gym.make(ENV, c=(5.0, 30.0), lo_rule={"vertical_force": 1, "leg_force": 1}).unwrapped
    draws = [env.reset(seed=s)[1] for s in range(30)]
    cs = [d["c"] for d in draws]
    assert 5.0 <= min(cs) < max(cs) <= 30.0
    assert {d["lo_rule"] for d in draws} == {0.0, 1.0}
    env.set_domain(mass=8.5, c=12.0)
    for _ in range(3):
        _, info = env.reset()
        assert info["mass"] == 8.5 and info["c"] == 12.0
    assert env.get_domain()["mass"] == 8.5
    env.set_domain()
    assert len({env.reset()[1]["c"] for _ in range(5)}) > 1
    with pytest.raises(ConfigError, match="stiffness"):
        env.set_domain(stiffness=1.0)


def test_set_task_applies_from_the_next_reset():
    env = gym.make(ENV).unwrapped
    env.reset(seed=0)
    env.set_domain(mass=8.0)
    env.set_task(target_speed=(1.0, 1.2), perturbation_probability=1.0)
    assert env.task["target_speed"] == 0.55  # pending
    obs, info = env.reset(seed=1)
    assert env.task["target_speed"] == (1.0, 1.2)
    assert 1.0 <= obs[TARGET] <= 1.2 and info["mass"] == 8.0
    assert env.step(jog(env))[4]["perturbed"] == 1.0
    with pytest.raises(ConfigError, match="render_mode"):
        env.set_task(render_mode="rgb_array")
    with pytest.raises(ConfigError):
        env.set_task(fall_height=1.0)


def test_set_task_keeps_the_core_and_equals_a_fresh_env():
    # The core takes the new task (BatchSim.set_task) instead of being rebuilt, and the episode that
    # follows is the one a fresh env with those kwargs gives, draw for draw.
    kw = dict(target_speed=(0.8, 1.0), perturbation_probability=0.7, mass=(6.0, 8.0), clock_jitter=0.05)
    env = gym.make(ENV).unwrapped
    env.reset(seed=0)
    core = env.sim
    env.set_task(**kw)
    fresh = gym.make(ENV, **kw).unwrapped
    runs = []
    for e in (env, fresh):
        obs, info = e.reset(seed=5)
        steps = [e.step(jog(e)) for _ in range(8)]
        runs.append([obs, [s[0] for s in steps], [s[1] for s in steps], [s[4]["perturbed"] for s in steps]])
    assert env.sim is core and json.loads(core.task_json)["perturbation"]["probability"] == 0.7
    for a, b in zip(*runs):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert sum(runs[0][3]) > 0


def _robot_pixels(frame):
    return sum(int(np.all(frame == np.array(c, dtype=np.uint8), axis=-1).sum()) for c in TRIPOD)


def test_rgb_array_frame_shows_the_robot():
    env = gym.make(ENV, render_mode="rgb_array", width=300, height=200)
    assert env.metadata["render_fps"] == pytest.approx(1 / 0.53)  # one frame a step: jogging's strides per second
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (200, 300, 3) and first.dtype == np.uint8
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 4  # not blank
    assert _robot_pixels(first) > 100  # both tripods' colours are drawn
    for _ in range(3):
        env.step(jog(env))
    frame = env.render()
    assert _robot_pixels(frame) > 100 and not np.array_equal(frame, first)
    # Robot drawn where the COM is: the middle column band holds the body colour.
    assert np.all(frame[:, 140:160] == np.array([55, 58, 70], dtype=np.uint8), axis=-1).any()


def test_rgb_array_list_gives_the_frames_of_the_last_stride():
    env = gym.make(ENV, render_mode="rgb_array_list")
    env.reset(seed=0)
    assert len(env.render()) == 1
    env.step(jog(env))
    frames = env.render()
    assert 20 <= len(frames) <= 30  # a 0.53 s stride at 50 fps
    assert not np.array_equal(frames[0], frames[len(frames) // 2])
    with pytest.warns(UserWarning, match="render_mode"):
        assert RHexSLIPEnv().render() is None  # no render mode: a warning, no frame


def test_pickle_and_deepcopy_continue_identically():
    env = gym.make(ENV, perturbation_probability=0.5, clock_jitter=0.05, render_mode="rgb_array")
    env.reset(seed=8)
    rng = np.random.default_rng(0)
    for _ in range(4):
        env.step(np.clip(jog(env) + rng.normal(0, 0.1, 6), -1, 1))
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        a_rng, b_rng = np.random.default_rng(5), np.random.default_rng(5)
        original = pickle.loads(pickle.dumps(env))
        for _ in range(5):
            a = original.step(np.clip(jog(env) + a_rng.normal(0, 0.1, 6), -1, 1))
            b = clone.step(np.clip(jog(env) + b_rng.normal(0, 0.1, 6), -1, 1))
            np.testing.assert_array_equal(a[0], b[0])
            assert a[1:] == b[1:]
        np.testing.assert_array_equal(original.render(), clone.render())
        np.testing.assert_array_equal(original.reset()[0], clone.reset()[0])


def test_bad_kwargs_raise():
    with pytest.raises(ConfigError):
        gym.make(ENV, target_speed=(1.0, 0.5))
    with pytest.raises(ConfigError, match="target_speed"):
        gym.make(ENV, target_speed="fast")
    with pytest.raises(ConfigError, match="render_mode"):
        RHexSLIPEnv(render_mode="depth_array")
    with pytest.raises(TypeError):
        gym.make(ENV, no_such_kwarg=1)


def test_the_env_kwarg_defaults_are_the_cores_task_defaults():
    # One owner for every default: the core's TaskSpec::default. The env's signature must agree with it.
    from rhex_gym.envs.rhex_slip import env_settings, task_dict

    core = dict(rspaces.TASK_DEFAULTS)
    core["domain"] = {k: v for k, v in core["domain"].items() if v is not None}
    assert task_dict(env_settings(), max_strides=core["max_strides"]) == core
    assert gym.spec(ENV).max_episode_steps == rspaces.MAX_EPISODE_STEPS == core["max_strides"]


def test_get_domain_and_its_first_name_get_params_agree():
    sim = BatchSim(2, seed=0)
    sim.set_domain(1, {"mass": 8.0})
    sim.reset()
    assert sim.get_domain(1) == sim.get_params(1) and sim.get_domain(1)["mass"] == 8.0
