//! The clock of Sec. 2.1 (Fig. 4): a piecewise-linear, monotone reference angle for each tripod.
//!
//! Each tripod's reference is a sequence of linear segments: a recirculation sweep followed by a slow
//! (stance) sweep of `phi_s` in `t_s`, placed by `phi_o` as `SweepConvention` reads it (centred on
//! `-phi_o` by default). Angles are unwrapped (they grow by 2 pi per cycle). A tripod takes the most
//! recently commanded parameters at the start of its recirculation, and the recirculation runs from
//! where the last slow sweep ended to the new slow sweep's start angle: the reference stays continuous
//! and every slow sweep is exactly as commanded. The start of tripod 1's
//! recirculation is the stride boundary.

use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::params::{Gait, SweepConvention};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SegmentKind {
    Recirculation,
    SlowSweep,
}

/// One linear piece of a tripod's reference: angle `a0` at `t0` to `a1` at `t1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    pub kind: SegmentKind,
    pub t0: f64,
    pub t1: f64,
    pub a0: f64,
    pub a1: f64,
}

impl Segment {
    pub fn angle(&self, t: f64) -> f64 {
        self.angle_and_rate(t).0
    }
    /// The angle at `t` and the rate, with the rate's division done once (the PD law needs both).
    pub fn angle_and_rate(&self, t: f64) -> (f64, f64) {
        let rate = self.rate();
        (self.a0 + rate * (t - self.t0), rate)
    }
    pub fn rate(&self) -> f64 {
        (self.a1 - self.a0) / (self.t1 - self.t0)
    }
}

/// What happened at a clock corner.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Corner {
    /// Tripod 1 started its recirculation: a stride boundary.
    pub stride_boundary: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The parameters the next recirculation of each tripod will take.
    pub commanded: Gait,
    /// The parameters of each tripod's current cycle (clock and PD gains).
    pub active: [Gait; 2],
    pub seg: [Segment; 2],
    /// Start of tripod 1's slow sweep in its current cycle; tripod 2's slow sweeps are timed from it.
    sweep_start_1: f64,
    /// How `phi_o` places the slow sweep (`[plant] phi_o_positive`, `sweep_anchor`).
    #[serde(default)]
    pub convention: SweepConvention,
}

/// The shortest recirculation, as a fraction of `t_c - t_s`, when tripod 2 re-times after a change of
/// `t_c` (it keeps the leg's recirculation speed bounded).
const MIN_RECIRCULATION_FRACTION: f64 = 0.25;

impl Clock {
    /// The clock for constant parameters at time `t`, with tripod 1's cycle `k` on
    /// `[origin + k t_c, origin + (k+1) t_c)` (recirculation first) and tripod 2 half a period later.
    pub fn new(gait: Gait, t: f64, origin: f64) -> Clock {
        Clock::with_convention(gait, t, origin, SweepConvention::default())
    }

    /// As `new`, with `phi_o` read by `convention`.
    pub fn with_convention(gait: Gait, t: f64, origin: f64, convention: SweepConvention) -> Clock {
        let start = convention.sweep_start(&gait);
        let seg = [0, 1].map(|j| {
            steady_segment(&gait, start, t - origin - 0.5 * j as f64 * gait.t_c, origin + 0.5 * j as f64 * gait.t_c)
        });
        let sweep_start_1 = match seg[0].kind {
            SegmentKind::SlowSweep => seg[0].t0,
            SegmentKind::Recirculation => seg[0].t1,
        };
        Clock { commanded: gait, active: [gait; 2], seg, sweep_start_1, convention }
    }

    /// Reference angle of tripod `j` at `t` (unwrapped), eq. (4)'s phi_r.
    pub fn angle(&self, j: usize, t: f64) -> f64 {
        self.seg[j].angle(t)
    }

    pub fn rate(&self, j: usize) -> f64 {
        self.seg[j].rate()
    }

    /// Tripod `j`'s reference angle at `t` and its rate (eq. 8's phi_r and phi_r dot).
    pub fn reference(&self, j: usize, t: f64) -> (f64, f64) {
        self.seg[j].angle_and_rate(t)
    }

    /// The next corner of either tripod's reference.
    pub fn next_corner(&self) -> f64 {
        self.seg[0].t1.min(self.seg[1].t1)
    }

    /// Touchdown time relative to the start of tripod 1's nearest slow sweep (the stride map's `tau`).
    pub fn phase_1(&self, t: f64) -> f64 {
        match self.seg[0].kind {
            SegmentKind::SlowSweep => t - self.seg[0].t0,
            SegmentKind::Recirculation => t - self.seg[0].t1,
        }
    }

    /// Shifts the clock by `dt` (a clock perturbation): the reference at `t` becomes the old one at
    /// `t - dt`, continued along the current segments.
    pub fn shift(&mut self, dt: f64) {
        for s in self.seg.iter_mut() {
            s.t0 += dt;
            s.t1 += dt;
        }
        self.sweep_start_1 += dt;
    }

