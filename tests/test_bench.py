"""``rhex-gym perf --quick --json`` (alias ``bench``): a smoke test of the benchmark's keys. Speed is measured by
the bench itself, never asserted here: only that every number is there, finite and positive."""

import json
import math
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
BATCH_KEYS = [f"batch_t{t}_n{n}" for t in (1, 2) for n in (1, 64, 1024)]
ROW_KEYS = {"strides_per_second", "sim_seconds_per_second", "us_per_stride", "rhs_evals_per_stride"}
TARGETS = {
    "batch_vs_scipy_per_core",
    "time_over_rhs_limit",
    "vector_env_over_batch_n1024",
    "threads_2_over_1_n1024",
    "gym_make_overhead_us",
    "us_per_jogging_stride",
    "rhs_evals_per_jogging_stride",
}


@pytest.fixture(scope="module")
def report(cli):
    out = cli("perf", "--quick", "--json", "--reference", str(ROOT / "reference"), timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def positive(v):
    return isinstance(v, (int, float)) and math.isfinite(v) and v > 0


def test_machine_is_described(report):
    m = report["machine"]
    assert m["cpu_model"] and m["logical_cpus"] >= 1
    assert report["quick"] is True


def test_every_case_is_there_with_positive_numbers(report):
    thr = report["throughput"]
    for key in BATCH_KEYS + ["gym_make", "vector_env_t1_n1024", "vector_env_t2_n1024"]:
        assert thr[key]["available"], (key, thr[key])
    assert any(k.startswith("sync_vector_env_n") for k in thr)
    assert "sb3_vec_env_t2_n1024" in thr  # measured, or reported as not available with the reason
    for key, row in thr.items():
        if not row["available"]:
            assert row["reason"], key
            continue
        assert ROW_KEYS <= set(row), key
        for k in ROW_KEYS:
            assert positive(row[k]), (key, k, row[k])
    assert positive(report["batch_step_call_us"])


def test_ratios_are_positive(report):
    r = report["ratios"]
    for key in ("threads_2_over_1_n1024", "time_over_rhs_limit", "vector_env_over_batch_n1024"):
        assert positive(r[key]), (key, r[key])
    assert math.isfinite(r["gym_make_overhead_us"])  # a difference of two times: its sign is noise near 0
    lim = report["rhs_limit"]
    for key in ("ns_per_rhs_eval", "rhs_evals_per_stride", "rhs_evals_needed_per_stride", "floor_us"):
        assert positive(lim[key]), (key, lim[key])
    assert {t["name"] for t in report["targets"]} == TARGETS


def test_accuracy_sweep_and_scipy_agreement(report):
    rows = report["accuracy"]["rust"]
    settings = {(r["integrator"], r["control_rate"]) for r in rows}
    assert settings >= {("rk4", 1000.0), ("rk2", 1000.0), ("dop853", 1000.0)}
    # The default is as accurate as the previous default (RK4 at 1 kHz) and needs fewer evaluations.
    acc = report["accuracy"]
    assert acc["default"]["map_error"] <= acc["before"]["map_error"]
    assert acc["default"]["rhs_evals_per_stride"] < acc["before"]["rhs_evals_per_stride"]
    for r in rows:
        assert r["map_error"] >= 0 and positive(r["us_per_stride"]) and positive(r["rhs_evals_per_stride"])
    sp = report["scipy"]
    if not sp["available"]:
        pytest.skip(sp["reason"])
    # Correctness, not speed: the two implementations find the same jogging fixed point.
    assert sp["agrees"] and sp["fixed_point_difference"] <= 1e-6
    assert positive(report["ratios"]["batch_vs_scipy_per_core"])
    for r in sp["rows"]:
        assert positive(r["us_per_stride"]) and r["map_error"] >= 0


def test_bench_is_an_alias_of_perf(cli):
    out = cli("bench", "--help", timeout=60)
    assert out.returncode == 0 and "--quick" in out.stdout


@pytest.fixture(scope="module")
def workload(cli):
    out = cli(
        "perf", "--quick", "--json", "--only-workload", "--ppo-config", str(ROOT / "configs" / "ppo.yaml"),
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert "throughput" not in r  # --only-workload: the stride part is not run
    return r["workload"]


def test_workload_section_has_every_layer_and_distribution(workload):
    a = workload["actions"]
    layers = {"BatchSim (raw)", "gymnasium vector env"} | ({"SB3 VecEnv"} if not a["unavailable"] else set())
    dists = {"uniform", "centre", "gait:slow_walking", "gait:medium_walking", "gait:jogging", "gait:running"}
    seen = {(c["layer"], c["actions"], c["num_envs"]) for c in a["cases"].values()}
    assert seen == {(lay, d, n) for lay in layers for d in dists for n in a["sizes"]}
    for key, c in a["cases"].items():
        for k in ("us_per_stride", "rhs_evals_per_stride", "events_per_stride"):
            assert positive(c[k]), (key, k, c[k])
        assert 0.0 <= c["episodes_ended_per_env_step"] <= 1.0
    # Uniform actions over the box end episodes (falls); a Table 3 gait held from the default start rarely does.
    n = max(a["sizes"])
    assert a["cases"][f"batch_n{n}_uniform"]["episodes_ended_per_env_step"] > 0.05
    assert all(positive(v) for v in a["ratios"].values())


def test_workload_resets_and_layer_costs(workload):
    r = workload["reset"]
    for k in ("batch_reset_us_per_env", "batch_step_us_per_env", "reset_over_step"):
        assert positive(r[k]), (k, r[k])
    o = workload["layer_overhead"]
    for k in ("vector_env_same_step", "vector_env_next_step", "sb3_vec_env"):
        if k in o:
            # The twin simulates the same strides (checked reward by reward), so the cost is the layer's own.
            assert o[k]["same_strides_as_twin"], k
            assert positive(o[k]["us_per_step"]) and positive(o[k]["twin_us_per_step"])


def test_workload_ppo_is_measured_or_skipped_with_the_reason(workload):
    p = workload["ppo"]
    if not p["available"]:
        assert p["reason"]
        pytest.skip(p["reason"])
    for k in ("zero_cost_us_per_stride", "env_us_per_stride", "training_strides_per_second"):
        assert positive(p[k]), (k, p[k])
    assert 0.0 <= p["env_share_of_wall_time"] <= 1.0
    assert p["num_envs"] == 32 and p["timesteps"] >= 2048


def test_pitching_section_times_both_bodies(report):
    p = report["pitching"]
    assert p["available"], p
    rows = {r["gait"]: r for r in p["rows"]}
    assert set(rows) == {"slow_walking", "medium_walking", "running"}
    for g, r in rows.items():
        assert r["available"], g
        for k in ("point_us", "point_rhs_evals", "pitching_us", "pitching_rhs_evals", "time_ratio", "evals_ratio"):
            assert r[k] > 0, (g, k, r[k])
