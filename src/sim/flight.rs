//! Flight in closed form: with no tripod in stance the COM moves on a parabola and the flight legs
//! follow the clock (eq. 4), which is linear on a segment, so each tripod's foot-height guard
//! `z(t) - zeta_0 cos(phi_r(t))` (eq. 13) is a closed-form function of time. Touchdown is its first root,
//! found without integrating (no right-hand-side evaluations).

use super::{Sim, Termination, ROOT_MAX_ITER, ROOT_TIME_TOL};
use crate::integrator::State;
use crate::params::TouchdownRule;
use crate::terrain::Terrain;

/// A guard searched for arming (after a liftoff below the ground) must rise this far above zero, m:
/// a foot at the ground to rounding (a second tripod at the same fixed angle) is not armed by noise.
pub(super) const ARM_MARGIN: f64 = 1e-10;

/// Horizontal padding of the riser look-up in `keeps_sign`, m: a riser closer than this to the point's
/// reach counts as within it (so that the guard equals its vertical gap wherever it is near zero).
const RISER_PAD: f64 = 1e-9;

/// The ballistic state `s` seconds after `x` (the energy quadratures do not change in flight).
pub(super) fn ballistic(x: &State, gravity: f64, s: f64) -> State {
    let mut out = *x;
    out[0] = x[0] + x[2] * s;
    out[1] = x[1] + (x[3] - 0.5 * gravity * s) * s;
    out[3] = x[3] - gravity * s;
    out
}

/// What a guard may do over a stretch, for `keeps_sign`: the guard is the clearance of a point (a
/// flight foot, or the COM shifted down by the fall height) from the ground.
#[derive(Debug, Clone, Copy)]
pub(super) struct GuardBounds {
    /// Bound on |u''| for the smooth part `u` of the guard: the vertical gap to the tread under the
    /// point (on flat ground, the whole guard).
    pub curvature: f64,
    /// Bound on |y''| of the point's horizontal position.
    pub accel_y: f64,
    /// Bound on `max(|y'|, |z'|)` of the point: the clearance is 1-Lipschitz in the max-norm (a min of
    /// maxima of coordinate differences), so this bounds |g'| whatever its kinks.
    pub speed: f64,
}

/// One probe of a guard: its value and the horizontal position of the point it measures.
pub(super) type Probe = (f64, f64);

/// Does the guard keep the sign of `ga, gb > 0` over a stretch of `h` between two probes?
///
/// Away from risers (no riser within the point's horizontal reach over the stretch, `accel_y` bounding
/// how far it bends away from its chord) the clearance is `min(u, R)` with `u` the smooth vertical gap
/// to the tread under the point and `R >= ` the horizontal distance to a riser `> 0`, so it keeps its
/// sign where `u` provably does: `u` lies above its chord minus `curvature h^2 / 8`. With a riser in
/// reach the clearance has kinks at the tread's corner that no curvature bounds (a foot that clips a
/// corner dips below zero and back within microseconds); there its Lipschitz bound decides: two cones
/// of slope `speed` from the ends meet above zero. The same test proves `ARM_MARGIN - g` keeps its
/// sign (the arming search), by the same two bounds.
pub(super) fn keeps_sign(terrain: &Terrain, b: &GuardBounds, (ga, ya): Probe, (gb, yb): Probe, h: f64) -> bool {
    if !(ga > 0.0 && gb > 0.0) {
        return false;
    }
    let bend = 0.125 * b.accel_y * h * h + RISER_PAD;
    if terrain.has_riser_within(ya.min(yb) - bend, ya.max(yb) + bend) {
        ga + gb - b.speed * h > 0.0
    } else {
        ga.min(gb) - 0.125 * b.curvature * h * h > 0.0 || above_parabola(ga, gb, b.curvature, h)
    }
}

/// Is `g > 0` on a stretch of `h` with `g(0) = ga > 0`, `g(h) = gb > 0` and `g'' <= m`? `g` lies above
/// its chord minus the parabola `m t (h - t) / 2`, whose minimum is exact (sharper than the chord's
/// `min(ga, gb) - m h^2 / 8`, so a stretch ending just short of a root is proven clear in one probe).
fn above_parabola(ga: f64, gb: f64, m: f64, h: f64) -> bool {
    let slope = (gb - ga) / h;
    let t = 0.5 * h - slope / m;
    if !(m > 0.0 && t > 0.0 && t < h) {
        return true; // the minimum is at an end
    }
    ga + slope * t - 0.5 * m * t * (h - t) > 0.0
}

