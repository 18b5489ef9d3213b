//! Period-1 gaits of the pitching stride map, as `crate::analysis::periodic` finds the point model's:
//! damped Newton on P(x) - x with a forward-difference Jacobian, a minimum-norm step, tighter numerics
//! when the stall is the integration's; eigenvalues of DP by central differences checked by halving.
//!
//! The section is tripod 1's middle-leg touchdown (docs/PITCHING.md). Its coordinates:
//! `(v, delta, tau, theta, omega)` (tau dropped when the clock plays no part, as `analysis::map` drops
//! it), then the anchor (`Pitching::anchors`: foot minus the hip's level position, relative to the
//! COM, m) of every other leg in stance there, tripod by tripod, front to rear. Which legs are in stance
//! (the `Pattern`) is the discrete part of the section: a map evaluation that ends with another pattern
//! is an error, as the point model's section changing dimension is. Under `lock_pitch` tripod 2's
//! middle anchor is the point model's `p_rel` to the last bit, and a level tripod's three anchors are
//! equal.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::body::Body;
use super::dynamics::{LEGS, MIDDLE};
use super::plant::{Contact, Pitching};
use super::stride::{next_stride, run_strides};
use crate::params::{Config, Gait, Plant, TorqueModel, TouchdownRule};
use crate::stride::RunEnd;

/// Newton stops when the max-norm of P(x) - x is at most this (`analysis::periodic::NEWTON_TOL`).
pub const NEWTON_TOL: f64 = 1e-10;
const NEWTON_MAX_ITER: usize = 40;
/// Forward-difference step of Newton's Jacobian (it only steers the iteration).
const NEWTON_FD_STEP: f64 = 1e-7;
/// Central-difference step of the stability Jacobian (`analysis::EIGEN_FD_STEP`).
pub const EIGEN_FD_STEP: f64 = 4e-5;
/// Tighter numerics, twice at most (a tenth of the tolerances each time).
const TIGHTEN_TRIES: usize = 2;

/// Which legs other than tripod 1's middle one are in stance at the section, `[tripod][leg]`.
pub type Pattern = [[bool; LEGS]; 2];

/// The pitching stride map: the plant and its (constant) gait.
#[derive(Debug, Clone)]
pub struct PitchMap {
    pub cfg: Config,
    pub body: Body,
    pub gait: Gait,
}

/// Why a map evaluation has no value.
#[derive(Debug, Clone, PartialEq)]
pub enum MapError {
    /// The stride did not reach the next section.
    Run(RunEnd),
    /// It did, with other legs in stance there.
    Pattern { start: Pattern, end: Pattern },
}

impl MapError {
    pub fn describe(&self) -> String {
        match self {
            MapError::Run(e) => e.name().to_string(),
            MapError::Pattern { start, end } => {
                format!("the stance pattern changed over the stride ({} -> {})", pattern_name(start), pattern_name(end))
            }
        }
    }
}

/// A pattern as the stance legs' names: `1f 1r 2f 2m 2r` (tripod, front/middle/rear), `-` for none.
pub fn pattern_name(p: &Pattern) -> String {
    let names: Vec<String> = (0..2)
        .flat_map(|j| (0..LEGS).map(move |i| (j, i)))
        .filter(|&(j, i)| (j, i) != (0, MIDDLE) && p[j][i])
        .map(|(j, i)| format!("{}{}", j + 1, ['f', 'm', 'r'][i]))
        .collect();
    if names.is_empty() {
        "-".into()
    } else {
        names.join(" ")
    }
}

/// One evaluation of the map.
#[derive(Debug, Clone)]
pub struct MapStep {
    pub x: Vec<f64>,
    pub pattern: Pattern,
    pub duration: f64,
    pub distance: f64,
    /// Smallest and largest pitch over the stride (step ends and events), rad.
    pub pitch_range: (f64, f64),
    pub rhs_evals: u64,
}

impl PitchMap {
    pub fn new(cfg: &Config, body: &Body) -> PitchMap {
        PitchMap { cfg: cfg.clone(), body: *body, gait: cfg.gait() }
    }

    /// Does the clock phase matter (and so belong in the section)? As `analysis::MapSetup::clock_driven`.
    pub fn clock_driven(&self) -> bool {
        self.cfg.plant.touchdown == TouchdownRule::Clock || self.cfg.plant.torque == TorqueModel::Motor
    }

