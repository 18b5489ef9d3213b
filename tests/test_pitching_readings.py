"""`rhex-gym claims --readings --config configs/pitching.toml`: every reading of rhex_gym.readings judged
under the pitching body beside the point model (claims_pitching.judge_readings). With pitch locked the
pitching body is the point model's limit, so every reading's pitching verdicts are its point verdicts except
`eigenvalue_counts` (the pitching section's extra coordinates; tests/test_pitching_claims.py). Short long
runs (--strides) keep these quick: docs/figures/readings_pitching.* is the full run's."""

import json
import pathlib

import pytest

from rhex_gym import ConfigError, analysis, claims, claims_pitching
from rhex_gym.readings import READINGS, apply, reading_of

ROOT = pathlib.Path(__file__).resolve().parents[1]
PITCHING = ROOT / "configs" / "pitching.toml"
STRIDES = "20"


@pytest.fixture(scope="module")
def locked(tmp_path_factory) -> str:
    text = PITCHING.read_text().replace("lock_pitch = false", "lock_pitch = true")
    assert "lock_pitch = true" in text
    path = tmp_path_factory.mktemp("locked") / "locked.toml"
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def from_cli(cli, tmp_path_factory):
    """One CLI run: the text on stdout, the JSON written by --out."""
    out = tmp_path_factory.mktemp("readings") / "r.json"
    p = cli("claims", "--readings", "--config", str(PITCHING), "--strides", STRIDES, "--out", str(out))
    assert p.returncode == 0, p.stderr
    return p.stdout, json.loads(out.read_text())


@pytest.fixture(scope="module")
def cli():
    import subprocess
    import sys

    exe = pathlib.Path(sys.executable).parent / "rhex-gym"
    return lambda *a: subprocess.run([str(exe), *a], capture_output=True, text=True, check=False)


def _comparable(g: dict) -> bool:
    """The pitching search finds period-1 gaits only: a gait compares where the point model's is period 1,
    or where neither body has one."""
    return g["point"]["period_strides"] == 1 or not (g["point"]["periodic"] or g["pitching"]["periodic"])


def test_pitch_locked_every_reading_gives_the_point_verdicts(locked):
    doc = claims_pitching.judge_readings(locked, strides=int(STRIDES))
    assert doc["body"]["lock_pitch"] is True
    assert [r["name"] for r in doc["readings"]] == [r.name for r in READINGS]
    compared = []
    for r in doc["readings"]:
        for g in r["gaits"]:  # the point model's period-1 gaits are the locked body's, at the same speed
            pt, pi = g["point"], g["pitching"]
            if pt["period_strides"] == 1:
                assert pi["periodic"] and pi["period_strides"] == 1, (r["name"], g["gait"])
                assert abs(pi["mean_speed"] - pt["mean_speed"]) < 1e-8, (r["name"], g["gait"])
        if not all(_comparable(g) for g in r["gaits"]):
            continue  # a point gait of period > 1, or one found by one search only: judged on other evidence
        compared.append(r["name"])
        for c in r["claims"]:
            if c["id"] == "eigenvalue_counts":
                continue  # the locked section's extra (zero) eigenvalues: tests/test_pitching_claims.py
            assert c["pitching"]["status"] == c["point"]["status"], (r["name"], c["id"], c["pitching"]["model"],
                                                                     c["point"]["model"])
        assert set(r["changed"]) <= {"eigenvalue_counts"}, (r["name"], r["changed"])
    assert "default" in compared and len(compared) >= len(READINGS) // 2, compared


def test_the_document_each_reading_applied_and_its_counts(from_cli):
    _, doc = from_cli
    assert doc["schema"] == claims_pitching.READINGS_SCHEMA == "rhex-gym.readings.pitching/1"
    assert doc["strides"] == int(STRIDES) and doc["body"]["lock_pitch"] is False
    assert [r["name"] for r in doc["readings"]] == [r.name for r in READINGS]
    ids = [c.id for c in claims.CLAIMS]
    for reading, r in zip(READINGS, doc["readings"]):
        assert r["description"] == reading.description
        assert r["reading"] == reading_of(apply(reading, str(PITCHING)), reading.jogging)
        assert [c["id"] for c in r["claims"]] == ids
        for body in ("point", "pitching"):
            s = r["summary"][body]
            assert set(s) == set(claims.STATUSES) and sum(s.values()) == len(ids)
            for st in claims.STATUSES:
                assert s[st] == sum(c[body]["status"] == st for c in r["claims"])
        assert r["changed"] == [c["id"] for c in r["claims"] if c["point"]["status"] != c["pitching"]["status"]]
        assert all(c["changed"] == (c["id"] in r["changed"]) for c in r["claims"])
        assert [g["gait"] for g in r["gaits"]] == list(analysis.PAPER_GAITS)


def test_the_point_column_is_the_point_models_judge(from_cli):
    """A reading's point verdicts are what rhex_gym.claims judges on the same config with the point body."""
    _, doc = from_cli
    k = [r.name for r in READINGS].index("phi_o_behind")
    reading = READINGS[k]
    pt = claims.run(claims_pitching.point_config(apply(reading, str(PITCHING))), reading.jogging, int(STRIDES))
    assert [c["status"] for c in pt["claims"]] == [c["point"]["status"] for c in doc["readings"][k]["claims"]]


def test_the_text_names_every_reading_with_its_counts(from_cli):
    text, doc = from_cli
    lines = text.splitlines()
    for r in doc["readings"]:
        row = next(line for line in lines if line.startswith(f"| `{r['name']}` | "))
        cells = [c.strip() for c in row.strip("|").split(" | ")]
        for body, cell in (("point", cells[1]), ("pitching", cells[2])):
            s = r["summary"][body]
            assert cell == f"{s['reproduced']} / {s['partly']} / {s['not']}", (r["name"], body, cell)
        assert (cells[3] == "none") == (not r["changed"])
        for i in r["changed"]:
            assert f"`{i}`" in cells[3]
        assert f"  {r['name']}: {r['description']}" in lines


def test_a_point_config_is_refused_by_name():
    with pytest.raises(ConfigError, match="plant.body"):
        claims_pitching.judge_readings(None, strides=10)
