"""The readings of the paper and the claims command: stable JSON schema, each criterion against a
synthetic pass and fail case, the reading keys doing what they say, and the independent SciPy model
following the default reading."""

import copy
import json

import numpy as np
import pytest

from rhex_gym import ConfigError, _rhex, analysis, claims, readings

# --- synthetic evidence -------------------------------------------------------------------------


def _gait(max_abs, speed, t_c, n=3, period=1, recovery=None, sweep=(-0.3, 0.3)):
    eig = [max_abs] + [max_abs / 10] * (n - 1)
    return {
        "periodic": True,
        "period_strides": period,
        "stride_period": t_c,
        "t_c": t_c,
        "duty": 0.5,
        "phi_s": 0.6,
        "eigenvalues_abs": eig,
        "mean_speed": speed,
        "sweep": list(sweep),
        "sweep_at_zero_offset": [-0.3, 0.3],
        "recovery": recovery or [],
    }


ROBOT = {"slow_walking": 0.34, "medium_walking": 0.36, "jogging": 0.58, "running": 1.47}


def _rec(dv, outcome="recovered", within10=2):
    return {
        "perturbation": {"speed": dv, "heading": 0.0, "phase": 0.0},
        "outcome": outcome,
        "strides_within_10pct": within10,
        "strides": within10,
    }


def paper_like() -> claims.Evidence:
    """Evidence with every claim of the paper true."""
    rec = [_rec(0.4), _rec(-0.4), _rec(0.0, within10=3)]
    leg = 0.17
    gaits = {
        "slow_walking": _gait(0.05, 0.33, 0.9, n=4, recovery=rec),
        "medium_walking": _gait(0.1, 0.35, 0.8, n=4, recovery=rec),
        "jogging": _gait(0.3, 0.56, 0.53, recovery=rec),
        "running": _gait(0.6, 0.6, 0.44, recovery=rec),
    }
    return claims.Evidence(
        gaits,
        dict(ROBOT),
        {"kind": "chaotic", "end": "completed", "strides": 6000, "lyapunov": 0.01, "period_strides": None},
        leg,
    )


def verdicts(ev):
    return {c["id"]: c["status"] for c in claims.judge(ev)}


def test_every_claim_has_a_fixed_criterion_and_a_unique_id():
    ids = [c.id for c in claims.CLAIMS]
    assert len(ids) == len(set(ids)) >= 12
    for c in claims.CLAIMS:
        assert c.statement and c.criterion and c.source


def test_criteria_pass_on_paper_like_evidence():
    v = verdicts(paper_like())
    failing = {k: s for k, s in v.items() if s != "reproduced" and k not in {"geometry_close_to_clock"}}
    assert failing == {}, failing


def _mutate(f):
    ev = paper_like()
    f(ev)
    return verdicts(ev)


@pytest.mark.parametrize(
    "claim,mutation,expected",
    [
        ("stable_all_four", lambda ev: ev.gaits["running"].update(period_strides=3), "partly"),
        ("stable_all_four", lambda ev: [g.update(periodic=False) for g in ev.gaits.values()], "not"),
        ("speed_three_of_four", lambda ev: ev.gaits["running"].update(mean_speed=1.47), "partly"),
        (
            "speed_three_of_four",
            lambda ev: [ev.gaits[g].update(mean_speed=0.01) for g in ("slow_walking", "medium_walking", "jogging")],
            "not",
        ),
        ("naive_clock_theory", lambda ev: ev.gaits["jogging"].update(t_c=0.23), "partly"),
        ("naive_geometry_symmetric", lambda ev: ev.gaits["jogging"].update(sweep_at_zero_offset=[0.0, 0.6]), "not"),
        ("all_eigenvalues_inside", lambda ev: ev.gaits["running"].update(eigenvalues_abs=[1.2, 0.1, 0.1]), "partly"),
        ("walking_order_of_ten", lambda ev: ev.gaits["running"].update(eigenvalues_abs=[0.2, 0.1, 0.1]), "partly"),
        (
            "walking_order_of_ten",
            lambda ev: ev.gaits["slow_walking"].update(eigenvalues_abs=[0.9, 0.1, 0.1, 0.1]),
            "not",
        ),
        ("dashed_line_monotone", lambda ev: ev.gaits["jogging"].update(eigenvalues_abs=[0.7, 0.1, 0.1]), "partly"),
        (
            "dashed_line_monotone",
            lambda ev: ev.gaits["slow_walking"].update(eigenvalues_abs=[0.9, 0.1, 0.1, 0.1]),
            "not",
        ),
        ("eigenvalue_counts", lambda ev: ev.gaits["slow_walking"].update(eigenvalues_abs=[0.05, 0.01, 0.01]), "partly"),
        (
            "corrected_in_1_3_strides",
            lambda ev: [r.update(strides_within_10pct=7) for g in ev.gaits.values() for r in g["recovery"]],
            "not",
        ),
        (
            "corrected_in_1_3_strides",
            lambda ev: [r.update(outcome="fell (fall)") for g in ev.gaits.values() for r in g["recovery"]],
            "not",
        ),
        (
            "large_speed_perturbations",
            lambda ev: ev.gaits["jogging"]["recovery"][0].update(outcome="fell (fall)"),
            "partly",
        ),
        ("large_speed_perturbations", lambda ev: ev.gaits["jogging"].update(mean_speed=1.0), "partly"),
        ("nonperiodic_under_fk_liftoff", lambda ev: ev.attractor.update(kind="quasi_periodic"), "partly"),
        ("nonperiodic_under_fk_liftoff", lambda ev: ev.attractor.update(kind="periodic", period_strides=1), "not"),
        ("nonperiodic_under_fk_liftoff", lambda ev: ev.attractor.update(end="fall"), "not"),
    ],
)
def test_each_criterion_fails_on_a_synthetic_counterexample(claim, mutation, expected):
    assert _mutate(mutation)[claim] == expected


