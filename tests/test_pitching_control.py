"""`rhex-gym library --config configs/pitching.toml`: the linear (LQR) stride design at each Table 3 gait's
pitching gait (``rhex_gym.control.pitching_designs``, ``src/pitching/control.rs``). Deeper checks (the
locked design against the point model's, the stride function against the continuing plant) are in
tests/pitching_control.rs."""

from __future__ import annotations

import json

import pytest

from rhex_gym import ConfigError, analysis, control

PITCHING = "configs/pitching.toml"


@pytest.fixture
def repo():
    import pathlib

    return pathlib.Path(__file__).resolve().parents[1]


def _config(repo, lock: bool) -> dict:
    import tomllib

    cfg = tomllib.loads((repo / PITCHING).read_text())
    cfg["body"]["lock_pitch"] = lock
    return cfg


def _abs(c) -> float:
    return (c[0] ** 2 + c[1] ** 2) ** 0.5


def test_running_is_open_loop_unstable_and_the_lqr_stabilises_it(repo):
    doc = control.pitching_designs(str(repo / PITCHING), ["running"], kicks=False)
    assert doc["schema"] == "rhex-gym.library.pitching/1" and doc["speed_continuation"] is False
    (e,) = doc["gaits"]
    assert e["found"], e["note"]
    d = e["design"]
    n = len(d["x"])
    assert d["labels"][:5] == ["v", "delta", "tau", "theta", "omega"] and len(d["K"]) == 6
    assert all(len(row) == n + 12 for row in d["K"])
    assert _abs(d["open_loop"][0]) > 1.0 > _abs(d["closed_loop"][0])
    # The augmented open loop is block triangular: A's n eigenvalues and the gait memory's 12 zeros.
    assert len(d["open_loop"]) == n + 12 and sum(_abs(c) < 1e-12 for c in d["open_loop"]) >= 12


def test_pitch_locked_open_loop_is_the_point_models(repo):
    """With pitch locked the design's eigenvalues above 1e-6 are the point model's (to 1e-4: off the point
    section's embedding the locked map is only piecewise smooth, tests/pitching_control.rs)."""
    locked = _config(repo, True)
    point = {**locked, "plant": {**locked["plant"], "body": "point"}}
    (e,) = control.pitching_designs(locked, ["running"], kicks=False)["gaits"]
    fp = analysis.analyze("running", config=point)["fixed_point"]["values"]
    # The design's gait u* is the preset's, the point model's too.
    pd = control.linear_design(fp, e["design"]["gait"], config=point, basin=False)
    big = lambda ev: sorted((c for c in ev if _abs(c) > 1e-6), key=lambda c: (-_abs(c), c[1]))  # noqa: E731
    a, b = big(e["design"]["open_loop"]), big(pd["open_loop"])
    assert len(a) == len(b) == len(fp)
    for x in a:
        assert min(_abs([x[0] - y[0], x[1] - y[1]]) for y in b) < 1e-4, (a, b)


def test_bad_weights_are_refused_by_name(repo):
    with pytest.raises(ConfigError, match=r"q has 2 weights for a 6-dimensional section state"):
        control.pitching_designs(str(repo / PITCHING), ["running"], q=[1.0, 2.0], kicks=False)
    (e,) = control.pitching_designs(str(repo / PITCHING), ["running"], kicks=False)["gaits"]
    q = e["design"]["q"]
    with pytest.raises(ConfigError, match=r"r\[2\] = 0 is outside the allowed range"):
        control.pitching_designs(str(repo / PITCHING), ["running"], q=q, r=[1, 1, 0, 1, 1, 1], kicks=False)


def test_the_cli_refuses_the_point_only_flags_by_name(cli, repo):
    r = cli("library", "--config", str(repo / PITCHING), "--no-design")  # (--speeds: tests/test_pitching_library.py)
    assert r.returncode != 0 and "--no-design" in r.stderr and "without --speeds" in r.stderr, r.stderr
    r = cli("library", "--config", str(repo / PITCHING), "--seeds", "running", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert [g["gait"] for g in doc["gaits"]] == ["running"]
    d = doc["gaits"][0]["design"]
    assert len(d["closed_loop_kicks"]) == len(d["open_loop_kicks"]) == 2 * len(doc["kick_sizes"])
