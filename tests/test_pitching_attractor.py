"""`rhex-gym attractor` under the pitching body: the point model's classification on the pitching section,
with the point model as its limit (pitch locked)."""

from __future__ import annotations

import json

import pytest

from rhex_gym import analysis

PITCHING = "configs/pitching.toml"


def _config(repo, lock: bool) -> dict:
    import tomllib

    cfg = tomllib.loads((repo / PITCHING).read_text())
    cfg["body"]["lock_pitch"] = lock
    return cfg


@pytest.fixture
def repo():
    import pathlib

    return pathlib.Path(__file__).resolve().parents[1]


def test_pitch_locked_attractor_is_the_point_models(repo):
    """With pitch locked the pitching plant is the point model: the same kind, period and touchdown
    sequence of a 200-stride jogging run under leg_force."""
    locked = _config(repo, True)
    point = {**locked, "plant": {**locked["plant"], "body": "point"}}
    a = analysis.attractor("jogging", "leg_force", 200, locked)
    b = analysis.attractor("jogging", "leg_force", 200, point)
    assert a["kind"] == b["kind"] and a["period_strides"] == b["period_strides"] and a["strides"] == b["strides"]
    assert max(abs(x - y) for x, y in zip(a["td_speed"], b["td_speed"])) < 1e-8
    assert abs(a["mean_speed"] - b["mean_speed"]) < 1e-9
    assert a["td_theta"] and max(abs(t) for t in a["td_theta"]) == 0.0


def test_the_command_reports_the_pitching_body(cli, repo):
    out = cli("attractor", "--config", str(repo / PITCHING), "--gait", "slow_walking", "--strides", "60", "--json")
    doc = json.loads(out.stdout)
    assert doc["body"] == "pitching" and doc["gait"] == "slow_walking" and doc["strides"] == 60
    assert doc["kind"] in ("periodic", "quasi-periodic", "chaotic") and doc["pitch_range"] >= 0.0
    point = json.loads(cli("attractor", "--gait", "slow_walking", "--strides", "60", "--json").stdout)
    assert "body" not in point and "pitch_range" not in point
