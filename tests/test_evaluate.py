"""`rhex-gym evaluate` as RL papers report it: models grouped by kind (never averaged across kinds), evaluation
seeds disjoint from every training seed, identical numbers for a policy evaluated twice, a seeded bootstrap,
and the IQM against a hand computation. Needs rliable (the `eval` extra); skipped without it."""

import json
import sys

import numpy as np
import pytest

from rhex_gym import ConfigError
from rhex_gym.rl import compare as C
from rhex_gym.rl.config import load_domain
from rhex_gym.rl.policies import ConstantGait


@pytest.fixture
def rliable():
    return pytest.importorskip("rliable")


def fake_run(name, digest, seed, n_envs=32, gait="jogging"):
    """A model as load_model returns a trained run, with an open-loop gait standing in for its network (the
    grouping and the seed check read only the info)."""
    pol = ConstantGait(gait, name=f"ppo[{name}]")
    info = {"kind": "sb3", "run": f"/nonexistent/{name}", "seed": seed, "env_kwargs": {}, "domain": None,
            "config_name": "ppo", "config_sha256": digest, "train_seeds": C.train_seed_range(seed, n_envs)}
    return (f"runs/{name}", pol, info)


def test_iqm_is_the_25_percent_trimmed_mean(rliable):
    from scipy.stats import trim_mean

    from rhex_gym.rl import aggregate as A

    x = [0.9, 0.1, 0.4, 0.3, 0.8, 0.2, 0.7, 0.5]
    # By hand: sorted 0.1 .. 0.9 without 0.6; drop the 2 lowest and the 2 highest of 8: mean(0.3, 0.4, 0.5, 0.7).
    by_hand = (0.3 + 0.4 + 0.5 + 0.7) / 4
    assert A.iqm(x) == pytest.approx(by_hand, abs=1e-15)
    assert A.iqm(x) == pytest.approx(trim_mean(x, 0.25), abs=1e-15)
    st = A.seed_interval(x, 200, 0)
    assert st["iqm"] == pytest.approx(by_hand, abs=1e-15)
    assert st["mean"] == pytest.approx(np.mean(x)) and st["n_runs"] == 8
    lo, hi = st["ci95"]
    assert min(x) <= lo <= by_hand <= hi <= max(x) and lo < hi
    # One run: every resample is that run.
    assert A.seed_interval([0.25], 200, 0)["ci95"] == [0.25, 0.25]
    # Missing values are left out and counted.
    assert A.seed_interval([0.1, None, float("nan"), 0.3], 200, 0)["n_missing"] == 2


def test_bootstrap_is_seeded(rliable):
    from rhex_gym.rl import aggregate as A

    x = [0.05, 0.02, 0.11, 0.07, 0.03]
    m = np.random.default_rng(1).random((16, 5))
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    a, b = A.seed_interval(x, 300, 7), A.seed_interval(x, 300, 7)
    assert a == b
    assert A.episode_interval(m, 300, 7) == A.episode_interval(m, 300, 7)
    p = A.profile(m, [0.2, 0.5, 0.8], 300, 7)
    assert p == A.profile(m, [0.2, 0.5, 0.8], 300, 7)
    assert A.seed_interval(x, 300, 8)["ci95"] != a["ci95"]  # the seed is used
    # The caller's global NumPy stream is left as it was.
    assert np.array_equal(np.random.get_state()[1], before)
    # Names give stable, distinct seeds (CRC-32, not the salted hash()).
    assert A.stream_seed(0, "nominal", "ppo", "fall_rate") == A.stream_seed(0, "nominal", "ppo", "fall_rate")
    assert A.stream_seed(0, "nominal", "ppo", "fall_rate") != A.stream_seed(0, "nominal", "lqr", "fall_rate")


def test_missing_rliable_names_the_extra(monkeypatch):
    from rhex_gym.rl import aggregate as A

    monkeypatch.setitem(sys.modules, "rliable", None)
    with pytest.raises(ConfigError, match=r"rhex-gym\[eval\]"):
        A.rliable()


def test_models_are_grouped_by_kind():
    gait = ("gait:jogging", ConstantGait("jogging"), {"kind": "open_loop", "env_kwargs": {}})
    lqr = ("control:lqr", ConstantGait("running", name="lqr"), {"kind": "linear", "env_kwargs": {}})
    models = [fake_run("ppo-seed0", "aa" * 32, 0), lqr, fake_run("ppo-seed1", "aa" * 32, 1),
              fake_run("res-seed0", "bb" * 32, 0), gait]
    groups = C.group_models(models)
    assert [(g["kind"], g["models"]) for g in groups] == [
        ("sb3", ["runs/ppo-seed0", "runs/ppo-seed1"]),  # the seeds of one config: one group
        ("control", ["control:lqr"]),
        ("sb3", ["runs/res-seed0"]),  # another config (the residual): its own group, though named alike
        ("gait", ["gait:jogging"]),
    ]
    labels = [g["label"] for g in groups]
    assert len(set(labels)) == 4 and labels[0].startswith("ppo#") and labels[2].startswith("ppo#")
    with pytest.raises(ConfigError, match="given twice"):
        C.group_models([lqr, ("lqr", lqr[1], lqr[2])])  # the alias is the same controller


