"""The paper's claims under the pitching body (issue 25, docs/PITCHING.md), beside the point model's.

``run(config)`` for a config with ``[plant] body = "pitching"``: the same criteria (``rhex_gym.claims.CLAIMS``,
unchanged) judged on two ``Evidence``: the point model's at the same config with ``plant.body = "point"``
(``claims.collect``), and the pitching body's, built the same way from the pitching plant:

- each Table 3 gait: ``rhex-gym analyze --config ... --json``'s pitching record (``pitching::report::analyze``)
  with ``period_strides`` (1 where the pitching map's period-1 gait was found: that search finds no other)
  and the paper's eight perturbations of that gait (``pitching::report::recover``);
- Sec. 3.2's long run: the pitching plant from the preset's start (``pitching::report::attractor``).

The document (schema ``rhex-gym.claims.pitching/1``) has both verdicts per claim, each gait's speed, period,
pitch amplitude and eigenvalues under both bodies, and two findings: whether pitching moves running toward
the robot's speed, and what it does to Fig. 11's ordering of the largest eigenvalue magnitudes.
"""

from __future__ import annotations

import json
from typing import Any

from rhex_gym import _rhex, analysis, claims
from rhex_gym.readings import READINGS, Reading, apply, config_dict, reading_of, resolved

SCHEMA = "rhex-gym.claims.pitching/1"
# An eigenvalue at most this is counted as zero in the eigenvalue-count note (the locked map's extra
# eigenvalues are exactly 0 or <= 1.5e-8, docs/PITCHING.md).
NEGLIGIBLE_EIGENVALUE = 1e-6


def is_pitching(config: Any = None) -> bool:
    """Does ``config`` select the pitching body (``[plant] body = "pitching"``)?"""
    return resolved(config)["plant"].get("body") == "pitching"


def point_config(config: Any = None) -> dict:
    """``config`` with ``plant.body = "point"``: the same plant, the paper's body."""
    cfg = config_dict(config)
    cfg.setdefault("plant", {})["body"] = "point"
    return cfg


def gait_evidence(config: Any, preset: str) -> dict:
    """One gait's pitching record as the claims read it: analyze's record, ``period_strides`` and
    ``recovery`` (the clock fields are added by :func:`collect`)."""
    rec = json.loads(_rhex.pitching_claims_json(config, preset))
    r = rec["analysis"]
    r["period_strides"] = 1 if r["periodic"] else None
    r["recovery"] = rec["recovery"]
    return r


def collect(config: Any, jogging: str = "jogging", strides: int = 6000) -> claims.Evidence:
    """The pitching body's ``Evidence``, as ``claims.collect`` gathers the point model's."""
    presets = {p["name"]: p for p in _rhex.presets()}
    base = config_dict(config)
    gaits, robot = {}, {}
    for name in analysis.PAPER_GAITS:
        preset = jogging if name == "jogging" else name
        r = gait_evidence(config, preset)
        p = presets[preset]
        r.update(t_c=p["t_c"], duty=p["duty"], phi_s=p["phi_s"], sweep=list(_rhex.slow_sweep(config, preset)))
        r["sweep_at_zero_offset"] = list(_rhex.slow_sweep({**base, "gait": {"preset": preset, "phi_o": 0.0}}, None))
        gaits[name], robot[name] = r, p["robot_speed"]
    attractor = json.loads(_rhex.pitching_attractor_json(config, jogging, "leg_force", strides))
    leg = float(resolved(config)["robot"]["leg_length"])
    return claims.Evidence(gaits, robot, attractor, leg)


def _summary(rows: list[dict]) -> dict:
    return {s: sum(c["status"] == s for c in rows) for s in claims.STATUSES}


