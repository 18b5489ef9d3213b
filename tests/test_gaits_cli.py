"""``rhex-gym gaits``: the documented keys, the options, and agreement with the SciPy reference model."""

import json

import pytest

from rhex_gym import ConfigError, analysis

KEYS = {"gait", "periodic", "period_strides", "mean_speed", "robot_speed", "stride_period", "fractions"}


def test_json_has_every_preset_and_the_documented_keys(cli):
    out = cli("gaits", "--json", "--strides", "30")
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    names = {r["gait"] for r in rows}
    assert {"slow_walking", "medium_walking", "jogging", "running", "jogging_table3"} <= names
    for r in rows:
        assert KEYS <= set(r), r
        assert set(r["fractions"]) == {"flight", "single", "double"}
        if r["periodic"]:
            assert abs(sum(r["fractions"].values()) - 1.0) < 1e-9


def test_table_output_and_lo_rule_option(cli):
    out = cli("gaits", "--strides", "20", "--lo-rule", "leg_force")
    assert out.returncode == 0, out.stderr
    assert "leg_force" in out.stdout and "jogging" in out.stdout


def test_bad_options_give_named_errors(tmp_path, cli):
    out = cli("gaits", "--lo-rule", "sticky")
    assert out.returncode == 2 and "lo_rule" in out.stderr and "vertical_force" in out.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\nmass = -3.0\n")
    out = cli("gaits", "--config", str(bad))
    assert out.returncode == 2 and "robot.mass" in out.stderr and "-3" in out.stderr
    with pytest.raises(ConfigError, match="strides"):
        analysis.gait_table(strides=0)


def test_config_file_changes_the_plant(tmp_path):
    cfg = tmp_path / "heavy.toml"
    cfg.write_text("[robot]\nmass = 9.0\n")
    base = {r["gait"]: r for r in analysis.gait_table(strides=30)}
    heavy = {r["gait"]: r for r in analysis.gait_table(str(cfg), strides=30)}
    assert heavy["jogging"]["mean_speed"] != base["jogging"]["mean_speed"]


def test_jogging_speed_matches_the_independent_scipy_model(scipy_model):
    fp = scipy_model.fixed_point("jogging")
    assert fp["converged"]
    rows = {r["gait"]: r for r in analysis.gait_table(strides=100)}
    assert rows["jogging"]["periodic"]
    assert abs(rows["jogging"]["mean_speed"] - fp["mean_speed"]) < 1e-5
    assert abs(rows["jogging"]["stride_period"] - fp["period"]) < 1e-9
