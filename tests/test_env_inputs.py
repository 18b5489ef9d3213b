"""Bad input to the envs' kwargs, seeds, indices, reset options and actions raises an error naming the
field, the value and what is allowed, never a silent misreading (a string read as a pair of its
characters, any object as a bool, 1.5 as 1); NumPy scalars are numbers and give the same task as
Python's."""

import json

import gymnasium as gym
import numpy as np
import pytest

from rhex_gym import ActionError, BatchSim, ConfigError, RHexSLIPEnv, RHexSLIPVectorEnv
from rhex_gym.envs.settings import task_dict

ENV = "RHexSLIP-v0"
RANGE_KWARGS = (
    "target_speed",
    "perturbation_speed",
    "perturbation_heading",
    "perturbation_phase",
    "c",
    "k",
    "mass",
    "supply_voltage",
    "clock_jitter",
    "initial_speed",
    "initial_heading",
    "initial_phase",
    "terrain_height_std",
    "terrain_patch_length",
)
DOMAIN_RANGE_KWARGS = ("c", "k", "mass", "supply_voltage", "clock_jitter", "terrain_height_std", "terrain_patch_length")
NUMBER_KWARGS = (
    "speed_weight",
    "stability_weight",
    "energy_weight",
    "survive_bonus",
    "fall_height",
    "perturbation_probability",
)


def task_of(**kwargs):
    return json.loads(RHexSLIPEnv(**kwargs).sim.task_json)


def vec(n=3, **kwargs):
    return RHexSLIPVectorEnv(num_envs=n, num_threads=1, **kwargs)


@pytest.mark.parametrize("name", RANGE_KWARGS)
@pytest.mark.parametrize("value", ["15", "12", "0.5", ("0.5", "1.0"), b"12", {"lo": 1, "hi": 2}, None, True])
def test_a_range_kwarg_takes_no_string_bool_or_mapping(name, value):
    if value is None and name in DOMAIN_RANGE_KWARGS:
        pytest.skip("None keeps the config's value for a domain kwarg")
    with pytest.raises(ConfigError, match=rf"^{name} = .* must be a number or a \(lo, hi\) pair of numbers$"):
        RHexSLIPEnv(**{name: value})


def test_a_string_range_is_rejected_through_gym_make_set_task_and_a_domain_file(tmp_path):
    with pytest.raises(ConfigError, match=r"c = '15' must be a number or a \(lo, hi\) pair"):
        gym.make(ENV, c="15")
    for env in (RHexSLIPEnv(), vec(2)):
        with pytest.raises(ConfigError, match=r"target_speed = '12' must be a number"):
            env.set_task(target_speed="12")
        assert env.task["target_speed"] == 0.55  # the bad change is not kept
    from rhex_gym.rl.config import load_domain

    path = tmp_path / "domain.yaml"
    path.write_text('randomisation:\n  c: "15"\n')
    with pytest.raises(ConfigError, match=r"c = '15' must be a number or a \(lo, hi\) pair"):
        load_domain(path)


@pytest.mark.parametrize(
    "kwargs, plain",
    [
        ({"target_speed": np.float32(0.5)}, {"target_speed": float(np.float32(0.5))}),
        ({"target_speed": np.int64(1)}, {"target_speed": 1}),
        ({"target_speed": np.array(0.8)}, {"target_speed": 0.8}),
        ({"target_speed": (np.float64(0.5), np.float32(1.25))}, {"target_speed": (0.5, 1.25)}),
        ({"target_speed": np.array([0.5, 1.25])}, {"target_speed": [0.5, 1.25]}),
        ({"c": np.int32(12), "mass": np.float64(7.5)}, {"c": 12, "mass": 7.5}),
        ({"perturbation_speed": np.float32(0.25)}, {"perturbation_speed": 0.25}),
        ({"speed_weight": np.float32(0.5), "survive_bonus": np.int64(2)}, {"speed_weight": 0.5, "survive_bonus": 2}),
        ({"lo_rule": {"leg_force": np.float32(0.25), "vertical_force": np.int8(1)}},
         {"lo_rule": {"leg_force": 0.25, "vertical_force": 1.0}}),
        ({"terrain_sensor": np.bool_(True)}, {"terrain_sensor": True}),
    ],
)
def test_numpy_scalars_are_numbers_and_give_the_same_task(kwargs, plain):
    assert task_of(**kwargs) == task_of(**plain)


