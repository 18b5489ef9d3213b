//! Error-controlled embedded Runge-Kutta pairs with dense output, in the shape of the `ode-solvers`
//! crate: a system with an in-place right-hand side, steppers that propose the next step size, and
//! counters. Dormand-Prince 5(4) (`dopri5`) and 8(5,3) (`dop853`), after Hairer, Norsett & Wanner,
//! *Solving ODEs I*, Sec. II.4-II.6 and their `DOPRI5`/`DOP853` codes.
//!
//! Written here rather than taken from a crate: the hybrid plant needs steps that end exactly on known
//! discontinuities (clock corners), re-steps to a located kink, the stale-FSAL rule after every event,
//! guards evaluated on a lazily built dense output, and no allocation per step; `ode-solvers` offers a
//! stop hook at step ends but no step-end constraint or event location, so the loop would have been
//! rewritten around it anyway.

use crate::integrator::DIM;

pub mod dop853;
pub mod dopri5;

/// A system `x' = f(t, x)` on `N` components (the point plant's 7 by default) with the derivative
/// written into the caller's buffer.
pub trait System<const N: usize = DIM> {
    /// The right-hand side reads only `x[..READS]`; the components after them are quadratures, whose
    /// stage values the steppers need not form (3 of the plant's 7 components).
    const READS: usize = N;
    /// The first `NORM` components are error-controlled (`Tolerances`; the point plant's `[y, z, vy,
    /// vz]`). `dop853` reads it; `dopri5` runs on the point plant only and keeps `NORM_DIM`.
    const NORM: usize = NORM_DIM;
    fn rhs(&self, t: f64, x: &[f64; N], dx: &mut [f64; N]);
}

/// Error tolerances. Only the mechanical state `[y, z, vy, vz]` is error-controlled: the energy
/// quadratures are integrals along it and inherit its accuracy, and `y` is scaled like `z` (a length
/// on the leg's scale) so that the tolerance does not loosen as the robot walks away from the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
    /// Longest step, s.
    pub h_max: f64,
    /// A proposal between `h_max / 2` and `h_max` is halved as at a step-end constraint (`Control::fit`);
    /// otherwise smooth steps run up to `h_max`.
    pub halve_at_cap: bool,
}

impl Tolerances {
    /// Scale of component `i` of the error-controlled state between `x0` and `x1`.
    #[inline]
    pub fn scale<const N: usize>(&self, i: usize, x0: &[f64; N], x1: &[f64; N]) -> f64 {
        let j = if i == 0 { 1 } else { i };
        self.atol + self.rtol * x0[j].abs().max(x1[j].abs())
    }
}

/// Error-controlled components (see `Tolerances`).
pub const NORM_DIM: usize = 4;

/// Step-size controller state carried from step to step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Controller {
    /// Proposed size of the next step, s.
    pub h: f64,
    /// Previous accepted error norm (the PI controller's memory).
    pub err_old: f64,
}

impl Default for Controller {
    fn default() -> Self {
        Controller { h: 1e-3, err_old: 1e-4 }
    }
}

/// Statistics of one call.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    pub evals: u64,
    pub rejected: u64,
    /// The accepted step was a retry aimed short of a kink (see `controlled`): the kink is just ahead.
    pub kink_ahead: bool,
}

/// An accepted step: its end, the FSAL stage, and a dense output built on demand (on `N` components,
/// the point plant's 7 by default).
pub trait DenseStep<const N: usize = DIM>: Copy {
    fn t0(&self) -> f64;
    fn h(&self) -> f64;
    fn x1(&self) -> &[f64; N];
    /// `f(t0 + h, x1)`: the first stage of the next step while the right-hand side is unchanged.
    fn k_end(&self) -> &[f64; N];
    /// Largest |z''| over the stages, m/s^2 (bounds the curvature of a foot-height guard).
    fn max_accel_z(&self) -> f64;
    /// States inside the step at no extra evaluation, with their times as fractions of the step (stage
    /// states for `dop853`, the dense output for `dopri5`): where a guard that dips below zero and back
    /// inside a step is looked for (`sim::adaptive`, a stance tripod's liftoff guard).
    fn probes(&self) -> [(f64, [f64; N]); 4];
    /// The companion of `probes`: vertical acceleration `f(t, x)[3]` at each probe when the
    /// stepper evaluated the right-hand side there (`dop853`'s stages), so a guard that is a function of it
    /// costs nothing to probe.
    fn probe_accel_z(&self) -> Option<[(f64, f64); 4]>;
    /// Builds the dense output (extra stages for `dop853`); returns the evaluations it took.
    fn prepare<S: System<N> + ?Sized>(&mut self, sys: &S) -> u64;
    /// The dense output at `t` in `[t0, t0 + h]` (after `prepare`).
    fn at(&self, t: f64) -> [f64; N];
    /// The dense output's polynomial continued past the step's end (after `prepare`); close to the end
    /// it is as accurate as inside, while the right-hand side stays on its branch.
    fn extrapolated(&self, t: f64) -> [f64; N];
    fn t1(&self) -> f64 {
        self.t0() + self.h()
    }
}