def recovery_summary(runs: list[dict]) -> dict:
    """The outcomes of a gait's perturbation runs, and how many were back within 10% in <= 3 strides."""
    out = {"runs": len(runs), "recovered": 0, "fell": 0, "not_within_horizon": 0}
    for x in runs:
        key = "fell" if str(x["outcome"]).startswith("fell") else x["outcome"]
        out[key] = out.get(key, 0) + 1
    quick = [x["strides_within_10pct"] for x in runs]
    out["within_10pct_in_3"] = sum(n is not None and n <= claims.CORRECTED_TOL_STRIDES for n in quick)
    return out


def _gait_row(name: str, point: dict, pitching: dict, robot: float) -> dict:
    def body(r: dict, extra: tuple[str, ...]) -> dict:
        out = {k: r.get(k) for k in ("periodic", "period_strides", "mean_speed", "stride_period", "eigenvalues_abs")}
        out["max_abs"] = claims._max_abs(r)
        out["recovery"] = recovery_summary(r.get("recovery", []))
        out.update({k: r.get(k) for k in extra})
        return out

    pt = body(point, ("stable",))
    pi = body(pitching, ("stable", "pitch_amplitude", "pitch_range", "stance_at_section", "note"))
    pi["eigenvalues_above_negligible"] = sum(m > NEGLIGIBLE_EIGENVALUE for m in pitching.get("eigenvalues_abs", []))
    return {"gait": name, "preset": point.get("gait", name), "robot_speed": robot, "t_c": point["t_c"],
            "point": pt, "pitching": pi}


def running_finding(gaits: list[dict]) -> dict:
    """Does the pitching body's running gait come closer to the robot's running speed than the point
    model's? (Its period-1 gait; ``None`` where it has none.)"""
    r = next(g for g in gaits if g["gait"] == "running")
    robot, v_pt, v_pi = r["robot_speed"], r["point"]["mean_speed"], r["pitching"]["mean_speed"]
    out = {"robot_speed": robot, "point_speed": v_pt, "pitching_speed": v_pi,
           "pitching_stable": r["pitching"]["stable"], "pitching_max_abs": r["pitching"]["max_abs"]}
    if v_pt is None or v_pi is None:
        which = "the pitching body has no period-1 running gait" if v_pi is None else "the point model has none"
        out.update(moves_toward=None, gap_closed=None,
                   text=f"running: {which}; no speed to compare with the robot's {robot:.2f} m/s")
        return out
    gap_pt, gap_pi = robot - v_pt, robot - v_pi
    closed = (abs(gap_pt) - abs(gap_pi)) / abs(gap_pt) if gap_pt else 0.0
    toward = abs(gap_pi) < abs(gap_pt)
    stab = "stable" if r["pitching"]["stable"] else f"unstable (max|lambda| {r['pitching']['max_abs']:.3f})"
    verdict = "moves running's periodic gait toward" if toward else "does not move running toward"
    reach = "" if abs(gap_pi) > claims.SPEED_ACCEPTABLE * robot else ", within 30% of it"
    out.update(moves_toward=toward, gap_closed=closed,
               text=f"pitching {verdict} the robot's {robot:.2f} m/s: {v_pi:.3f} m/s against the point model's "
               f"{v_pt:.3f} ({closed:+.0%} of the gap closed, {gap_pi:.3f} m/s short{reach}); that gait is {stab}"
               + ("" if r["pitching"]["stable"] else ", so the open-loop plant cannot run on it"))
    return out


