//! Periodic gaits: settle by simulation, detect the period (up to `MAX_PERIOD` strides), refine the
//! orbit point by damped Newton on P^k(x) - x with a finite-difference Jacobian.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::map::{distance, MapSetup};
use crate::sim::Sim;
use crate::stride::{next_stride, RunEnd, MAX_PERIOD};

/// Newton stops when the residual max-norm of P^k(x) - x is at most this.
pub const NEWTON_TOL: f64 = 1e-9;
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
    let mut x = x0.to_vec();
    let (mut px, mut res) = residual(setup, &x, k).map_err(|e| format!("map failed: {}", e.name()))?;
    for it in 0..NEWTON_MAX_ITER {
        if res <= NEWTON_TOL {
            return Ok((x, res, it));
        }
        if px.len() != x.len() {
            return Err("the section changes dimension along the orbit (tripod 2's contact differs)".into());
        }
        let j = fd_jacobian(setup, &x, &px, k, NEWTON_FD_STEP).map_err(|e| format!("Jacobian failed: {}", e.name()))?;
        let d = x.len();
        let a = j - DMatrix::identity(d, d);
        let r = DVector::from_iterator(d, px.iter().zip(&x).map(|(p, xi)| p - xi));
        // Minimum-norm step: where P has an eigenvalue 1 (the conservative SLIP's energy direction)
        // the orbit is one of a family and the step does not move along it.
        let dx = a.svd(true, true).solve(&(-r), 1e-9).map_err(|e| format!("Newton step: {e}"))?;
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
                return Err(format!("Newton stalled at residual {res:.3e}"));
            }
        }
    }
    if res <= NEWTON_TOL {
        Ok((x, res, NEWTON_MAX_ITER))
    } else {
        Err(format!("Newton did not converge: residual {res:.3e}"))
    }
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
    })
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
        return match newton(setup, &start, 1) {
            Ok((x, r, it)) => orbit(setup, &x, 1, r, it),
            Err(e) => Err(format!(
                "the settling run ended after {} strides ({}) and Newton from there failed: {e}",
                points.len(),
                end.name()
            )),
        };
    }
    let mut candidates: Vec<(f64, usize)> = Vec::new();
    if let Some(k) = detect_period(&points, 1e-6) {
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
    let mut last_err = "no candidate period: the settled run does not repeat within 12 strides".to_string();
    for (_, k) in candidates {
        match newton(setup, &points[n - 1], k) {
            Ok((x, r, it)) => {
                // A period-k point that is really a period-j point for j | k reports as period j.
                let k_min = (1..=k)
                    .find(|&j| {
                        k % j == 0
                            && setup.step_k(&x, j).map(|s| distance(&s.x, &x) <= 1e3 * NEWTON_TOL).unwrap_or(false)
                    })
                    .unwrap_or(k);
                return orbit(setup, &x, k_min, r, it);
            }
            Err(e) => last_err = format!("period {k}: {e}"),
        }
    }
    Err(last_err)
}