/// An embedded pair: one accepted step under the controller, or one step of a given size (on `N`
/// components, the point plant's 7 by default).
pub trait Method<const N: usize = DIM> {
    type Step: DenseStep<N>;
    /// One accepted step from `(t, x)` (with `k1 = f(t, x)`) of at most `h_max`. `kink(step)` says which
    /// switching function of the right-hand side changed sign over a rejected attempt, if one did (see
    /// `controlled`).
    #[allow(clippy::too_many_arguments)]
    fn step<S: System<N> + ?Sized, K: Fn(&Self::Step) -> Option<Crossing>>(
        sys: &S,
        ctl: &mut Controller,
        tol: &Tolerances,
        t: f64,
        x: &[f64; N],
        k1: &[f64; N],
        h_max: f64,
        kink: K,
    ) -> (Self::Step, Stats);
    /// One step of exactly `h` without error control (a re-step to a point inside an accepted step).
    fn step_exact<S: System<N> + ?Sized>(sys: &S, t: f64, x: &[f64; N], k1: &[f64; N], h: f64) -> (Self::Step, Stats);
}

/// The shared controller: PI step-size control (Hairer's), landing on the step-end constraint.
pub(crate) struct Control {
    pub order: f64,
    pub safety: f64,
    pub beta: f64,
    pub fac_min: f64,
    pub fac_max: f64,
}

pub(crate) const MAX_REJECTS: usize = 60;

impl Control {
    /// Step size to try first, given the proposal `h` and the constraint `limit`: land on the
    /// constraint, and split what is left in two rather than leave a sliver.
    pub fn fit(h: f64, limit: f64) -> f64 {
        if h >= limit {
            limit
        } else if h > 0.5 * limit {
            0.5 * limit
        } else {
            h
        }
    }

    /// Updates the controller after accepting a step of `hs` (proposed `h`) with error norm `err`.
    pub fn accept(&self, ctl: &mut Controller, h: f64, hs: f64, err: f64, rejected: bool) {
        let e = 1.0 / self.order - self.beta * 0.75;
        let err = err.max(1e-300);
        // DOP853's exponent 1/8 by three square roots (a powf costs several of them).
        let fac11 = if e == 0.125 { err.sqrt().sqrt().sqrt() } else { err.powf(e) };
        let mut fac = if self.beta == 0.0 { fac11 } else { fac11 / ctl.err_old.powf(self.beta) };
        fac = (fac / self.safety).clamp(1.0 / self.fac_max, 1.0 / self.fac_min);
        let mut h_new = hs / fac;
        if rejected {
            h_new = h_new.min(hs);
        }
        // A step cut short by the constraint says how long the next may be only if its error was large
        // enough to be measured (its growth factor is not the cap's); otherwise the proposal stands.
        ctl.h = if hs >= h {
            h_new
        } else if fac > 1.0 / self.fac_max {
            h.min(h_new)
        } else {
            h
        };
        ctl.err_old = err.max(1e-4);
    }

    /// The next size to try after rejecting a step of `hs` with error norm `err`.
    pub fn reject(&self, hs: f64, err: f64) -> f64 {
        let fac = if err.is_finite() {
            (err.powf(1.0 / self.order) / self.safety).min(1.0 / self.fac_min)
        } else {
            1.0 / self.fac_min
        };
        hs / fac
    }
}

/// A switching function of the right-hand side that changed sign over an attempted step: `g0` at its
/// start, `g1` at its end (`which` tells the functions apart).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    pub which: usize,
    pub g0: f64,
    pub g1: f64,
}

