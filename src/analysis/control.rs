//! Stride-to-stride control on the Poincare map: the action Jacobian, controllability, a discrete
//! LQR gain and the closed loop it predicts.
//!
//! The env applies a new gait at a stride boundary (the start of tripod 1's recirculation), which
//! comes after the touchdown the controller observes. The stride from touchdown k to touchdown k+1
//! therefore runs under the gait in force, u_{k-1}, until the boundary, and under the new one, u_k,
//! after it: x_{k+1} = F(x_k, u_{k-1}, u_k). Around a period-1 gait (x*, u*) the linear design uses
//! the augmented state z_k = (x_k - x*, u_{k-1} - u*), which the observation carries (the touchdown
//! state and the gait in force):
//!
//! ```text
//! z_{k+1} = [[A, B_prev], [0, 0]] z_k + [[B], [I]] (u_k - u*)
//! ```
//!
//! with A = dF/dx (the open-loop DP), B_prev = dF/du_{k-1} and B = dF/du_k, all by central
//! differences checked by halving.

use nalgebra::DMatrix;
use serde::Serialize;

use super::eigen::{eigenvalues, EIGEN_FD_STEP};
use super::map::MapSetup;
use crate::params::{Gait, GAIT_FIELDS};
use crate::sim::{Stop, StopAt};
use crate::stride::{RunEnd, MAX_STRIDE_PERIODS};

/// Scale of each gait field (in `GAIT_FIELDS` order): the unit in which the action's difference
/// step and the LQR's input weight are measured (roughly a tenth of each field's range in Table 3).
pub const GAIT_SCALE: [f64; 6] = [0.1, 0.1, 0.1, 0.1, 10.0, 0.5];
/// Scale of each section coordinate (v, delta, tau, p_rel): 0.1 m/s, 0.1 rad, 0.01 s, 0.01 m. The LQR's
/// default state weight is one over its square, and the feedback's saturation is measured in it.
pub const STATE_SCALE: [f64; 4] = [0.1, 0.1, 0.01, 0.01];
/// The linear law holds near the orbit only: each entry of the deviation fed back is clipped to this
/// many of its scale units (`STATE_SCALE`, `GAIT_SCALE`), so that far from the orbit (a start from
/// another gait, a large kick) the feedback does not extrapolate the linearisation.
pub const Z_LIMIT: f64 = 2.0;
/// Central-difference step of the action Jacobian, in units of `GAIT_SCALE`. Larger than the state
/// step (1e-5) because a gait change moves clock corners, where the fixed-tick map is rough at the
/// 1e-9 level.
pub const ACTION_FD_STEP: f64 = 1e-4;

/// What one controlled stride gives.
#[derive(Debug, Clone)]
pub struct ControlStep {
    /// The next touchdown's section state.
    pub x: Vec<f64>,
    pub duration: f64,
    pub distance: f64,
    /// Electrical energy drawn by the motors over the stride, J.
    pub electrical_energy: f64,
}

/// One stride from the touchdown `x` with `u_prev` in force until the next stride boundary and `u`
/// from it on (as the env applies an action).
pub fn control_step(setup: &MapSetup, x: &[f64], u_prev: &Gait, u: &Gait) -> Result<ControlStep, RunEnd> {
    let s = MapSetup { cfg: setup.cfg.clone(), gait: *u_prev };
    let mut sim = s.start(x)?;
    let (t0, y0, e0) = (sim.t, sim.x[0], sim.x[6]);
    let horizon = MAX_STRIDE_PERIODS * u_prev.t_c.max(u.t_c);
    match sim.advance(sim.t + horizon, StopAt { touchdown_1: false, stride_boundary: true }) {
        Stop::StrideBoundary => {}
        Stop::Terminated(t) => return Err(RunEnd::Terminated(t)),
        _ => return Err(RunEnd::NoTouchdown),
    }
    sim.command(*u).map_err(|_| RunEnd::NoTouchdown)?;
    match sim.to_next_touchdown(horizon) {
        Stop::Touchdown1 => {}
        Stop::Terminated(t) => return Err(RunEnd::Terminated(t)),
        _ => return Err(RunEnd::NoTouchdown),
    }
    let td = sim.last_touchdown.ok_or(RunEnd::NoTouchdown)?;
    Ok(ControlStep {
        x: setup.section(&td),
        duration: td.t - t0,
        distance: td.y - y0,
        electrical_energy: sim.x[6] - e0,
    })
}

fn nudge(g: &Gait, i: usize, d: f64) -> Gait {
    let mut a = g.to_array();
    a[i] += d;
    Gait::from_array(a)
}

/// (A, B_prev, B).
type Jacobians = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

