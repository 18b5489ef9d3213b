//! The gait table and the gait atlas under the pitching body (`rhex-gym gaits` / `rhex-gym atlas` with
//! `plant.body = "pitching"`), as `crate::gaits` and `crate::analysis::atlas` make them for the point model.
//!
//! - The gait table runs every preset for a number of strides from its `[initial]` state (pitch and
//!   pitch rate 0) and summarises the run as `crate::stride::summarise` does, on the pitching section's
//!   own coordinates (`PitchMap::coords`: its stance pattern must repeat too), plus the pitch amplitude.
//! - An atlas cell looks for a period-1 gait of the pitching stride map (`periodic::find_fixed_point`):
//!   Newton from the point model's period-1 fixed point at the cell lifted level (pitch 0), else from the
//!   section after `ATLAS_SETTLE` strides from the preset's start. A cell without one carries its
//!   `failure` class and the full `note`; none is dropped.
//!
//! Under `lock_pitch` the locked map's section has more coordinates than the point model's (theta, omega
//! and the other stance legs' anchors) but its image is the point model's section embedded level; the
//! extra eigenvalues are 0 up to difference error. Off that embedding (one leg's anchor moved alone) the
//! locked map is only piecewise smooth (docs/PITCHING.md), so a cell under `lock_pitch` also reports the
//! eigenvalues of the map restricted to the embedding (`embedded_max_abs_eigenvalue`): the point model's
//! coordinates lifted by `PitchMap::level`, one stride, read back. That is the number to hold to the
//! point model's.

use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::Serialize;

use super::body::{check_supported, Body};
use super::periodic::{self, find_fixed_point, pattern_name, Pattern, PitchMap, EIGEN_FD_STEP};
use super::plant::Pitching;
use super::stride::next_stride;
use crate::analysis::atlas::ATLAS_SETTLE;
use crate::analysis::eigen::{eigen as point_eigen, EIGEN_FD_STEP as POINT_EIGEN_FD_STEP};
use crate::analysis::{find_orbit, MapSetup};
use crate::error::{Result, SimError};
use crate::gaits::PERIODIC_TOL;
use crate::params::{BodyModel, Config, Gait, GaitSpec, Plant, GAIT_FIELDS, PRESETS};
use crate::sim::Termination;
use crate::stride::{distance, Fractions, RunEnd, MAX_PERIOD};

/// The point model's config at `cfg` (`plant.body = "point"`, everything else the same).
fn point_config(cfg: &Config) -> Config {
    Config { plant: Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() }
}

/// `cfg` must select the pitching body, in a form its stepper runs.
fn check_pitching(cfg: &Config) -> Result<()> {
    if cfg.plant.body != BodyModel::Pitching {
        return Err(SimError::Config(format!(
            "plant.body = {:?}: the pitching gait table and atlas need plant.body = \"pitching\"",
            cfg.plant.body.name()
        )));
    }
    check_supported(cfg)
}

// ------------------------------------------------------------------------------------------------
// The gait table

/// One preset under the pitching body: `crate::gaits::GaitRow`'s fields, then the pitching ones.
#[derive(Debug, Clone, Serialize)]
pub struct PitchGaitRow {
    pub gait: String,
    pub lo_rule: String,
    pub periodic: bool,
    pub period_strides: Option<usize>,
    pub mean_speed: f64,
    pub robot_speed: Option<f64>,
    pub stride_period: f64,
    /// Fractions of the stride time by legs in stance: `flight` none, `single` 1-3, `double` 4-6 (under
    /// `lock_pitch` a tripod's three legs switch together, so these are the point model's one and two
    /// tripods).
    pub fractions: Fractions,
    pub end: String,
    pub strides: usize,
    pub residual: f64,
    pub events_per_stride: f64,
    pub rhs_evals_per_stride: f64,
    pub params: Gait,
    /// `"pitching"`.
    pub body_model: &'static str,
    pub body: Body,
    /// Peak-to-peak pitch over the summarised strides (the last period, or the last quarter), rad, and
    /// the range it spans.
    pub pitch_amplitude: f64,
    pub pitch_range: (f64, f64),
    /// Fraction of the summarised strides' time with 0, 1, ..., 6 legs in stance.
    pub stance_legs: [f64; 7],
    /// Which legs besides tripod 1's middle one are in stance at the last section reached.
    pub stance_at_section: String,
}