def fig11_finding(gaits: list[dict]) -> dict:
    """Fig. 11's ordering of max|lambda| (``claims.FIG11_ORDER``: running > jogging > medium walking > slow
    walking) under each body: the gaits with a periodic gait by decreasing max|lambda|, and how many of the
    order's pairs hold among them."""
    by = {g["gait"]: g for g in gaits}
    out: dict[str, Any] = {"paper_order": list(claims.FIG11_ORDER)}
    words = []
    for body in ("point", "pitching"):
        m = {g: by[g][body]["max_abs"] for g in claims.FIG11_ORDER}
        have = [g for g in claims.FIG11_ORDER if m[g] is not None]
        order = sorted(have, key=lambda g: -m[g])
        pairs = [(a, b) for i, a in enumerate(have) for b in have[i + 1 :]]
        ok = sum(m[a] > m[b] for a, b in pairs)
        missing = [g for g in claims.FIG11_ORDER if m[g] is None]
        unstable = [g for g in have if m[g] >= 1.0]
        kept = not missing and ok == len(pairs)
        out[body] = {"max_abs": m, "order": order, "pairs_in_order": ok, "pairs": len(pairs), "missing": missing,
                     "unstable": unstable, "kept": kept}
        desc = " > ".join(f"{g} {m[g]:.3f}" for g in order)
        extra = "".join(f", {g}: no periodic gait" for g in missing)
        extra += "".join(f", {g} unstable" for g in unstable)
        words.append(f"{body}: {desc or 'no gait'}{extra} ({ok}/{len(pairs)} pairs of the paper's order"
                     f"{'' if not missing else ' among the gaits found'}; order {'kept' if kept else 'not kept'})")
    out["text"] = "Fig. 11 max|lambda| ordering, " + "; ".join(words)
    return out


def run(config: Any = None, jogging: str = "jogging", strides: int = 6000) -> dict:
    """Every claim judged under the pitching body beside the point model at the same config; the
    ``rhex-gym claims --config <pitching config> --json`` document."""
    if not is_pitching(config):
        raise _rhex.ConfigError(
            'the pitching claims need plant.body = "pitching" (rhex_gym.claims.run judges the point model)'
        )
    ev_pt = claims.collect(point_config(config), jogging, strides)
    ev_pi = collect(config, jogging, strides)
    point, pitching = claims.judge(ev_pt), claims.judge(ev_pi)
    rows = []
    for a, b in zip(point, pitching):
        rows.append({k: a[k] for k in ("id", "source", "statement", "criterion")}
                    | {"point": {k: a[k] for k in ("status", "model", "values")},
                       "pitching": {k: b[k] for k in ("status", "model", "values")},
                       "changed": a["status"] != b["status"]})
    gaits = [_gait_row(g, ev_pt.gaits[g], ev_pi.gaits[g], ev_pt.robot[g]) for g in analysis.PAPER_GAITS]
    body = next(iter(ev_pi.gaits.values()))["body"]
    att = ev_pi.attractor
    return {
        "schema": SCHEMA,
        "reading": reading_of(config, jogging),
        "body": body,
        "strides": strides,
        "gaits": gaits,
        "attractor": {b: {k: e.attractor.get(k) for k in ("kind", "end", "strides", "period_strides", "lyapunov",
                                                            "mean_speed")}
                      for b, e in (("point", ev_pt), ("pitching", ev_pi))}
        | {"pitching_td_theta_last": att.get("td_theta", [])[-10:]},
        "claims": rows,
        "summary": {"point": _summary(point), "pitching": _summary(pitching)},
        "findings": {"running": running_finding(gaits), "fig11": fig11_finding(gaits)},
    }


def _f(x: float | None, spec: str = ".3f") -> str:
    return "-" if x is None else format(x, spec)


