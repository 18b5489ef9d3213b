"""rhex-gym baselines (alias benchmark) and the evaluation helpers (no SB3 needed): the recovery metric on hand-made
sequences, a small benchmark end to end (table, JSON, CSV, plot), same-seed evaluation, and the
closed-loop stride-map eigenvalues of open-loop gaits against rhex-gym analyze."""

import csv
import json

import numpy as np
import pytest

from rhex_gym import BatchSim, analysis
from rhex_gym.cli import main
from rhex_gym.rl import eval as E
from rhex_gym.rl.eigen import closed_loop_eigenvalues
from rhex_gym.rl.policies import ConstantGait, GaitSchedule, RandomPolicy


def _events(v, pert_at, fell=False, warmup=0):
    v = np.array(v, dtype=float)
    p = np.zeros(len(v), dtype=bool)
    p[list(pert_at)] = True
    return E.recovery_events(v, p, fell, warmup)


def test_recovery_counts_strides_back_within_tolerance():
    ev = _events([1.0, 1.0, 1.0, 1.5, 1.2, 1.12, 1.05, 1.0], [3])
    assert ev == [{"stride": 3, "v_pre": 1.0, "strides": 3, "outcome": "recovered"}]  # |1.05 - 1| <= 0.1
    assert _events([1.0, 1.0, 1.0, 1.02, 1.0], [3])[0]["strides"] == 0  # never left the band
    # absolute floor of 0.05 m/s at low speed
    assert _events([0.2, 0.2, 0.2, 0.5, 0.24], [3])[0]["strides"] == 1


def test_recovery_censoring_and_falls():
    assert _events([1, 1, 1, 2, 2, 2, 1], [3, 5])[0]["outcome"] == "censored"  # second kick first
    assert _events([1, 1, 1, 2, 2], [3], fell=True)[0]["outcome"] == "fell"
    assert _events([1, 1, 1, 2, 2], [3], fell=False)[0]["outcome"] == "censored"  # episode ended
    assert _events([1, 1, 1, 2, 1], [1, 3]) == []  # a kick with another in the 3 strides before it is skipped
    assert _events([1, 1, 1, 1, 1], [2]) == []  # fewer than 3 clean strides before the kick


def test_same_seeds_give_same_targets_plants_and_starts():
    kw = {"target_speed": (0.4, 1.0), "mass": (6.0, 8.0), "perturbation_probability": 0.3}
    a = E.run_episodes(ConstantGait("jogging"), kw, 6, seed=5, max_steps=5)
    b = E.run_episodes(ConstantGait("running"), kw, 6, seed=5, max_steps=5)
    np.testing.assert_array_equal(a["target"], b["target"])
    c = E.run_episodes(ConstantGait("jogging"), kw, 6, seed=5, max_steps=5)
    np.testing.assert_array_equal(a["x_velocity"], c["x_velocity"])
    np.testing.assert_array_equal(a["perturbed"], b["perturbed"])  # same kicks, stride for stride


def test_gait_schedule_picks_nearest_speed():
    s = GaitSchedule({"running": 0.56, "jogging": 0.77})
    assert s.gait_for(0.4) == "running" and s.gait_for(0.7) == "jogging" and s.gait_for(1.0) == "jogging"
    names = list(BatchSim.obs_names)
    obs = np.zeros((2, len(names)), dtype=np.float32)
    obs[:, names.index("target_speed")] = [0.5, 0.9]
    np.testing.assert_array_equal(s(obs), np.stack([ConstantGait("running").action, ConstantGait("jogging").action]))
    assert RandomPolicy(0)(obs).shape == (2, 6)


def test_benchmark_end_to_end(tmp_path, capsys):
    out = tmp_path / "bm"
    assert main(["baselines", "--episodes", "4", "--strides", "40", "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "best_gait" in text and "perturbed_dr" in text and "random" in text
    res = json.loads((out / "benchmark.json").read_text())
    rows = res["rows"]
    assert len(rows) == 3 * 6
    by = {(r["policy"], r["condition"]): r for r in rows}
    assert by[("jogging", "nominal")]["falls"] == 0
    assert by[("random", "nominal")]["falls"] == 4
    # The env's jogging runs at the gait table's speed (an independent path through the core).
    table = {r["gait"]: r for r in analysis.gait_table(strides=100)}
    assert abs(by[("jogging", "nominal")]["mean_speed"] - table["jogging"]["mean_speed"]) < 0.01
    speeds = res["schedule"]["gaits"]
    by_target = res["schedule"]["by_target"]
    assert by_target[min(by_target, key=float)] == min(speeds, key=speeds.get), "slowest target, slowest gait"
    assert by_target[max(by_target, key=float)] == max(speeds, key=speeds.get), "fastest target, fastest gait"
    # the schedule is at least as good as each single gait at tracking, nominally
    assert by[("best_gait", "nominal")]["speed_error"] <= min(
        by[(g, "nominal")]["speed_error"] for g in ("jogging", "running")) + 1e-12
    with open(out / "benchmark.csv") as f:
        assert len(list(csv.DictReader(f))) == 18
    assert (out / "benchmark.png").stat().st_size > 10_000


def test_benchmark_rejects_unknown_condition(tmp_path):
    assert main(["benchmark", "--conditions", "windy", "--out", str(tmp_path)]) == 2


@pytest.mark.parametrize("gait", ["jogging", "running", "medium_walking"])
def test_open_loop_eigenvalues_match_analyze(gait):
    pol = ConstantGait(gait)
    r = closed_loop_eigenvalues(pol, dict(pol.start_kwargs), settle=200)
    ref = analysis.analyze(gait)["eigenvalues_abs"]
    assert r["period"] == 1 and not r["contact_changed"]
    assert len(r["nontrivial_abs"]) == len(ref)
    np.testing.assert_allclose(r["nontrivial_abs"], ref, rtol=1e-3, atol=2e-5)
    assert r["stable"] and r["precision"] < 1e-4


def test_evaluate_open_loop_gait_cli(tmp_path):
    out = tmp_path / "ev"
    assert main(["evaluate", "gait:jogging", "--conditions", "nominal,strong", "--episodes", "4", "--strides", "30",
                 "--eigen-targets", "0.54", "--out", str(out), "--no-progress"]) == 0
    res = json.loads((out / "evaluate.json").read_text())
    e = res["eigen"][0]
    assert e["gait"] == "jogging"
    np.testing.assert_allclose(e["closed_loop"]["nontrivial_abs"], e["analyze_abs"], rtol=1e-3, atol=2e-5)
    assert {r["condition"] for r in res["rows"]} == {"nominal", "strong"}