/// The period of a run's last sections (smallest k <= `MAX_PERIOD` with the last k sections within `tol`
/// of the ones k strides before, stance pattern included) and the k = 1 residual, as
/// `crate::stride::detect_period`.
fn detect_period(sections: &[(Vec<f64>, Pattern)], tol: f64) -> (Option<usize>, f64) {
    let n = sections.len();
    let d = |a: &(Vec<f64>, Pattern), b: &(Vec<f64>, Pattern)| {
        if a.1 == b.1 {
            distance(&a.0, &b.0)
        } else {
            f64::INFINITY
        }
    };
    let mut first = f64::INFINITY;
    for k in 1..=MAX_PERIOD {
        if n < 2 * k {
            break;
        }
        let r = (n - k..n).map(|i| d(&sections[i], &sections[i - k])).fold(0.0, f64::max);
        if k == 1 {
            first = r;
        }
        if r <= tol {
            return (Some(k), r);
        }
    }
    (None, first)
}

/// `strides` strides of `cfg` under its pitching body from its `[initial]` state.
pub fn gait_row(cfg: &Config, name: &str, robot_speed: Option<f64>, strides: usize) -> Result<PitchGaitRow> {
    check_pitching(cfg)?;
    let body = cfg.body;
    let map = PitchMap::new(cfg, &body);
    let mut p = Pitching::new(cfg, &body)?;
    let mut runs = Vec::with_capacity(strides);
    let mut sections = Vec::with_capacity(strides);
    let mut end = RunEnd::Completed;
    for _ in 0..strides {
        match next_stride(&mut p) {
            Ok(s) => {
                runs.push(s);
                sections.push(map.coords(&p));
            }
            Err(e) => {
                end = e;
                break;
            }
        }
    }
    let (period, residual) =
        if end == RunEnd::Completed { detect_period(&sections, PERIODIC_TOL) } else { (None, f64::INFINITY) };
    let n = runs.len();
    let window = period.unwrap_or((n / 4).max(1)).min(n.max(1));
    let tail = &runs[n.saturating_sub(window)..];
    let (time, dist) = tail.iter().fold((0.0, 0.0), |(t, d), s| (t + s.duration(), d + s.distance()));
    let mode = tail.iter().fold([0.0; 7], |m, s| std::array::from_fn(|i| m[i] + s.counters.mode_time[i]));
    let total = mode.iter().sum::<f64>().max(f64::MIN_POSITIVE);
    let pitch_range = tail
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| (lo.min(s.pitch_range.0), hi.max(s.pitch_range.1)));
    let pitch_range = if tail.is_empty() { (0.0, 0.0) } else { pitch_range };
    let per = |x: u64| if n > 0 { x as f64 / n as f64 } else { 0.0 };
    let last = sections.last().map(|s| s.1).unwrap_or_else(|| map.coords(&p).1);
    Ok(PitchGaitRow {
        gait: name.to_string(),
        lo_rule: cfg.plant.lo_rule.name().to_string(),
        periodic: period.is_some(),
        period_strides: period,
        mean_speed: if time > 0.0 { dist / time } else { 0.0 },
        robot_speed,
        stride_period: if tail.is_empty() { 0.0 } else { time / tail.len() as f64 },
        fractions: Fractions {
            flight: mode[0] / total,
            single: mode[1..=3].iter().sum::<f64>() / total,
            double: mode[4..=6].iter().sum::<f64>() / total,
        },
        end: end.name().to_string(),
        strides: n,
        residual,
        events_per_stride: per(runs.iter().map(|s| s.counters.events).sum()),
        rhs_evals_per_stride: per(runs.iter().map(|s| s.counters.rhs_evals).sum()),
        params: cfg.gait(),
        body_model: "pitching",
        body,
        pitch_amplitude: pitch_range.1 - pitch_range.0,
        pitch_range,
        stance_legs: mode.map(|m| m / total),
        stance_at_section: pattern_name(&last),
    })
}

/// Every preset under `base`'s pitching body, robot, motor, plant and initial heading/phase, as
/// `crate::gaits::gait_table` (a base config with explicit gait values adds a row named `config`).
pub fn gait_table(base: &Config, strides: usize) -> Result<Vec<PitchGaitRow>> {
    check_pitching(base)?;
    let mut rows = Vec::new();
    for p in PRESETS.iter() {
        let mut cfg = base.clone();
        cfg.gait = GaitSpec { preset: Some(p.name.to_string()), ..Default::default() };
        cfg.validate()?;
        rows.push(gait_row(&cfg, p.name, Some(p.robot_speed), strides)?);
    }
    let g = &base.gait;
    if [g.t_c, g.duty, g.phi_s, g.phi_o, g.k_p, g.k_d].iter().any(|v| v.is_some()) {
        rows.push(gait_row(base, "config", None, strides)?);
    }
    Ok(rows)
}