    /// The clock's invariants at time `t` (for a state restored from bytes): every gait inside the
    /// gait limits, each segment one of its gait's (a slow sweep lasts `t_s` and sweeps `phi_s`), and
    /// every segment and tripod 1's sweep start within `reach` seconds of `t`. Errors name the field
    /// under `path` (`sim.clock`).
    pub fn check_invariants(&self, path: &str, t: f64, reach: f64) -> Result<()> {
        let invalid = |m: String| Err(SimError::Config(m));
        self.commanded.validate(&format!("{path}.commanded"))?;
        for j in 0..2 {
            let g = self.active[j];
            g.validate(&format!("{path}.active[{j}]"))?;
            let s = self.seg[j];
            let f = format!("{path}.seg[{j}]");
            let finite = [s.t0, s.t1, s.a0, s.a1].iter().all(|v| v.is_finite());
            if !(finite && s.t1 > s.t0 && s.a1 >= s.a0) {
                return invalid(format!("{f} = {s:?} must run forward in time and angle"));
            }
            let (dt, da) = (s.t1 - s.t0, s.a1 - s.a0);
            let ok = match s.kind {
                SegmentKind::SlowSweep => {
                    (dt - g.t_s()).abs() <= 1e-9 * (1.0 + s.t0.abs())
                        && (da - g.phi_s).abs() <= 1e-9 * (1.0 + s.a0.abs())
                }
                // A recirculation runs to the first copy of the next sweep's start angle above its own.
                SegmentKind::Recirculation => dt <= reach && da <= TAU * (1.0 + 1e-12),
            };
            if !ok {
                return invalid(format!(
                    "{f} = {s:?} is not a segment of {path}.active[{j}] (a slow sweep lasts t_s and sweeps phi_s)"
                ));
            }
            if s.t1 < t - reach || s.t0 > t + reach {
                return invalid(format!("{f} = {s:?} is more than {reach} s from sim.t = {t}"));
            }
        }
        if (self.sweep_start_1 - t).abs() > reach {
            return invalid(format!(
                "{path}.sweep_start_1 = {} is more than {reach} s from sim.t = {t}",
                self.sweep_start_1
            ));
        }
        Ok(())
    }

    /// Moves on every segment that ends at or before `t` (called exactly at corners).
    pub fn roll(&mut self, t: f64) -> Corner {
        let mut corner = Corner::default();
        for j in 0..2 {
            while self.seg[j].t1 <= t {
                let s = self.seg[j];
                self.seg[j] = match s.kind {
                    SegmentKind::SlowSweep => {
                        if j == 0 {
                            corner.stride_boundary = true;
                        }
                        self.recirculation(j, s.t1, s.a1)
                    }
                    SegmentKind::Recirculation => {
                        let g = self.active[j];
                        Segment {
                            kind: SegmentKind::SlowSweep,
                            t0: s.t1,
                            t1: s.t1 + g.t_s(),
                            a0: s.a1,
                            a1: s.a1 + g.phi_s,
                        }
                    }
                };
            }
        }
        corner
    }

    /// Plans tripod `j`'s recirculation from `(t, angle)` with the commanded parameters.
    fn recirculation(&mut self, j: usize, t: f64, angle: f64) -> Segment {
        let g = self.commanded;
        self.active[j] = g;
        let nominal = g.t_c - g.t_s();
        let t1 = if j == 0 {
            self.sweep_start_1 = t + nominal;
            t + nominal
        } else {
            // Tripod 2's slow sweeps start half a period after tripod 1's.
            let anchor = self.sweep_start_1 + 0.5 * g.t_c;
            let n = ((t + nominal - anchor) / g.t_c).round();
            (anchor + n * g.t_c).max(t + MIN_RECIRCULATION_FRACTION * nominal)
        };
        // The first copy of the new slow sweep's start angle above the current angle.
        let base = self.convention.sweep_start(&g);
        let mut a1 = base + TAU * ((angle - base) / TAU).ceil();
        if a1 <= angle {
            a1 += TAU;
        }
        Segment { kind: SegmentKind::Recirculation, t0: t, t1, a0: angle, a1 }
    }
}