    /// The coordinates' names for `pattern`: `v delta tau theta omega`, then `a1f`, `a2m`, ... (the anchor
    /// of tripod 1's front leg, tripod 2's middle leg, ...).
    pub fn labels(&self, pattern: &Pattern) -> Vec<String> {
        let mut l: Vec<String> = ["v", "delta", "tau", "theta", "omega"].iter().map(|s| s.to_string()).collect();
        if !self.clock_driven() {
            l.remove(2);
        }
        for (j, row) in pattern.iter().enumerate() {
            for (i, &on) in row.iter().enumerate() {
                if on && (j, i) != (0, MIDDLE) {
                    l.push(format!("a{}{}", j + 1, ['f', 'm', 'r'][i]));
                }
            }
        }
        l
    }

    /// The section coordinates and pattern of a plant at tripod 1's middle-leg touchdown.
    pub fn coords(&self, p: &Pitching) -> (Vec<f64>, Pattern) {
        let s = p.section();
        let mut x = vec![s.v, s.delta];
        if self.clock_driven() {
            x.push(s.tau);
        }
        x.push(s.theta);
        x.push(s.omega);
        let anchors = p.anchors();
        let mut pattern = [[false; LEGS]; 2];
        for j in 0..2 {
            for i in 0..LEGS {
                if (j, i) == (0, MIDDLE) {
                    continue;
                }
                if let Some(a) = anchors[j][i] {
                    pattern[j][i] = true;
                    x.push(a);
                }
            }
        }
        (x, pattern)
    }

    /// A plant at the section state `(x, pattern)`.
    pub fn start(&self, x: &[f64], pattern: &Pattern) -> Result<Pitching, MapError> {
        let (tau, rest) = if self.clock_driven() { (x[2], &x[3..]) } else { (self.cfg.initial.phase, &x[2..]) };
        let (theta, omega, feet) = (rest[0], rest[1], &rest[2..]);
        let mut anchors = [[None; LEGS]; 2];
        let mut k = 0;
        for j in 0..2 {
            for i in 0..LEGS {
                if pattern[j][i] && (j, i) != (0, MIDDLE) {
                    anchors[j][i] = Some(*feet.get(k).ok_or(MapError::Run(RunEnd::NoTouchdown))?);
                    k += 1;
                }
            }
        }
        Pitching::at_section(&self.cfg, &self.body, self.gait, x[0], x[1], tau, theta, omega, &anchors)
            .map_err(|_| MapError::Run(RunEnd::NoTouchdown))
    }

    /// P(x): one stride from the section state `(x, pattern)`; an error if it ends with another pattern.
    pub fn step(&self, x: &[f64], pattern: &Pattern) -> Result<MapStep, MapError> {
        let mut p = self.start(x, pattern)?;
        let s = next_stride(&mut p).map_err(MapError::Run)?;
        let (xe, pe) = self.coords(&p);
        if pe != *pattern {
            return Err(MapError::Pattern { start: *pattern, end: pe });
        }
        Ok(MapStep {
            x: xe,
            pattern: pe,
            duration: s.duration(),
            distance: s.distance(),
            pitch_range: s.pitch_range,
            rhs_evals: s.counters.rhs_evals,
        })
    }

    /// The level section state of a point-model section `(v, delta, tau[, p_rel])` (`analysis::MapSetup`'s
    /// coordinates): theta = omega = 0, tripod 1's front and rear legs landing with its middle one (a
    /// level tripod's three legs land at one instant, at one anchor), and tripod 2's three legs at
    /// `p_rel` when it is given.
    pub fn level(&self, point: &[f64]) -> Result<(Vec<f64>, Pattern), MapError> {
        let n = if self.clock_driven() { 3 } else { 2 };
        let tau = if self.clock_driven() { point[2] } else { self.cfg.initial.phase };
        let p_rel = point.get(n).copied();
        let p = Pitching::at_section(
            &self.cfg,
            &self.body,
            self.gait,
            point[0],
            point[1],
            tau,
            0.0,
            0.0,
            &[[None; LEGS]; 2],
        )
        .map_err(|_| MapError::Run(RunEnd::NoTouchdown))?;
        let a1 = match p.legs()[0][MIDDLE] {
            Contact::Stance { anchor, .. } => anchor,
            Contact::Flight { .. } => unreachable!("at_section puts tripod 1's middle leg in stance"),
        };
        let mut x = point[..n].to_vec();
        x.extend([0.0, 0.0, a1, a1]);
        let mut pattern = [[true, false, true], [false; LEGS]];
        if let Some(pr) = p_rel {
            x.extend([pr, pr, pr]);
            pattern[1] = [true; LEGS];
        }
        Ok((x, pattern))
    }
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    crate::stride::distance(a, b)
}

