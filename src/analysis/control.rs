//! Stride-to-stride control on the Poincare map: the action Jacobian, controllability, a discrete
//! LQR gain, the closed loop it predicts, and the basins along a kick (docs/STRIDE_CONTROL.md).
//!
//! The env applies a new gait at a stride boundary (the start of tripod 1's recirculation), which
//! comes after the touchdown the controller observes, and each tripod takes the gait commanded last
//! at the start of its own recirculation (Sec. 2.1's clock; tripod 2 half a period after tripod 1).
//! The stride from touchdown k to touchdown k+1 therefore starts with tripod 1 on the gait in force,
//! u_{k-1}, and tripod 2 on the sweep it began under the gait before it, u_{k-2} (on the walking
//! branch that sweep spans the touchdown; on the jogging branch the sweep has ended and tripod 2's
//! recirculation starts where it ended); the new gait u_k takes over at the boundary:
//! x_{k+1} = F(x_k, u_{k-2}, u_{k-1}, u_k). Around a period-1 gait (x*, u*) the linear design uses
//! the augmented state z_k = (x_k - x*, u_{k-1} - u*, u_{k-2} - u*), which the observation carries
//! (the touchdown state, the gait in force and the one before it):
//!
//! ```text
//! z_{k+1} = [[A, B_prev, B_prev2], [0, 0, 0], [0, I, 0]] z_k + [[B], [I], [0]] (u_k - u*)
//! ```
//!
//! with A = dF/dx (the open-loop DP), B_prev2 = dF/du_{k-2}, B_prev = dF/du_{k-1} and B = dF/du_k,
//! all by central differences checked by halving. The stride function starts from the clock the
//! env's clock rule gives at the touchdown after these gaits (`clock_at_touchdown`).

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::eigen::EIGEN_FD_STEP;
use super::library::{entry, trace_branch, Branch, LibraryEntry};
use super::map::MapSetup;
use crate::clock::{Clock, SegmentKind};
use crate::error::{check_range, SimError};
use crate::params::{Config, Gait, SweepConvention, TouchdownRule, GAIT_FIELDS};
use crate::sim::{Contact, Sim, Stop, StopAt};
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

/// The clock at a touchdown `t_td` s after the stride boundary before it, by the env's clock rule:
/// a steady clock under `u_before` (u_{k-2}) up to that boundary, `u_prev` (u_{k-1}) commanded there,
/// and every corner up to the touchdown rolled in time order. Times are those of `Sim::at_touchdown`
/// (the boundary at 0). Near a period-1 gait the clock at a touchdown depends on these two gaits and
/// the phase only: the sweeps and recirculations under older gaits have ended before it.
pub fn clock_at_touchdown(convention: SweepConvention, u_before: &Gait, u_prev: &Gait, t_td: f64) -> Clock {
    // Tripod 1's cycle under u_before ends at the boundary 0; start in the middle of its sweep.
    let mut c = Clock::with_convention(*u_before, -0.5 * u_before.t_s(), -u_before.t_c, convention);
    c.commanded = *u_prev;
    loop {
        let t = c.next_corner();
        if t > t_td {
            break;
        }
        c.roll(t);
    }
    c
}

/// A robot at the touchdown with section coordinates `x`, its clock reached through `u_before` and
/// `u_prev` (`clock_at_touchdown`).
fn start_in_force(setup: &MapSetup, x: &[f64], u_before: &Gait, u_prev: &Gait) -> Result<Sim, RunEnd> {
    let s = MapSetup { cfg: setup.cfg.clone(), gait: *u_prev };
    let mut sim = s.start(x)?;
    if u_before == u_prev {
        // The steady clock of `MapSetup::start` is the clock this history gives.
        return Ok(sim);
    }
    let clock = clock_at_touchdown(sim.clock.convention, u_before, u_prev, sim.t);
    if clock.seg[0].kind == SegmentKind::Recirculation && setup.cfg.plant.touchdown == TouchdownRule::Clock {
        // Touchdown before tripod 1's slow sweep: its leg angle lies on the recirculation that began
        // where the sweep under u_before ended, and sets the body over the foot.
        let (phi, leg) = (clock.angle(0, sim.t), sim.robot.leg_length);
        sim.x[1] = leg * phi.cos();
        sim.contact[0] = Contact::Stance { foot_y: -leg * phi.sin(), foot_z: 0.0, armed: false };
    }
    sim.clock = clock;
    // Re-evaluates every switching function on the new clock (and the flat start).
    let ground = sim.terrain().clone();
    sim.set_terrain(ground);
    Ok(sim)
}

