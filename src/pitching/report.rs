//! The pitching plant's analysis record (`rhex-gym analyze` with `plant.body = "pitching"`, schema
//! `rhex-gym.analyze.pitching/1`): the period-1 gait of the pitching stride map beside the point model's
//! at the same config, or, where Newton finds none, what a run from the preset's start does.

use serde::Serialize;

use super::periodic::{self, Pattern, PitchMap, PitchOrbit, Settle, EIGEN_FD_STEP};
use super::{Body, Contact, LEGS, MIDDLE};
use crate::analysis::attractor::{Attractor, CHAOS_THRESHOLD, LYAP_ALIGN, LYAP_EPS, LYAP_STRIDES, TAIL};
use crate::analysis::periodic::detect_period;
use crate::analysis::recovery::{strides_within, Perturbation, RECOVERY_HORIZON, RECOVERY_TOL};
use crate::analysis::{eigen as point_eigen, find_orbit, paper_perturbations, MapSetup, Recovery, SETTLE_STRIDES};
use crate::params::{BodyModel, Config};
use crate::stride::RunEnd;

/// Strides of the settling run that gives Newton its second start, and that a failed search reports.
const SETTLE_PITCHING: usize = 100;
const REPORT_STRIDES: usize = 40;

/// The point model's period-1 gait at the same config (`plant.body = "point"`).
#[derive(Debug, Clone, Serialize)]
pub struct PointSummary {
    pub periodic: bool,
    pub period_strides: Option<usize>,
    pub mean_speed: Option<f64>,
    pub stride_period: Option<f64>,
    pub eigenvalues_abs: Vec<f64>,
    pub stable: Option<bool>,
    pub note: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct FixedPoint {
    pub labels: Vec<String>,
    pub values: Vec<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct PitchAnalysis {
    pub schema: &'static str,
    pub gait: String,
    pub lo_rule: String,
    pub body: Body,
    pub robot_speed: Option<f64>,
    /// A period-1 gait of the pitching map was found (Newton residual <= 1e-10).
    pub periodic: bool,
    pub mean_speed: Option<f64>,
    pub stride_period: Option<f64>,
    /// Peak-to-peak pitch over the periodic stride, rad, and its range.
    pub pitch_amplitude: Option<f64>,
    pub pitch_range: Option<(f64, f64)>,
    pub fixed_point: Option<FixedPoint>,
    pub residual: Option<f64>,
    /// Which legs are in stance at the section (`periodic::pattern_name`).
    pub stance_at_section: Option<String>,
    pub eigenvalues_abs: Vec<f64>,
    pub eigen_precision: Option<f64>,
    pub stable: Option<bool>,
    /// Where Newton started and how it converged, or why no gait was found.
    pub note: String,
    /// Where no gait was found: a run of `REPORT_STRIDES` strides from the preset's start.
    pub run: Option<Settle>,
    pub point_model: PointSummary,
}

fn point_summary(cfg: &Config) -> (PointSummary, Option<Vec<f64>>) {
    let cfg = Config { plant: crate::params::Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() };
    let setup = MapSetup::new(&cfg);
    match find_orbit(&setup, SETTLE_STRIDES) {
        Ok(o) => {
            let used = match o.tightened {
                Some(p) => MapSetup::new(&Config { plant: p, ..cfg.clone() }),
                None => setup.clone(),
            };
            let ev = point_eigen::eigen(&used, &o.points[0], o.period, point_eigen::EIGEN_FD_STEP).ok();
            let summary = PointSummary {
                periodic: true,
                period_strides: Some(o.period),
                mean_speed: Some(o.mean_speed),
                stride_period: Some(o.stride_period),
                eigenvalues_abs: ev.as_ref().map(|e| e.eigenvalues_abs.clone()).unwrap_or_default(),
                stable: ev.as_ref().map(|e| e.stable),
                note: String::new(),
            };
            (summary, (o.period == 1).then(|| o.points[0].clone()))
        }
        Err(e) => (
            PointSummary {
                periodic: false,
                period_strides: None,
                mean_speed: None,
                stride_period: None,
                eigenvalues_abs: vec![],
                stable: None,
                note: e,
            },
            None,
        ),
    }
}

/// The record of `name` (a preset, or the config's own gait) under the pitching body `cfg.body`.
pub fn analyze(cfg: &Config, name: &str) -> PitchAnalysis {
    analyze_orbit(cfg, name).0
}

/// `analyze`, and the period-1 gait it found (for the analyses that start from it).
fn analyze_orbit(cfg: &Config, name: &str) -> (PitchAnalysis, Option<PitchOrbit>) {
    let (point_model, point_fp) = point_summary(cfg);
    let body = cfg.body;
    let robot_speed = crate::params::preset(name).ok().map(|p| p.robot_speed);
    let mut a = PitchAnalysis {
        schema: "rhex-gym.analyze.pitching/1",
        gait: name.to_string(),
        lo_rule: cfg.plant.lo_rule.name().to_string(),
        body,
        robot_speed,
        periodic: false,
        mean_speed: None,
        stride_period: None,
        pitch_amplitude: None,
        pitch_range: None,
        fixed_point: None,
        residual: None,
        stance_at_section: None,
        eigenvalues_abs: vec![],
        eigen_precision: None,
        stable: None,
        note: String::new(),
        run: None,
        point_model,
    };
    if let Err(e) = super::check_supported(cfg) {
        a.note = e.to_string();
        return (a, None);
    }
    let map = PitchMap::new(cfg, &body);
    let mut orbit = None;
    match periodic::find_fixed_point(&map, point_fp.as_deref(), SETTLE_PITCHING) {
        Ok(o) => {
            a.periodic = true;
            a.mean_speed = Some(o.speed);
            a.stride_period = Some(o.period);
            a.pitch_amplitude = Some(o.pitch_amplitude());
            a.pitch_range = Some(o.pitch_range);
            a.residual = Some(o.residual);
            a.stance_at_section = Some(periodic::pattern_name(&o.pattern));
            a.note = o.note.clone();
            match periodic::eigen(&o.map, &o.x, &o.pattern, EIGEN_FD_STEP) {
                Ok(e) => {
                    a.eigenvalues_abs = e.eigenvalues_abs;
                    a.eigen_precision = Some(e.precision);
                    a.stable = Some(e.stable);
                }
                Err(e) => a.note = format!("{}; eigenvalues failed: {}", a.note, e.describe()),
            }
            a.fixed_point = Some(FixedPoint { labels: o.labels.clone(), values: o.x.clone() });
            orbit = Some(o);
        }
        Err(e) => {
            a.note = format!("no period-1 gait found: {e}");
            a.run = Some(periodic::settle(&map, REPORT_STRIDES));
        }
    }
    (a, orbit)
}

/// One stride of each body from its periodic gait (or, where the pitching map has none, from the preset's
/// start), sampled every `dt`: for `rhex-gym analyze --plot` (the pitching stride beside the point model's).
#[derive(Debug, Clone, Serialize)]
pub struct StrideTrace {
    pub gait: String,
    /// Where the pitching stride starts: "periodic gait" or "preset start".
    pub pitching_start: String,
    /// `[t, y, z, theta]` from the section, s, m, m, rad.
    pub pitching: Vec<[f64; 4]>,
    /// `[t, y, z]` of the point model from its section, s, m, m (empty when it has no periodic gait).
    pub point: Vec<[f64; 3]>,
}

/// `StrideTrace` of `name` under `cfg` (its `[body]`), sampled every `dt` s.
pub fn stride_trace(cfg: &Config, name: &str, dt: f64) -> crate::error::Result<StrideTrace> {
    super::check_supported(cfg)?;
    let dt = dt.clamp(1e-4, 0.05);
    let point_cfg = Config { plant: crate::params::Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() };
    let setup = MapSetup::new(&point_cfg);
    let mut point = Vec::new();
    let point_fp = find_orbit(&setup, SETTLE_STRIDES).ok().filter(|o| o.period == 1).map(|o| o.points[0].clone());
    if let Some(x) = &point_fp {
        if let Ok(mut sim) = setup.start(x) {
            let (t0, y0) = (sim.t, sim.x[0]);
            point.push([0.0, 0.0, sim.x[1]]);
            loop {
                let stop = sim.advance(sim.t + dt, crate::sim::StopAt { touchdown_1: true, stride_boundary: false });
                point.push([sim.t - t0, sim.x[0] - y0, sim.x[1]]);
                if stop != crate::sim::Stop::Time || sim.t - t0 > 4.0 {
                    break;
                }
            }
        }
    }
    let map = PitchMap::new(cfg, &cfg.body);
    let found = periodic::find_fixed_point(&map, point_fp.as_deref(), SETTLE_PITCHING).ok();
    let (mut p, pitching_start) = match &found {
        Some(o) => (o.map.start(&o.x, &o.pattern).map_err(|e| crate::SimError::Config(e.describe()))?, "periodic gait"),
        None => (super::Pitching::new(cfg, &cfg.body)?, "preset start"),
    };
    let (t0, y0) = (p.t(), p.state()[0]);
    let mut pitching = vec![[0.0, 0.0, p.state()[1], p.state()[4]]];
    loop {
        let stop = p.advance(p.t() + dt, true);
        let x = p.state();
        pitching.push([p.t() - t0, x[0] - y0, x[1], x[4]]);
        if stop != super::Stop::Time || p.t() - t0 > 4.0 {
            break;
        }
    }
    Ok(StrideTrace { gait: name.to_string(), pitching_start: pitching_start.to_string(), pitching, point })
}

/// What a stride of each body costs at a gait's periodic gait (`rhex-gym perf`, the pitching section).
#[derive(Debug, Clone, Serialize)]
pub struct StrideCost {
    pub gait: String,
    pub strides: usize,
    /// Per stride of the point model and of the pitching body, each from its own periodic gait.
    pub point_us: f64,
    pub point_rhs_evals: f64,
    pub pitching_us: f64,
    pub pitching_rhs_evals: f64,
}

/// `strides` strides of each body from its periodic gait at `name`, each from the same cloned state, timed
/// in `rounds` interleaved rounds (best round kept, as the rest of `rhex-gym perf` does). `None` when either
/// body has no period-1 gait there.
pub fn stride_cost(cfg: &Config, name: &str, strides: usize, rounds: usize) -> Option<StrideCost> {
    use std::time::Instant;
    super::check_supported(cfg).ok()?;
    let point_cfg = Config { plant: crate::params::Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() };
    let setup = MapSetup::new(&point_cfg);
    let fp = find_orbit(&setup, SETTLE_STRIDES).ok().filter(|o| o.period == 1)?.points[0].clone();
    let sim = setup.start(&fp).ok()?;
    let map = PitchMap::new(cfg, &cfg.body);
    let o = periodic::find_fixed_point(&map, Some(&fp), SETTLE_PITCHING).ok()?;
    let plant = o.map.start(&o.x, &o.pattern).ok()?;
    let (n, mut best) = (strides.max(1), [f64::INFINITY; 2]);
    let mut evals = [0u64; 2];
    for _ in 0..rounds.max(1) {
        let t = Instant::now();
        evals[0] = 0;
        for _ in 0..n {
            let mut s = sim.clone();
            evals[0] += crate::stride::next_stride(&mut s).ok()?.counters.rhs_evals;
        }
        best[0] = best[0].min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        evals[1] = 0;
        for _ in 0..n {
            let mut p = plant.clone();
            evals[1] += super::next_stride(&mut p).ok()?.counters.rhs_evals;
        }
        best[1] = best[1].min(t.elapsed().as_secs_f64());
    }
    let per = |v: f64| v / n as f64;
    Some(StrideCost {
        gait: name.to_string(),
        strides: n,
        point_us: per(best[0]) * 1e6,
        point_rhs_evals: per(evals[0] as f64),
        pitching_us: per(best[1]) * 1e6,
        pitching_rhs_evals: per(evals[1] as f64),
    })
}

// --- The claims' analyses (`rhex-gym claims` under the pitching body) ----------------------------------

/// Scales that make "1%" meaningful per section coordinate, as `analysis::recovery` scales the point
/// model's: speed to the orbit's speed, heading to 1 rad, phase to t_c; pitch to 1 rad (an angle, as the
/// heading), pitch rate to 1 rad per clock period, every foot anchor to the leg length (as `p_rel`).
fn recovery_scales(map: &PitchMap, orbit: &PitchOrbit) -> Vec<f64> {
    let t_c = map.gait.t_c;
    orbit
        .labels
        .iter()
        .zip(&orbit.x)
        .map(|(l, x)| match l.as_str() {
            "v" => x.abs().max(1e-3),
            "delta" | "theta" => 1.0,
            "tau" => t_c,
            "omega" => 1.0 / t_c,
            _ => map.cfg.robot.leg_length,
        })
        .collect()
}

/// Scaled max-norm distance of `(x, pattern)` to the orbit's section state; infinite when other legs are
/// in stance there (the point model's section changing dimension).
fn orbit_error(orbit: &PitchOrbit, scales: &[f64], x: &[f64], pattern: &Pattern) -> f64 {
    if *pattern != orbit.pattern || x.len() != orbit.x.len() {
        return f64::INFINITY;
    }
    x.iter().zip(&orbit.x).zip(scales).map(|((a, b), c)| (a - b).abs() / c).fold(0.0, f64::max)
}

/// Sec. 3's perturbation `p` of the pitching gait's section state (speed, heading and clock phase, as
/// `analysis::recovery::perturbed`; pitch, pitch rate and tripod 2's feet unchanged, as the point model
/// keeps `p_rel`; tripod 1's feet moved with its middle foot), followed for
/// `RECOVERY_HORIZON` strides of the plant: the point model's `Recovery` record.
pub fn recover(orbit: &PitchOrbit, p: Perturbation) -> Recovery {
    let map = &orbit.map;
    let fell = |e: &str, errors: Vec<f64>| Recovery {
        perturbation: p,
        strides: None,
        strides_within_10pct: None,
        outcome: format!("fell ({e})"),
        errors,
    };
    if !map.clock_driven() && p.speed == 0.0 && p.heading == 0.0 {
        return Recovery {
            perturbation: p,
            strides: None,
            strides_within_10pct: None,
            outcome: "not_applicable".into(),
            errors: vec![],
        };
    }
    let mut x = orbit.x.clone();
    x[0] = (x[0] + p.speed).max(0.0);
    x[1] += p.heading;
    if map.clock_driven() {
        x[2] += p.phase;
    }
    // Tripod 1's legs run on one clock: a phase change moves the middle foot's landing place, and its
    // other stance feet move with it (under `lock_pitch` they land with it, the point model's one foot).
    let middle_anchor = |x: &[f64]| match map.start(x, &orbit.pattern).map(|pl| pl.legs()[0][MIDDLE]) {
        Ok(Contact::Stance { anchor, .. }) => Some(anchor),
        _ => None,
    };
    if let (Some(a0), Some(a1)) = (middle_anchor(&orbit.x), middle_anchor(&x)) {
        for (xi, l) in x.iter_mut().zip(&orbit.labels) {
            if l == "a1f" || l == "a1r" {
                *xi += a1 - a0;
            }
        }
    }
    let scales = recovery_scales(map, orbit);
    let mut plant = match map.start(&x, &orbit.pattern) {
        Ok(pl) => pl,
        Err(e) => return fell(&e.describe(), vec![]),
    };
    let mut errors = Vec::with_capacity(RECOVERY_HORIZON);
    for _ in 0..RECOVERY_HORIZON {
        if let Err(e) = super::next_stride(&mut plant) {
            return fell(e.name(), errors);
        }
        let (xs, pat) = map.coords(&plant);
        errors.push(orbit_error(orbit, &scales, &xs, &pat));
    }
    let strides = strides_within(&errors, RECOVERY_TOL);
    Recovery {
        perturbation: p,
        strides,
        strides_within_10pct: strides_within(&errors, 0.1),
        outcome: if strides.is_some() { "recovered" } else { "not_within_horizon" }.into(),
        errors,
    }
}

/// What `rhex-gym claims` needs of one gait under the pitching body: `analyze`'s record, and the
/// recovery from the paper's eight perturbations of its period-1 gait (empty where it has none).
#[derive(Debug, Clone, Serialize)]
pub struct ClaimsGait {
    pub analysis: PitchAnalysis,
    pub recovery: Vec<Recovery>,
}

pub fn claims_gait(cfg: &Config, name: &str) -> ClaimsGait {
    let (analysis, orbit) = analyze_orbit(cfg, name);
    let recovery = match &orbit {
        Some(o) => paper_perturbations().into_iter().map(|p| recover(o, p)).collect(),
        None => vec![],
    };
    ClaimsGait { analysis, recovery }
}

/// A section state with its stance pattern as coordinates (0 or 1 per leg), so that a change of pattern is
/// a distance of 1 for the period test and a distinct state for the count.
fn keyed(x: &[f64], pattern: &Pattern) -> Vec<f64> {
    let mut k = x.to_vec();
    k.extend(pattern.iter().flatten().map(|&on| if on { 1.0 } else { 0.0 }));
    k
}

/// Largest Lyapunov exponent of the pitching stride map along the recorded states, as
/// `analysis::attractor`'s for the point model (Benettin; a state whose stride changes the stance pattern,
/// or whose shadow's does, is skipped, as the point model skips a change of dimension).
fn lyapunov(map: &PitchMap, states: &[(Vec<f64>, Pattern)]) -> Option<f64> {
    let d = states.first()?.0.len();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut u: Vec<f64> = (0..d).map(|i| if i == 0 { 1.0 } else { 0.5 }).collect();
    let n0 = norm(&u);
    u.iter_mut().for_each(|x| *x /= n0);
    let (mut sum, mut count) = (0.0, 0usize);
    for (i, (x, pat)) in states.iter().enumerate() {
        if x.len() != d {
            continue;
        }
        let xs: Vec<f64> = x.iter().zip(&u).map(|(a, b)| a + LYAP_EPS * b).collect();
        let (Ok(p), Ok(q)) = (map.step(x, pat), map.step(&xs, pat)) else {
            continue;
        };
        let diff: Vec<f64> = q.x.iter().zip(&p.x).map(|(a, b)| a - b).collect();
        let g = norm(&diff) / LYAP_EPS;
        if g > 0.0 && g.is_finite() {
            if i >= LYAP_ALIGN {
                sum += g.ln();
                count += 1;
            }
            u = diff.iter().map(|v| v / (g * LYAP_EPS)).collect();
        }
    }
    (count > 0).then(|| sum / count as f64)
}

/// Sec. 3.2's long run under the pitching body: the point model's `Attractor` record, and the pitch at
/// every section.
#[derive(Debug, Clone, Serialize)]
pub struct PitchAttractor {
    #[serde(flatten)]
    pub attractor: Attractor,
    pub td_theta: Vec<f64>,
}

/// `strides` strides of the pitching plant from the preset's start (`cfg.initial`, level), classified as
/// `analysis::attractor::attractor` classifies the point model's run (the same tail, period test,
/// Lyapunov estimate and threshold), on the section coordinates of `periodic::PitchMap`.
pub fn attractor(cfg: &Config, strides: usize) -> PitchAttractor {
    let map = PitchMap::new(cfg, &cfg.body);
    let empty = |end: String| Attractor {
        strides: 0,
        end,
        kind: "fell".into(),
        period_strides: None,
        distinct_states: 0,
        lyapunov: None,
        mean_speed: 0.0,
        td_speed: vec![],
        td_height: vec![],
        td_time: vec![],
        td_y: vec![],
        last_state: vec![],
    };
    if let Err(e) = super::check_supported(cfg) {
        return PitchAttractor { attractor: empty(e.to_string()), td_theta: vec![] };
    }
    let mut p = match super::Pitching::new(cfg, &cfg.body) {
        Ok(p) => p,
        Err(e) => return PitchAttractor { attractor: empty(e.to_string()), td_theta: vec![] },
    };
    let mut states: Vec<(Vec<f64>, Pattern)> = Vec::with_capacity(strides);
    let (mut v, mut z, mut t, mut y, mut th) = (vec![], vec![], vec![], vec![], vec![]);
    let mut end = RunEnd::Completed;
    for _ in 0..strides {
        match super::next_stride(&mut p) {
            Ok(s) => {
                states.push(map.coords(&p));
                v.push(s.end.v);
                z.push(s.end.z);
                t.push(s.end.t);
                y.push(s.end.y);
                th.push(s.end.theta);
            }
            Err(e) => {
                end = e;
                break;
            }
        }
    }
    let n = states.len();
    let tail: Vec<Vec<f64>> = states[n.saturating_sub(TAIL)..].iter().map(|(x, pat)| keyed(x, pat)).collect();
    let mut keys: Vec<Vec<i64>> = tail.iter().map(|x| x.iter().map(|c| (c * 1e6).round() as i64).collect()).collect();
    keys.sort();
    keys.dedup();
    let period = if end == RunEnd::Completed { detect_period(&tail, 1e-6) } else { None };
    let lyap = if end == RunEnd::Completed && period.is_none() {
        lyapunov(&map, &states[n.saturating_sub(LYAP_STRIDES)..])
    } else {
        None
    };
    let kind = match (end, period, lyap) {
        (RunEnd::Completed, Some(_), _) => "periodic",
        (RunEnd::Completed, None, Some(l)) if l > CHAOS_THRESHOLD => "chaotic",
        (RunEnd::Completed, None, _) => "quasi_periodic",
        _ => "fell",
    };
    let mean_speed = if n >= 2 {
        let i = n.saturating_sub(TAIL).min(n - 2);
        (y[n - 1] - y[i]) / (t[n - 1] - t[i])
    } else {
        0.0
    };
    let attractor = Attractor {
        strides: n,
        end: end.name().into(),
        kind: kind.into(),
        period_strides: period,
        distinct_states: keys.len(),
        lyapunov: lyap,
        mean_speed,
        td_speed: v,
        td_height: z,
        td_time: t,
        td_y: y,
        last_state: states.last().map(|s| s.0.clone()).unwrap_or_default(),
    };
    PitchAttractor { attractor, td_theta: th }
}

// --- A multi-stride trace (`rhex-gym render` under the pitching body) -----------------------------------

/// One sample of the pitching plant: the COM, the pitch, every hip and every foot.
#[derive(Debug, Clone, Serialize)]
pub struct TraceSample {
    /// Time since the first recorded sample, s.
    pub t: f64,
    /// COM position, m, and pitch, rad (counter-clockwise, nose up).
    pub y: f64,
    pub z: f64,
    pub theta: f64,
    /// Hips front, middle, rear: `[y, z]`, m (`Pitching::hip`).
    pub hips: [[f64; 2]; LEGS],
    /// Feet `[tripod][leg]`: `[y, z, stance]` (stance 1 or 0). A stance foot is where it is pinned; a flight
    /// foot is at the rest length along its hip angle (the clock's, or the fixed touchdown angle).
    pub feet: [[[f64; 3]; LEGS]; 2],
}

/// `strides` strides of the pitching plant sampled every `dt` s after `settle` unrecorded strides.
#[derive(Debug, Clone, Serialize)]
pub struct RunTrace {
    pub gait: String,
    /// "periodic gait" (the period-1 gait's section state) or "preset start" (where the map has none).
    pub start: String,
    pub body: Body,
    pub leg_length: f64,
    pub settle: usize,
    /// Strides completed while recording, and how the run ended (`completed`, or a fall's name).
    pub strides: usize,
    pub end: String,
    pub samples: Vec<TraceSample>,
}

fn sample(p: &super::Pitching, t0: f64) -> TraceSample {
    let x = p.state();
    let l0 = p.robot.leg_length;
    let mut hips = [[0.0; 2]; LEGS];
    for (i, h) in hips.iter_mut().enumerate() {
        let q = p.hip(i, x);
        *h = [q[0], q[1]];
    }
    let mut feet = [[[0.0; 3]; LEGS]; 2];
    for j in 0..2 {
        for i in 0..LEGS {
            feet[j][i] = match p.legs()[j][i] {
                Contact::Stance { anchor, foot_z, .. } => [anchor + p.hip_offset(i), foot_z, 1.0],
                Contact::Flight { .. } => {
                    let phi = p.flight_hip_angle(j, p.t()) - x[4]; // world angle, psi = phi + theta
                    [hips[i][0] - l0 * phi.sin(), hips[i][1] - l0 * phi.cos(), 0.0]
                }
            };
        }
    }
    TraceSample { t: p.t() - t0, y: x[0], z: x[1], theta: x[4], hips, feet }
}

/// `RunTrace` of `name` under `cfg`: from the pitching map's period-1 gait where Newton finds one, else
/// from the preset's start; `settle` strides unrecorded, then up to `strides` strides sampled every `dt`
/// (clamped to 1e-4..0.1 s), ending early at a fall (its last sample is the fall's instant).
pub fn run_trace(cfg: &Config, name: &str, settle: usize, strides: usize, dt: f64) -> crate::error::Result<RunTrace> {
    super::check_supported(cfg)?;
    let dt = dt.clamp(1e-4, 0.1);
    let (_, orbit) = analyze_orbit(cfg, name);
    let (mut p, start) = match &orbit {
        Some(o) => (o.map.start(&o.x, &o.pattern).map_err(|e| crate::SimError::Config(e.describe()))?, "periodic gait"),
        None => (super::Pitching::new(cfg, &cfg.body)?, "preset start"),
    };
    let mut trace = RunTrace {
        gait: name.to_string(),
        start: start.to_string(),
        body: cfg.body,
        leg_length: cfg.robot.leg_length,
        settle,
        strides: 0,
        end: RunEnd::Completed.name().to_string(),
        samples: vec![],
    };
    for k in 0..settle {
        if let Err(e) = super::next_stride(&mut p) {
            trace.end = format!("{} while settling, after {k} strides", e.name());
            return Ok(trace);
        }
    }
    let t0 = p.t();
    let max_time = crate::stride::MAX_STRIDE_PERIODS * p.clock.active[0].t_c.max(p.clock.commanded.t_c);
    trace.samples.push(sample(&p, t0));
    let mut next = t0 + dt;
    let mut stride_start = t0;
    while trace.strides < strides {
        match p.advance(next, true) {
            super::Stop::Time => {
                trace.samples.push(sample(&p, t0));
                next = t0 + dt * trace.samples.len() as f64;
                if p.t() - stride_start > max_time {
                    trace.end = RunEnd::NoTouchdown.name().to_string();
                    break;
                }
            }
            super::Stop::Touchdown1 => {
                trace.strides += 1;
                stride_start = p.t();
            }
            super::Stop::Terminated(t) => {
                trace.samples.push(sample(&p, t0));
                trace.end = RunEnd::Terminated(t).name().to_string();
                break;
            }
        }
    }
    Ok(trace)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::recover as point_recover;

    fn config(gait: &str, lock: bool) -> Config {
        let text = include_str!("../../configs/pitching.toml")
            .replace("preset = \"jogging\"", &format!("preset = \"{gait}\""));
        let (mut cfg, _) = super::super::from_toml_str(&text).unwrap();
        cfg.body.lock_pitch = lock;
        cfg
    }

    #[test]
    fn locked_recovery_is_the_point_models_stride_for_stride() {
        // Pitch locked, tripod 1's feet moving together: each perturbed run is the point model's, so the
        // scaled errors agree to roundoff wherever both are finite (the extra anchors equal the middle one).
        let cfg = config("medium_walking", true);
        let (_, orbit) = analyze_orbit(&cfg, "medium_walking");
        let orbit = orbit.expect("a locked gait");
        let pcfg = Config { plant: crate::params::Plant { body: BodyModel::Point, ..cfg.plant }, ..cfg.clone() };
        let setup = MapSetup::new(&pcfg);
        let po = find_orbit(&setup, SETTLE_STRIDES).unwrap();
        for p in paper_perturbations() {
            let (a, b) = (recover(&orbit, p), point_recover(&setup, &po, p));
            assert_eq!(a.outcome, b.outcome, "{p:?}");
            assert_eq!(a.strides_within_10pct, b.strides_within_10pct, "{p:?}");
            assert_eq!(a.errors.len(), b.errors.len());
            // The locked section also holds tripod 1's front and rear anchors, which follow tau: its error is
            // at least the point model's and of its order.
            for (x, y) in a.errors.iter().zip(&b.errors) {
                if x.is_finite() && y.is_finite() && *y > 1e-6 {
                    assert!(*x >= y * (1.0 - 1e-6) && *x <= 3.0 * y, "{p:?}: {x} vs {y}");
                }
            }
        }
    }

    #[test]
    fn the_run_trace_pins_stance_feet_and_samples_at_dt() {
        let cfg = config("slow_walking", false);
        let tr = run_trace(&cfg, "slow_walking", 0, 2, 0.01).unwrap();
        assert_eq!((tr.start.as_str(), tr.end.as_str(), tr.strides), ("periodic gait", "completed", 2));
        for w in tr.samples.windows(2) {
            assert!((w[1].t - w[0].t - 0.01).abs() < 1e-12);
            for j in 0..2 {
                for i in 0..LEGS {
                    let (a, b) = (w[0].feet[j][i], w[1].feet[j][i]);
                    if a[2] == 1.0 && b[2] == 1.0 {
                        assert!(a[0] == b[0] && a[1] == b[1], "a stance foot moved: {a:?} -> {b:?}");
                    }
                }
            }
        }
        // Both tripods took turns: every leg was in stance and in flight over two strides.
        for j in 0..2 {
            for i in 0..LEGS {
                let stance: Vec<bool> = tr.samples.iter().map(|s| s.feet[j][i][2] == 1.0).collect();
                assert!(stance.contains(&true) && stance.contains(&false), "leg {j} {i}");
            }
        }
    }
}