/// The segment of a steady clock that contains local time `u` (tripod time minus its origin); the slow
/// sweep starts at angle `start` (plus whole turns).
fn steady_segment(g: &Gait, sweep_start: f64, u: f64, origin: f64) -> Segment {
    let k = (u / g.t_c).floor();
    let tau = u - k * g.t_c;
    let start = origin + k * g.t_c;
    let recirc = g.t_c - g.t_s();
    let lo = sweep_start + TAU * k;
    if tau < recirc {
        Segment { kind: SegmentKind::Recirculation, t0: start, t1: start + recirc, a0: lo - TAU + g.phi_s, a1: lo }
    } else {
        Segment { kind: SegmentKind::SlowSweep, t0: start + recirc, t1: start + g.t_c, a0: lo, a1: lo + g.phi_s }
    }
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    // The clock's angle gains a turn a stride, so `phi_r - phi` is rarely in range. The floor is taken
    // by truncation (one instruction; `f64::floor` is a libm call on the baseline x86-64 target, and
    // `rem_euclid` a slow software fmod: 8-13% of a stride's time).
    let q = (a + PI) * (1.0 / TAU);
    let mut k = q as i64 as f64;
    if k > q {
        k -= 1.0;
    }
    let w = a - TAU * k;
    if w <= -PI {
        w + TAU
    } else if w > PI {
        w - TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::preset;

    #[test]
    fn wrap_angle_is_the_remainder_in_the_half_open_range() {
        let mut a = -4000.0;
        while a < 4000.0 {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            let k = (a - w) / TAU;
            assert!((k - k.round()).abs() < 1e-9, "{a} -> {w}: not a whole number of turns");
            a += 0.37;
        }
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(0.25), 0.25);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!(wrap_angle(f64::NAN).is_nan());
    }

    fn run(clock: &mut Clock, t_end: f64, mut f: impl FnMut(&Clock, f64)) {
        let mut t: f64 = 0.0;
        while t < t_end {
            let tn = (t + 1e-3).min(clock.next_corner());
            f(clock, tn);
            t = tn;
            clock.roll(t);
        }
    }

    #[test]
    fn steady_clock_period_sweep_and_continuity() {
        for name in ["jogging", "slow_walking", "running"] {
            let g = preset(name).unwrap().gait;
            let mut c = Clock::new(g, 0.0, 0.0);
            assert_eq!(c.seg[0].kind, SegmentKind::Recirculation);
            let start = c.convention.sweep_start(&g);
            assert!((c.angle(0, 0.0) - (start + g.phi_s - TAU)).abs() < 1e-12);
            let mut last = [c.angle(0, 0.0), c.angle(1, 0.0)];
            run(&mut c, 5.0, |c, t| {
                for j in 0..2 {
                    let a = c.angle(j, t);
                    assert!(a >= last[j] - 1e-12, "monotone");
                    assert!((a - last[j]).abs() < 0.1, "continuous");
                    last[j] = a;
                    // Period t_c and the half-period offset, from the closed form.
                    let closed = Clock::new(g, t - 1e-9, 0.0);
                    assert!((wrap_angle(closed.angle(j, t - 1e-9) - a)).abs() < 1e-6);
                }
                if c.seg[0].kind == SegmentKind::SlowSweep {
                    assert!((c.seg[0].a1 - c.seg[0].a0 - g.phi_s).abs() < 1e-12);
                    assert!((c.seg[0].t1 - c.seg[0].t0 - g.t_s()).abs() < 1e-12);
                    assert!((wrap_angle(c.seg[0].a0) - start).abs() < 1e-12);
                }
            });
            let c1 = Clock::new(g, 0.3, 0.0);
            let c2 = Clock::new(g, 0.3 + g.t_c, 0.0);
            assert!((c2.angle(0, 0.3 + g.t_c) - c1.angle(0, 0.3) - TAU).abs() < 1e-9);
            let c3 = Clock::new(g, 0.3 + 0.5 * g.t_c, 0.0);
            assert!((c3.angle(1, 0.3 + 0.5 * g.t_c) - c1.angle(0, 0.3)).abs() < 1e-9);
        }
    }

    #[test]
    fn parameter_change_keeps_the_reference_continuous_and_sweeps_exact() {
        let a = preset("slow_walking").unwrap().gait;
        let b = preset("running").unwrap().gait;
        let mut c = Clock::new(a, 0.0, 0.0);
        let mut last = [c.angle(0, 0.0), c.angle(1, 0.0)];
        let mut t: f64 = 0.0;
        let mut boundaries = 0;
        while t < 6.0 {
            let tn = (t + 1e-3).min(c.next_corner());
            for j in 0..2 {
                let x = c.angle(j, tn);
                assert!(x >= last[j] && x - last[j] < 0.1);
                last[j] = x;
            }
            t = tn;
            if c.roll(t).stride_boundary {
                boundaries += 1;
                c.commanded = if boundaries % 2 == 0 { a } else { b };
            }
            for j in 0..2 {
                if c.seg[j].kind == SegmentKind::SlowSweep && c.seg[j].t0 == t {
                    let g = c.active[j];
                    assert!((c.seg[j].a1 - c.seg[j].a0 - g.phi_s).abs() < 1e-12);
                    assert!((wrap_angle(c.seg[j].a0) - c.convention.sweep_start(&g)).abs() < 1e-9);
                }
            }
        }
        assert!(boundaries > 4);
    }
}
