"""`rhex-gym gaits` and `rhex-gym atlas` under the pitching body (src/pitching/atlas.rs) from the front door:
with pitch locked they are the point model's, the point model's own output is unchanged in form, a bad axis
is refused by name, and the atlas does not depend on the thread count."""

import json
import pathlib

import pytest

from rhex_gym import ConfigError, _rhex, analysis
from rhex_gym.analysis import Axis

ROOT = pathlib.Path(__file__).resolve().parents[1]
PITCHING = ROOT / "configs" / "pitching.toml"
POINT_KEYS = {"gait", "lo_rule", "periodic", "period_strides", "mean_speed", "robot_speed", "stride_period",
              "fractions", "end", "strides", "residual", "events_per_stride", "rhs_evals_per_stride", "params"}


def _config(tmp_path, locked: bool, body: str = "pitching") -> str:
    text = PITCHING.read_text()
    if locked:
        text = text.replace("lock_pitch = false", "lock_pitch = true")
        assert "lock_pitch = true" in text
    if body == "point":
        text = text.replace('body = "pitching"', 'body = "point"')
        assert 'body = "point"' in text
    path = tmp_path / f"{body}_{'locked' if locked else 'free'}.toml"
    path.write_text(text)
    return str(path)


def test_locked_gait_table_is_the_point_table(tmp_path):
    # Rows that settle are the point model's to 1e-9; a row that does not (running in 30 strides) amplifies
    # the last bits stride by stride, so every row is held to 1e-9 over 3 strides (tests/pitching_atlas.rs
    # shows the 30-stride divergence is the point model's own sensitivity to its tolerances).
    for strides in (3, 30):
        locked = analysis.gait_table(_config(tmp_path, True), strides=strides)
        point = analysis.gait_table(_config(tmp_path, True, body="point"), strides=strides)
        assert [r["gait"] for r in locked] == [r["gait"] for r in point]
        for a, b in zip(locked, point):
            assert POINT_KEYS <= set(a) and set(b) == POINT_KEYS
            assert a["body_model"] == "pitching" and a["body"]["lock_pitch"] is True
            assert (a["periodic"], a["period_strides"], a["end"]) == (b["periodic"], b["period_strides"], b["end"])
            if strides == 3 or b["periodic"]:
                assert abs(a["mean_speed"] - b["mean_speed"]) <= 1e-9, (a["gait"], a["mean_speed"], b["mean_speed"])
            assert a["pitch_amplitude"] == 0.0
        assert strides == 3 or sum(b["periodic"] for b in point) >= 3


def test_gaits_cli_under_the_pitching_body(cli):
    p = cli("gaits", "--config", str(PITCHING), "--strides", "30")
    assert p.returncode == 0, p.stderr
    head = p.stdout.splitlines()[0]
    assert "pitch pp" in head and "pitching body" in p.stdout
    j = cli("gaits", "--config", str(PITCHING), "--strides", "30", "--json")
    rows = json.loads(j.stdout)
    assert all(POINT_KEYS <= set(r) and r["body_model"] == "pitching" for r in rows)
    # The free body pitches wherever it completes a stride.
    assert any(r["pitch_amplitude"] > 1e-3 for r in rows if r["strides"] > 0)
    # The point model's table has none of the pitching keys or columns.
    q = cli("gaits", "--strides", "30")
    assert q.returncode == 0 and "pitch" not in q.stdout, q.stderr
    assert set(json.loads(cli("gaits", "--strides", "30", "--json").stdout)[0]) == POINT_KEYS


def test_locked_atlas_row_is_the_point_atlas_row(tmp_path):
    x, y = Axis.parse("t_c:0.45:0.9:3"), Axis.parse("phi_s:0.6:0.9:2")
    for j in range(y.n):
        a = analysis.atlas_row(x, y, j, config=_config(tmp_path, True))
        b = analysis.atlas_row(x, y, j, config=_config(tmp_path, True, body="point"))
        for ca, cb in zip(a, b):
            assert ca["periodic"] == (cb["periodic"] and cb["period_strides"] == 1), (ca["note"], cb["note"])
            if ca["periodic"]:
                assert abs(ca["mean_speed"] - cb["mean_speed"]) <= 1e-9
                assert abs(ca["embedded_max_abs_eigenvalue"] - cb["max_abs_eigenvalue"]) <= 1e-6
                assert ca["stable"] == cb["stable"]
            else:
                assert ca["failure"] and ca["note"]


def test_bad_axis_name_is_refused_by_name():
    with pytest.raises(ConfigError, match="t_cc"):
        Axis.parse("t_cc:0.3:1.0:4")
    with pytest.raises(ConfigError, match="t_cc.*allowed.*phi_s"):
        _rhex.pitching_atlas_json([(0.5, 0.7)], "t_cc", "phi_s", str(PITCHING))
    with pytest.raises(ConfigError, match=r"plant\.body"):
        _rhex.pitching_atlas_json([(0.5, 0.7)], "t_c", "phi_s", None)


def test_atlas_is_the_same_on_one_and_two_threads(tmp_path):
    x, y = Axis.parse("t_c:0.4:0.9:3"), Axis.parse("phi_s:0.6:0.9:2")
    runs = [analysis.atlas(x, y, config=str(PITCHING), threads=t, progress=False) for t in (1, 2)]
    assert json.dumps(runs[0]["cells"]) == json.dumps(runs[1]["cells"])
    assert runs[0]["body_model"] == "pitching" and len(runs[0]["cells"]) == 6


def test_atlas_cli_writes_resumes_and_plots(cli, tmp_path):
    out = tmp_path / "a.json"
    args = ("atlas", "--config", str(PITCHING), "--x", "t_c:0.5:0.8:2", "--y", "phi_s:0.6:0.8:2", "--out", str(out))
    p = cli(*args, "--plot", str(tmp_path))
    assert p.returncode == 0, p.stderr
    assert "pitching body" in p.stdout and "point model at the same cells" in p.stdout
    r = json.loads(out.read_text())
    assert r["body_model"] == "pitching" and r["rows_done"] == 2 and len(r["cells"]) == 4
    for c in r["cells"]:
        assert c["periodic"] and c["max_abs_eigenvalue"] is not None or c["failure"], c
    assert (tmp_path / "atlas_pitching.png").stat().st_size > 10_000
    # Run again: every row is in the file, so it resumes with nothing left to do and keeps the cells.
    q = cli(*args)
    assert q.returncode == 0, q.stderr
    assert json.loads(out.read_text())["cells"] == r["cells"]


def test_an_atlas_cell_at_a_preset_is_the_analyze_record():
    # Two routes to one gait: the atlas cell at running's own t_c and phi_s (base running) and
    # `rhex-gym analyze`'s pitching record of running (src/pitching/report.rs, its own settling length).
    x, y = Axis.parse("t_c:0.44:0.5:1"), Axis.parse("phi_s:0.84:0.9:1")
    (c,) = analysis.atlas_row(x, y, 0, gait="running", config=str(PITCHING))
    r = analysis.analyze("running", config=str(PITCHING))
    assert c["periodic"] == r["periodic"]
    if c["periodic"]:
        assert abs(c["mean_speed"] - r["mean_speed"]) <= 1e-9
        assert abs(c["max_abs_eigenvalue"] - r["eigenvalues_abs"][0]) <= 1e-6
        assert abs(c["pitch_amplitude"] - r["pitch_amplitude"]) <= 1e-9
        assert c["stable"] == r["stable"]
    assert c["point_period"] == r["point_model"]["period_strides"]
