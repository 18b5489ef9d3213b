//! Periodic gaits: settle by simulation, detect the period (up to `MAX_PERIOD` strides), refine the
//! orbit point by damped Newton on P^k(x) - x with a finite-difference Jacobian.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::map::{distance, MapSetup};
use crate::params::Plant;
use crate::sim::Sim;
use crate::stride::{next_stride, RunEnd, MAX_PERIOD};

/// Newton stops when the residual max-norm of P^k(x) - x is at most this.
pub const NEWTON_TOL: f64 = 1e-10;
const NEWTON_MAX_ITER: usize = 40;
/// Forward-difference step of Newton's Jacobian (the Jacobian only steers the iteration).
const NEWTON_FD_STEP: f64 = 1e-7;

/// A periodic orbit of the stride map.
#[derive(Debug, Clone, Serialize)]
pub struct Orbit {
    /// The orbit's section states, starting from the refined point.
    pub points: Vec<Vec<f64>>,
    pub period: usize,
    pub residual: f64,
    pub newton_iters: usize,
    pub mean_speed: f64,
    pub stride_period: f64,
    /// Clock cycles per period of the orbit.
    pub cycles: i64,
    /// The plant numerics Newton converged with, when tighter than the configured ones.
    #[serde(skip)]
    pub tightened: Option<Plant>,
    /// How the orbit was found, when Newton needed tighter integration.
    pub note: String,
}

/// Why Newton did not converge.
#[derive(Debug, Clone, PartialEq)]
pub enum NewtonFailure {
    /// No step reduced the residual below this value.
    Stalled(f64),
    Other(String),
}

impl NewtonFailure {
    fn describe(&self) -> String {
        match self {
            NewtonFailure::Stalled(r) => format!("Newton stalled at residual {r:.3e}"),
            NewtonFailure::Other(e) => e.clone(),
        }
    }
}

/// Tighter numerics, twice at most: a tenth of the tolerances (`dop853`, `dopri5`) or twice the
/// substeps (fixed steps).
const TIGHTEN_TRIES: usize = 2;

fn tighter(p: &Plant) -> Plant {
    let mut t = *p;
    if p.integrator.is_adaptive() {
        let s = p.stepping();
        t.rtol = Some((s.rtol * 0.1).max(1e-14));
        t.atol = Some((s.atol * 0.1).max(1e-16));
    } else {
        t.substeps = (p.substeps * 2).min(1000);
    }
    t
}

fn numerics(p: &Plant) -> String {
    if p.integrator.is_adaptive() {
        let s = p.stepping();
        format!("rtol = {:.0e}, atol = {:.0e}", s.rtol, s.atol)
    } else {
        format!("substeps = {}", p.substeps)
    }
}

/// The integration error of `P^k` at `x`: its change when the numerics are tightened.
fn map_noise(setup: &MapSetup, x: &[f64], k: usize) -> Option<f64> {
    let mut fine = setup.clone();
    fine.cfg.plant = tighter(&setup.cfg.plant);
    let a = setup.step_k(x, k).ok()?.x;
    let b = fine.step_k(x, k).ok()?.x;
    Some(distance(&a, &b))
}

/// Section states at the first `strides` touchdowns of a run from the config's `[initial]` state.
pub fn settle(setup: &MapSetup, strides: usize) -> (Vec<Vec<f64>>, RunEnd) {
    let mut out = Vec::with_capacity(strides);
    let mut sim = match Sim::new(&setup.cfg) {
        Ok(s) => s,
        Err(_) => return (out, RunEnd::NoTouchdown),
    };
    for _ in 0..strides {
        match next_stride(&mut sim) {
            Ok(s) => out.push(setup.section(&s.end)),
            Err(e) => return (out, e),
        }
    }
    (out, RunEnd::Completed)
}

/// The touchdown a run from the config's `[initial]` table starts at.
fn start_touchdown(setup: &MapSetup) -> crate::error::Result<crate::sim::Touchdown> {
    let sim = Sim::new(&setup.cfg)?;
    sim.last_touchdown.ok_or_else(|| crate::error::SimError::Integration("no starting touchdown".into()))
}

/// The smallest k with the last k states each within `tol` of the state k strides before.
pub fn detect_period(points: &[Vec<f64>], tol: f64) -> Option<usize> {
    let n = points.len();
    (1..=MAX_PERIOD).find(|&k| n >= 2 * k && (n - k..n).all(|i| distance(&points[i], &points[i - k]) <= tol))
}