def test_the_task_of_valid_kwargs_is_what_it_was():
    # The values the core gets, written out: a number is [v, v] (perturbations [-|m|, |m|]), a pair as given.
    t = task_dict({**_defaults(), "target_speed": 0.7, "c": (10, 20), "perturbation_speed": -0.3})
    assert t["target_speed"] == [0.7, 0.7]
    assert t["domain"]["c"] == [10.0, 20.0]
    assert t["perturbation"]["speed"] == [-0.3, 0.3]
    assert t["perturbation"]["heading"] == [-0.4, 0.4]
    assert "terrain_sensor" not in t


def _defaults():
    from rhex_gym.envs.rhex_slip import env_settings

    return env_settings()


@pytest.mark.parametrize("value", ["no", "yes", "", 1, 0, None, [], np.float32(1.0)])
def test_terrain_sensor_must_be_a_bool(value):
    with pytest.raises(ConfigError, match=r"^terrain_sensor = .* must be True or False$"):
        RHexSLIPEnv(terrain_sensor=value)
    with pytest.raises(ConfigError, match=r"terrain_sensor = "):
        RHexSLIPEnv().set_task(terrain_sensor=value)
    assert task_of(terrain_sensor=True)["terrain_sensor"] is True
    assert "terrain_sensor" not in task_of(terrain_sensor=False)  # the core's default: no sensor