// ------------------------------------------------------------------------------------------------
// The atlas

/// Why a cell has no (stable) period-1 pitching gait, from the search's note. `None` for a stable one
/// or an unstable one whose eigenvalues were found.
pub const FAILURES: [&str; 6] = [
    // Newton (from every start) stalled above its tolerance, integration noise ruled out.
    "newton_stalled",
    // The stance pattern at the section kept changing under Newton.
    "stance_pattern_changed",
    // A stride from a start (or for the Jacobian) did not reach the next section (a fall, ...).
    "stride_failed",
    // No start could be made (the settling run did not start).
    "no_start",
    // A period-1 gait was found but its eigenvalues could not be computed.
    "eigen_failed",
    // None of the above matched the note (the note says what happened).
    "unclassified",
];

/// The class of one start's failure (`reason`: what follows "from <start>: " in the search's note).
fn classify_reason(reason: &str) -> &'static str {
    if reason.contains("stalled") {
        "newton_stalled"
    } else if reason.contains("pattern kept changing") {
        "stance_pattern_changed"
    } else if reason.contains("failed") || RUN_ENDS.iter().any(|e| reason.trim() == e.name()) {
        "stride_failed"
    } else if reason.contains("did not start") || reason.starts_with("level start") {
        "no_start"
    } else {
        "unclassified"
    }
}

/// How a run of strides can end early (its `name` is how a start's failure reads).
const RUN_ENDS: [RunEnd; 7] = [
    RunEnd::NoTouchdown,
    RunEnd::Terminated(Termination::Fall),
    RunEnd::Terminated(Termination::LegGeometry),
    RunEnd::Terminated(Termination::NonFinite),
    RunEnd::Terminated(Termination::EventStorm),
    RunEnd::Terminated(Termination::Internal),
    RunEnd::Terminated(Termination::StepBudget),
];

/// The class of a search that found no gait, from its note (`find_fixed_point`'s `Err`: each start's
/// failure, "from <start>: <reason>", joined by "; "): the class of the start that got furthest, in the
/// order newton_stalled (Newton ran), stance_pattern_changed, stride_failed, no_start.
fn classify(note: &str) -> &'static str {
    let classes: Vec<&'static str> = note
        .split("; from ")
        .flat_map(|seg| {
            // A segment is "from <start>: <reason>", or a start that could not be made ("level start: ...",
            // "the settling run did not start (...)"), possibly after the previous one.
            seg.split("; ").map(|part| {
                let part = part.strip_prefix("from ").unwrap_or(part);
                match part.split_once(": ") {
                    Some((what, reason)) if !what.starts_with("level start") && !what.contains("did not start") => {
                        classify_reason(reason)
                    }
                    _ => classify_reason(part),
                }
            })
        })
        .collect();
    FAILURES.iter().find(|f| classes.contains(f)).copied().unwrap_or("unclassified")
}

/// One atlas cell under the pitching body: `crate::analysis::atlas::Cell`'s fields (so the point atlas's
/// plotting and resume checks read it), then the pitching ones.
#[derive(Debug, Clone, Serialize)]
pub struct PitchCell {
    pub x: f64,
    pub y: f64,
    /// A period-1 gait of the pitching map was found (Newton residual <= 1e-10).
    pub periodic: bool,
    pub stable: bool,
    /// 1 where `periodic` (the pitching search is for period-1 gaits only).
    pub period_strides: Option<usize>,
    pub mean_speed: Option<f64>,
    pub max_abs_eigenvalue: Option<f64>,
    /// How the gait was found, or every start's failure.
    pub note: String,
    /// `None` for a gait with eigenvalues, else one of `FAILURES`.
    pub failure: Option<&'static str>,
    pub stride_period: Option<f64>,
    /// Peak-to-peak pitch over the periodic stride, rad.
    pub pitch_amplitude: Option<f64>,
    pub residual: Option<f64>,
    pub stance_at_section: Option<String>,
    /// The section's dimension at the gait (and so the number of eigenvalues).
    pub dimension: Option<usize>,
    pub eigen_precision: Option<f64>,
    /// The point model at the cell, as its atlas computes it (`crate::analysis::atlas::cell`): its orbit's
    /// period (`None` without one), mean speed, stability and largest |eigenvalue|.
    pub point_period: Option<usize>,
    pub point_mean_speed: Option<f64>,
    pub point_stable: bool,
    pub point_max_abs_eigenvalue: Option<f64>,
    /// Under `lock_pitch` only: the largest |eigenvalue| of the map restricted to the point model's
    /// section embedded level (module doc), and its precision.
    pub embedded_max_abs_eigenvalue: Option<f64>,
    pub embedded_precision: Option<f64>,
}