/// A, B_prev and B at `(x, u)` with steps `hx` (state, own units) and `hu` (in `GAIT_SCALE` units).
fn jacobians(setup: &MapSetup, x: &[f64], u: &Gait, hx: f64, hu: f64) -> Result<Jacobians, RunEnd> {
    let n = x.len();
    let f = |x: &[f64], up: &Gait, uk: &Gait| -> Result<Vec<f64>, RunEnd> {
        let y = control_step(setup, x, up, uk)?.x;
        if y.len() != n {
            return Err(RunEnd::NoTouchdown);
        }
        Ok(y)
    };
    let mut a = DMatrix::zeros(n, n);
    for c in 0..n {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[c] += hx;
        xm[c] -= hx;
        let (p, m) = (f(&xp, u, u)?, f(&xm, u, u)?);
        for r in 0..n {
            a[(r, c)] = (p[r] - m[r]) / (2.0 * hx);
        }
    }
    let mut b_prev = DMatrix::zeros(n, 6);
    let mut b = DMatrix::zeros(n, 6);
    for c in 0..6 {
        let h = hu * GAIT_SCALE[c];
        let (up, um) = (nudge(u, c, h), nudge(u, c, -h));
        let (p, m) = (f(x, &up, u)?, f(x, &um, u)?);
        let (q, w) = (f(x, u, &up)?, f(x, u, &um)?);
        for r in 0..n {
            b_prev[(r, c)] = (p[r] - m[r]) / (2.0 * h);
            b[(r, c)] = (q[r] - w[r]) / (2.0 * h);
        }
    }
    Ok((a, b_prev, b))
}

/// The linearised stride map at a period-1 gait.
#[derive(Debug, Clone)]
pub struct Linearisation {
    pub x: Vec<f64>,
    pub u: Gait,
    pub a: DMatrix<f64>,
    pub b_prev: DMatrix<f64>,
    pub b: DMatrix<f64>,
    /// Largest change of any entry of A, B_prev or B (B's in `GAIT_SCALE` units) when both steps
    /// are halved.
    pub precision: f64,
}

pub fn linearise(setup: &MapSetup, x: &[f64]) -> Result<Linearisation, RunEnd> {
    let u = setup.gait;
    let (a, bp, b) = jacobians(setup, x, &u, EIGEN_FD_STEP, ACTION_FD_STEP)?;
    let (a2, bp2, b2) = jacobians(setup, x, &u, 0.5 * EIGEN_FD_STEP, 0.5 * ACTION_FD_STEP)?;
    let scale = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&GAIT_SCALE));
    let precision = [(&a - &a2).amax(), ((&bp - &bp2) * &scale).amax(), ((&b - &b2) * &scale).amax()]
        .into_iter()
        .fold(0.0, f64::max);
    Ok(Linearisation { x: x.to_vec(), u, a, b_prev: bp, b, precision })
}

impl Linearisation {
    pub fn dim(&self) -> usize {
        self.x.len()
    }

    /// The augmented system (z = (x - x*, u_prev - u*)) of the module's doc.
    pub fn augmented(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.dim();
        let mut a = DMatrix::zeros(n + 6, n + 6);
        a.view_mut((0, 0), (n, n)).copy_from(&self.a);
        a.view_mut((0, n), (n, 6)).copy_from(&self.b_prev);
        let mut b = DMatrix::zeros(n + 6, 6);
        b.view_mut((0, 0), (n, 6)).copy_from(&self.b);
        b.view_mut((n, 0), (6, 6)).copy_from(&DMatrix::identity(6, 6));
        (a, b)
    }
}

/// Controllability of the augmented pair.
#[derive(Debug, Clone, Serialize)]
pub struct Controllability {
    /// Rank of [B, AB, ..., A^{m-1} B] (m the augmented dimension), singular values above
    /// `1e-9` times the largest.
    pub rank: usize,
    pub dimension: usize,
    pub singular_values: Vec<f64>,
    /// For each section coordinate, the gait field whose change moves it most in one stride
    /// (|B| with the field in `GAIT_SCALE` units), and that sensitivity.
    pub strongest_input: Vec<(String, String, f64)>,
}

pub fn controllability(lin: &Linearisation, labels: &[&str]) -> Controllability {
    let (a, b) = lin.augmented();
    let m = a.nrows();
    let mut blocks = Vec::with_capacity(m);
    let mut cur = b.clone();
    for _ in 0..m {
        blocks.push(cur.clone());
        cur = &a * cur;
    }
    let mut c = DMatrix::zeros(m, 6 * m);
    for (i, blk) in blocks.iter().enumerate() {
        c.view_mut((0, 6 * i), (m, 6)).copy_from(blk);
    }
    let mut sv: Vec<f64> = c.singular_values().iter().copied().collect();
    sv.sort_by(|p, q| q.total_cmp(p));
    let top = sv.first().copied().unwrap_or(0.0);
    let rank = sv.iter().filter(|s| **s > 1e-9 * top).count();
    let strongest_input = (0..lin.dim())
        .map(|r| {
            let (c, v) = (0..6).map(|c| (c, (lin.b[(r, c)] * GAIT_SCALE[c]).abs())).fold((0, 0.0), |best, cur| {
                if cur.1 > best.1 {
                    cur
                } else {
                    best
                }
            });
            (labels.get(r).unwrap_or(&"?").to_string(), GAIT_FIELDS[c].to_string(), v)
        })
        .collect();
    Controllability { rank, dimension: m, singular_values: sv, strongest_input }
}