/// What the first-root search found over its span.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Search {
    /// The guard reaches zero here (the far side of the root).
    Root(f64),
    /// No root in the span.
    Clear,
    /// No root up to here, and the search's budget is spent: the caller ends its step here and searches
    /// again from this point (a search never gives up silently).
    Until(f64),
}

/// The first `s` in `(0, span]` with `g(s) <= 0`, given `g(0) > 0` (`p0`), probing `f(s) = (g, y)`.
///
/// The grid is adapted so that `g` provably stays positive between grid points (`proven`, mostly
/// `keeps_sign`), so a root is never skipped however often the guard turns (a leg sweeping through
/// vertical) or whatever corner the point passes. A probe at or below zero brackets a root, refined
/// by Illinois iteration to `ROOT_TIME_TOL`; a bracket may hold several roots (a foot that clips a
/// corner and lands later), so the stretch up to the refined root's near side is then proven clear the
/// same way, and an earlier root found there replaces it. A stretch shorter than `ROOT_TIME_TOL` is
/// passed unproven (a clip shorter than the event tolerance). After `4 ROOT_MAX_ITER` probes without a
/// conclusion it returns how far the guard is proven positive.
pub(super) fn first_root(
    f: impl Fn(f64) -> Probe,
    p0: Probe,
    span: f64,
    proven: impl Fn(Probe, Probe, f64) -> bool,
) -> Search {
    let g = |s: f64| f(s).0;
    let (mut a, mut pa) = (0.0, p0);
    let mut h = span;
    // A root found so far (its far side), and the near side's probe: clear up to `end`, it is the first.
    let mut root: Option<f64> = None;
    let (mut end, mut p_end) = (span, None);
    for _ in 0..4 * ROOT_MAX_ITER {
        if a >= end {
            return root.map_or(Search::Clear, Search::Root);
        }
        let b = (a + h).min(end);
        let pb = match p_end {
            Some(p) if b == end => p,
            _ => f(b),
        };
        if pb.0 <= 0.0 {
            let (near, far) = illinois_bracket(&g, a, pa.0, b, pb.0);
            root = Some(far);
            if near <= a {
                return Search::Root(far);
            }
            (end, p_end) = (near, Some(f(near)));
            h = near - a;
            continue;
        }
        if proven(pa, pb, b - a) || b - a <= ROOT_TIME_TOL {
            a = b;
            pa = pb;
            h *= 2.0;
        } else {
            h *= 0.5;
        }
    }
    if a >= end {
        root.map_or(Search::Clear, Search::Root)
    } else {
        Search::Until(a)
    }
}

/// Illinois (modified regula falsi) on a bracket with `fa > 0 >= fb`; returns the far side.
pub(crate) fn illinois(f: &impl Fn(f64) -> f64, a: f64, fa: f64, b: f64, fb: f64) -> f64 {
    illinois_bracket(f, a, fa, b, fb).1
}

/// Illinois on a bracket with `fa > 0 >= fb`: the final bracket `(near, far)`, `f(near) > 0 >= f(far)`.
fn illinois_bracket(f: &impl Fn(f64) -> f64, mut a: f64, mut fa: f64, mut b: f64, mut fb: f64) -> (f64, f64) {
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
    (a, b)
}

/// What ends a flight segment early.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FlightEvent {
    Touchdown(usize),
    /// The guard of a tripod that lifted off below the ground becomes positive: it is armed from here.
    Arm(usize),
    Fall,
    /// A search spent its budget (`Search::Until`): the segment ends here and the next one searches on.
    Resume,
}

impl Sim {
    /// Tripod `j`'s flight foot, fore-aft, at `(t, x)`, m.
    pub(super) fn flight_foot_y(&self, j: usize, t: f64, x: &State) -> f64 {
        x[0] - self.robot.leg_length * self.flight_angle(j, t).sin()
    }

    /// Tripod `j`'s flight guard `s` seconds after the current point, on the current clock segment: the
    /// foot's clearance from the ground on the parabola, and the foot's fore-aft position.
    fn flight_guard_at(&self, j: usize, s: f64) -> Probe {
        let z = self.x[1] + (self.x[3] - 0.5 * self.robot.gravity * s) * s;
        let (phi, y) = (self.flight_angle(j, self.t + s), self.x[0] + self.x[2] * s);
        (self.foot_clearance(phi, y, z), y - self.robot.leg_length * phi.sin())
    }

