"""`rhex-gym claims --config configs/pitching.toml` (issue 25): the paper's criteria, unchanged, judged under
the pitching body beside the point model. Its evidence is `analyze`'s record; with pitch locked its verdicts
are the point model's (the limit); the findings are read from the numbers beside them. Short long runs
(--strides) keep these quick: the 6000-stride run is docs/figures/claims_pitching.*'s."""

import json
import pathlib

import pytest

from rhex_gym import ConfigError, claims, claims_pitching

ROOT = pathlib.Path(__file__).resolve().parents[1]
PITCHING = ROOT / "configs" / "pitching.toml"


def _locked_config(tmp_path) -> str:
    text = PITCHING.read_text().replace("lock_pitch = false", "lock_pitch = true")
    assert "lock_pitch = true" in text
    path = tmp_path / "locked.toml"
    path.write_text(text)
    return str(path)


def test_the_evidence_of_a_gait_is_what_analyze_gives(cli):
    p = cli("analyze", "--gait", "running", "--config", str(PITCHING), "--json")
    assert p.returncode == 0, p.stderr
    a = json.loads(p.stdout)
    a = a[0] if isinstance(a, list) else a
    r = claims_pitching.gait_evidence(str(PITCHING), "running")
    for k, v in a.items():
        assert r[k] == v, k
    assert r["period_strides"] == (1 if a["periodic"] else None)
    assert len(r["recovery"]) == 8 if a["periodic"] else r["recovery"] == []


def test_pitch_locked_gives_the_point_models_verdicts(tmp_path):
    doc = claims_pitching.run(_locked_config(tmp_path), strides=60)
    assert doc["schema"] == claims_pitching.SCHEMA and doc["body"]["lock_pitch"] is True
    for c in doc["claims"]:
        if c["id"] == "eigenvalue_counts":
            continue  # the section's dimension: checked below
        assert c["pitching"]["status"] == c["point"]["status"], (c["id"], c["pitching"]["model"], c["point"]["model"])
    # The locked map's section has theta, omega and every stance foot: its extra eigenvalues are (nearly) 0,
    # and those above 1e-6 are as many as the point model's, at its values.
    for g in doc["gaits"]:
        pt, pi = g["point"], g["pitching"]
        assert pi["eigenvalues_above_negligible"] == len(pt["eigenvalues_abs"]), g["gait"]
        assert len(pi["eigenvalues_abs"]) > len(pt["eigenvalues_abs"])
        assert abs(pi["mean_speed"] - pt["mean_speed"]) < 1e-8 and abs(pi["max_abs"] - pt["max_abs"]) < 1e-3
    assert doc["findings"]["fig11"]["pitching"]["order"] == doc["findings"]["fig11"]["point"]["order"]
    # The recovery runs are the point model's stride for stride to the 10% count.
    jog = claims_pitching.gait_evidence(_locked_config(tmp_path), "jogging")["recovery"]
    pt = claims.collect(claims_pitching.point_config(_locked_config(tmp_path)), strides=10).gaits["jogging"]["recovery"]
    assert [(x["outcome"], x["strides_within_10pct"]) for x in jog] == [
        (x["outcome"], x["strides_within_10pct"]) for x in pt
    ]


def test_the_cli_reports_both_bodies_and_its_findings_follow_from_its_numbers(cli, tmp_path):
    out = tmp_path / "c.json"
    p = cli("claims", "--config", str(PITCHING), "--strides", "40", "--json", "--out", str(out))
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc == json.loads(out.read_text())
    assert doc["schema"] == "rhex-gym.claims.pitching/1" and len(doc["claims"]) == len(claims.CLAIMS)
    assert [c["id"] for c in doc["claims"]] == [c.id for c in claims.CLAIMS]
    for body in ("point", "pitching"):
        s = doc["summary"][body]
        assert sum(s.values()) == len(claims.CLAIMS)
        assert s["reproduced"] == sum(c[body]["status"] == "reproduced" for c in doc["claims"])
    gaits = {g["gait"]: g for g in doc["gaits"]}
    assert set(gaits) == set(claims.FIG11_ORDER)
    run = gaits["running"]
    f = doc["findings"]["running"]
    assert f["pitching_speed"] == run["pitching"]["mean_speed"] and f["point_speed"] == run["point"]["mean_speed"]
    if f["pitching_speed"] is not None:
        assert f["moves_toward"] == (abs(1.47 - f["pitching_speed"]) < abs(1.47 - f["point_speed"]))
        assert run["pitching"]["pitch_amplitude"] > 1e-3  # the free body pitches
    for g in doc["gaits"]:  # the per-gait recovery counts add up to the claim's totals
        for body in ("point", "pitching"):
            r = g[body]["recovery"]
            assert r["recovered"] + r["fell"] + r["not_within_horizon"] == r["runs"]
            assert r["runs"] == (8 if g[body]["periodic"] else 0)
    for body in ("point", "pitching"):
        v = next(c for c in doc["claims"] if c["id"] == "corrected_in_1_3_strides")[body]["values"]
        assert v["runs"] == sum(g[body]["recovery"]["runs"] for g in doc["gaits"])
        assert v["falls"] == sum(g[body]["recovery"]["fell"] for g in doc["gaits"])
    fig = doc["findings"]["fig11"]
    for body in ("point", "pitching"):
        m = [gaits[g][body]["max_abs"] for g in claims.FIG11_ORDER]
        assert fig[body]["max_abs"] == dict(zip(claims.FIG11_ORDER, m))
        assert fig[body]["kept"] == (None not in m and all(a > b for a, b in zip(m, m[1:])))
    text = cli("claims", "--config", str(PITCHING), "--strides", "40")
    assert text.returncode == 0 and "point model |" in text.stdout and "Fig. 11 max|lambda| ordering" in text.stdout


def test_each_judge_refuses_the_other_body_by_name():
    # (claims --readings under the pitching body: tests/test_pitching_readings.py)
    with pytest.raises(ConfigError, match="plant.body"):
        claims_pitching.run(None)
    with pytest.raises(ConfigError, match="plant.body"):  # the point model's judge does not run it as a point
        claims.run(str(PITCHING), strides=10)