fn set_field(spec: &mut GaitSpec, name: &str, v: f64) -> Result<()> {
    let slot = match name {
        "t_c" => &mut spec.t_c,
        "duty" => &mut spec.duty,
        "phi_s" => &mut spec.phi_s,
        "phi_o" => &mut spec.phi_o,
        "k_p" => &mut spec.k_p,
        "k_d" => &mut spec.k_d,
        _ => {
            return Err(SimError::Config(format!(
                "atlas axis {name:?} is unknown; allowed: {}",
                GAIT_FIELDS.join(", ")
            )))
        }
    };
    *slot = Some(v);
    Ok(())
}

/// The largest |eigenvalue| (and its precision, the change when the step is halved) of the locked map
/// restricted to the level embedding of the point model's section, at the point model's coordinates `xp`
/// (`v, delta[, tau][, p_rel]`).
fn embedded_eigen(map: &PitchMap, xp: &[f64]) -> std::result::Result<(f64, f64), String> {
    let lift_step_read = |x: &[f64]| -> std::result::Result<Vec<f64>, String> {
        let (xs, pat) = map.level(x).map_err(|e| e.describe())?;
        let s = map.step(&xs, &pat).map_err(|e| e.describe())?;
        let labels = map.labels(&pat);
        let core = if map.clock_driven() { 3 } else { 2 };
        let mut out = s.x[..core].to_vec();
        if xp.len() > core {
            let k = labels.iter().position(|l| l == "a2m").ok_or("no tripod-2 middle anchor at the section")?;
            out.push(s.x[k]);
        }
        Ok(out)
    };
    let jac = |h: f64| -> std::result::Result<DMatrix<f64>, String> {
        let d = xp.len();
        let mut j = DMatrix::zeros(d, d);
        for c in 0..d {
            let (mut a, mut b) = (xp.to_vec(), xp.to_vec());
            a[c] += h;
            b[c] -= h;
            let (pa, pb) = (lift_step_read(&a)?, lift_step_read(&b)?);
            for r in 0..d {
                j[(r, c)] = (pa[r] - pb[r]) / (2.0 * h);
            }
        }
        Ok(j)
    };
    let ev = crate::analysis::eigen::eigenvalues(&jac(EIGEN_FD_STEP)?);
    let half = crate::analysis::eigen::eigenvalues(&jac(0.5 * EIGEN_FD_STEP)?);
    let precision = ev.iter().zip(&half).map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1])).fold(0.0, f64::max);
    Ok((ev.first().map_or(0.0, |c| c[0].hypot(c[1])), precision))
}