/// Forward-difference Jacobian of P^k at `x` (P^k(x) given), column by column.
fn fd_jacobian(setup: &MapSetup, x: &[f64], px: &[f64], k: usize, h: f64) -> Result<DMatrix<f64>, RunEnd> {
    let d = x.len();
    let mut j = DMatrix::zeros(d, d);
    for c in 0..d {
        let mut xp = x.to_vec();
        xp[c] += h;
        let p = setup.step_k(&xp, k)?.x;
        if p.len() != d {
            return Err(RunEnd::NoTouchdown);
        }
        for r in 0..d {
            j[(r, c)] = (p[r] - px[r]) / h;
        }
    }
    Ok(j)
}

fn residual(setup: &MapSetup, x: &[f64], k: usize) -> Result<(Vec<f64>, f64), RunEnd> {
    let p = setup.step_k(x, k)?.x;
    let r = distance(&p, x);
    Ok((p, r))
}

/// Damped Newton on P^k(x) - x from `x0`. Returns the point, the residual and the iterations.
pub fn newton(setup: &MapSetup, x0: &[f64], k: usize) -> Result<(Vec<f64>, f64, usize), String> {
    newton_detail(setup, x0, k).map_err(|e| e.describe())
}

fn newton_detail(setup: &MapSetup, x0: &[f64], k: usize) -> Result<(Vec<f64>, f64, usize), NewtonFailure> {
    use NewtonFailure::Other;
    let mut x = x0.to_vec();
    let (mut px, mut res) = residual(setup, &x, k).map_err(|e| Other(format!("map failed: {}", e.name())))?;
    for it in 0..NEWTON_MAX_ITER {
        if res <= NEWTON_TOL {
            return Ok((x, res, it));
        }
        if px.len() != x.len() {
            return Err(Other("the section changes dimension along the orbit (tripod 2's contact differs)".into()));
        }
        let j = fd_jacobian(setup, &x, &px, k, NEWTON_FD_STEP)
            .map_err(|e| Other(format!("Jacobian failed: {}", e.name())))?;
        let d = x.len();
        let a = j - DMatrix::identity(d, d);
        let r = DVector::from_iterator(d, px.iter().zip(&x).map(|(p, xi)| p - xi));
        // Minimum-norm step: where P has an eigenvalue 1 (the conservative SLIP's energy direction)
        // the orbit is one of a family and the step does not move along it.
        let dx = a.svd(true, true).solve(&(-r), 1e-9).map_err(|e| Other(format!("Newton step: {e}")))?;
        // Damping: halve the step until the residual falls.
        let mut lambda = 1.0;
        loop {
            let xt: Vec<f64> = x.iter().zip(dx.iter()).map(|(xi, di)| xi + lambda * di).collect();
            if let Ok((pt, rt)) = residual(setup, &xt, k) {
                if rt < res {
                    x = xt;
                    px = pt;
                    res = rt;
                    break;
                }
            }
            lambda *= 0.5;
            if lambda < 1e-4 {
                return Err(NewtonFailure::Stalled(res));
            }
        }
    }
    if res <= NEWTON_TOL {
        Ok((x, res, NEWTON_MAX_ITER))
    } else {
        Err(NewtonFailure::Stalled(res))
    }
}

/// Newton's point, residual and iterations, the numerics used when tightened, and the note.
type Found = (Vec<f64>, f64, usize, Option<Plant>, String);

/// Newton on `P^k`; when it stalls at a residual the integration error explains (the map changes by
/// at least a thousandth of the residual when the numerics are tightened), retries with tighter
/// numerics. Returns the point, residual, iterations and the numerics used when tightened.
fn newton_honest(setup: &MapSetup, x0: &[f64], k: usize) -> Result<Found, String> {
    let mut cur = setup.clone();
    let mut history = String::new();
    for attempt in 0..=TIGHTEN_TRIES {
        match newton_detail(&cur, x0, k) {
            Ok((x, r, it)) => {
                let tightened = (attempt > 0).then_some(cur.cfg.plant);
                let note = if attempt > 0 {
                    format!(
                        "Newton converged with {} ({history}; the configured numerics are too coarse for this map)",
                        numerics(&cur.cfg.plant)
                    )
                } else {
                    String::new()
                };
                return Ok((x, r, it, tightened, note));
            }
            Err(NewtonFailure::Stalled(r)) => {
                let noise = map_noise(&cur, x0, k).unwrap_or(0.0);
                let sep = if history.is_empty() { "" } else { "; " };
                history.push_str(&format!(
                    "{sep}with {} it stalled at residual {r:.1e}, where the integration error of the map is {noise:.1e}",
                    numerics(&cur.cfg.plant)
                ));
                if noise < 1e-3 * r || attempt == TIGHTEN_TRIES {
                    let why = if noise >= 1e-3 * r {
                        "the integration error explains the stall"
                    } else {
                        "the integration error does not explain the stall"
                    };
                    return Err(format!("{history}: {why}"));
                }
                cur.cfg.plant = tighter(&cur.cfg.plant);
            }
            Err(NewtonFailure::Other(e)) => return Err(e),
        }
    }
    Err(history)
}

