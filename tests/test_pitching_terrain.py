"""`rhex-gym terrain` under the pitching body: the largest steps survived, beside the point model's, as the
command prints them (the plant's terrain rules are tested in tests/pitching_terrain.rs)."""

from __future__ import annotations

import json
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_the_pitching_terrain_command_reports_both_bodies(cli):
    out = cli("terrain", "--config", str(ROOT / "configs/pitching.toml"), "--gait", "slow_walking", "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["schema"] == "rhex-gym.terrain.pitching/1"
    (g,) = doc["gaits"]
    assert g["gait"] == "slow_walking" and g["periodic"] and g["stable"]
    # The bisection's two tolerances bracket the same step, and each body survives a positive one.
    for key in ("max_step_down", "max_step_up"):
        assert 0.0 < g[key] <= doc["max_height"]
        assert abs(g[key] - g[f"{key}_half_tol"]) <= doc["tolerance"]
    # The point model's columns are the point command's own numbers for the same gait.
    point = json.loads(cli("terrain", "--gait", "slow_walking", "--json").stdout)
    p = point["gaits"][0]
    assert g["point_max_step_down"] == p["max_step_down"] and g["point_max_step_up"] == p["max_step_up"]
