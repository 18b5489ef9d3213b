//! Flight in closed form: with no tripod in stance the COM moves on a parabola and the flight legs
//! follow the clock (eq. 4), which is linear on a segment, so each tripod's foot-height guard
//! `z(t) - zeta_0 cos(phi_r(t))` (eq. 13) is a closed-form function of time. Touchdown is its first root,
//! found without integrating (no right-hand-side evaluations).

use super::{Sim, Termination, ROOT_MAX_ITER, ROOT_TIME_TOL};
use crate::integrator::State;
use crate::params::TouchdownRule;

/// A guard searched for arming (after a liftoff below the ground) must rise this far above zero, m:
/// a foot at the ground to rounding (a second tripod at the same fixed angle) is not armed by noise.
pub(super) const ARM_MARGIN: f64 = 1e-10;

/// Rounding radius of a tread's corner for the root search's curvature bound, m (see
/// `flight_guard_curvature`).
const CORNER_RADIUS: f64 = 2e-5;
/// Longest step over which a guard is searched with one curvature bound, s (`adaptive.rs`'s `H_MAX`).
const MAX_STEP: f64 = 0.02;

/// The ballistic state `s` seconds after `x` (the energy quadratures do not change in flight).
pub(super) fn ballistic(x: &State, gravity: f64, s: f64) -> State {
    let mut out = *x;
    out[0] = x[0] + x[2] * s;
    out[1] = x[1] + (x[3] - 0.5 * gravity * s) * s;
    out[3] = x[3] - gravity * s;
    out
}

/// The first `s` in `(0, span]` with `f(s) <= 0`, given `f(0) = f0 > 0` and `|f''| <= curvature`.
///
/// The grid is adapted so that `f` provably stays positive between grid points (a function with
/// `|f''| <= M` lies above its chord minus `M h^2 / 8`), so a root is never skipped however often the
/// guard turns (a leg sweeping through vertical); a sign change is refined by Illinois iteration to
/// `ROOT_TIME_TOL`. Returns the far side of the root (where `f <= 0`).
pub(super) fn first_root(f: impl Fn(f64) -> f64, f0: f64, curvature: f64, span: f64) -> Option<f64> {
    let (mut a, mut fa) = (0.0, f0);
    let mut h = span;
    for _ in 0..4 * ROOT_MAX_ITER {
        if a >= span {
            return None;
        }
        let b = (a + h).min(span);
        let fb = f(b);
        if fb <= 0.0 {
            return Some(illinois(&f, a, fa, b, fb));
        }
        if fa.min(fb) - 0.125 * curvature * (b - a) * (b - a) > 0.0 || b - a <= ROOT_TIME_TOL {
            a = b;
            fa = fb;
            h *= 2.0;
        } else {
            h *= 0.5;
        }
    }
    // Only a guard grazing zero over a long stretch gets here; it has not crossed.
    None
}