@pytest.mark.parametrize("name", NUMBER_KWARGS)
@pytest.mark.parametrize("value", ["abc", "0.5", None, True, [1.0], (0.1, 0.2), 1 + 1j])
def test_a_number_kwarg_names_itself_and_its_value(name, value):
    with pytest.raises(ConfigError, match=rf"^{name} = .* must be a number \(int or float\)$"):
        RHexSLIPEnv(**{name: value})


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"target_speed": float("nan")}, "target_speed"),
        ({"target_speed": (0.3, float("inf"))}, "target_speed"),
        ({"c": (float("-inf"), 20.0)}, "c"),
        ({"speed_weight": float("inf")}, "speed_weight"),
        ({"perturbation_probability": float("nan")}, "perturbation_probability"),
        ({"energy_weight": 10**400}, "energy_weight"),
        ({"lo_rule": {"leg_force": float("nan")}}, r"lo_rule\['leg_force'\]"),
    ],
)
def test_a_non_finite_kwarg_is_named(kwargs, field):
    with pytest.raises(ConfigError, match=rf"^{field} = .* must be finite$"):
        RHexSLIPEnv(**kwargs)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"lo_rule": {"leg_force": "x"}}, r"lo_rule\['leg_force'\] = 'x' must be a number"),
        ({"lo_rule": {"leg_force": None}}, r"lo_rule\['leg_force'\] = None must be a number"),
        ({"lo_rule": ["leg_force"]}, r"lo_rule = \['leg_force'\] must be None, a rule name or a dict"),
        ({"terrain": "flat"}, r"terrain = 'flat' must be None or a dict"),
        ({"terrain": [1]}, r"terrain = \[1\] must be None or a dict"),
        ({"terrain": []}, r"terrain = \[\] must be None or a dict"),
        ({"initial_gait": 3}, r"initial_gait = 3 must be a preset name"),
        ({"action_bounds": {"t_c": 0.5}}, r"action_bounds\.t_c = 0\.5 must be a \(lo, hi\) pair of numbers"),
        ({"action_bounds": {"t_c": (0.2, 0.5, 0.9)}}, r"action_bounds\.t_c = \(0\.2, 0\.5, 0\.9\) must be a \("),
        ({"action_bounds": {"t_c": ("0.3", "0.9")}}, r"action_bounds\.t_c = \('0\.3', '0\.9'\) must be a \(lo, hi\)"),
        ({"action_bounds": {"t_c": "39"}}, r"action_bounds\.t_c = '39' must be a \(lo, hi\)"),
        ({"action_bounds": {"t_c": (0.3, float("nan"))}}, r"action_bounds\.t_c = \(0\.3, nan\) must be finite"),
        ({"action_bounds": [1]}, r"action_bounds = \[1\] must be None or a dict of \(lo, hi\) pairs by field \(t_c"),
        ({"action_bounds": "t_c"}, r"action_bounds = 't_c' must be None or a dict"),
        ({"width": "a"}, r"width = 'a' must be an int"),
        ({"width": 100.7}, r"width = 100\.7 must be an int"),
        ({"height": 0}, r"height = 0 is outside the allowed range \[16, 4096\]"),
        ({"height": 200, "width": True}, r"width = True must be an int"),
    ],
)
def test_bad_env_kwargs_get_named_errors_in_both_envs(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        RHexSLIPEnv(**kwargs)
    with pytest.raises(ConfigError, match=message):
        vec(2, **kwargs)


def test_valid_action_bounds_and_frame_sizes_in_numpy_types_are_kept():
    env = RHexSLIPEnv(action_bounds={"t_c": np.array([0.3, 0.9]), "k_p": [np.float32(10.0), 50]})
    assert env.action_bounds["t_c"] == (0.3, 0.9) and env.action_bounds["k_p"] == (10.0, 50.0)
    env = RHexSLIPEnv(render_mode="rgb_array", width=np.int64(64), height=np.int16(48))
    env.reset(seed=0)
    assert env.render().shape == (48, 64, 3)


# -- the vector env's own kwargs ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"num_envs": 1.5}, r"num_envs = 1\.5 must be an int"),
        ({"num_envs": 2.0}, r"num_envs = 2\.0 must be an int"),
        ({"num_envs": "2"}, r"num_envs = '2' must be an int"),
        ({"num_envs": True}, r"num_envs = True must be an int"),
        ({"max_episode_steps": 1.5}, r"max_episode_steps = 1\.5 must be None or an int in \[1, "),
        ({"max_episode_steps": "a"}, r"max_episode_steps = 'a' must be None or an int in \[1, "),
        ({"max_episode_steps": 0}, r"max_episode_steps = 0 must be None or in \[1, "),
        ({"num_threads": 1.5}, r"num_threads = 1\.5 must be an int"),
        ({"autoreset_mode": "foo"}, r"autoreset_mode = 'foo'; allowed: 'NextStep' .*'SameStep' .*'Disabled'"),
        ({"autoreset_mode": 1}, r"autoreset_mode = 1; allowed: 'NextStep'"),
    ],
)
def test_bad_vector_kwargs_get_named_errors(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        RHexSLIPVectorEnv(**{"num_envs": 2, **kwargs})
    env = RHexSLIPVectorEnv(num_envs=2)
    if "max_episode_steps" in kwargs:
        with pytest.raises(ConfigError, match=message):
            env.max_episode_steps = kwargs["max_episode_steps"]
        assert env.max_episode_steps == 200


def test_vector_kwargs_take_numpy_ints():
    env = RHexSLIPVectorEnv(num_envs=np.int64(2), max_episode_steps=np.int32(7), num_threads=np.uint8(1))
    assert env.num_envs == 2 and type(env.num_envs) is int
    assert env.max_episode_steps == 7 and type(env.max_episode_steps) is int
    assert json.loads(env.sim.task_json)["max_strides"] == 7
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, len(BatchSim.obs_names))
    assert RHexSLIPVectorEnv(num_envs=2, autoreset_mode="SameStep").autoreset_mode.value == "SameStep"