/// Discrete LQR: the gain K minimising sum z'Qz + v'Rv for z+ = A z + B v, v = -K z, by iterating
/// the Riccati difference equation to its fixed point.
pub fn dlqr(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DMatrix<f64>, String> {
    let mut p = q.clone();
    for _ in 0..100_000 {
        let bt_p = b.transpose() * &p;
        let s = r + &bt_p * b;
        let k = s.clone().lu().solve(&(&bt_p * a)).ok_or("LQR: R + B'PB is singular")?;
        let next = q + a.transpose() * &p * a - a.transpose() * &p * b * &k;
        let next = 0.5 * (&next + next.transpose());
        let change = (&next - &p).amax() / next.amax().max(1e-300);
        p = next;
        if change < 1e-13 {
            let bt_p = b.transpose() * &p;
            return (r + &bt_p * b).lu().solve(&(&bt_p * a)).ok_or_else(|| "LQR: R + B'PB is singular".into());
        }
    }
    Err("LQR: the Riccati iteration did not converge (is (A, B) stabilisable?)".into())
}

/// Eigenvalues of A - B K, largest magnitude first.
pub fn closed_loop(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &DMatrix<f64>) -> Vec<[f64; 2]> {
    eigenvalues(&(a - b * k))
}

/// The gait `u* - K sat(z)` for the augmented deviation `z` (`sat` clips each entry to `Z_LIMIT` of its
/// scale), clipped to the gait bounds as the env's action bounds clip.
pub fn feedback(u_star: &Gait, k: &DMatrix<f64>, z: &nalgebra::DVector<f64>) -> Gait {
    let n = z.len() - 6;
    let sat = nalgebra::DVector::from_iterator(
        z.len(),
        z.iter().enumerate().map(|(i, v)| {
            let scale = if i < n { STATE_SCALE[i] } else { GAIT_SCALE[i - n] };
            v.clamp(-Z_LIMIT * scale, Z_LIMIT * scale)
        }),
    );
    let du = -(k * sat);
    let base = u_star.to_array();
    let mut a = [0.0; 6];
    for i in 0..6 {
        let (lo, hi, _, _) = crate::params::GAIT_BOUNDS[i];
        // Inside the closed bounds by a hair, as the env's action bounds clip.
        a[i] = (base[i] + du[i]).clamp(lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo));
    }
    Gait::from_array(a)
}

/// Strides from the touchdown `x0` with the gait in force `u*` under the law `u_k = u* - K sat(z_k)`
/// (`k = None`: open loop, `u_k = u*`); a stride whose touchdown has another contact mode than the
/// design's gets `u*` (the policy of rhex_gym.control does the same). Returns the distance of each touchdown to `x*`, or the reason
/// the run ended.
pub fn run_closed_loop(
    setup: &MapSetup,
    x_star: &[f64],
    k: Option<&DMatrix<f64>>,
    x0: &[f64],
    strides: usize,
) -> Result<Vec<f64>, RunEnd> {
    let n = x_star.len();
    let u_star = setup.gait;
    let (mut x, mut u_prev) = (x0.to_vec(), u_star);
    let mut err = Vec::with_capacity(strides);
    for _ in 0..strides {
        let u = match k {
            Some(k) if x.len() == n => {
                let z = nalgebra::DVector::from_iterator(
                    n + 6,
                    (0..n).map(|i| x[i] - x_star[i]).chain((0..6).map(|i| u_prev.to_array()[i] - u_star.to_array()[i])),
                );
                feedback(&u_star, k, &z)
            }
            _ => u_star,
        };
        let s = control_step(setup, &x, &u_prev, &u)?;
        x = s.x;
        u_prev = u;
        err.push(if x.len() == n { super::map::distance(&x, x_star) } else { f64::INFINITY });
    }
    Ok(err)
}

/// Strides a run is followed for when it is judged recovered or not.
pub const BASIN_STRIDES: usize = 30;

/// The largest multiple `s` of the kick `direction` (added to `x*`) from which the run survives
/// `BASIN_STRIDES` strides and ends within 1e-3 of `x*`, by bisection on `[0, s_max]` to `tol`.
pub fn basin_along(
    setup: &MapSetup,
    x_star: &[f64],
    k: Option<&DMatrix<f64>>,
    direction: &[f64],
    s_max: f64,
    tol: f64,
) -> f64 {
    let ok = |s: f64| {
        let x0: Vec<f64> = x_star.iter().zip(direction).map(|(a, d)| a + s * d).collect();
        if x0[0] <= 0.0 {
            return false;
        }
        matches!(run_closed_loop(setup, x_star, k, &x0, BASIN_STRIDES), Ok(e) if e.last().is_some_and(|v| *v < 1e-3))
    };
    if ok(s_max) {
        return s_max;
    }
    let (mut lo, mut hi) = (0.0, s_max);
    while hi - lo > tol {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}