def test_geometry_criterion_passes_and_fails():
    ev = paper_like()
    for g in ev.gaits.values():
        g["mean_speed"] = claims.naive_speed_geometry_general(tuple(g["sweep"]), g["duty"] * g["t_c"], ev.leg_length)
    assert verdicts(ev)["geometry_close_to_clock"] == "reproduced"
    for g in ev.gaits.values():
        g["mean_speed"] *= 2.0
    assert verdicts(ev)["geometry_close_to_clock"] == "not"


def test_naive_geometry_general_reduces_to_the_papers_formula_at_zero_offset():
    for phi_s, t_c, duty in [(0.6, 0.9, 0.69), (0.84, 0.44, 0.39)]:
        general = claims.naive_speed_geometry_general((-phi_s / 2, phi_s / 2), duty * t_c, 0.17)
        assert general == pytest.approx(analysis.naive_speed_geometry(t_c, duty, phi_s), rel=1e-12)


# --- the command --------------------------------------------------------------------------------


def test_claims_json_schema_is_stable(cli):
    out = cli("claims", "--json", "--strides", "300")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["schema"] == "rhex-gym.claims/1"
    assert set(doc) == {"schema", "reading", "claims", "summary"}
    assert set(doc["reading"]) == {"phi_o_positive", "sweep_anchor", "pd_sign", "lo_rule", "jogging"}
    assert [c["id"] for c in doc["claims"]] == [c.id for c in claims.CLAIMS]
    for c in doc["claims"]:
        assert set(c) == {"id", "source", "statement", "criterion", "status", "model", "values"}
        assert c["status"] in claims.STATUSES
    assert sum(doc["summary"].values()) == len(doc["claims"])


def test_claims_follow_the_config(tmp_path, cli):
    cfg = tmp_path / "printed_pd.toml"
    cfg.write_text('[plant]\npd_sign = "as_printed"\n')
    doc = json.loads(cli("claims", "--json", "--strides", "300", "--config", str(cfg)).stdout)
    assert doc["reading"]["pd_sign"] == "as_printed"
    status = {c["id"]: c["status"] for c in doc["claims"]}
    assert status["stable_all_four"] == "not", "with eq. (8)'s printed sign every gait falls"


def test_bad_config_is_a_named_error(tmp_path, cli):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('[plant]\nphi_o_positive = "sideways"\n')
    out = cli("claims", "--config", str(cfg))
    assert out.returncode == 2 and "phi_o_positive" in out.stderr


# --- the readings ---------------------------------------------------------------------------------


def test_readings_apply_over_a_config_without_changing_it():
    base = {"robot": {"mass": 7.5}, "plant": {"lo_rule": "leg_force"}}
    before = copy.deepcopy(base)
    r = next(x for x in readings.READINGS if x.name == "phi_o_behind")
    cfg = readings.apply(r, base)
    assert base == before
    assert cfg["plant"] == {"lo_rule": "leg_force", "phi_o_positive": "behind"} and cfg["robot"]["mass"] == 7.5
    assert readings.reading_of(cfg)["phi_o_positive"] == "behind"
    assert readings.reading_of(None)["phi_o_positive"] == "ahead", "the default reading"
    with pytest.raises(ConfigError):
        readings.config_dict("/nonexistent/plant.toml")


def test_slow_sweep_follows_the_reading():
    jog = next(p for p in _rhex.presets() if p["name"] == "jogging")
    a0, a1 = _rhex.slow_sweep(None, "jogging")
    assert (a0 + a1) / 2 == pytest.approx(-jog["phi_o"]) and a1 - a0 == pytest.approx(jog["phi_s"])
    b0, b1 = _rhex.slow_sweep({"plant": {"phi_o_positive": "behind"}}, "jogging")
    assert (b0 + b1) / 2 == pytest.approx(jog["phi_o"])
    s0, _ = _rhex.slow_sweep({"plant": {"sweep_anchor": "start"}}, "jogging")
    assert s0 == pytest.approx(-jog["phi_o"])


# --- the independent SciPy model follows the default reading ------------------------------------


@pytest.mark.parametrize("gait", analysis.PAPER_GAITS)
def test_scipy_model_agrees_on_every_presets_fixed_point(scipy_model, gait):
    r = analysis.analyze(gait)
    assert r["periodic"] and r["period_strides"] == 1
    x = np.array(r["fixed_point"]["values"])
    px = scipy_model.section_map(gait, x)
    assert np.max(np.abs(px - x)) < 1e-6, (gait, px - x)