/// Illinois (modified regula falsi) on a bracket with `fa > 0 >= fb`; returns the far side.
pub(super) fn illinois(f: &impl Fn(f64) -> f64, mut a: f64, mut fa: f64, mut b: f64, mut fb: f64) -> f64 {
    let mut side = 0i8;
    for _ in 0..ROOT_MAX_ITER {
        if b - a <= ROOT_TIME_TOL {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if fc > 0.0 {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
    }
    b
}

/// What ends a flight segment early.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FlightEvent {
    Touchdown(usize),
    /// The guard of a tripod that lifted off below the ground becomes positive: it is armed from here.
    Arm(usize),
    Fall,
}

impl Sim {
    /// Tripod `j`'s flight guard `s` seconds after the current point, on the current clock segment: the
    /// foot's clearance from the ground on the parabola.
    fn flight_guard_at(&self, j: usize, s: f64) -> f64 {
        let z = self.x[1] + (self.x[3] - 0.5 * self.robot.gravity * s) * s;
        self.foot_clearance(self.flight_angle(j, self.t + s), self.x[0] + self.x[2] * s, z)
    }

    /// The COM's clearance above the fall height `s` seconds after `x0`, on the parabola (off flat
    /// ground searched with gravity as its curvature: a COM that passes a tread's corner within the fall
    /// height only briefly may go unseen here; the state check after the segment sees a lasting one).
    fn fall_guard_at(&self, x0: &State, s: f64) -> f64 {
        let z = x0[1] + (x0[3] - 0.5 * self.robot.gravity * s) * s - self.plant.min_height;
        if self.terrain.is_flat() {
            return z;
        }
        self.terrain.clearance(x0[0] + x0[2] * s, z)
    }

    /// Bound on the flight guard's second derivative: gravity plus the foot's centripetal term.
    ///
    /// Off flat ground the guard is a minimum over treads of `max(vertical gap, horizontal gaps)`. Its
    /// horizontal parts have the horizontal acceleration plus the same centripetal term as second
    /// derivative: zero in flight; in stance steps (`adaptive.rs`, which passes its bound on the
    /// vertical acceleration) assumed no larger than the vertical one (true for the leg angles of this
    /// model up to the tangential hip force; the stepper's factor 2 covers it). The `max` makes a kink
    /// at a tread's corner that no curvature bounds: a foot that clips a corner dips below zero and back
    /// within a short time. The bound therefore adds `v^2 / CORNER_RADIUS` (v bounding the foot's speed),
    /// the curvature of a corner rounded to that radius, so that the root search refines near the ground
    /// enough to catch a clip deeper than about `8 CORNER_RADIUS`.
    pub(super) fn flight_guard_curvature(&self, j: usize, accel_z: f64) -> f64 {
        let w = match self.plant.touchdown {
            TouchdownRule::Clock => self.clock.rate(j),
            TouchdownRule::FixedAngle => 0.0,
        };
        let l = self.robot.leg_length;
        let m = accel_z + l * w * w;
        if !self.terrain.has_corners() {
            return m;
        }
        // The COM speed may grow within a step by its acceleration over the longest step.
        let v = self.x[2].hypot(self.x[3]) + l * w.abs() + MAX_STEP * accel_z + 0.5;
        m + v * v / CORNER_RADIUS
    }

    /// Advances in flight, exactly, to `target` or to the first event before it. Returns true if
    /// tripod 1 touched down.
    pub(super) fn flight_segment(&mut self, target: f64) -> bool {
        let (t0, x0) = (self.t, self.x);
        let span = target - t0;
        let g = self.robot.gravity;
        let mut first: Option<(f64, FlightEvent)> = None;
        let mut consider = |s: Option<f64>, e: FlightEvent| {
            if let Some(s) = s {
                if first.is_none_or(|(b, _)| s < b) {
                    first = Some((s, e));
                }
            }
        };
        for j in 0..2 {
            let turn_ok = self.plant.touchdown == TouchdownRule::Clock || self.td_turn == j;
            if !turn_ok {
                continue;
            }
            let m = self.flight_guard_curvature(j, g);
            let g0 = self.flight_guard_at(j, 0.0);
            self.counters.guard_evals += 1;
            if !self.contact[j].armed() && g0 > ARM_MARGIN {
                self.contact[j].arm();
            }
            if self.contact[j].armed() {
                if g0 > 0.0 {
                    consider(first_root(|s| self.flight_guard_at(j, s), g0, m, span), FlightEvent::Touchdown(j));
                }
            } else {
                let up = first_root(|s| ARM_MARGIN - self.flight_guard_at(j, s), ARM_MARGIN - g0, m, span);
                consider(up, FlightEvent::Arm(j));
            }
        }
        let h0 = self.fall_guard_at(&x0, 0.0);
        consider(first_root(|s| self.fall_guard_at(&x0, s), h0, g, span), FlightEvent::Fall);
        let s_end = first.map_or(span, |(s, _)| s);
        self.pass_ticks(t0 + s_end, |t| ballistic(&x0, g, t - t0));
        self.accumulate_mode_time(s_end);
        self.t = if s_end >= span { target } else { t0 + s_end };
        // At the root's own `s` (not `self.t - t0`, which rounds): the guard here is the one the root
        // finder saw, on its far side.
        self.x = ballistic(&x0, g, s_end);
        let mut td1 = false;
        match first {
            None => {
                self.refresh_guards();
            }
            Some((_, FlightEvent::Arm(j))) => {
                // The far side of the root, where the foot is at or just above the ground.
                if self.flight_guard_at(j, 0.0) > 0.0 {
                    self.contact[j].arm();
                }
                self.refresh_guards();
            }
            Some((_, FlightEvent::Touchdown(j))) => {
                td1 = self.switch(j);
                self.check_storm();
                self.check_state();
                self.refresh_guards();
                td1 |= self.settle_jumps();
            }
            Some((_, FlightEvent::Fall)) => {
                if self.status.is_none() {
                    self.status = Some(Termination::Fall);
                }
            }
        }
        td1
    }
}
