"""The env under the pitching body (`[plant] body = "pitching"`, configs/pitching.toml) from Python: BatchSim,
gymnasium.make and the vector env step it, the observation gains pitch and pitch_rate at the end, pitch
locked is the point model's env, results do not depend on threads, the new domain keys are checked by name
and refused by the point body, a body end on the ground is a fall, and a pickled state continues exactly."""

import pathlib
import pickle

import gymnasium as gym
import numpy as np
import pytest

import rhex_gym  # noqa: F401 (registers RHexSLIP-v0)
from rhex_gym import BatchSim, ConfigError

ROOT = pathlib.Path(__file__).resolve().parents[1]
PITCHING = ROOT / "configs" / "pitching.toml"
GAITS = {p["name"]: [p[k] for k in ("t_c", "duty", "phi_s", "phi_o", "k_p", "k_d")] for p in rhex_gym.presets()}


def _configs(tmp_path, numerics: str | None) -> tuple[str, str]:
    """A point config and the pitching config with pitch locked, both in the numerics tier ``numerics``."""
    tier = f'numerics = "{numerics}"\n' if numerics else ""
    text = PITCHING.read_text().replace("lock_pitch = false", "lock_pitch = true")
    assert "lock_pitch = true" in text and "[plant]\n" in text
    locked, point = tmp_path / "locked.toml", tmp_path / "point.toml"
    locked.write_text(text.replace("[plant]\n", "[plant]\n" + tier))
    point.write_text("[plant]\n" + tier)
    return str(point), str(locked)


def test_batchsim_appends_pitch_and_pitch_rate():
    sim = BatchSim(3, config=str(PITCHING), seed=1, num_threads=1)
    assert sim.body == "pitching" and sim.obs_dim == len(BatchSim.obs_names) + 2
    assert sim.observation_names == list(BatchSim.obs_names) + ["pitch", "pitch_rate"]
    assert set(sim.extra_obs_bounds) == {"pitch", "pitch_rate"}
    obs, _ = sim.reset(seed=2)
    assert obs.shape == (3, sim.obs_dim)
    pitches = []
    for _ in range(5):
        obs, _, term, trunc, _ = sim.step(np.tile(GAITS["jogging"], (3, 1)))
        assert not term.any() and not trunc.any()
        pitches.append(obs[:, -2])
        state = sim.get_state()
        assert state["pitch"].shape == (3,)
    assert np.abs(pitches).max() > 1e-3  # a free body pitches
    point = BatchSim(2, seed=1)
    assert point.body == "point" and point.obs_dim == len(BatchSim.obs_names) and point.extra_obs_bounds == {}
    assert "pitch" not in point.get_state() and "inertia" not in point.get_domain(0)


# Each plant steps to its tier's tolerances, differently (three legs against one lumped leg): in the
# analysis tier the two envs agree to 3e-11 over 8 strides at every preset, in the env tier (rtol 1e-10) a
# gait's transient from the drawn start amplifies the difference to 2e-9 (jogging, third stride).
@pytest.mark.parametrize("numerics, tol", [("analysis", 1e-9), (None, 1e-8)])
@pytest.mark.parametrize("gait", ["slow_walking", "medium_walking", "jogging", "running", "jogging_table3"])
def test_pitch_locked_equals_the_point_env(tmp_path, gait, numerics, tol):
    task = {"initial_gait": gait, "perturbation": {"probability": 0.3, "speed": [-0.1, 0.1], "phase": [-0.01, 0.01]}}
    point_cfg, locked_cfg = _configs(tmp_path, numerics)
    point = BatchSim(2, config=point_cfg, seed=4, num_threads=1, task=task)
    locked = BatchSim(2, config=locked_cfg, seed=4, num_threads=1, task=task)
    n = len(BatchSim.obs_names)
    a, _ = point.reset(seed=4)
    b, _ = locked.reset(seed=4)
    assert np.abs(a - b[:, :n]).max() <= 1e-6  # float32 observations
    assert (b[:, n:] == 0).all()  # held level
    rows = [BatchSim.info_rows.index(k) for k in ("x_velocity", "td_speed", "td_phase", "electrical_energy")]
    for _ in range(6):
        oa, ra, ta, _, ia = point.step_table(np.tile(GAITS[gait], (2, 1)))
        ob, rb, tb, _, ib = locked.step_table(np.tile(GAITS[gait], (2, 1)))
        assert (ta == tb).all()
        assert np.abs(ra - rb).max() <= tol
        assert np.abs(oa - ob[:, :n]).max() <= 1e-6 and (ob[:, n:] == 0).all()
        assert np.abs(ia[rows] - ib[rows]).max() <= tol * 100  # energy in J: a relative tolerance