/// One cell: `base` with two gait values replaced.
pub fn cell(base: &Config, xn: &str, x: f64, yn: &str, y: f64) -> Result<PitchCell> {
    let mut cfg = base.clone();
    set_field(&mut cfg.gait, xn, x)?;
    set_field(&mut cfg.gait, yn, y)?;
    cfg.validate()?;
    check_pitching(&cfg)?;
    let setup = MapSetup::new(&point_config(&cfg));
    let point = find_orbit(&setup, ATLAS_SETTLE);
    let point_period = point.as_ref().ok().map(|o| o.period);
    let point_ev = point.as_ref().ok().map(|o| point_eigen(&setup, &o.points[0], o.period, POINT_EIGEN_FD_STEP));
    let seed = point.as_ref().ok().filter(|o| o.period == 1).map(|o| o.points[0].clone());
    let mut c = PitchCell {
        x,
        y,
        periodic: false,
        stable: false,
        period_strides: None,
        mean_speed: None,
        max_abs_eigenvalue: None,
        note: String::new(),
        failure: None,
        stride_period: None,
        pitch_amplitude: None,
        residual: None,
        stance_at_section: None,
        dimension: None,
        eigen_precision: None,
        point_period,
        point_mean_speed: point.as_ref().ok().map(|o| o.mean_speed),
        point_stable: point_ev.as_ref().is_some_and(|e| e.as_ref().is_ok_and(|e| e.stable)),
        point_max_abs_eigenvalue: point_ev
            .as_ref()
            .and_then(|e| e.as_ref().ok())
            .and_then(|e| e.eigenvalues_abs.first().copied()),
        embedded_max_abs_eigenvalue: None,
        embedded_precision: None,
    };
    let map = PitchMap::new(&cfg, &cfg.body);
    let o = match find_fixed_point(&map, seed.as_deref(), ATLAS_SETTLE) {
        Ok(o) => o,
        Err(e) => {
            let why = if seed.is_none() { "no point-model period-1 gait to start from; " } else { "" };
            c.note = format!("{why}{e}");
            c.failure = Some(classify(&e));
            return Ok(c);
        }
    };
    c.periodic = true;
    c.period_strides = Some(1);
    c.mean_speed = Some(o.speed);
    c.stride_period = Some(o.period);
    c.pitch_amplitude = Some(o.pitch_amplitude());
    c.residual = Some(o.residual);
    c.stance_at_section = Some(pattern_name(&o.pattern));
    c.dimension = Some(o.x.len());
    c.note = o.note.clone();
    match periodic::eigen(&o.map, &o.x, &o.pattern, EIGEN_FD_STEP) {
        Ok(e) => {
            c.stable = e.stable;
            c.max_abs_eigenvalue = e.eigenvalues_abs.first().copied();
            c.eigen_precision = Some(e.precision);
        }
        Err(e) => {
            c.failure = Some("eigen_failed");
            c.note = format!("{}; eigenvalues failed: {}", c.note, e.describe());
        }
    }
    if cfg.body.lock_pitch {
        if let Some(xp) = &seed {
            match embedded_eigen(&map, xp) {
                Ok((m, p)) => {
                    c.embedded_max_abs_eigenvalue = Some(m);
                    c.embedded_precision = Some(p);
                }
                Err(e) => c.note = format!("{}; embedded eigenvalues failed: {e}", c.note),
            }
        }
    }
    Ok(c)
}

/// Many cells in parallel on the current rayon pool (one result per `(x, y)`, in order).
pub fn cells(base: &Config, xn: &str, yn: &str, points: &[(f64, f64)]) -> Result<Vec<PitchCell>> {
    if xn == yn {
        return Err(SimError::Config(format!("the atlas axes must be two different gait fields, got {xn} twice")));
    }
    // Refuse a bad axis name or a non-pitching config before any work, even for an empty row.
    set_field(&mut GaitSpec::default(), xn, 0.0)?;
    set_field(&mut GaitSpec::default(), yn, 0.0)?;
    check_pitching(base)?;
    points.par_iter().map(|(x, y)| cell(base, xn, *x, yn, *y)).collect()
}

#[cfg(test)]
mod tests {
    use super::classify;

    #[test]
    fn failures_are_classified_by_the_start_that_got_furthest() {
        // Notes as `periodic::find_fixed_point` writes them (from an 8 x 8 atlas of configs/pitching.toml).
        let fall = "from the point model's fixed point, level, one stride on (pattern 1r 2r): the first stride \
                    failed (fall); from the last section before the run's fall after 8 strides: the first \
                    stride failed (fall)";
        assert_eq!(classify(fall), "stride_failed");
        let stall = "from the point model's fixed point, level, one stride on (pattern 1r): rtol 1e-10: stalled \
                     at 2.0e0, map noise 1.7e-10; from the section after 60 strides from the preset's start, one \
                     stride on (pattern 1f 2f 2m): the stance pattern kept changing";
        assert_eq!(classify(stall), "newton_stalled");
        let flips = "from the section after 60 strides from the preset's start, one stride on (pattern 1r 2r): \
                     the stance pattern kept changing";
        assert_eq!(classify(flips), "stance_pattern_changed");
        assert_eq!(classify("from the last section before the run's fall after 1 strides: fall"), "stride_failed");
        assert_eq!(classify("the settling run did not start (start: initial.speed = inf)"), "no_start");
        assert_eq!(classify("something else"), "unclassified");
    }
}