def test_compare_never_averages_across_kinds(rliable):
    domain = load_domain(None)
    models = [fake_run("ppo-seed0", "aa" * 32, 0, gait="jogging"), fake_run("ppo-seed1", "aa" * 32, 1,
              gait="running"), ("gait:running", ConstantGait("running"), {"kind": "open_loop", "env_kwargs": {}})]
    _, rows, summary = C.compare(models, ["nominal"], (0.5, 0.5), domain, 3, 20, 5000, progress=False, reps=50)
    s = summary["nominal"]
    ppo = s["groups"][s["policy_group"]]
    assert ppo["n_runs"] == 2 and s["groups"]["gait:running"]["n_runs"] == 1
    err = {r["model"]: r["speed_error"] for r in rows if r.get("model")}
    # The 'policy' mean is over the first model's group only (the two runs), not the gait given beside them.
    assert s["policy"]["speed_error"][0] == pytest.approx((err["runs/ppo-seed0"] + err["runs/ppo-seed1"]) / 2)
    assert ppo["metrics"]["speed_error"]["per_run"] == [err["runs/ppo-seed0"], err["runs/ppo-seed1"]]
    assert s["groups"]["gait:running"]["metrics"]["speed_error"]["iqm"] == err["gait:running"]
    assert set(s["groups"]) == {"best_gait", s["policy_group"], "gait:running"}


def test_compare_refuses_evaluation_seeds_a_model_trained_on(rliable):
    run = fake_run("ppo-seed0", "aa" * 32, 0, n_envs=32)  # trained on reset seeds 0..31
    with pytest.raises(C.SeedOverlapError, match=r"evaluation seeds \[10, 14\) overlap its training seeds \[0, 32\)"):
        C.compare([run], ["nominal"], (0.5, 0.5), load_domain(None), 4, 20, 10, progress=False, reps=50)


def test_evaluation_seeds_must_be_disjoint_from_training_seeds():
    run = fake_run("ppo-seed0", "aa" * 32, 0, n_envs=32)  # trained on reset seeds 0..31
    with pytest.raises(C.SeedOverlapError, match=r"evaluation seeds \[10, 14\) overlap"):
        C.check_seeds([run], C.evaluation_seeds(10, 4))
    # The schedule's calibration episodes come after the evaluation's: with a run trained on [32, 64),
    # evaluation [28, 32) misses it, calibration [32, 36) does not.
    later = fake_run("ppo-seed32", "aa" * 32, 32, n_envs=32)
    with pytest.raises(C.SeedOverlapError, match=r"schedule calibration seeds \[32, 36\)"):
        C.check_seeds([later], C.evaluation_seeds(28, 4))
    C.check_seeds([run], C.evaluation_seeds(32, 4))  # adjacent, not overlapping
    C.check_seeds([run], C.evaluation_seeds(20_000, 64))
    untracked = (run[0], run[1], {**run[2], "train_seeds": None})
    with pytest.raises(C.SeedOverlapError, match="records no training seed"):
        C.check_seeds([untracked], C.evaluation_seeds(20_000, 64))


def test_same_policy_evaluated_twice_gives_identical_numbers(rliable, tmp_path):
    from rhex_gym.cli import main

    outs = []
    for k in range(2):
        out = tmp_path / f"ev{k}"
        assert main(["evaluate", "gait:jogging", "gait:running", "--conditions", "nominal,perturbed", "--episodes",
                     "4", "--strides", "30", "--eigen-targets", "", "--out", str(out), "--no-progress", "--no-plot",
                     "--bootstrap-reps", "100"]) == 0
        res = json.loads((out / "evaluate.json").read_text())
        res.pop("elapsed_s")
        outs.append((res, (out / "evaluate.md").read_text()))
    assert outs[0] == outs[1]
    res, table = outs[0]
    assert table.count("\n| perturbed | gait:jogging | 1 |") == 1
    assert res["seeds"] == {"evaluation": [20000, 20004], "schedule calibration": [20004, 20008]}
    assert [g["models"] for g in res["groups"]] == [["gait:jogging"], ["gait:running"]]
    # The interfaces of the earlier JSON are kept beside the new keys.
    s = res["summary"]["perturbed"]
    for key in ("policy", "best_gait", "per_model", "survived_where_gait_fell", "fell_where_gait_survived", "groups"):
        assert key in s
    g = s["groups"]["gait:jogging"]
    assert g["metrics"]["fall_rate"]["iqm"] == s["per_model"]["gait:jogging"]["fall_rate"]
    assert len(g["profile"]["tau"]) == len(g["profile"]["fraction"]) == len(C.PROFILE_TAUS)
