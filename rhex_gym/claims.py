"""The paper's checkable claims, each with a fixed numeric criterion, judged on the model as configured.

``run(config)`` collects the evidence once (the stride-map analysis of the four Table 3 gaits and the
Sec. 3.2 long run) and judges every claim in ``CLAIMS`` on it: ``reproduced``, ``partly`` or ``not``.
Each criterion is a pure function of the evidence, so it can be tested on synthetic numbers
(tests/test_claims.py). The criteria were fixed before any reading was compared against them, and the
same criteria judge every reading (``rhex_gym.readings``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from rhex_gym import _rhex, analysis
from rhex_gym.readings import READINGS, Reading, apply, config_dict, reading_of, resolved

SCHEMA = "rhex-gym.claims/1"
STATUSES = ("reproduced", "partly", "not")
WALKING = ("slow_walking", "medium_walking")
# Fig. 11's order "from running to walking": the operating points by decreasing clock speed.
FIG11_ORDER = ("running", "jogging", "medium_walking", "slow_walking")

# The fixed thresholds, named once (the README and docs/READINGS.md quote them).
SPEED_ACCEPTABLE = 0.30  # "predicts average speed acceptably": |model / robot - 1| <= 30 %
NAIVE_CLOCK_FIT = 0.15  # theory 1 "does quite well": |C / t_c / robot - 1| <= 15 %
GEOMETRY_CLOSE = 0.30  # model speed within 30 % of the clock's stance distance over stance period
ORDER_OF_TEN = 5.0  # "an order of ten": a ratio >= 5 (within a factor 2 of 10)
CORRECTED_TOL_STRIDES = 3  # "corrected within 1-3 strides": back within 10 % of scale in <= 3 strides
OFTEN = 0.5  # "often": in at least half of the perturbed runs that did not fall


@dataclass
class Evidence:
    """What the claims are judged on: ``gaits`` maps each Table 3 gait to ``rhex-gym analyze --json``
    (with ``t_c``, ``duty``, ``phi_s`` and the reading's ``sweep`` added), ``robot`` to Table 3's speeds,
    ``attractor`` is the Sec. 3.2 run (jogging, LO at f_k = 0, 6000 strides)."""

    gaits: dict[str, dict]
    robot: dict[str, float]
    attractor: dict
    leg_length: float


@dataclass(frozen=True)
class Verdict:
    status: str
    model: str
    values: dict[str, Any]


@dataclass(frozen=True)
class Claim:
    id: str
    source: str
    statement: str
    criterion: str
    judge: Callable[[Evidence], Verdict]


def _max_abs(r: dict) -> float | None:
    return max(r["eigenvalues_abs"]) if r.get("periodic") and r.get("eigenvalues_abs") else None


def _period1(r: dict) -> bool:
    return bool(r.get("periodic")) and r.get("period_strides") == 1


def _fmt(x: float | None, spec: str = ".3f") -> str:
    return "-" if x is None else format(x, spec)


def _grade(n_ok: int, n_all: int, partly_at: int = 1) -> str:
    return "reproduced" if n_ok == n_all else ("partly" if n_ok >= partly_at else "not")


# --- Sec. 3.1 -------------------------------------------------------------------------------------


def judge_stable_all(ev: Evidence) -> Verdict:
    ok = {}
    for g, r in ev.gaits.items():
        m = _max_abs(r)
        entrained = _period1(r) and abs(r["stride_period"] / r["t_c"] - 1.0) <= 0.01
        ok[g] = bool(entrained and m is not None and m < 1.0)
    n = sum(ok.values())
    text = ", ".join(f"{g}: {'stable period-1' if v else _describe(ev.gaits[g])}" for g, v in ok.items())
    return Verdict(_grade(n, len(ok)), text, {"stable_period1": ok})


def _describe(r: dict) -> str:
    if not r.get("periodic"):
        return "no periodic gait"
    if r.get("period_strides") != 1:
        return f"period {r['period_strides']}"
    return f"max|lambda| {_fmt(_max_abs(r))}"


def judge_speed_three(ev: Evidence) -> Verdict:
    err = {}
    for g, r in ev.gaits.items():
        v = r.get("mean_speed") if r.get("periodic") else None
        err[g] = None if v is None else v / ev.robot[g] - 1.0
    good = [
        g
        for g in ("slow_walking", "medium_walking", "jogging")
        if err[g] is not None and abs(err[g]) <= SPEED_ACCEPTABLE
    ]
    running_off = err["running"] is None or abs(err["running"]) > SPEED_ACCEPTABLE
    status = "reproduced" if len(good) == 3 and running_off else ("partly" if good else "not")
    text = ", ".join(f"{g} {_fmt(err[g], '+.0%')}" for g in err)
    return Verdict(status, f"model vs robot speed: {text}", {"relative_error": err})


def judge_naive_clock(ev: Evidence) -> Verdict:
    err = {g: analysis.naive_speed_clock(r["t_c"]).item() / ev.robot[g] - 1.0 for g, r in ev.gaits.items()}
    good = [g for g in ("slow_walking", "medium_walking", "jogging") if abs(err[g]) <= NAIVE_CLOCK_FIT]
    running_off = abs(err["running"]) > NAIVE_CLOCK_FIT
    status = "reproduced" if len(good) == 3 and running_off else ("partly" if good else "not")
    text = ", ".join(f"{g} {err[g]:+.0%}" for g in err)
    return Verdict(status, f"0.3/t_c vs robot: {text}", {"relative_error": err})


def naive_speed_geometry_general(sweep: tuple[float, float], t_s: float, leg_length: float) -> float:
    """Theory 2 before its phi_o = 0 simplification: the clock's stance distance over its stance period,
    zeta0 (sin(end) - sin(start)) / t_s, for the slow sweep as the reading places it."""
    a0, a1 = sweep
    return leg_length * (math.sin(a1) - math.sin(a0)) / t_s


def judge_naive_geometry_symmetric(ev: Evidence) -> Verdict:
    # The text: theory 2 "can be simplified further for phi_o = 0 (symmetric stance phases) to yield
    # 2 zeta0 sin(phi_s/2) / t_s". Under the reading, a phi_o = 0 sweep must be symmetric about vertical.
    asym = {g: r["sweep_at_zero_offset"][0] + r["sweep_at_zero_offset"][1] for g, r in ev.gaits.items()}
    n = sum(abs(a) < 1e-12 for a in asym.values())
    return Verdict(
        _grade(n, len(asym), partly_at=len(asym) + 1),
        "sweep at phi_o = 0: " + ("symmetric about vertical" if n == len(asym) else "not symmetric"),
        {"start_plus_end_at_zero_offset": asym},
    )


def judge_geometry_close(ev: Evidence) -> Verdict:
    err = {}
    for g, r in ev.gaits.items():
        theory = naive_speed_geometry_general(tuple(r["sweep"]), r["duty"] * r["t_c"], ev.leg_length)
        v = r.get("mean_speed") if r.get("periodic") else None
        err[g] = None if v is None else v / theory - 1.0
    n = sum(e is not None and abs(e) <= GEOMETRY_CLOSE for e in err.values())
    text = ", ".join(f"{g} {_fmt(e, '+.0%')}" for g, e in err.items())
    return Verdict(_grade(n, len(err), partly_at=2), f"model vs clock-geometry speed: {text}", {"relative_error": err})


# --- Fig. 11 --------------------------------------------------------------------------------------


def judge_all_inside_unit_circle(ev: Evidence) -> Verdict:
    m = {g: _max_abs(r) for g, r in ev.gaits.items()}
    n = sum(v is not None and v < 1.0 for v in m.values())
    text = ", ".join(f"{g} {_fmt(v)}" for g, v in m.items())
    return Verdict(_grade(n, len(m)), f"max|lambda|: {text}", {"max_abs": m})


def judge_walking_order_of_ten(ev: Evidence) -> Verdict:
    m = {g: _max_abs(r) for g, r in ev.gaits.items()}
    if any(v is None for v in m.values()):
        return Verdict("not", "a gait has no periodic orbit", {"max_abs": m})
    ratio = m["running"] / m["slow_walking"] if m["slow_walking"] > 0 else math.inf
    smaller = max(m[g] for g in WALKING) < min(m["jogging"], m["running"])
    status = (
        "reproduced" if smaller and ratio >= ORDER_OF_TEN else ("partly" if smaller or ratio >= ORDER_OF_TEN else "not")
    )
    return Verdict(
        status,
        f"running / slow walking = {ratio:.2f}; walking below jogging and running: {'yes' if smaller else 'no'}",
        {"ratio_running_to_slow_walking": ratio, "walking_smaller": smaller, "max_abs": m},
    )


def judge_dashed_line(ev: Evidence) -> Verdict:
    m = [_max_abs(ev.gaits[g]) for g in FIG11_ORDER]
    if any(v is None for v in m):
        return Verdict("not", "a gait has no periodic orbit", {"max_abs": dict(zip(FIG11_ORDER, m))})
    pairs = [(i, j) for i in range(4) for j in range(i + 1, 4)]
    ordered = sum(m[i] > m[j] for i, j in pairs)
    status = "reproduced" if ordered == len(pairs) else ("partly" if ordered >= len(pairs) - 1 else "not")
    text = " > ".join(f"{g} {v:.3f}" for g, v in zip(FIG11_ORDER, m))
    return Verdict(status, f"{text} ({ordered}/{len(pairs)} pairs in order)", {"pairs_in_order": ordered})


def judge_counts(ev: Evidence) -> Verdict:
    want = {"running": 3, "jogging": 3, "slow_walking": 4, "medium_walking": 4}
    got = {g: (len(r["eigenvalues_abs"]) if r.get("periodic") else None) for g, r in ev.gaits.items()}
    n = sum(got[g] == want[g] for g in want)
    return Verdict(_grade(n, len(want)), ", ".join(f"{g} {got[g]}" for g in want), {"count": got})


# --- Sec. 3 (recovery) ----------------------------------------------------------------------------


def judge_corrected_quickly(ev: Evidence) -> Verdict:
    runs = [x for r in ev.gaits.values() if r.get("periodic") for x in r.get("recovery", [])]
    survived = [x for x in runs if not str(x["outcome"]).startswith("fell")]
    quick = [
        x
        for x in survived
        if x["strides_within_10pct"] is not None and x["strides_within_10pct"] <= CORRECTED_TOL_STRIDES
    ]
    frac = len(quick) / len(survived) if survived else 0.0
    status = "reproduced" if frac >= OFTEN else ("partly" if frac >= OFTEN / 2 else "not")
    return Verdict(
        status,
        f"{len(quick)} of {len(survived)} non-falling recoveries back within 10% in <= 3 strides "
        f"({len(runs) - len(survived)} of {len(runs)} fell)",
        {"fraction": frac, "runs": len(runs), "falls": len(runs) - len(survived)},
    )


def judge_large_speed_perturbation(ev: Evidence) -> Verdict:
    r = ev.gaits["jogging"]
    if not r.get("periodic"):
        return Verdict("not", "jogging has no periodic gait", {})
    speed_only = [
        x
        for x in r["recovery"]
        if x["perturbation"]["heading"] == 0 and x["perturbation"]["phase"] == 0 and x["perturbation"]["speed"] != 0
    ]
    size = max(abs(x["perturbation"]["speed"]) for x in speed_only) / r["mean_speed"]
    back = sum(x["outcome"] == "recovered" for x in speed_only)
    status = "reproduced" if back == len(speed_only) and size > 0.5 else ("partly" if back else "not")
    return Verdict(
        status,
        f"jogging recovers from {back} of {len(speed_only)} speed kicks of {size:.0%} of its mean speed",
        {"recovered": back, "kicks": len(speed_only), "relative_size": size},
    )


# --- Sec. 3.2 -------------------------------------------------------------------------------------


def judge_nonperiodic_lo(ev: Evidence) -> Verdict:
    a = ev.attractor
    kind, end = a.get("kind"), a.get("end")
    status = "not" if end != "completed" else {"chaotic": "reproduced", "quasi_periodic": "partly"}.get(kind, "not")
    lyap = a.get("lyapunov")
    text = f"{kind} after {a.get('strides')} strides ({end})" + (
        f", Lyapunov {lyap:.4f}/stride" if lyap is not None else ""
    )
    if kind == "periodic":
        text += f", period {a.get('period_strides')}"
    return Verdict(
        status, text, {"kind": kind, "end": end, "lyapunov": lyap, "period_strides": a.get("period_strides")}
    )


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "stable_all_four",
        "Sec. 3.1, Fig. 10",
        "the model exhibits the appropriate stable dynamics at all points",
        "each of the four gaits is a period-1 gait entrained to the clock (stride period within 1% of t_c) with "
        "max|lambda| < 1",
        judge_stable_all,
    ),
    Claim(
        "speed_three_of_four",
        "Sec. 3.1, Fig. 10",
        "it also predicts average speed acceptably at three of them [the exception is the fast run]",
        f"|model/robot - 1| <= {SPEED_ACCEPTABLE:.0%} at both walking gaits and jogging, and > "
        f"{SPEED_ACCEPTABLE:.0%} at running; partly if at least one of the three",
        judge_speed_three,
    ),
    Claim(
        "naive_clock_theory",
        "Sec. 3.1",
        "<v> = C/t_c with C = 0.3 does quite well overall, except for high speed running",
        f"|0.3/t_c / robot - 1| <= {NAIVE_CLOCK_FIT:.0%} at walking and jogging, > {NAIVE_CLOCK_FIT:.0%} at running "
        "(tests Table 3's t_c)",
        judge_naive_clock,
    ),
    Claim(
        "naive_geometry_symmetric",
        "Sec. 3.1",
        "theory 2 simplifies for phi_o = 0 (symmetric stance phases) to 2 zeta0 sin(phi_s/2)/t_s",
        "with phi_o = 0 the reading's slow sweep is symmetric about vertical (start + end = 0)",
        judge_naive_geometry_symmetric,
    ),
    Claim(
        "geometry_close_to_clock",
        "Sec. 3.1",
        "for a gait which exists, the actual stride/stance periods and geometry are close to those of the clock "
        "reference",
        f"model mean speed within {GEOMETRY_CLOSE:.0%} of the clock's stance distance / t_s at each gait; partly at "
        "two or three",
        judge_geometry_close,
    ),
    Claim(
        "all_eigenvalues_inside",
        "Fig. 11",
        "all the eigenvalues have magnitudes less than one",
        "every gait periodic with all |lambda| < 1",
        judge_all_inside_unit_circle,
    ),
    Claim(
        "walking_order_of_ten",
        "Fig. 11",
        "the magnitudes for walking gaits are significantly smaller than those for jogging and running, differing by "
        "an order of ten for slow walking",
        "max|lambda| of both walking gaits below jogging's and running's, and running / slow walking >= "
        f"{ORDER_OF_TEN:g}; partly if one holds",
        judge_walking_order_of_ten,
    ),
    Claim(
        "dashed_line_monotone",
        "Fig. 11",
        "the dashed line connects maximum magnitudes, illustrating increasing stability in moving from running to "
        "walking",
        "max|lambda| strictly decreasing running > jogging > medium walking > slow walking; partly with one pair out "
        "of order",
        judge_dashed_line,
    ),
    Claim(
        "eigenvalue_counts",
        "Fig. 11, Sec. 3.1",
        "for running, the stride map has three eigenvalues; for walking, four",
        "3 section coordinates for running and jogging, 4 (double stance at touchdown) for both walking gaits",
        judge_counts,
    ),
    Claim(
        "corrected_in_1_3_strides",
        "Sec. 3",
        "substantial deviations are often corrected within 1-3 strides",
        f"of the paper's 8 perturbations at each gait, at least {OFTEN:.0%} of the runs that do not fall are back "
        f"within 10% of scale in <= {CORRECTED_TOL_STRIDES} strides; partly at half that",
        judge_corrected_quickly,
    ),
    Claim(
        "large_speed_perturbations",
        "Sec. 3",
        "perturbations to apex velocity of well over 50% do not deter the system from returning to steady locomotion",
        "jogging recovers from both +-0.4 m/s speed kicks, and 0.4 m/s exceeds 50% of its mean speed",
        judge_large_speed_perturbation,
    ),
    Claim(
        "nonperiodic_under_fk_liftoff",
        "Sec. 3.2, Fig. 12",
        "with LO at f_k = 0 the jogging attractor is non-periodic, apparently chaotic, over 6000 strides",
        "jogging under lo_rule = leg_force runs 6000 strides without falling and is classified chaotic (reproduced) "
        "or quasi-periodic (partly)",
        judge_nonperiodic_lo,
    ),
)


def collect(config: Any = None, jogging: str = "jogging", strides: int = 6000) -> Evidence:
    """Runs the analysis the claims need; ``jogging`` is the preset used for Table 3's jogging row
    (``jogging`` with t_c = 0.53 s, or ``jogging_table3`` as printed)."""
    presets = {p["name"]: p for p in _rhex.presets()}
    base = config_dict(config)  # read once; each gait's phi_o = 0 variant is a copy of it
    gaits, robot = {}, {}
    for name in analysis.PAPER_GAITS:
        preset = jogging if name == "jogging" else name
        r = analysis.analyze(preset, config=config)
        p = presets[preset]
        r.update(t_c=p["t_c"], duty=p["duty"], phi_s=p["phi_s"], sweep=list(_rhex.slow_sweep(config, preset)))
        r["sweep_at_zero_offset"] = list(_rhex.slow_sweep({**base, "gait": {"preset": preset, "phi_o": 0.0}}, None))
        gaits[name], robot[name] = r, p["robot_speed"]
    attractor = analysis.attractor(jogging, lo_rule="leg_force", strides=strides, config=config)
    leg = float(resolved(config)["robot"]["leg_length"])
    return Evidence(gaits, robot, attractor, leg)


def judge(ev: Evidence) -> list[dict]:
    out = []
    for c in CLAIMS:
        v = c.judge(ev)
        assert v.status in STATUSES, v.status
        out.append(
            {
                "id": c.id,
                "source": c.source,
                "statement": c.statement,
                "criterion": c.criterion,
                "status": v.status,
                "model": v.model,
                "values": v.values,
            }
        )
    return out


def run(config: Any = None, jogging: str = "jogging", strides: int = 6000) -> dict:
    """Every claim judged on the model as ``config`` sets it up; the ``rhex-gym claims --json`` document.
    The point model only: under ``plant.body = "pitching"`` ``rhex_gym.claims_pitching.run`` judges both bodies."""
    if resolved(config)["plant"].get("body") == "pitching":
        raise _rhex.ConfigError(
            'plant.body = "pitching": rhex_gym.claims judges the point model; rhex_gym.claims_pitching.run (what '
            "rhex-gym claims runs for this config) judges the claims under both bodies"
        )
    claims = judge(collect(config, jogging, strides))
    summary = {s: sum(c["status"] == s for c in claims) for s in STATUSES}
    return {"schema": SCHEMA, "reading": reading_of(config, jogging), "claims": claims, "summary": summary}


def format_text(doc: dict) -> str:
    r = doc["reading"]
    lines = ["reading: " + ", ".join(f"{k} = {v}" for k, v in r.items()), ""]
    for c in doc["claims"]:
        lines += [
            f"[{c['status']:>10}] {c['id']} ({c['source']})",
            f'    paper: "{c["statement"]}"',
            f"    criterion: {c['criterion']}",
            f"    model: {c['model']}",
        ]
    s = doc["summary"]
    lines += ["", f"{s['reproduced']} reproduced, {s['partly']} partly, {s['not']} not, of {len(doc['claims'])} claims"]
    return "\n".join(lines)


def judge_readings(
    config: Any = None, readings: tuple[Reading, ...] = READINGS, strides: int = 6000, progress=None
) -> list[dict]:
    """:func:`run` for each reading of :mod:`rhex_gym.readings` on top of ``config``."""
    rows = []
    for r in readings:
        doc = run(apply(r, config), r.jogging, strides)
        doc["name"], doc["description"] = r.name, r.description
        rows.append(doc)
        if progress is not None:
            progress(r.name, doc["summary"])
    return rows


_MARK = {"reproduced": "yes", "partly": "partly", "not": "**no**"}


def readings_table(rows: list[dict]) -> str:
    """One row per reading, one column per claim."""
    ids = [c["id"] for c in rows[0]["claims"]]
    head = "| reading | " + " | ".join(f"`{i}`" for i in ids) + " | reproduced / partly / not |"
    lines = [head, "|" + " --- |" * (len(ids) + 2)]
    for r in rows:
        cells = [_MARK[c["status"]] for c in r["claims"]]
        s = r["summary"]
        lines.append(f"| `{r['name']}` | " + " | ".join(cells) + f" | {s['reproduced']} / {s['partly']} / {s['not']} |")
    return "\n".join(lines)