/// Where to retry after a rejected attempt of `hs` across a kink: the secant through the two nearest
/// ends past the kink when an earlier attempt crossed the same function (both on the far branch, so the
/// estimate improves faster than the secant from the start), otherwise the secant from the step's start.
///
/// The retry aims short of the estimate by about its error (`KINK_SHORT_FIRST`, `KINK_SHORT_FAR`), so that
/// it is a smooth step, accepted, whose dense output then finds the kink just ahead (`Stats::kink_ahead`):
/// an estimate from the ends of steps across the kink is off by their error, and a retry that ends past
/// the kink has to be redone up to it.
fn kink_retry(c: Crossing, hs: f64, far: Option<(usize, f64, f64)>) -> Option<f64> {
    let from_start = KINK_SHORT_FIRST * hs * c.g0 / (c.g0 - c.g1);
    let s = match far {
        Some((w, s_f, g_f)) if w == c.which && s_f > hs && g_f != c.g1 => {
            let s = KINK_SHORT_FAR * (hs - c.g1 * (s_f - hs) / (g_f - c.g1));
            if s > 0.0 && s < hs {
                s
            } else {
                from_start
            }
        }
        _ => from_start,
    };
    (s > 0.0 && s < hs).then_some(s)
}

/// Fraction of the first kink estimate (the secant from the step's start) that a retry aims at: that
/// estimate was off by 0.6% at the jogging corner (issue 12).
pub(crate) const KINK_SHORT_FIRST: f64 = 0.98;
/// Fraction of a far-side secant estimate that a retry aims at (off by 3e-5 of the step at jogging).
const KINK_SHORT_FAR: f64 = 0.9999;

/// The accept/reject loop the pairs share: `attempt(hs)` takes one step of `hs` (costing `evals`
/// evaluations) and returns it with its error norm.
///
/// A rejected attempt across a kink of the right-hand side (`kink` says which switching function
/// crossed, with its values at the attempt's ends) is retried just short of the kink rather than shrunk
/// by the error: the error estimate of a step over a kink says nothing about the step size the smooth
/// branches allow, and shrinking by it took a cascade of rejections down to a step of 1e-5 s after each
/// clock corner (eq. 9's saturation, issue 12). The retries' ends past the kink are remembered, so that
/// the next estimate is a secant on the far branch (`kink_retry`); an accepted retry says so
/// (`Stats::kink_ahead`), and the caller finds the kink on its dense output.
pub(crate) fn controlled<St>(
    control: &Control,
    ctl: &mut Controller,
    tol: &Tolerances,
    h_max: f64,
    evals: u64,
    mut attempt: impl FnMut(f64) -> (St, f64),
    kink: impl Fn(&St) -> Option<Crossing>,
) -> (St, Stats) {
    let mut stats = Stats::default();
    // The cap takes part in `fit`'s halving like a constraint does: smooth steps settle near
    // `tol.h_max / 2` (see `params::ANALYSIS_MAX_STEP`).
    let limit = h_max.min(tol.h_max);
    let mut h = ctl.h.min(tol.h_max);
    let mut rejected = false;
    let mut far: Option<(usize, f64, f64)> = None;
    let mut aimed = false;
    // Without the halving at the cap, only a real constraint (a step end nearer than the cap) is fitted.
    let fit = |h: f64| if tol.halve_at_cap || h_max <= tol.h_max { Control::fit(h, limit) } else { h };
    for _ in 0..MAX_REJECTS {
        let hs = fit(h);
        let (st, err) = attempt(hs);
        stats.evals += evals;
        if err <= 1.0 {
            control.accept(ctl, h, hs, err, rejected);
            stats.kink_ahead = aimed && hs == h;
            return (st, stats);
        }
        stats.rejected += 1;
        rejected = true;
        let retry = kink(&st).and_then(|c| {
            let r = kink_retry(c, hs, far);
            far = Some((c.which, hs, c.g1));
            r
        });
        aimed = retry.is_some();
        h = retry.unwrap_or_else(|| control.reject(hs, err));
    }
    // Tolerance unattainable (a non-finite state): the caller's state checks end the run.
    let (st, _) = attempt(fit(h));
    stats.evals += evals;
    (st, stats)
}