def _run(sim, steps=12):
    out = []
    for _ in range(steps):
        r = sim.step_autoreset(np.tile(GAITS["jogging"], (sim.num_envs, 1)), "same_step")
        out.append([np.asarray(x).copy() for x in r])
    return out


def test_results_do_not_depend_on_threads_or_batch_size():
    task = {"max_strides": 5, "perturbation": {"probability": 0.5},
            "domain": {"inertia": [0.05, 0.4], "hip_spacing": [0.1, 0.25]}}
    one = _run(BatchSim(4, config=str(PITCHING), seed=9, num_threads=1, task=task))
    two = _run(BatchSim(4, config=str(PITCHING), seed=9, num_threads=2, task=task))
    single = _run(BatchSim(1, config=str(PITCHING), seed=9, num_threads=1, task=task))
    tables = (4, 7)  # the info tables are (rows, N); the other outputs are (N, ...)
    for a, b, c in zip(one, two, single):
        for k, (x, y, z) in enumerate(zip(a, b, c)):
            assert np.array_equal(x, y)
            env0 = x[:, :1] if k in tables else x[:1]
            assert np.array_equal(env0, z)


def test_domain_keys_are_checked_by_name_and_refused_by_the_point_body():
    with pytest.raises(ConfigError, match=r"domain\.inertia\[0\]"):
        BatchSim(1, config=str(PITCHING), task={"domain": {"inertia": [0.0, 1.0]}})
    with pytest.raises(ConfigError, match=r"task\.domain\.hip_spacing\[1\] = 0\.3"):
        BatchSim(1, config=str(PITCHING), task={"domain": {"hip_spacing": [0.1, 0.3]}})
    sim = BatchSim(1, config=str(PITCHING), seed=0)
    with pytest.raises(ConfigError, match=r"hip_spacing = 0\.4"):
        sim.set_domain(0, {"hip_spacing": 0.4})
    sim.set_domain(0, {"inertia": 0.5})
    sim.reset()
    assert sim.get_domain(0)["inertia"] == 0.5
    with pytest.raises(ConfigError, match=r"task\.domain\.inertia.*pitching"):
        BatchSim(1, task={"domain": {"inertia": [0.1, 0.2]}})
    point = BatchSim(1, seed=0)
    for key in ("inertia", "hip_spacing"):
        with pytest.raises(ConfigError, match=rf"{key}.*point body"):
            point.set_domain(0, {key: 0.1})
        with pytest.raises(ConfigError, match=rf"{key}.*point body"):
            point.reset(options={key: 0.1})
    with pytest.raises(ConfigError, match=r"state\.pitch.*point body"):
        point.set_state(0, {"pitch": 0.1})


def test_a_body_end_on_the_ground_is_terminated():
    sim = BatchSim(1, config=str(PITCHING), seed=2)
    sim.reset(seed=2)
    z = float(sim.get_state()["z"][0])
    pitch = -float(np.arcsin((z - 0.008) / 0.265))  # the front end 8 mm above the ground
    sim.set_state(0, {"pitch": pitch, "pitch_rate": -40.0})
    _, _, term, trunc, info = sim.step(np.array([GAITS["jogging"]]))
    assert term[0] and not trunc[0] and info["reason"][0] == 1.0  # Termination::Fall
    assert sim.get_state()["z"][0] > 0.05  # the COM did not fall


def test_gymnasium_make_and_the_vector_env_run_the_pitching_body():
    env = gym.make("RHexSLIP-v0", config=str(PITCHING))
    assert env.observation_space.shape == (32,) and env.unwrapped.obs_names[-2:] == ("pitch", "pitch_rate")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    for _ in range(3):
        obs, reward, term, trunc, _ = env.step(env.unwrapped.physical_to_action("jogging"))
        assert env.observation_space.contains(obs) and np.isfinite(reward)
    venv = gym.make_vec("RHexSLIP-v0", num_envs=3, vectorization_mode="vector_entry_point", config=str(PITCHING))
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 32)
    obs, *_ = venv.step(np.tile(env.unwrapped.physical_to_action("jogging"), (3, 1)))
    assert venv.single_observation_space.contains(obs[0])
    with pytest.raises(ConfigError, match=r"render_mode.*pitching"):
        gym.make("RHexSLIP-v0", config=str(PITCHING), render_mode="rgb_array")


def test_a_pickled_pitching_batch_continues_exactly():
    sim = BatchSim(2, config=str(PITCHING), seed=3, task={"perturbation": {"probability": 0.5}})
    _run(sim, 3)
    copy = pickle.loads(pickle.dumps(sim))
    for a, b in zip(_run(sim, 4), _run(copy, 4)):
        for x, y in zip(a, b):
            assert np.array_equal(x, y)