/// One stride from the touchdown `x` with `u_prev` in force (and in force at the boundary before, so
/// that the history is steady) until the next stride boundary and `u` from it on.
pub fn control_step(setup: &MapSetup, x: &[f64], u_prev: &Gait, u: &Gait) -> Result<ControlStep, RunEnd> {
    control_step_after(setup, x, u_prev, u_prev, u)
}

/// One stride from the touchdown `x` reached with `u_before` (u_{k-2}) in force until the boundary
/// before it and `u_prev` (u_{k-1}) from there, `u` commanded at the next boundary (as the env applies
/// an action): the stride function F(x, u_{k-2}, u_{k-1}, u_k) of the module's doc.
pub fn control_step_after(
    setup: &MapSetup,
    x: &[f64],
    u_before: &Gait,
    u_prev: &Gait,
    u: &Gait,
) -> Result<ControlStep, RunEnd> {
    let mut sim = start_in_force(setup, x, u_before, u_prev)?;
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

/// (A, B_prev2, B_prev, B).
type Jacobians = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

/// A, B_prev2, B_prev and B at `(x, u)` with steps `hx` (state, own units) and `hu` (in `GAIT_SCALE`
/// units).
fn jacobians(setup: &MapSetup, x: &[f64], u: &Gait, hx: f64, hu: f64) -> Result<Jacobians, RunEnd> {
    let n = x.len();
    let f = |x: &[f64], ub: &Gait, up: &Gait, uk: &Gait| -> Result<Vec<f64>, RunEnd> {
        let y = control_step_after(setup, x, ub, up, uk)?.x;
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
        let (p, m) = (f(&xp, u, u, u)?, f(&xm, u, u, u)?);
        for r in 0..n {
            a[(r, c)] = (p[r] - m[r]) / (2.0 * hx);
        }
    }
    let mut bs = [DMatrix::zeros(n, 6), DMatrix::zeros(n, 6), DMatrix::zeros(n, 6)];
    for c in 0..6 {
        let h = hu * GAIT_SCALE[c];
        let (up, um) = (nudge(u, c, h), nudge(u, c, -h));
        // Which of (u_{k-2}, u_{k-1}, u_k) is nudged.
        for (which, b) in bs.iter_mut().enumerate() {
            let at = |g: &Gait| {
                let mut w = [*u; 3];
                w[which] = *g;
                w
            };
            let ([pb, pp, pk], [mb, mp, mk]) = (at(&up), at(&um));
            let (p, m) = (f(x, &pb, &pp, &pk)?, f(x, &mb, &mp, &mk)?);
            for r in 0..n {
                b[(r, c)] = (p[r] - m[r]) / (2.0 * h);
            }
        }
    }
    let [b_prev2, b_prev, b] = bs;
    Ok((a, b_prev2, b_prev, b))
}

/// The linearised stride map at a period-1 gait.
#[derive(Debug, Clone)]
pub struct Linearisation {
    pub x: Vec<f64>,
    pub u: Gait,
    pub a: DMatrix<f64>,
    /// dF/du_{k-2}: zero when tripod 2's sweep under u_{k-2} ends before the touchdown and tripod 2
    /// touches down in its next sweep (the jogging branch).
    pub b_prev2: DMatrix<f64>,
    pub b_prev: DMatrix<f64>,
    pub b: DMatrix<f64>,
    /// Largest change of any entry of A, B_prev2, B_prev or B (the B's in `GAIT_SCALE` units) when
    /// both steps are halved.
    pub precision: f64,
}

pub fn linearise(setup: &MapSetup, x: &[f64]) -> Result<Linearisation, RunEnd> {
    let u = setup.gait;
    let (a, bq, bp, b) = jacobians(setup, x, &u, EIGEN_FD_STEP, ACTION_FD_STEP)?;
    let (a2, bq2, bp2, b2) = jacobians(setup, x, &u, 0.5 * EIGEN_FD_STEP, 0.5 * ACTION_FD_STEP)?;
    let scale = DMatrix::from_diagonal(&DVector::from_row_slice(&GAIT_SCALE));
    let precision = [
        (&a - &a2).amax(),
        ((&bq - &bq2) * &scale).amax(),
        ((&bp - &bp2) * &scale).amax(),
        ((&b - &b2) * &scale).amax(),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    Ok(Linearisation { x: x.to_vec(), u, a, b_prev2: bq, b_prev: bp, b, precision })
}

/// Entries of the augmented state beyond the section coordinates: the gait in force, then the one
/// before it.
pub const GAIT_MEMORY: usize = 12;

impl Linearisation {
    pub fn dim(&self) -> usize {
        self.x.len()
    }

    /// The augmented system (z = (x - x*, u_{k-1} - u*, u_{k-2} - u*)) of the module's doc.
    pub fn augmented(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.dim();
        let mut a = DMatrix::zeros(n + GAIT_MEMORY, n + GAIT_MEMORY);
        a.view_mut((0, 0), (n, n)).copy_from(&self.a);
        a.view_mut((0, n), (n, 6)).copy_from(&self.b_prev);
        a.view_mut((0, n + 6), (n, 6)).copy_from(&self.b_prev2);
        a.view_mut((n + 6, n), (6, 6)).copy_from(&DMatrix::identity(6, 6));
        let mut b = DMatrix::zeros(n + GAIT_MEMORY, 6);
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
pub fn closed_loop(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &DMatrix<f64>) -> Result<Vec<[f64; 2]>, String> {
    spectrum(&(a - b * k))
}

/// Eigenvalues of an augmented matrix, largest magnitude first (as `eigen::eigenvalues` orders them).
/// The gait memory's shift block (u_{k-2}' = u_{k-1}) is a nilpotent block of exact zeros and ones,
/// on which nalgebra's unshifted-restart Schur iteration can run forever: the iteration is bounded,
/// and on failure it runs on the matrix in a fixed orthonormal basis (a Householder reflection, a
/// similarity: the same eigenvalues), which breaks the exact structure.
pub fn spectrum(m: &DMatrix<f64>) -> Result<Vec<[f64; 2]>, String> {
    const MAX_SWEEPS: usize = 10_000;
    let attempt = |m: DMatrix<f64>| nalgebra::linalg::Schur::try_new(m, f64::EPSILON, MAX_SWEEPS);
    let schur = attempt(m.clone()).or_else(|| {
        let n = m.nrows();
        let v = DVector::from_iterator(n, (0..n).map(|i| 1.0 + 0.37 * i as f64));
        let h = DMatrix::identity(n, n) - 2.0 * &v * v.transpose() / v.norm_squared();
        attempt(&h * m * &h)
    });
    let s = schur.ok_or_else(|| format!("the eigenvalues of a {0}x{0} matrix did not converge", m.nrows()))?;
    let mut ev: Vec<[f64; 2]> = s.complex_eigenvalues().iter().map(|c| [c.re, c.im]).collect();
    ev.sort_by(|a, b| b[0].hypot(b[1]).total_cmp(&a[0].hypot(a[1])).then(a[1].total_cmp(&b[1])));
    Ok(ev)
}

/// The gait `u* - K sat(z)` for the augmented deviation `z` (`sat` clips each entry to `Z_LIMIT` of its
/// scale), clipped to the gait bounds as the env's action bounds clip. `z` is the section deviation
/// (n entries) followed by the deviations of the gait in force and, optionally, of the one before it
/// (6 each).
pub fn feedback(u_star: &Gait, k: &DMatrix<f64>, z: &DVector<f64>) -> Gait {
    let n = if z.len() >= 3 + GAIT_MEMORY { z.len() - GAIT_MEMORY } else { z.len() - 6 };
    let sat = DVector::from_iterator(
        z.len(),
        z.iter().enumerate().map(|(i, v)| {
            let scale = if i < n { STATE_SCALE[i] } else { GAIT_SCALE[(i - n) % 6] };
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

/// `feedback` for inputs from outside: `z` has 3 or 4 section entries and 6 or 12 gait entries, `k` is
/// 6 rows of `z.len()`, every value finite.
pub fn checked_feedback(u_star: &[f64; 6], k: &[Vec<f64>], z: &[f64]) -> Result<Gait, SimError> {
    let m = z.len();
    let allowed = [3 + 6, 4 + 6, 3 + GAIT_MEMORY, 4 + GAIT_MEMORY];
    if !allowed.contains(&m) || k.len() != 6 || k.iter().any(|row| row.len() != m) {
        return Err(SimError::Config(format!(
            "stride_feedback: z has {m} entries (allowed: {allowed:?}) and K must be 6 rows of {m}; got {} rows of {:?}",
            k.len(),
            k.iter().map(Vec::len).collect::<Vec<_>>()
        )));
    }
    if let Some(v) = u_star.iter().chain(k.iter().flatten()).chain(z).find(|v| !v.is_finite()) {
        return Err(SimError::Config(format!("stride_feedback: every value must be finite, got {v}")));
    }
    let km = DMatrix::from_fn(6, m, |r, c| k[r][c]);
    Ok(feedback(&Gait::from_array(*u_star), &km, &DVector::from_column_slice(z)))
}

/// The augmented deviation z = (x - x*, u_prev - u*, u_before - u*).
pub fn deviation(x: &[f64], x_star: &[f64], u_prev: &Gait, u_before: &Gait, u_star: &Gait) -> DVector<f64> {
    let (p, b, s) = (u_prev.to_array(), u_before.to_array(), u_star.to_array());
    DVector::from_iterator(
        x.len() + GAIT_MEMORY,
        x.iter().zip(x_star).map(|(a, c)| a - c).chain((0..6).map(|i| p[i] - s[i])).chain((0..6).map(|i| b[i] - s[i])),
    )
}

/// Strides from the touchdown `x0` with the gait `u*` in force (since two boundaries back) under the
/// law `u_k = u* - K sat(z_k)` (`k = None`: open loop, `u_k = u*`); a stride whose touchdown has
/// another contact mode than the design's gets `u*` (the policy of rhex_gym.control does the same).
/// Returns the distance of each touchdown to `x*`, or the reason the run ended.
pub fn run_closed_loop(
    setup: &MapSetup,
    x_star: &[f64],
    k: Option<&DMatrix<f64>>,
    x0: &[f64],
    strides: usize,
) -> Result<Vec<f64>, RunEnd> {
    let n = x_star.len();
    let u_star = setup.gait;
    let (mut x, mut u_prev, mut u_before) = (x0.to_vec(), u_star, u_star);
    let mut err = Vec::with_capacity(strides);
    for _ in 0..strides {
        let u = match k {
            Some(k) if x.len() == n => feedback(&u_star, k, &deviation(&x, x_star, &u_prev, &u_before, &u_star)),
            _ => u_star,
        };
        let s = control_step_after(setup, &x, &u_before, &u_prev, &u)?;
        x = s.x;
        (u_before, u_prev) = (u_prev, u);
        err.push(if x.len() == n { super::map::distance(&x, x_star) } else { f64::INFINITY });
    }
    Ok(err)
}

/// Strides a run is followed for when it is judged recovered or not.
pub const BASIN_STRIDES: usize = 30;
/// A run has recovered when its last touchdown is this close to `x*`.
pub const RECOVERED_TOL: f64 = 1e-3;

/// Does the run from `x* + s direction` survive `BASIN_STRIDES` strides and end within
/// `RECOVERED_TOL` of `x*`?
pub fn recovers(setup: &MapSetup, x_star: &[f64], k: Option<&DMatrix<f64>>, direction: &[f64], s: f64) -> bool {
    let x0: Vec<f64> = x_star.iter().zip(direction).map(|(a, d)| a + s * d).collect();
    if x0[0] <= 0.0 {
        return false;
    }
    matches!(run_closed_loop(setup, x_star, k, &x0, BASIN_STRIDES), Ok(e) if e.last().is_some_and(|v| *v < RECOVERED_TOL))
}

/// The basin of one loop along a kick ray: recovery is not monotone in the kick's size (a larger kick
/// can land nearer the orbit), so a bisection alone can hinge on one borderline trial. This is the
/// scan and, inside its first failing interval, the bisection.
#[derive(Debug, Clone, Serialize)]
pub struct RayBasin {
    /// The kick sizes scanned (multiples of the direction): `step`, 2 `step`, ..., up to `s_max`.
    pub sizes: Vec<f64>,
    /// Whether the run from each recovers.
    pub recovered: Vec<bool>,
    /// The recovered sizes as closed intervals of scanned sizes (0, the orbit, included).
    pub intervals: Vec<[f64; 2]>,
    /// The largest size before the first failure, by bisection to `tol` inside the first failing scan
    /// interval (`s_max` if no scanned size fails).
    pub edge: f64,
    /// Every scanned size beyond the first failure fails too.
    pub monotone: bool,
}

/// `RayBasin` along `direction` on `(0, s_max]` in steps of `step`, the edge bisected to `tol`.
pub fn ray_basin(
    setup: &MapSetup,
    x_star: &[f64],
    k: Option<&DMatrix<f64>>,
    direction: &[f64],
    s_max: f64,
    step: f64,
    tol: f64,
) -> RayBasin {
    let count = (s_max / step - 1e-9).ceil().max(1.0) as usize;
    let sizes: Vec<f64> = (1..=count).map(|i| (i as f64 * step).min(s_max)).collect();
    let recovered: Vec<bool> = sizes.iter().map(|s| recovers(setup, x_star, k, direction, *s)).collect();
    let mut intervals: Vec<[f64; 2]> = Vec::new();
    let mut open: Option<[f64; 2]> = Some([0.0, 0.0]);
    for (s, ok) in sizes.iter().zip(&recovered) {
        match (ok, open.as_mut()) {
            (true, Some(iv)) => iv[1] = *s,
            (true, None) => open = Some([*s, *s]),
            (false, Some(_)) => intervals.extend(open.take()),
            (false, None) => {}
        }
    }
    intervals.extend(open);
    let first_fail = recovered.iter().position(|ok| !ok);
    let edge = match first_fail {
        None => s_max,
        Some(i) => {
            let (mut lo, mut hi) = (if i == 0 { 0.0 } else { sizes[i - 1] }, sizes[i]);
            while hi - lo > tol {
                let mid = 0.5 * (lo + hi);
                if recovers(setup, x_star, k, direction, mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        }
    };
    let monotone = first_fail.is_none_or(|i| recovered[i..].iter().all(|ok| !ok));
    RayBasin { sizes, recovered, intervals, edge, monotone }
}

/// The largest multiple `s` of the kick `direction` (added to `x*`) from which the run recovers
/// (`recovers`) before the first failure, by bisection on `[0, s_max]` to `tol` (one trial decides
/// each halving: `ray_basin` scans the ray as well).
pub fn basin_along(
    setup: &MapSetup,
    x_star: &[f64],
    k: Option<&DMatrix<f64>>,
    direction: &[f64],
    s_max: f64,
    tol: f64,
) -> f64 {
    let ok = |s: f64| recovers(setup, x_star, k, direction, s);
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

pub use crate::params::PAPER_KICK;
/// The design's basin scan along the paper's kick: sizes up to this multiple of it, in steps of
/// `BASIN_SCAN_STEP`, the first failure's edge bisected to `BASIN_TOL`.
pub const BASIN_MAX: f64 = 3.0;
pub const BASIN_SCAN_STEP: f64 = 0.1;
pub const BASIN_TOL: f64 = 0.01;

/// The basins of the open and the closed loop along one sign of the paper's kick.
#[derive(Debug, Clone, Serialize)]
pub struct KickBasin {
    pub direction: Vec<f64>,
    /// The edges (`RayBasin::edge`) of the open and the closed loop.
    pub open_loop: f64,
    pub closed_loop: f64,
    pub open_loop_scan: RayBasin,
    pub closed_loop_scan: RayBasin,
}

/// Branches of period-1 gaits over t_c from each seed and the library entry at each target speed
/// (`rhex-gym library --json`); a seed whose branch cannot be traced is listed with the reason.
#[derive(Debug, Clone, Serialize)]
pub struct GaitLibrary {
    pub branches: Vec<Branch>,
    pub entries: Vec<LibraryEntry>,
    pub failed_seeds: Vec<String>,
}

/// The speeds a library is asked for, m/s: (0, `LIBRARY_MAX_SPEED`].
pub const LIBRARY_MAX_SPEED: f64 = 20.0;
/// The t_c range a branch is followed over lies in [`LIBRARY_T_MIN`, `LIBRARY_T_MAX`] s.
pub const LIBRARY_T_MIN: f64 = 0.05;
pub const LIBRARY_T_MAX: f64 = 5.0;

/// The gait library at `speeds` from the branches over `t_lo..t_hi` from each seed preset.
pub fn gait_library(
    cfg: &Config,
    speeds: &[f64],
    seeds: &[String],
    t_lo: f64,
    t_hi: f64,
) -> Result<GaitLibrary, SimError> {
    for (i, v) in speeds.iter().enumerate() {
        check_range(&format!("speeds[{i}]"), *v, 0.0, LIBRARY_MAX_SPEED, true, false)?;
    }
    if !(t_lo.is_finite() && t_hi.is_finite() && LIBRARY_T_MIN <= t_lo && t_lo < t_hi && t_hi <= LIBRARY_T_MAX) {
        return Err(SimError::Config(format!(
            "t_range = ({t_lo}, {t_hi}) must satisfy {LIBRARY_T_MIN} <= lo < hi <= {LIBRARY_T_MAX} s"
        )));
    }
    let (mut branches, mut failed_seeds) = (Vec::new(), Vec::new());
    for s in seeds {
        match trace_branch(cfg, s, t_lo, t_hi) {
            Ok(b) => branches.push(b),
            Err(e) => failed_seeds.push(format!("{s}: {e}")),
        }
    }
    let entries = speeds.iter().map(|v| entry(cfg, &branches, *v)).collect();
    Ok(GaitLibrary { branches, entries, failed_seeds })
}

/// The linear design at a period-1 gait (`linear_design`), as `rhex-gym library` reports it.
#[derive(Debug, Clone, Serialize)]
pub struct LinearDesign {
    pub basin: Vec<KickBasin>,
    pub labels: Vec<&'static str>,
    pub x: Vec<f64>,
    pub gait: [f64; 6],
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B_prev2")]
    pub b_prev2: Vec<Vec<f64>>,
    #[serde(rename = "B_prev")]
    pub b_prev: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    pub precision: f64,
    pub controllability: Controllability,
    /// The gain on z = (x - x*, u_{k-1} - u*, u_{k-2} - u*): 6 rows of n + 12.
    #[serde(rename = "K")]
    pub k: Vec<Vec<f64>>,
    /// Eigenvalues of the augmented A - B K and A, largest magnitude first.
    pub closed_loop: Vec<[f64; 2]>,
    pub open_loop: Vec<[f64; 2]>,
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|r| m.row(r).iter().copied().collect()).collect()
}

/// Checks the design's weights: `q` has one per section coordinate, optionally followed by one per
/// field of the gait in force and optionally one per field of the gait before it (`GAIT_SCALE` units;
/// absent ones are 0), `r` one per gait field; all finite and >= 0, `r` > 0.
pub fn check_weights(n: usize, q: &[f64], r: &[f64]) -> Result<(), SimError> {
    if ![n, n + 6, n + GAIT_MEMORY].contains(&q.len()) || r.len() != 6 {
        return Err(SimError::Config(format!(
            "q has {} weights for a {n}-dimensional section state (allowed: {n}, {} with the gait in force, \
             {} with the gait before it) and r has {} for 6 gait fields",
            q.len(),
            n + 6,
            n + GAIT_MEMORY,
            r.len()
        )));
    }
    for (name, ws) in [("q", q), ("r", r)] {
        if let Some((i, w)) = ws.iter().enumerate().find(|(_, w)| !w.is_finite() || **w < 0.0) {
            return Err(SimError::Config(format!("{name}[{i}] = {w} is outside the allowed range [0, inf)")));
        }
    }
    if let Some(i) = r.iter().position(|w| *w == 0.0) {
        return Err(SimError::Config(format!(
            "r[{i}] = 0 is outside the allowed range (0, inf): every input weight must be > 0"
        )));
    }
    Ok(())
}

/// The linear design at the period-1 gait `gait` with touchdown state `x`: A, B_prev2, B_prev, B,
/// their precision, controllability, and with diagonal weights `q` and `r` (`check_weights`; state
/// weights in the section's units, gait weights in `GAIT_SCALE` units) the LQR gain K of the
/// augmented state and the closed loop it predicts. With `basin`, also the basins of the open and the
/// closed loop along both signs of the paper's kick (`ray_basin`: a few thousand strides more).
pub fn linear_design(
    cfg: &Config,
    x: &[f64],
    gait: &Gait,
    q: &[f64],
    r: &[f64],
    basin: bool,
) -> Result<LinearDesign, SimError> {
    gait.validate("gait")?;
    let setup = MapSetup { cfg: cfg.clone(), gait: *gait };
    setup.check_section(x)?;
    let n = x.len();
    check_weights(n, q, r)?;
    // A stride that fails is the integration's failure; a gain that cannot be designed is the inputs'.
    let lin =
        linearise(&setup, x).map_err(|e| SimError::Integration(format!("a perturbed stride failed ({})", e.name())))?;
    let labels = setup.labels(n);
    let ctrl = controllability(&lin, &labels);
    let (a, b) = lin.augmented();
    let mut qm = DMatrix::zeros(n + GAIT_MEMORY, n + GAIT_MEMORY);
    for (i, w) in q.iter().enumerate() {
        qm[(i, i)] = if i < n { *w } else { w / GAIT_SCALE[(i - n) % 6].powi(2) };
    }
    let rm = DMatrix::from_diagonal(&DVector::from_iterator(6, (0..6).map(|i| r[i] / GAIT_SCALE[i].powi(2))));
    let k = dlqr(&a, &b, &qm, &rm).map_err(SimError::Config)?;
    let basins = if !basin {
        Vec::new()
    } else {
        [-1.0, 1.0]
            .iter()
            .map(|sign| {
                let mut d: Vec<f64> = PAPER_KICK.iter().map(|v| v * sign).collect();
                d.resize(n, 0.0);
                let scan = |k| ray_basin(&setup, x, k, &d, BASIN_MAX, BASIN_SCAN_STEP, BASIN_TOL);
                let (open, closed) = (scan(None), scan(Some(&k)));
                KickBasin {
                    direction: d.clone(),
                    open_loop: open.edge,
                    closed_loop: closed.edge,
                    open_loop_scan: open,
                    closed_loop_scan: closed,
                }
            })
            .collect()
    };
    Ok(LinearDesign {
        basin: basins,
        labels,
        x: x.to_vec(),
        gait: gait.to_array(),
        a: rows(&lin.a),
        b_prev2: rows(&lin.b_prev2),
        b_prev: rows(&lin.b_prev),
        b: rows(&lin.b),
        precision: lin.precision,
        controllability: ctrl,
        k: rows(&k),
        closed_loop: closed_loop(&a, &b, &k).map_err(SimError::Integration)?,
        open_loop: spectrum(&a).map_err(SimError::Integration)?,
    })
}
