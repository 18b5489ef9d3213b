//! A gait library over speed: period-1 gaits (x*(v), u*(v)) as a function of the mean speed v.
//!
//! Parametrisation: each branch starts at a Table 3 seed gait and moves only its clock period t_c, the
//! other five fields staying at the seed's values (the clock period is what the paper's naive theory
//! ties to speed, <v> = C / t_c). A branch is followed by natural-parameter continuation in t_c: the
//! fixed point at each step is refined by Newton from the previous one. It ends where Newton fails,
//! the gait stops being period-1, or the section changes dimension; a fold is where the speed turns
//! back along t_c. At a target speed the library takes, among every branch point bracketing it, the
//! stable gait with the smallest largest |eigenvalue|, located by bisection in t_c.

use serde::Serialize;

use super::control::control_step;
use super::eigen::{eigen, EIGEN_FD_STEP};
use super::map::MapSetup;
use super::periodic::{find_orbit, newton, orbit};
use crate::params::{preset, Config, Gait, GaitSpec, GAIT_BOUNDS};

/// Continuation step in t_c, s.
pub const LIBRARY_DT: f64 = 0.01;
/// A library gait's speed matches its target to this, m/s.
pub const SPEED_TOL: f64 = 1e-6;

#[derive(Debug, Clone, Serialize)]
pub struct GaitPoint {
    pub t_c: f64,
    pub speed: f64,
    pub gait: [f64; 6],
    pub x: Vec<f64>,
    pub residual: f64,
    pub eigenvalues_abs: Vec<f64>,
    pub stable: bool,
    /// Electrical energy over m g distance, per stride.
    pub cost_of_transport: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Branch {
    pub seed: String,
    /// Points in increasing t_c.
    pub points: Vec<GaitPoint>,
    /// t_c of each fold (the speed turns back), between two points.
    pub folds: Vec<f64>,
    /// Why the branch ends at its low and its high t_c.
    pub ends: [String; 2],
}

#[derive(Debug, Clone, Serialize)]
pub struct LibraryEntry {
    pub target_speed: f64,
    pub found: bool,
    pub branch: Option<String>,
    pub point: Option<GaitPoint>,
    pub note: String,
}

fn with_t_c(seed: &Gait, t_c: f64) -> Gait {
    Gait { t_c, ..*seed }
}

/// The period-1 gait at `u` by Newton from `x0`, with its speed, eigenvalues and cost of transport.
pub fn gait_point(cfg: &Config, u: Gait, x0: &[f64]) -> Result<GaitPoint, String> {
    let setup = MapSetup { cfg: cfg.clone(), gait: u };
    let (x, res, iters) = newton(&setup, x0, 1)?;
    let o = orbit(&setup, &x, 1, res, iters)?;
    let e = eigen(&setup, &x, 1, EIGEN_FD_STEP).map_err(|e| format!("eigenvalues: {}", e.name()))?;
    let s = control_step(&setup, &x, &u, &u).map_err(|e| format!("stride: {}", e.name()))?;
    let weight = cfg.robot.mass * cfg.robot.gravity;
    Ok(GaitPoint {
        t_c: u.t_c,
        speed: o.mean_speed,
        gait: u.to_array(),
        x,
        residual: res,
        eigenvalues_abs: e.eigenvalues_abs,
        stable: e.stable,
        cost_of_transport: s.electrical_energy / (weight * s.distance.max(1e-12)),
    })
}

/// Follows the seed preset's branch over t_c in `[t_lo, t_hi]`.
pub fn trace_branch(base: &Config, seed: &str, t_lo: f64, t_hi: f64) -> Result<Branch, String> {
    let p = preset(seed).map_err(|e| e.to_string())?;
    let mut cfg = base.clone();
    cfg.gait = GaitSpec { preset: Some(seed.to_string()), ..Default::default() };
    let start = find_orbit(&MapSetup::new(&cfg), super::SETTLE_STRIDES)?;
    if start.period != 1 {
        return Err(format!("seed {seed} is period {}, not 1", start.period));
    }
    let first = gait_point(&cfg, p.gait, &start.points[0])?;
    let (lo_bound, hi_bound) = (GAIT_BOUNDS[0].0.max(t_lo), GAIT_BOUNDS[0].1.min(t_hi));
    let mut ends = [String::new(), String::new()];
    let mut sides: [Vec<GaitPoint>; 2] = [Vec::new(), Vec::new()];
    for (side, dir) in [(0usize, -1.0f64), (1, 1.0)] {
        let mut prev = first.clone();
        loop {
            let t = prev.t_c + dir * LIBRARY_DT;
            if t < lo_bound - 1e-12 || t > hi_bound + 1e-12 {
                ends[side] = format!("range end t_c = {:.3}", prev.t_c);
                break;
            }
            match gait_point(&cfg, with_t_c(&p.gait, t), &prev.x) {
                Ok(pt) if pt.x.len() == prev.x.len() => {
                    prev = pt.clone();
                    sides[side].push(pt);
                }
                Ok(_) => {
                    ends[side] = format!("t_c = {t:.3}: tripod 2's contact at the section changes");
                    break;
                }
                Err(e) => {
                    ends[side] = format!("t_c = {t:.3}: {e}");
                    break;
                }
            }
        }
    }
    let mut points: Vec<GaitPoint> = sides[0].drain(..).rev().collect();
    points.push(first);
    points.append(&mut sides[1]);
    let folds = points
        .windows(3)
        .filter(|w| (w[1].speed - w[0].speed) * (w[2].speed - w[1].speed) < 0.0)
        .map(|w| w[1].t_c)
        .collect();
    Ok(Branch { seed: seed.into(), points, folds, ends })
}

/// The library entry at `v`: the best bracketing branch segment, refined by bisection in t_c.
pub fn entry(base: &Config, branches: &[Branch], v: f64) -> LibraryEntry {
    let mut best: Option<(String, GaitPoint)> = None;
    let mut notes = Vec::new();
    for br in branches {
        let mut cfg = base.clone();
        cfg.gait = GaitSpec { preset: Some(br.seed.clone()), ..Default::default() };
        let seed = match preset(&br.seed) {
            Ok(p) => p.gait,
            Err(_) => continue,
        };
        for w in br.points.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            if (a.speed - v) * (b.speed - v) > 0.0 {
                continue;
            }
            match bisect(&cfg, &seed, a, b, v) {
                Ok(pt) => {
                    let better = match &best {
                        None => true,
                        Some((_, q)) => (pt.stable, -lambda(&pt)) > (q.stable, -lambda(q)),
                    };
                    if better {
                        best = Some((br.seed.clone(), pt));
                    }
                }
                Err(e) => notes.push(format!("{} near t_c {:.3}: {e}", br.seed, a.t_c)),
            }
        }
    }
    match best {
        Some((b, p)) => {
            LibraryEntry { target_speed: v, found: true, branch: Some(b), point: Some(p), note: notes.join("; ") }
        }
        None => LibraryEntry {
            target_speed: v,
            found: false,
            branch: None,
            point: None,
            note: if notes.is_empty() { "no branch reaches this speed".into() } else { notes.join("; ") },
        },
    }
}

fn lambda(p: &GaitPoint) -> f64 {
    p.eigenvalues_abs.first().copied().unwrap_or(f64::INFINITY)
}

fn bisect(cfg: &Config, seed: &Gait, a: &GaitPoint, b: &GaitPoint, v: f64) -> Result<GaitPoint, String> {
    let (mut lo, mut hi) = (a.clone(), b.clone());
    for _ in 0..60 {
        for p in [&lo, &hi] {
            if (p.speed - v).abs() <= SPEED_TOL {
                return Ok(p.clone());
            }
        }
        // Secant guess, kept inside the bracket.
        let f = ((v - lo.speed) / (hi.speed - lo.speed)).clamp(0.1, 0.9);
        let t = lo.t_c + f * (hi.t_c - lo.t_c);
        let x0 = if f < 0.5 { lo.x.clone() } else { hi.x.clone() };
        let mid = gait_point(cfg, with_t_c(seed, t), &x0)?;
        if mid.x.len() != lo.x.len() {
            return Err("the section changes dimension inside the bracket".into());
        }
        if (mid.speed - v) * (lo.speed - v) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Err(format!("bisection did not reach {SPEED_TOL:e} m/s"))
}