def format_text(doc: dict) -> str:
    b, r = doc["body"], doc["reading"]
    lines = [
        f"pitching body: I = {b['inertia']} kg m^2, d = {b['hip_spacing']} m, L = {b['length']} m, "
        f"lock_pitch = {str(b['lock_pitch']).lower()}; beside the point model at the same config",
        "reading: " + ", ".join(f"{k} = {v}" for k, v in r.items()),
        "",
        "Table 3 gaits:",
        f"  {'gait':<16}{'robot':>7}{'t_c':>7} | {'point m/s':>9}{'period':>8}{'max|eig|':>9} | "
        f"{'pitching m/s':>12}{'period':>8}{'pitch amp':>10}{'max|eig|':>9}",
    ]
    for g in doc["gaits"]:
        p, q = g["point"], g["pitching"]
        lines.append(
            f"  {g['gait']:<16}{g['robot_speed']:>7.2f}{g['t_c']:>7.2f} | {_f(p['mean_speed']):>9}"
            f"{_f(p['stride_period']):>8}{_f(p['max_abs']):>9} | {_f(q['mean_speed']):>12}{_f(q['stride_period']):>8}"
            f"{_f(q['pitch_amplitude'], '.4f'):>10}{_f(q['max_abs']):>9}"
            + ("" if q["periodic"] else "  (no period-1 gait)")
            + ("  (unstable)" if q["periodic"] and q["stable"] is False else "")
        )
    lines.append("  |eigenvalues|:")
    for g in doc["gaits"]:
        for body in ("point", "pitching"):
            e = g[body]["eigenvalues_abs"] or []
            big = sum(m > NEGLIGIBLE_EIGENVALUE for m in e)
            lines.append(f"    {g['gait']:<16}{body + ':':<10}" + (", ".join(f"{m:.4f}" for m in e) if e else "-")
                         + (f"  ({len(e)}, {big} above {NEGLIGIBLE_EIGENVALUE:g})" if e else ""))
    quick = f"quick: within 10% in <= {claims.CORRECTED_TOL_STRIDES} strides"
    lines.append(f"  recovery from the paper's perturbations ({quick}):")
    for g in doc["gaits"]:
        words = []
        for body in ("point", "pitching"):
            r = g[body]["recovery"]
            words.append(f"{body} " + (f"{r['recovered']} recovered, {r['fell']} fell, {r['not_within_horizon']} not "
                                       f"back in 100 strides, of {r['runs']} ({r['within_10pct_in_3']} quick)"
                                       if r["runs"] else "no gait to perturb"))
        lines.append(f"    {g['gait']:<16}" + "; ".join(words))
    f = doc["findings"]
    lines += ["", f["running"]["text"], f["fig11"]["text"]]
    a = doc["attractor"]
    lines.append(
        "Sec. 3.2 long run (jogging, LO at f_k = 0): "
        + "; ".join(
            f"{bd}: {a[bd]['kind']} after {a[bd]['strides']} strides ({a[bd]['end']})" for bd in ("point", "pitching")
        )
    )
    lines += ["", "claims (point model | pitching body):"]
    for c in doc["claims"]:
        mark = "  <- changed" if c["changed"] else ""
        lines += [
            f"[{c['point']['status']:>10} | {c['pitching']['status']:<10}] {c['id']} ({c['source']}){mark}",
            f'    paper: "{c["statement"]}"',
            f"    criterion: {c['criterion']}",
            f"    point model: {c['point']['model']}",
            f"    pitching:    {c['pitching']['model']}",
        ]
    n = len(doc["claims"])
    for body, label in (("point", "point model"), ("pitching", "pitching body")):
        s = doc["summary"][body]
        lines.append(f"{label}: {s['reproduced']} reproduced, {s['partly']} partly, {s['not']} not, of {n} claims")
    return "\n".join(lines)


# --- the readings (rhex-gym claims --readings --config <pitching config>) ----------------------------

READINGS_SCHEMA = "rhex-gym.readings.pitching/1"


def reading_row(doc: dict, reading: Reading) -> dict:
    """One reading's row of the readings document: :func:`run`'s verdicts for both bodies (each claim's
    status, model line and values), their counts, the claims that change, and the two findings' text."""
    return {
        "name": reading.name,
        "description": reading.description,
        "reading": doc["reading"],
        "strides": doc["strides"],
        "claims": doc["claims"],
        "summary": doc["summary"],
        "changed": [c["id"] for c in doc["claims"] if c["changed"]],
        "gaits": [{"gait": g["gait"], "robot_speed": g["robot_speed"],
                   **{b: {k: g[b][k] for k in ("periodic", "period_strides", "mean_speed", "max_abs")}
                      for b in ("point", "pitching")}}
                  for g in doc["gaits"]],
        "findings": {k: v["text"] for k, v in doc["findings"].items()},
    }


