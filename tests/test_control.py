"""The stride-map controller from Python: the library command's JSON, the linear policy on the env
(tracking, determinism), and its closed loop measured by evaluate's finite differences on the full plant
against the linearisation's prediction."""

import json

import numpy as np
import pytest

from rhex_gym import ConfigError, control
from rhex_gym.envs import spaces as rspaces
from rhex_gym.rl import eval as E
from rhex_gym.rl.eigen import closed_loop_eigenvalues
from rhex_gym.rl.policies import from_spec

OBS = list(rspaces.BatchSim.obs_names)


def test_library_json_schema_and_speeds(cli):
    out = cli("library", "--speeds", "0.45,0.55", "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert {"branches", "entries"} <= set(doc)
    for e in doc["entries"]:
        assert e["found"], e["note"]
        p = e["point"]
        assert abs(p["speed"] - e["target_speed"]) <= 1e-6
        assert {"t_c", "gait", "x", "eigenvalues_abs", "stable", "cost_of_transport"} <= set(p)
        d = e["design"]
        assert d["controllability"]["rank"] == d["controllability"]["dimension"]
        # The gain acts on (x - x*, gait in force - u*, gait before it - u*).
        assert len(d["K"]) == 6 and len(d["K"][0]) == len(p["x"]) + 12
        b = d["basin"][0]
        assert {"open_loop", "closed_loop", "open_loop_scan", "closed_loop_scan"} <= set(b)
        scan = b["closed_loop_scan"]
        assert len(scan["sizes"]) == len(scan["recovered"]) and scan["edge"] <= scan["sizes"][-1]
    for b in doc["branches"]:
        assert len(b["points"]) > 3 and len(b["ends"]) == 2


def test_bad_speeds_are_named_errors(cli):
    with pytest.raises(ConfigError, match="speeds"):
        control.library([-1.0])
    with pytest.raises(ConfigError, match="lo:hi:n"):
        control.parse_speeds("fast")
    out = cli("library", "--speeds", "0.5,nan")
    assert out.returncode == 2 and "speeds" in out.stderr


@pytest.fixture(scope="module")
def lqr():
    return control.LinearStridePolicy.build([0.5, 0.55, 0.6])


def test_the_linear_policy_tracks_its_speed_and_is_deterministic(lqr):
    s1, _ = E.evaluate(lqr, {"target_speed": 0.55}, 4, 123, 60, 1)
    s2, _ = E.evaluate(lqr, {"target_speed": 0.55}, 4, 123, 60, 1)
    assert s1 == s2
    assert s1["falls"] == 0 and abs(s1["mean_speed"] - 0.55) < 0.01, s1


def test_predict_has_the_sb3_shape(lqr):
    obs = np.zeros((3, len(OBS)), dtype=np.float32)
    obs[:, OBS.index("target_speed")] = 0.55
    a, state = lqr.predict(obs)
    assert a.shape == (3, 6) and state is None and np.all(np.abs(a) <= 1.0)
    assert lqr.predict(obs[0])[0].shape == (6,)


# The closed loop on both branches: tripod 2 is mid-sweep at a walking touchdown (its sweep began under
# the gait before the one in force) and in flight at a jogging one.
BRANCH_SPEEDS = {"slow_walking": (0.35, 0.5, 0.7), "jogging": (0.45, 0.55, 0.8, 1.0)}
# The warm-up gait after reset: the jogging preset lies outside the linear law's basin at 1.0 m/s (the
# robot falls while settling, with the design of the steady restart too), the running preset inside it.
WARM_UP = {1.0: "running"}


@pytest.fixture(scope="module")
def branch_policies():
    return {seed: control.LinearStridePolicy(control.library(speeds, seeds=(seed,)))
            for seed, speeds in BRANCH_SPEEDS.items()}


@pytest.mark.parametrize("seed,speed", [(b, v) for b, vs in BRANCH_SPEEDS.items() for v in vs])
def test_closed_loop_measured_on_the_uninterrupted_plant_matches_the_prediction(branch_policies, seed, speed):
    """eig(A - B K) of the design against the closed loop rl/eigen.py measures on the env (finite
    differences of whole env strides, no stride restarted): an independent check of the design model."""
    pol = branch_policies[seed]
    d = pol.design_for(speed)
    assert d["branch"] == seed and abs(d["speed"] - speed) < 1e-9, (d["branch"], d["speed"])
    assert (len(d["x"]) == 4) == (seed == "slow_walking"), "tripod 2 in stance at the touchdown when walking"
    predicted = sorted((float(np.hypot(*c)) for c in d["closed_loop"]), reverse=True)
    cl = closed_loop_eigenvalues(pol, {"target_speed": speed, "initial_gait": WARM_UP.get(speed, "jogging")},
                                 settle=120)
    assert cl["period"] == 1, cl
    measured = cl["eigenvalues_abs"]
    # The two slowest modes, each within its own precision (its change when the step is halved) beside the
    # ~1e-3 floor the float32 observation leaves.
    for p, m, e in zip(predicted[:2], measured[:2], cl["precision_abs"][:2]):
        assert abs(p - m) < 2e-3 + 3 * e, (seed, speed, predicted[:3], measured[:3], cl["precision_abs"][:3])


def test_the_observation_carries_the_gait_before_the_one_in_force():
    from rhex_gym.envs.vector import RHexSLIPVectorEnv

    env = RHexSLIPVectorEnv(num_envs=1, max_episode_steps=None, target_speed=0.5)
    gait = [OBS.index(n) for n in rspaces.ACTION_NAMES]
    prev = [OBS.index(f"prev_{n}") for n in rspaces.ACTION_NAMES]
    obs, _ = env.reset(seed=3)
    # After reset both are the warm-up gait.
    np.testing.assert_array_equal(obs[0, prev], obs[0, gait])
    seen = [obs[0, gait]]
    rng = np.random.default_rng(0)
    for _ in range(4):
        obs, *_ = env.step(rng.uniform(-0.3, 0.3, (1, 6)).astype(np.float32))
        np.testing.assert_array_equal(obs[0, prev], seen[-1])
        seen.append(obs[0, gait])
    assert not np.array_equal(seen[-1], seen[-2])
    # The same seed again gives the same first observation, whatever ran before.
    obs2, _ = env.reset(seed=3)
    np.testing.assert_array_equal(obs2[0, prev], seen[0])
    env.close()


def test_from_spec_names():
    assert from_spec("gait:jogging").name == "jogging"
    with pytest.raises(ConfigError, match="control:lqr"):
        from_spec("control:pid")
