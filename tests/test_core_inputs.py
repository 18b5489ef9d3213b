"""Bad input at the core's Python boundary (found by a review): a named ConfigError, never a panic, a
silent misreading or a NaN."""

import math
import pickle

import numpy as np
import pytest

from rhex_gym import BatchSim, ConfigError, _rhex, analysis, control

JOGGING = [0.53, 0.32, 0.70, 0.22, 34.2, 1.19]


@pytest.mark.parametrize("x, match", [
    ([], r"x has 0 coordinates; a section state is \(v, delta, tau\), or \(v, delta, tau, p_rel\)"),
    ([0.9], r"x has 1 coordinates"),
    ([0.9, -0.8, 0.03, 0.0, 1.0], r"x has 5 coordinates"),
    ([0.9, -0.8, 1e300], r"x\[2\] \(tau\) = 1e300 is outside the allowed range \[-0.53, 0.53\]"),
    ([1e308, -0.8, 0.03], r"x\[0\] \(v\) = 1e308 is outside the allowed range \[0, 20\]"),
    ([0.9, -0.8, 0.03, 1e300], r"x\[3\] \(p_rel\) = 1e300"),
    ([0.9, 2.0, 0.03], r"x\[1\] \(delta\) = 2 is outside the allowed range \(-1.57"),
    ([0.9, float("nan"), 0.03], r"x\[1\] \(delta\) = NaN"),
])
def test_section_states_are_checked_before_a_stride_is_taken(x, match):
    with pytest.raises(ConfigError, match=match):
        analysis.trajectory(x, 3)
    with pytest.raises(ConfigError, match=match):
        control.linear_design(x, JOGGING, basin=False)


def test_a_valid_section_state_still_gives_a_finite_trajectory():
    fp = analysis.analyze("jogging")["fixed_point"]["values"]
    tr = analysis.trajectory(fp, 2)
    assert all(np.all(np.isfinite(v)) for v in tr.values())


@pytest.mark.parametrize("state, match", [
    ({"vy": 1e12}, r"state.vy = 1e12 is outside the allowed range \[-100, 100\]"),
    ({"y": 1e300}, r"state.y = 1e300 is outside the allowed range \[-1000000, 1000000\]"),
    ({"z": 0.0}, r"state.z = 0 is outside the allowed range \(0, 1000\]"),
    ({"y": "a"}, r"state.y = 'a' must be a number"),
    ({"w": 1.0}, r"unknown state key \"w\"; allowed: y, z, vy, vz"),
])
def test_set_state_names_the_key_value_and_range(state, match):
    sim = BatchSim(1, seed=0)
    before = pickle.dumps(sim)
    with pytest.raises(ConfigError, match=match):
        sim.set_state(0, state)
    assert pickle.dumps(sim) == before, "a refused state leaves the env as it was"


def test_a_negative_or_too_large_env_index_gets_the_range():
    sim = BatchSim(2, seed=0)
    for call in (lambda: sim.get_domain(-1), lambda: sim.set_state(2, {"y": 0.0}), lambda: sim.capture([0, -3])):
        with pytest.raises(ConfigError, match=r"index = (-1|2|-3) is outside the allowed range \[0, 2\)"):
            call()


@pytest.mark.parametrize("kwargs, match", [
    ({"config": {"robot": [9.8, 70.0]}}, r"config.robot must be a table of named keys, got an array"),
    ({"config": {"plant": "dop853"}}, r"config.plant must be a table of named keys, got a string"),
    ({"task": {"perturbation": [1]}}, r"task.perturbation must be a table of named keys, got an array"),
    ({"config": {"robot": {"mass": float("nan")}}}, r"config.robot.mass = NaN must be finite"),
    ({"task": {"target_speed": [float("inf"), 1.0]}}, r"task.target_speed\[0\] = inf must be finite"),
])
def test_config_and_task_tables_are_tables_and_numbers_are_finite(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        BatchSim(1, **kwargs)


def test_a_table_written_as_an_array_in_toml_is_refused(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("robot = [9.8, 70.0]\n")
    with pytest.raises(ConfigError, match=r"config.robot must be a table of named keys, got an array"):
        BatchSim(1, config=str(p))


def test_an_atlas_over_one_field_twice_is_refused():
    with pytest.raises(ConfigError, match=r"two different gait fields, got t_c twice"):
        _rhex.atlas_json([(0.3, 0.4)], "t_c", "t_c")


def test_range_errors_print_extreme_values_in_exponent_form():
    with pytest.raises(ConfigError) as e:
        BatchSim(1, config={"robot": {"mass": 1e300}})
    assert "robot.mass = 1e300 is outside the allowed range [0.1, 1000]" in str(e.value)
    assert len(str(e.value)) < 200


def test_a_plant_too_stiff_for_the_stepper_is_truncated_not_hung():
    cfg = {"motor": {"armature_resistance": 0.001, "torque_constant": 10.0, "speed_constant": 0.0},
           "plant": {"max_steps_per_stride": 2000}}
    sim = BatchSim(1, config=cfg, seed=0, num_threads=1)
    sim.reset(seed=220840189)
    obs, reward, terminated, truncated, info = sim.step(np.array([[5.0, 0.98, 0.01, -math.pi / 2, 0.0, 90.83]]))
    assert info["reason"][0] == 7, info["reason"]  # step_budget
    assert truncated[0] and not terminated[0], "a step budget truncates the episode, it does not terminate it"
    assert np.all(np.isfinite(obs)) and np.isfinite(reward[0])


@pytest.mark.parametrize("vy", [1e12, 1e32, 1e300])
def test_a_restored_absurd_speed_ends_as_diverged_not_as_an_internal_error(vy):
    import json

    state = json.loads(BatchSim(2, seed=0).__getstate__())
    state[0][1]["sim"]["x"][2] = vy
    sim = BatchSim(1, seed=0)
    sim.__setstate__(json.dumps(state).encode())
    obs, reward, terminated, truncated, info = sim.step(np.tile(JOGGING, (2, 1)))
    assert info["reason"][1] == 3 and terminated[1], info["reason"]  # non_finite (diverged), not 6 (internal)
    assert info["reason"][0] == 0 and np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))


def test_a_dict_config_error_names_the_key_without_a_place_in_internal_json():
    with pytest.raises(ConfigError) as e:
        BatchSim(1, config={"robot": {"masss": 7.0}})
    msg = str(e.value)
    assert msg.startswith("config.robot.masss: unknown field `masss`, expected one of") and "line" not in msg, msg