fn tighter(p: &Plant) -> Plant {
    let mut t = *p;
    let s = p.stepping();
    t.rtol = Some((s.rtol * 0.1).max(1e-14));
    t.atol = Some((s.atol * 0.1).max(1e-16));
    t
}

fn residual(map: &PitchMap, x: &[f64], pat: &Pattern) -> Result<(Vec<f64>, f64), MapError> {
    let p = map.step(x, pat)?.x;
    let r = distance(&p, x);
    Ok((p, r))
}

/// Why Newton did not converge.
#[derive(Debug, Clone, PartialEq)]
pub enum NewtonFailure {
    /// No step reduced the residual below `residual`; `x` is the best point reached.
    Stalled { residual: f64, x: Vec<f64> },
    /// A map evaluation failed (at the start, or for the Jacobian at `x`).
    Map { what: String, x: Option<Vec<f64>> },
}

impl NewtonFailure {
    pub fn describe(&self) -> String {
        match self {
            NewtonFailure::Stalled { residual, .. } => format!("Newton stalled at residual {residual:.2e}"),
            NewtonFailure::Map { what, .. } => what.clone(),
        }
    }
    fn best(&self) -> Option<&[f64]> {
        match self {
            NewtonFailure::Stalled { x, .. } => Some(x),
            NewtonFailure::Map { x, .. } => x.as_deref(),
        }
    }
}

/// Damped Newton on P(x) - x from `x0` with the pattern held: the point, residual and iterations.
pub fn newton(map: &PitchMap, x0: &[f64], pat: &Pattern) -> Result<(Vec<f64>, f64, usize), NewtonFailure> {
    let mut x = x0.to_vec();
    let (mut px, mut res) = residual(map, &x, pat)
        .map_err(|e| NewtonFailure::Map { what: format!("map failed: {}", e.describe()), x: None })?;
    let d = x.len();
    for it in 0..NEWTON_MAX_ITER {
        if res <= NEWTON_TOL {
            return Ok((x, res, it));
        }
        let mut j = DMatrix::zeros(d, d);
        for c in 0..d {
            let mut xp = x.clone();
            xp[c] += NEWTON_FD_STEP;
            let p = map
                .step(&xp, pat)
                .map_err(|e| NewtonFailure::Map {
                    what: format!("Jacobian failed: {}", e.describe()),
                    x: Some(x.clone()),
                })?
                .x;
            for r in 0..d {
                j[(r, c)] = (p[r] - px[r]) / NEWTON_FD_STEP;
            }
        }
        let a = j - DMatrix::identity(d, d);
        let r = DVector::from_iterator(d, px.iter().zip(&x).map(|(p, xi)| p - xi));
        // Minimum-norm step, as the point model's Newton takes.
        let dx = a
            .svd(true, true)
            .solve(&(-r), 1e-9)
            .map_err(|e| NewtonFailure::Map { what: format!("Newton step: {e}"), x: Some(x.clone()) })?;
        let mut lambda = 1.0;
        loop {
            let xt: Vec<f64> = x.iter().zip(dx.iter()).map(|(xi, di)| xi + lambda * di).collect();
            if let Ok((pt, rt)) = residual(map, &xt, pat) {
                if rt < res {
                    x = xt;
                    px = pt;
                    res = rt;
                    break;
                }
            }
            lambda *= 0.5;
            if lambda < 1e-4 {
                return Err(NewtonFailure::Stalled { residual: res, x });
            }
        }
    }
    if res <= NEWTON_TOL {
        Ok((x, res, NEWTON_MAX_ITER))
    } else {
        Err(NewtonFailure::Stalled { residual: res, x })
    }
}

