"""The stride-map controller from Python: the library command's JSON, the linear policy on the env
(tracking, determinism), and its closed loop measured by evaluate's finite differences on the full plant
against the linearisation's prediction."""

import json

import numpy as np
import pytest

from rhex_gym import ConfigError, control
from rhex_gym.rl import eval as E
from rhex_gym.rl.eigen import closed_loop_eigenvalues
from rhex_gym.rl.policies import from_spec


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
        assert len(d["K"]) == 6 and len(d["K"][0]) == len(p["x"]) + 6
        assert {"open_loop", "closed_loop"} <= set(d["basin"][0])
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
    obs = np.zeros((3, 24), dtype=np.float32)
    obs[:, 21] = 0.55
    a, state = lqr.predict(obs)
    assert a.shape == (3, 6) and state is None and np.all(np.abs(a) <= 1.0)
    assert lqr.predict(obs[0])[0].shape == (6,)


def test_closed_loop_measured_on_the_plant_matches_the_prediction(lqr):
    d = lqr.design_for(0.55)
    predicted = sorted((float(np.hypot(*c)) for c in d["closed_loop"]), reverse=True)
    cl = closed_loop_eigenvalues(lqr, {"target_speed": 0.55}, settle=60)
    assert cl["period"] == 1
    measured = cl["eigenvalues_abs"]
    # The two slowest modes; the float32 observation limits the measured ones to ~1e-3.
    for p, m in zip(predicted[:2], measured[:2]):
        assert abs(p - m) < 2e-3 + 3 * (cl["precision"] or 0.0), (predicted, measured)


def test_from_spec_names():
    assert from_spec("gait:jogging").name == "jogging"
    with pytest.raises(ConfigError, match="control:lqr"):
        from_spec("control:pid")
