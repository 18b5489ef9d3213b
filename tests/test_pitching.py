"""The pitching body from the front door (issue 25): `[plant] body = "pitching"` through `rhex-gym analyze`
and `rhex_gym.analysis.analyze`, its limit (pitch locked is the point model), and the commands that do not
run it yet refusing it by name. The plant itself is tested in tests/pitching.rs."""

import json
import pathlib

import gymnasium as gym
import pytest

import rhex_gym  # noqa: F401 (registers RHexSLIP-v0)
from rhex_gym import ConfigError, analysis

ROOT = pathlib.Path(__file__).resolve().parents[1]
PITCHING = ROOT / "configs" / "pitching.toml"


def _locked_config(tmp_path) -> str:
    text = PITCHING.read_text().replace("lock_pitch = false", "lock_pitch = true")
    assert "lock_pitch = true" in text
    path = tmp_path / "locked.toml"
    path.write_text(text)
    return str(path)


def test_pitch_locked_is_the_point_model_through_analyze(tmp_path):
    # With theta held at 0 the three legs of a tripod stay parallel and equal: the pitching record's gait
    # must be the point model's, computed by the other plant, to Newton's tolerance.
    r = analysis.analyze("slow_walking", config=_locked_config(tmp_path))
    assert r["schema"] == "rhex-gym.analyze.pitching/1" and r["body"]["lock_pitch"] is True
    assert r["periodic"] and r["residual"] <= 1e-10, r["note"]
    pm = r["point_model"]
    assert pm["periodic"] and pm["period_strides"] == 1
    assert abs(r["mean_speed"] - pm["mean_speed"]) < 1e-8
    assert abs(r["stride_period"] - pm["stride_period"]) < 1e-8
    assert r["pitch_amplitude"] == 0.0
    # The point model's eigenvalues are among the locked map's (whose extra pitch rows are zero).
    for m in pm["eigenvalues_abs"]:
        assert min(abs(m - e) for e in r["eigenvalues_abs"]) < 1e-4, (m, r["eigenvalues_abs"])


def test_the_pitching_body_pitches_and_is_reported_beside_the_point_model(cli):
    p = cli("analyze", "--gait", "medium_walking", "--config", str(PITCHING), "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["schema"] == "rhex-gym.analyze.pitching/1" and r["body"]["lock_pitch"] is False
    assert r["periodic"] and r["residual"] <= 1e-10, r["note"]
    assert r["pitch_amplitude"] > 1e-3  # a free body pitches under the hip torques' reaction
    assert r["fixed_point"]["labels"][:5] == ["v", "delta", "tau", "theta", "omega"]
    assert r["point_model"]["periodic"]
    text = cli("analyze", "--gait", "medium_walking", "--config", str(PITCHING))
    assert text.returncode == 0 and "point model:" in text.stdout and "pitching:" in text.stdout, text.stderr


def test_the_env_and_batchsim_run_a_pitching_config_and_refuse_rendering_it_by_name():
    # The env under the pitching body is tested in tests/test_pitching_env.py.
    assert rhex_gym.BatchSim(2, config=str(PITCHING)).obs_dim == len(rhex_gym.BatchSim.obs_names) + 2
    assert gym.make("RHexSLIP-v0", config=str(PITCHING)).observation_space.shape == (32,)
    with pytest.raises(ConfigError, match=r"plant\.body"):
        gym.make("RHexSLIP-v0", config=str(PITCHING), render_mode="rgb_array")


def test_bad_body_values_name_the_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(PITCHING.read_text().replace("inertia = 0.177", "inertia = -1.0"))
    with pytest.raises(ConfigError, match=r"body\.inertia.*-1"):
        analysis.analyze("jogging", config=str(bad))
    bad.write_text("[plant]\nbody = \"pitchng\"\n")
    with pytest.raises(ConfigError, match=r"pitchng"):
        analysis.analyze("jogging", config=str(bad))


def test_the_stride_trace_closes_on_the_periodic_gait(tmp_path):
    # A trace from the pitching fixed point must end a stride later where it started (pitch, height) and
    # have covered the record's mean speed times its period: the record and the trace agree.
    r = analysis.analyze("medium_walking", config=str(PITCHING))
    tr = analysis.pitching_trace("medium_walking", config=str(PITCHING), dt=0.002)
    assert tr["pitching_start"] == "periodic gait"
    t, y, z, theta = tr["pitching"][-1]
    _, _, z0, theta0 = tr["pitching"][0]
    assert abs(t - r["stride_period"]) < 1e-9
    assert abs(y - r["mean_speed"] * r["stride_period"]) < 1e-6
    assert abs(z - z0) < 1e-8 and abs(theta - theta0) < 1e-8
    assert max(abs(s[3]) for s in tr["pitching"]) > 1e-3  # it pitches within the stride
    pt = tr["point"][-1]
    assert abs(pt[0] - r["point_model"]["stride_period"]) < 1e-9
    from rhex_gym import plots

    assert plots.pitching_stride(tr, tmp_path / "p.png").stat().st_size > 10_000