/// Newton, retried with tighter numerics when it stalls where tightening changes the map by at least a
/// thousandth of the residual (as `analysis::periodic` does). The point, residual, iterations, the map
/// it converged on, and how.
type Honest = Result<(Vec<f64>, f64, usize, PitchMap, String), (String, Option<Vec<f64>>)>;

fn newton_honest(map: &PitchMap, x0: &[f64], pat: &Pattern) -> Honest {
    let mut cur = map.clone();
    let mut history = String::new();
    for attempt in 0..=TIGHTEN_TRIES {
        match newton(&cur, x0, pat) {
            Ok((x, r, it)) => {
                let note = if attempt > 0 {
                    let s = cur.cfg.plant.stepping();
                    format!("converged with rtol {:.0e} ({history})", s.rtol)
                } else {
                    String::new()
                };
                return Ok((x, r, it, cur, note));
            }
            Err(NewtonFailure::Stalled { residual: r, x: best }) => {
                let mut fine = cur.clone();
                fine.cfg.plant = tighter(&cur.cfg.plant);
                let noise = match (cur.step(x0, pat), fine.step(x0, pat)) {
                    (Ok(a), Ok(b)) => distance(&a.x, &b.x),
                    _ => 0.0,
                };
                let sep = if history.is_empty() { "" } else { "; " };
                let rtol = cur.cfg.plant.stepping().rtol;
                history.push_str(&format!("{sep}rtol {rtol:.0e}: stalled at {r:.1e}, map noise {noise:.1e}"));
                if noise < 1e-3 * r || attempt == TIGHTEN_TRIES {
                    return Err((history, Some(best)));
                }
                cur = fine;
            }
            Err(e) => return Err((e.describe(), e.best().map(|b| b.to_vec()))),
        }
    }
    Err((history, None))
}

/// A period-1 gait of the pitching map.
#[derive(Debug, Clone, Serialize)]
pub struct PitchOrbit {
    pub x: Vec<f64>,
    #[serde(skip)]
    pub pattern: Pattern,
    pub labels: Vec<String>,
    pub residual: f64,
    pub newton_iters: usize,
    pub speed: f64,
    pub period: f64,
    /// Pitch over the orbit's stride (step ends and events), rad.
    pub pitch_range: (f64, f64),
    /// Where Newton started from, and how it converged.
    pub note: String,
    /// The map Newton converged on (tighter numerics than configured, if it needed them).
    #[serde(skip)]
    pub map: PitchMap,
}

impl PitchOrbit {
    pub fn pitch_amplitude(&self) -> f64 {
        self.pitch_range.1 - self.pitch_range.0
    }
}

/// A run of the map from the preset's start: how far it got and the pitch at each section.
#[derive(Debug, Clone, Serialize)]
pub struct Settle {
    pub strides: usize,
    pub end: String,
    /// Pitch and pitch rate at each section reached (the start first), rad and rad/s.
    pub theta: Vec<f64>,
    pub omega: Vec<f64>,
    /// Peak-to-peak pitch of each stride, rad.
    pub amplitude: Vec<f64>,
    /// The last section state reached and its pattern.
    #[serde(skip)]
    pub last: (Vec<f64>, Pattern),
}

/// Up to `n` strides from the config's `[initial]` state (pitch and pitch rate 0).
pub fn settle(map: &PitchMap, n: usize) -> Settle {
    let mut p = match Pitching::new(&map.cfg, &map.body) {
        Ok(p) => p,
        Err(e) => {
            return Settle {
                strides: 0,
                end: format!("start: {e}"),
                theta: vec![],
                omega: vec![],
                amplitude: vec![],
                last: (vec![], [[false; LEGS]; 2]),
            }
        }
    };
    let first = p.section();
    let mut last = map.coords(&p);
    let (mut theta, mut omega, mut amplitude) = (vec![first.theta], vec![first.omega], vec![]);
    let mut strides = 0;
    let mut end = RunEnd::Completed;
    for _ in 0..n {
        let (s, e) = run_strides(&mut p, 1);
        if let Some(s) = s.first() {
            strides += 1;
            theta.push(s.end.theta);
            omega.push(s.end.omega);
            amplitude.push(s.pitch_amplitude());
            last = map.coords(&p);
        }
        if e != RunEnd::Completed {
            end = e;
            break;
        }
    }
    Settle { strides, end: end.name().to_string(), theta, omega, amplitude, last }
}

