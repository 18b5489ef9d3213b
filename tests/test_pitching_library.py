"""`rhex-gym library --config configs/pitching.toml --speeds lo:hi:n` (src/pitching/library.rs): each seed's
period-1 pitching gait continued in t_c, and the gait of each target speed on the branches. The branch
passes through the seed's gait as analyze finds it; with pitch locked it is the point model's branch
(src/analysis/library.rs), at the same speeds."""

import json
import pathlib

import pytest

from rhex_gym import ConfigError, claims_pitching, control

ROOT = pathlib.Path(__file__).resolve().parents[1]
PITCHING = ROOT / "configs" / "pitching.toml"


def _locked(tmp_path) -> str:
    text = PITCHING.read_text().replace("lock_pitch = false", "lock_pitch = true")
    assert "lock_pitch = true" in text
    path = tmp_path / "locked.toml"
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def lib():
    return control.pitching_library([0.3, 0.45, 0.65, 2.0], str(PITCHING), ["slow_walking", "running"])


def test_the_branch_passes_through_the_seed_gait_and_each_entry_has_its_speed(lib):
    assert lib["schema"] == "rhex-gym.library.pitching.speeds/1"
    assert [b["seed"] for b in lib["branches"]] == ["slow_walking", "running"]
    for b in lib["branches"]:
        seed = claims_pitching.gait_evidence(str(PITCHING), b["seed"])
        assert seed["periodic"]
        p0 = min(b["points"], key=lambda p: abs(p["t_c"] - [g for g in control._rhex.presets()
                                                           if g["name"] == b["seed"]][0]["t_c"]))
        assert abs(p0["speed"] - seed["mean_speed"]) < 1e-8, (b["seed"], p0["speed"], seed["mean_speed"])
        assert b["stance_at_section"] == seed["stance_at_section"]
        tcs = [p["t_c"] for p in b["points"]]
        assert tcs == sorted(tcs) and len(tcs) >= 3
        for p in b["points"]:
            assert p["residual"] <= 1e-10 and len(p["x"]) == len(b["labels"])
            assert p["stable"] == (p["eigenvalues_abs"][0] + p["eigen_precision"] < 1.0)
    for e in lib["entries"]:
        if not e["found"]:
            assert e["target_speed"] == 2.0 and e["point"] is None  # no branch reaches 2 m/s
            continue
        p = e["point"]
        assert abs(p["speed"] - e["target_speed"]) <= 1e-6
        br = next(b for b in lib["branches"] if b["seed"] == e["branch"])
        assert br["points"][0]["t_c"] <= p["t_c"] <= br["points"][-1]["t_c"]
        assert p["gait"][1:] == br["points"][0]["gait"][1:] and p["gait"][0] == p["t_c"]
        d = e["design"]
        assert d is not None and d["gait"] == p["gait"] and len(d["x"]) == len(p["x"])
    assert sum(e["found"] for e in lib["entries"]) == 3


def test_pitch_locked_the_branch_is_the_point_models(tmp_path):
    cfg = _locked(tmp_path)
    pi = control.pitching_library([0.31, 0.4], cfg, ["slow_walking"], design=False)
    pt = control.library([0.31, 0.4], claims_pitching.point_config(cfg), ["slow_walking"])
    (bi,), (bp,) = pi["branches"], pt["branches"]
    by = {round(p["t_c"], 9): p for p in bp["points"]}
    common = [p for p in bi["points"] if round(p["t_c"], 9) in by]
    assert len(common) >= 10, (len(common), len(bi["points"]), len(bp["points"]))
    for p in common:
        assert abs(p["speed"] - by[round(p["t_c"], 9)]["speed"]) < 1e-8, p["t_c"]
    for ei, ep in zip(pi["entries"], pt["entries"]):
        assert ei["found"] == ep["found"]
        if ei["found"]:
            assert abs(ei["point"]["t_c"] - ep["point"]["t_c"]) < 1e-4


def test_the_cli(cli):
    p = cli("library", "--config", str(PITCHING), "--speeds", "0.3:0.5:2", "--seeds", "slow_walking", "--json",
            "--no-design")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert [e["target_speed"] for e in doc["entries"]] == [0.3, 0.5]
    assert all(e["found"] and e["design"] is None for e in doc["entries"])
    t = cli("library", "--config", str(PITCHING), "--speeds", "0.3:0.5:2", "--seeds", "slow_walking")
    assert t.returncode == 0 and "branch slow_walking" in t.stdout
    bad = cli("library", "--config", str(PITCHING), "--speeds", "0.3:0.5:2", "--plot", "/tmp")
    assert bad.returncode != 0 and "--plot" in bad.stderr
    with pytest.raises(ConfigError, match="plant.body"):
        control.pitching_library([0.3], None, ["slow_walking"])