/// The orbit through `x` of period `k`, with its mean speed.
pub fn orbit(setup: &MapSetup, x: &[f64], k: usize, residual: f64, iters: usize) -> Result<Orbit, String> {
    let mut points = vec![x.to_vec()];
    let (mut dur, mut dist, mut cycles) = (0.0, 0.0, 0);
    let mut cur = x.to_vec();
    for i in 0..k {
        let s = setup.step(&cur).map_err(|e| format!("orbit stride failed: {}", e.name()))?;
        dur += s.duration;
        dist += s.distance;
        cycles += s.cycles;
        cur = s.x;
        if i + 1 < k {
            points.push(cur.clone());
        }
    }
    Ok(Orbit {
        points,
        period: k,
        residual,
        newton_iters: iters,
        mean_speed: dist / dur,
        stride_period: dur / k as f64,
        cycles,
        tightened: None,
        note: String::new(),
    })
}

fn found(setup: &MapSetup, res: Found, k: usize) -> Result<Orbit, String> {
    let (x, r, it, tightened, note) = res;
    let mut used = setup.clone();
    if let Some(p) = tightened {
        used.cfg.plant = p;
    }
    // A period-k point that is really a period-j point for j | k reports as period j.
    let k_min = (1..=k)
        .find(|&j| {
            k.is_multiple_of(j) && used.step_k(&x, j).map(|s| distance(&s.x, &x) <= 1e3 * NEWTON_TOL).unwrap_or(false)
        })
        .unwrap_or(k);
    let mut o = orbit(&used, &x, k_min, r, it)?;
    o.tightened = tightened;
    o.note = note;
    Ok(o)
}

/// Settles `settle_strides` strides, then finds the periodic orbit: the settled period first, else
/// every k <= 12 in order of how nearly the settled run repeats with that period.
pub fn find_orbit(setup: &MapSetup, settle_strides: usize) -> Result<Orbit, String> {
    let (points, end) = settle(setup, settle_strides);
    if end != RunEnd::Completed {
        // An unstable gait (the classic SLIP) never settles: look for a period-1 orbit by Newton
        // from the last touchdown reached, or from the starting touchdown.
        let start = match points.last() {
            Some(p) => p.clone(),
            None => setup.section(&start_touchdown(setup).map_err(|e| format!("start: {e}"))?),
        };
        return match newton_honest(setup, &start, 1) {
            Ok(res) => found(setup, res, 1),
            Err(e) => Err(format!(
                "the settling run ended after {} strides ({}) and Newton for a period-1 orbit from there failed: {e}",
                points.len(),
                end.name()
            )),
        };
    }
    let settled = detect_period(&points, 1e-6);
    let mut candidates: Vec<(f64, usize)> = Vec::new();
    if let Some(k) = settled {
        candidates.push((0.0, k));
    }
    let n = points.len();
    let mut rest: Vec<(f64, usize)> = (1..=MAX_PERIOD)
        .filter(|&k| n > k && !candidates.iter().any(|c| c.1 == k))
        .map(|k| (distance(&points[n - 1], &points[n - 1 - k]), k))
        .filter(|(r, _)| *r < 0.05)
        .collect();
    rest.sort_by(|a, b| a.0.total_cmp(&b.0));
    candidates.extend(rest);
    if candidates.is_empty() {
        return Err("no candidate period: the settled run does not repeat within 12 strides".to_string());
    }
    // Report the failure of the most plausible candidate (the settled period, else the nearest
    // repeat), named as a candidate: a failed candidate is not a period the orbit has.
    let mut first_err: Option<String> = None;
    for (d, k) in candidates {
        match newton_honest(setup, &points[n - 1], k) {
            Ok(res) => return found(setup, res, k),
            Err(e) => {
                if first_err.is_none() {
                    let how = if settled == Some(k) {
                        format!("the settled run repeats every {k} strides to 1e-6")
                    } else {
                        format!("the settled run repeats to within {d:.1e} at best (every {k} strides)")
                    };
                    first_err = Some(format!("{how}, but Newton on P^{k} failed: {e}"));
                }
            }
        }
    }
    Err(first_err.unwrap_or_default())
}