fn orbit(
    map: PitchMap,
    x: Vec<f64>,
    pattern: Pattern,
    residual: f64,
    iters: usize,
    note: String,
) -> Result<PitchOrbit, String> {
    let s = map.step(&x, &pattern).map_err(|e| format!("orbit stride: {}", e.describe()))?;
    Ok(PitchOrbit {
        labels: map.labels(&pattern),
        x,
        pattern,
        residual,
        newton_iters: iters,
        speed: s.distance / s.duration,
        period: s.duration,
        pitch_range: s.pitch_range,
        note,
        map,
    })
}

/// Stance-pattern switches Newton may follow from one start.
const PATTERN_TRIES: usize = 3;

/// Newton from `(x0, pat)`. The map is smooth only while the stance pattern at the section holds (a leg of
/// tripod 1 landing just before or just after the middle one changes it): when the first stride from
/// the start, or the Newton step from the best point reached, changes the pattern, Newton restarts one
/// true stride on from there, with the pattern that stride ends with (at most `PATTERN_TRIES` times).
fn newton_from(map: &PitchMap, x0: &[f64], pat: &Pattern, what: &str) -> Result<PitchOrbit, String> {
    let (mut x, mut pat, mut what) = (x0.to_vec(), *pat, what.to_string());
    let mut last_err = String::new();
    for _ in 0..=PATTERN_TRIES {
        let moved = match map.step(&x, &pat) {
            Ok(_) => match newton_honest(map, &x, &pat) {
                Ok((x, r, it, used, how)) => {
                    let note = if how.is_empty() { format!("from {what}") } else { format!("from {what}; {how}") };
                    return orbit(used, x, pat, r, it, note);
                }
                Err((e, best)) => {
                    last_err = format!("from {what}: {e}");
                    // Did the best point's stride change the pattern? Then follow it.
                    match best.map(|b| (map.step(&b, &pat), b)) {
                        Some((Err(MapError::Pattern { .. }), b)) => b,
                        _ => return Err(last_err),
                    }
                }
            },
            Err(MapError::Pattern { .. }) => x.clone(),
            Err(e) => return Err(format!("from {what}: the first stride failed ({})", e.describe())),
        };
        let mut p = map.start(&moved, &pat).map_err(|e| e.describe())?;
        next_stride(&mut p).map_err(|e| format!("from {what}: {}", e.name()))?;
        let (x1, p1) = map.coords(&p);
        what = format!("{what}, one stride on (pattern {})", pattern_name(&p1));
        (x, pat) = (x1, p1);
    }
    Err(if last_err.is_empty() { format!("from {what}: the stance pattern kept changing") } else { last_err })
}

/// The period-1 gait of the pitching map: Newton from the point model's fixed point `point` levelled
/// (`PitchMap::level`), else from the section after `settle_strides` strides from the preset's start
/// (or the last one reached when the run falls). `Err` lists why each start failed.
pub fn find_fixed_point(map: &PitchMap, point: Option<&[f64]>, settle_strides: usize) -> Result<PitchOrbit, String> {
    let mut why = Vec::new();
    if let Some(pt) = point {
        match map.level(pt) {
            Ok((x0, pat)) => match newton_from(map, &x0, &pat, "the point model's fixed point, level") {
                Ok(o) => return Ok(o),
                Err(e) => why.push(e),
            },
            Err(e) => why.push(format!("level start: {}", e.describe())),
        }
    }
    let s = settle(map, settle_strides);
    if s.last.0.is_empty() {
        why.push(format!("the settling run did not start ({})", s.end));
        return Err(why.join("; "));
    }
    let what = if s.end == "completed" {
        format!("the section after {} strides from the preset's start", s.strides)
    } else {
        format!("the last section before the run's {} after {} strides", s.end, s.strides)
    };
    match newton_from(map, &s.last.0, &s.last.1, &what) {
        Ok(o) => Ok(o),
        Err(e) => {
            why.push(e);
            Err(why.join("; "))
        }
    }
}