# -- seeds --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "seed, message",
    [
        (-1, r"^seed = -1 must be None or an int >= 0$"),
        (True, r"^seed = True must be None or an int >= 0$"),
        ("123", r"^seed = '123' must be None, an int >= 0 or a list of 3 seeds"),
        (1.5, r"^seed = 1\.5 must be None, an int >= 0 or a list of 3 seeds"),
        (np.float64(1.0), r"^seed = np\.float64\(1\.0\) must be None, an int >= 0 or a list"),
        ([1.7, 0, 1], r"^seed\[0\] = 1\.7 must be None or an int >= 0$"),
        ([0, -1, 1], r"^seed\[1\] = -1 must be None or an int >= 0$"),
        ([0, 1, "a"], r"^seed\[2\] = 'a' must be None or an int >= 0$"),
        ([0, False, 1], r"^seed\[1\] = False must be None or an int >= 0$"),
        (np.array([0, -2, 1]), r"^seed\[1\] = np\.int64\(-2\) must be None or an int >= 0$"),
        ([1], r"^seed: a list of 1 seeds for num_envs = 3$"),
    ],
)
def test_bad_vector_seeds_are_named_like_a_negative_seed(seed, message):
    env = vec(3)
    with pytest.raises(ConfigError, match=message):
        env.reset(seed=seed)


def test_numpy_int_seeds_seed_as_python_ints():
    env = vec(3)
    ref = env.reset(seed=5)[0]
    np.testing.assert_array_equal(env.reset(seed=np.int64(5))[0], ref)
    np.testing.assert_array_equal(env.reset(seed=np.array([5, 6, 7]))[0], ref)
    np.testing.assert_array_equal(env.reset(seed=(np.uint32(5), 6, np.int8(7)))[0], ref)
    other = env.reset(seed=[5, 9, 7])[0]
    assert not np.array_equal(other[1], ref[1])  # the list is read entry by entry
    np.testing.assert_array_equal(other[[0, 2]], ref[[0, 2]])
    single = RHexSLIPEnv()
    ref1 = single.reset(seed=5)[0]
    np.testing.assert_array_equal(single.reset(seed=np.int64(5))[0], ref1)
    np.testing.assert_array_equal(ref1, ref[0])
    with pytest.raises(ConfigError, match=r"^seed = -1 must be None or an int >= 0$"):
        single.reset(seed=-1)
    with pytest.raises(ConfigError, match=r"^seed = 1\.5 must be None or an int >= 0$"):
        single.reset(seed=1.5)


# -- indices, reset options ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda e: e.set_domain(5, c=10.0), r"set_domain: env index = 5 is outside the allowed range \[0, 2\]"),
        (lambda e: e.set_domain(-1, c=10.0), r"set_domain: env index = -1 is outside the allowed range \[0, 2\]"),
        (lambda e: e.set_domain([0, 3], c=10.0), r"set_domain: env index = 3 is outside the allowed range \[0, 2\]"),
        (lambda e: e.set_domain(1.0, c=10.0), r"set_domain: indices = 1\.0 must be None, an env index or a list"),
        (lambda e: e.set_domain("0", c=10.0), r"set_domain: indices = '0' must be None, an env index or a list"),
        (lambda e: e.set_domain([0.5], c=10.0), r"set_domain: env index = 0\.5 must be an int"),
        (lambda e: e.get_domain(3), r"get_domain: env index = 3 is outside the allowed range \[0, 2\]"),
    ],
)
def test_a_bad_env_index_names_the_index_and_the_range(call, message):
    env = vec(3)
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=message):
        call(env)
    assert env.get_domain(np.int64(2)) == env.get_domain([2])
    env.set_domain(np.array([0, 2]), c=11.0)
    env.reset()
    assert [d["c"] for d in env.get_domain()][::2] == [11.0, 11.0]