    /// The COM's clearance above the fall height `s` seconds after `x0`, on the parabola, and the COM's
    /// fore-aft position.
    fn fall_guard_at(&self, x0: &State, s: f64) -> Probe {
        let y = x0[0] + x0[2] * s;
        let z = x0[1] + (x0[3] - 0.5 * self.robot.gravity * s) * s;
        (self.fall_clearance(y, z), y)
    }

    /// The flight leg's angular rate on the current clock segment (0 under a fixed touchdown angle).
    fn flight_leg_rate(&self, j: usize) -> f64 {
        match self.plant.touchdown {
            TouchdownRule::Clock => self.clock.rate(j),
            TouchdownRule::FixedAngle => 0.0,
        }
    }

    /// Bounds on tripod `j`'s flight guard over a step (`keeps_sign`), given bounds on the COM's
    /// acceleration (each component) and speed (max-norm) over it: the foot adds the leg's centripetal
    /// term `l w^2` to both accelerations and `l |w|` to the speed. In flight the COM's acceleration is
    /// gravity alone (horizontal 0); in stance steps (`adaptive.rs`, which passes its bound on the
    /// vertical acceleration for both components) the horizontal one is assumed no larger than the
    /// vertical (true for the leg angles of this model up to the tangential hip force; the stepper's
    /// factor 2 covers it).
    pub(super) fn flight_foot_bounds(&self, j: usize, accel_y: f64, accel_z: f64, speed: f64) -> GuardBounds {
        let (l, w) = (self.robot.leg_length, self.flight_leg_rate(j));
        GuardBounds { curvature: accel_z + l * w * w, accel_y: accel_y + l * w * w, speed: speed + l * w.abs() }
    }

    /// Advances in flight, exactly, to `target` or to the first event before it. Returns true if
    /// tripod 1 touched down.
    pub(super) fn flight_segment(&mut self, target: f64) -> bool {
        let (t0, x0) = (self.t, self.x);
        let span = target - t0;
        let g = self.robot.gravity;
        // The COM's speed over the segment, max-norm: |vz| is largest at one of its ends.
        let speed = x0[2].abs().max(x0[3].abs()).max((x0[3] - g * span).abs());
        let mut first: Option<(f64, FlightEvent)> = None;
        let mut consider = |found: Search, e: FlightEvent| {
            let (s, e) = match found {
                Search::Root(s) => (s, e),
                Search::Until(s) => (s, FlightEvent::Resume),
                Search::Clear => return,
            };
            if first.is_none_or(|(b, _)| s < b) {
                first = Some((s, e));
            }
        };
        let terrain = &self.terrain;
        for j in 0..2 {
            let turn_ok = self.plant.touchdown == TouchdownRule::Clock || self.td_turn == j;
            if !turn_ok {
                continue;
            }
            let bounds = self.flight_foot_bounds(j, 0.0, g, speed);
            let p0 = self.flight_guard_at(j, 0.0);
            self.counters.guard_evals += 1;
            if !self.contact[j].armed() && p0.0 > ARM_MARGIN {
                self.contact[j].arm();
            }
            if self.contact[j].armed() {
                if p0.0 > 0.0 {
                    let proven = |a, b, h| keeps_sign(terrain, &bounds, a, b, h);
                    let found = first_root(|s| self.flight_guard_at(j, s), p0, span, proven);
                    consider(found, FlightEvent::Touchdown(j));
                }
            } else {
                let up = |s: f64| {
                    let (v, y) = self.flight_guard_at(j, s);
                    (ARM_MARGIN - v, y)
                };
                let proven = |a, b, h| keeps_sign(terrain, &bounds, a, b, h);
                consider(first_root(up, (ARM_MARGIN - p0.0, p0.1), span, proven), FlightEvent::Arm(j));
            }
        }
        // The COM's fall guard: the vertical gap to the tread under it on the parabola (curvature g,
        // no horizontal acceleration), with a riser in reach its Lipschitz bound.
        let fall = GuardBounds { curvature: g, accel_y: 0.0, speed };
        let p0 = self.fall_guard_at(&x0, 0.0);
        let proven = |a, b, h| keeps_sign(terrain, &fall, a, b, h);
        consider(first_root(|s| self.fall_guard_at(&x0, s), p0, span, proven), FlightEvent::Fall);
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
            Some((_, FlightEvent::Resume)) => {
                // A search that did not conclude: the segment counts as a step of this stride, so an
                // endless graze ends the stride as `step_budget` rather than spinning.
                self.count_step(1);
                self.refresh_guards();
            }
            Some((_, FlightEvent::Arm(j))) => {
                // The far side of the root, where the foot is at or just above the ground.
                if self.flight_guard_at(j, 0.0).0 > 0.0 {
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