/// Central-difference Jacobian of P at `(x, pat)`.
pub fn jacobian(map: &PitchMap, x: &[f64], pat: &Pattern, h: f64) -> Result<DMatrix<f64>, MapError> {
    let d = x.len();
    let mut j = DMatrix::zeros(d, d);
    for c in 0..d {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[c] += h;
        xm[c] -= h;
        let (p, m) = (map.step(&xp, pat)?.x, map.step(&xm, pat)?.x);
        for r in 0..d {
            j[(r, c)] = (p[r] - m[r]) / (2.0 * h);
        }
    }
    Ok(j)
}

/// Eigenvalues of DP at a fixed point, `[re, im]` largest magnitude first, and their precision (the
/// largest change when the difference step is halved), as `analysis::eigen` reports them.
#[derive(Debug, Clone, Serialize)]
pub struct PitchEigen {
    pub eigenvalues: Vec<[f64; 2]>,
    pub eigenvalues_abs: Vec<f64>,
    pub precision: f64,
    pub stable: bool,
}

pub fn eigen(map: &PitchMap, x: &[f64], pat: &Pattern, h: f64) -> Result<PitchEigen, MapError> {
    let ev = crate::analysis::eigen::eigenvalues(&jacobian(map, x, pat, h)?);
    let half = crate::analysis::eigen::eigenvalues(&jacobian(map, x, pat, 0.5 * h)?);
    let precision = ev.iter().zip(&half).map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1])).fold(0.0, f64::max);
    let abs: Vec<f64> = ev.iter().map(|c| c[0].hypot(c[1])).collect();
    let stable = abs.first().is_some_and(|m| m + precision < 1.0);
    Ok(PitchEigen { eigenvalues: ev, eigenvalues_abs: abs, precision, stable })
}

/// One step of a continuation in the pitch inertia.
#[derive(Debug, Clone, Serialize)]
pub struct Continued {
    /// `I` as a multiple of the body's.
    pub factor: f64,
    pub orbit: Option<PitchOrbit>,
    /// Largest |eigenvalue| at the orbit (NaN when the eigenvalues failed).
    pub max_abs_eig: f64,
    /// Why Newton failed at this factor.
    pub failure: Option<String>,
}

/// Numerical continuation of the period-1 gait in `I`: from the point model's fixed point `point` under
/// `lock_pitch` (the `I -> infinity` limit), then at `I = factor * map.body.inertia` for each of
/// `factors` in turn, Newton starting from the previous factor's fixed point (one stride on when the
/// stance pattern changes). Stops at the first factor where Newton fails. A path to the gait at the
/// body's own `I` (factor 1) when Newton from a level start does not reach it; the values of `I` on the
/// way are steps of the method, not readings.
pub fn continue_in_inertia(map: &PitchMap, point: &[f64], factors: &[f64]) -> Vec<Continued> {
    let mut out = Vec::new();
    let locked = PitchMap { body: Body { lock_pitch: true, ..map.body }, ..map.clone() };
    let start = match map.level(point) {
        Ok(s) => s,
        Err(e) => {
            out.push(Continued {
                factor: f64::INFINITY,
                orbit: None,
                max_abs_eig: f64::NAN,
                failure: Some(e.describe()),
            });
            return out;
        }
    };
    let mut prev = match newton_from(&locked, &start.0, &start.1, "the point model's fixed point, locked") {
        Ok(o) => (o.x.clone(), o.pattern),
        Err(e) => {
            out.push(Continued { factor: f64::INFINITY, orbit: None, max_abs_eig: f64::NAN, failure: Some(e) });
            return out;
        }
    };
    for &f in factors {
        let m = PitchMap { body: Body { inertia: f * map.body.inertia, lock_pitch: false, ..map.body }, ..map.clone() };
        match newton_from(&m, &prev.0, &prev.1, &format!("the fixed point before I x {f}")) {
            Ok(o) => {
                let max =
                    eigen(&o.map, &o.x, &o.pattern, EIGEN_FD_STEP).map(|e| e.eigenvalues_abs[0]).unwrap_or(f64::NAN);
                prev = (o.x.clone(), o.pattern);
                out.push(Continued { factor: f, orbit: Some(o), max_abs_eig: max, failure: None });
            }
            Err(e) => {
                out.push(Continued { factor: f, orbit: None, max_abs_eig: f64::NAN, failure: Some(e) });
                break;
            }
        }
    }
    out
}