@pytest.mark.parametrize(
    "options, message",
    [
        ({"target_speed": "a"}, r"options\['target_speed'\] = 'a' must be a number \(int or float\)"),
        ({"c": [10.0, 20.0]}, r"options\['c'\] = \[10\.0, 20\.0\] must be a number"),
        ({"mass": True}, r"options\['mass'\] = True must be a number"),
        ({1: 1.0}, r"options: key 1 must be a str; allowed: target_speed, c, k, mass"),
        ([("c", 10.0)], r"options = \[\('c', 10\.0\)\] must be a dict"),
    ],
)
def test_bad_reset_options_name_the_key(options, message):
    for env in (RHexSLIPEnv(), vec(2)):
        with pytest.raises(ConfigError, match=message):
            env.reset(seed=0, options=options)


def test_reset_options_in_numpy_types_are_the_plain_ones():
    single = RHexSLIPEnv()
    a = single.reset(seed=1, options={"target_speed": np.float32(0.75), "c": np.int64(12)})[0]
    b = single.reset(seed=1, options={"target_speed": float(np.float32(0.75)), "c": 12})[0]
    np.testing.assert_array_equal(a, b)
    assert single.get_domain()["c"] == 12.0


# -- actions ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", [">f8", ">f4", "<f4", ">i8"])
def test_actions_in_any_int_or_float_dtype_and_byte_order_are_the_native_float64_ones(dtype):
    rng = np.random.default_rng(3)
    acts = rng.uniform(-1, 1, (4, 2, 6)).astype(np.dtype(dtype).newbyteorder("=")).astype(np.float64)
    if np.dtype(dtype).kind == "i":
        acts = np.round(acts)  # -1, 0, 1
    for make in (lambda: vec(2), RHexSLIPEnv):
        runs = []
        for cast in (lambda a: a, lambda a: a.astype(dtype)):
            env = make()
            env.reset(seed=4)
            out = []
            for a in acts:
                step = env.step(cast(a if env.__class__ is RHexSLIPVectorEnv else a[0]))
                out.append((np.asarray(step[0]).copy(), np.asarray(step[1])))
            runs.append(out)
        for (o1, r1), (o2, r2) in zip(*runs):
            np.testing.assert_array_equal(o1, o2)
            np.testing.assert_array_equal(r1, r2)


@pytest.mark.parametrize(
    "action, dtype",
    [(np.full(6, "a"), "<U1"), (np.full(6, 0.5 + 1j), "complex128"), (np.ones(6, bool), "bool")],
)
def test_actions_of_strings_complex_numbers_or_bools_are_rejected_naming_the_dtype(action, dtype):
    single = RHexSLIPEnv()
    single.reset(seed=0)
    with pytest.raises(ActionError, match=rf"^action must hold ints or floats .*; got dtype {dtype}$"):
        single.step(action)
    env = vec(2)
    env.reset(seed=0)
    with pytest.raises(ActionError, match=rf"^actions must hold ints or floats .*; got dtype {dtype}$"):
        env.step(np.stack([action, action]))
    with pytest.raises(ActionError, match=r"^action must be an array of numbers"):
        single.step([[0.0] * 6, [0.0]])


def test_a_gait_dict_with_a_non_number_names_the_field():
    env = RHexSLIPEnv()
    gait = {"t_c": 0.53, "duty": 0.32, "phi_s": 0.70, "phi_o": 0.22, "k_p": 34.2, "k_d": "1.19"}
    with pytest.raises(ActionError, match=r"^gait\.k_d = '1\.19' must be a number \(int or float\)$"):
        env.physical_to_action(gait)
    gait["k_d"] = np.float32(1.19)
    np.testing.assert_array_equal(
        env.physical_to_action(gait), env.physical_to_action({**gait, "k_d": float(np.float32(1.19))})
    )