def judge_readings(
    config: Any = None, readings: tuple[Reading, ...] = READINGS, strides: int = 6000, progress=None
) -> dict:
    """:func:`run` for each reading of :mod:`rhex_gym.readings` set over ``config`` (a pitching config),
    as ``claims.judge_readings`` does for the point model; the ``rhex-gym claims --readings --config
    <pitching config> --json`` document (schema ``READINGS_SCHEMA``)."""
    if not is_pitching(config):
        raise _rhex.ConfigError(
            'the pitching readings need plant.body = "pitching" (rhex_gym.claims.judge_readings judges the point '
            "model's)"
        )
    rows, body = [], None
    for r in readings:
        doc = run(apply(r, config), r.jogging, strides)
        body = doc["body"]
        rows.append(reading_row(doc, r))
        if progress is not None:
            progress(r.name, doc["summary"])
    return {"schema": READINGS_SCHEMA, "body": body, "strides": strides, "readings": rows}


_MARK = {"reproduced": "yes", "partly": "partly", "not": "no"}


def _counts(s: dict) -> str:
    return f"{s['reproduced']} / {s['partly']} / {s['not']}"


def _gait_words(b: dict, none: str) -> str:
    if not b["periodic"]:
        return f"no {none}"
    period = "" if b["period_strides"] == 1 else f" (period {b['period_strides']} strides)"
    return f"{_f(b['mean_speed'])} m/s, max|eig| {_f(b['max_abs'])}{period}"


def readings_text(doc: dict) -> str:
    """The readings document as text: one row per reading with the verdict counts (reproduced / partly /
    not) of both bodies and the claims whose verdict the pitching body changes, then each claim's verdicts
    per reading (point | pitching)."""
    b, rows = doc["body"], doc["readings"]
    lines = [
        f"pitching body: I = {b['inertia']} kg m^2, d = {b['hip_spacing']} m, L = {b['length']} m, "
        f"lock_pitch = {str(b['lock_pitch']).lower()}; each reading beside the point model at the same config; "
        f"Sec. 3.2 long run {doc['strides']} strides",
        "",
        "| reading | point model: reproduced / partly / not | pitching body: reproduced / partly / not "
        "| claims that change (point -> pitching) |",
        "| --- | --- | --- | --- |",
    ]
    for r in rows:
        by = {c["id"]: c for c in r["claims"]}
        changed = ", ".join(f"`{i}` {_MARK[by[i]['point']['status']]} -> {_MARK[by[i]['pitching']['status']]}"
                            for i in r["changed"]) or "none"
        lines.append(f"| `{r['name']}` | {_counts(r['summary']['point'])} | {_counts(r['summary']['pitching'])} "
                     f"| {changed} |")
    ids = [c["id"] for c in rows[0]["claims"]]
    lines += ["", "each claim, point | pitching:", "",
              "| reading | " + " | ".join(f"`{i}`" for i in ids) + " |", "|" + " --- |" * (len(ids) + 1)]
    for r in rows:
        cells = [f"{_MARK[c['point']['status']]} \\| {_MARK[c['pitching']['status']]}" for c in r["claims"]]
        lines.append(f"| `{r['name']}` | " + " | ".join(cells) + " |")
    lines += ["", "readings:"]
    for r in rows:
        lines.append(f"  {r['name']}: {r['description']}")
        for g in r["gaits"]:
            p, q = g["point"], g["pitching"]
            lines.append(f"    {g['gait']:<16}robot {g['robot_speed']:.2f} m/s; point "
                         f"{_gait_words(p, 'periodic gait')}; pitching {_gait_words(q, 'period-1 gait')}")
        lines += [f"    {t}" for t in r["findings"].values()]
    return "\n".join(lines)
