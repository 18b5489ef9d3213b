//! The steppers. Fixed: one Runge-Kutta step per grid point, events located by re-stepping to the
//! root. Adaptive (`dopri5`): error-controlled steps in stance that end on clock corners and at eq. (9)'s
//! located saturation kinks, events located on the dense output, flight in closed form; ticks are
//! sampled from the dense output.

use super::{Sim, Stop, StopAt, NG, ROOT_MAX_ITER, ROOT_TIME_TOL};
use crate::clock::SegmentKind;
use crate::integrator::{self, State, DIM};
use crate::params::PdMode;

impl Sim {
    /// At a clock corner (the current point): stops before rolling when asked to (a tripod-1 touchdown
    /// here, or a stride boundary, so that a gait commanded now is the one tripod 1's recirculation
    /// takes), else rolls the clock and fires the guards that jumped. Returns whether tripod 1 touched
    /// down, or the stop.
    pub(super) fn at_corner(&mut self, stop: StopAt, td1: bool) -> Result<bool, Stop> {
        let at_boundary = self.clock.seg[0].kind == SegmentKind::SlowSweep && self.clock.seg[0].t1 <= self.t;
        if td1 && stop.touchdown_1 {
            return Err(Stop::Touchdown1);
        }
        if at_boundary && stop.stride_boundary && !self.paused_at_boundary {
            self.paused_at_boundary = true;
            return Err(Stop::StrideBoundary);
        }
        self.paused_at_boundary = false;
        if self.clock.roll(self.t).stride_boundary {
            self.events_in_stride = 0;
            self.steps_in_stride = 0;
        }
        Ok(self.settle_jumps())
    }

    pub(super) fn grid_time(&self, n: u64) -> f64 {
        self.anchor + n as f64 / (self.plant.control_rate * self.plant.substeps as f64)
    }

    pub(super) fn step(&mut self, h: f64, k1: &State) -> State {
        let m = self.plant.integrator;
        self.counters.rhs_evals += integrator::stages(m) as u64 - 1;
        let (t, x) = (self.t, self.x);
        let me = &*self;
        let mut f = |tt: f64, xx: &State, dd: &mut State| me.rhs(tt, xx, dd);
        integrator::step(m, &mut f, t, &x, h, Some(k1))
    }

    /// Finds the earliest root in `(0, h]` of a switching function that crossed, by Illinois
    /// iteration on re-stepped trial states (so the event time is that of the integrator's own
    /// solution). Returns the step to the root, on the far side of it.
    pub(super) fn locate(&mut self, h: f64, k1: &State, g_end: [f64; NG], crossed: [bool; NG]) -> f64 {
        let mut best = h;
        for j in 0..NG {
            if !crossed[j] {
                continue;
            }
            let (mut a, mut fa, mut b, mut fb) = (0.0, self.guard[j], h, g_end[j]);
            let positive_start = fa > 0.0;
            let mut side = 0i8;
            for _ in 0..ROOT_MAX_ITER {
                if b - a <= ROOT_TIME_TOL || a >= best {
                    break;
                }
                let mut c = (a * fb - b * fa) / (fb - fa);
                if !(c > a && c < b) {
                    c = 0.5 * (a + b);
                }
                let xc = self.step(c, k1);
                let gc = self.switching_value(j, self.t + c, &xc);
                self.counters.guard_evals += 1;
                if (gc > 0.0) == positive_start {
                    a = c;
                    fa = gc;
                    if side == 1 {
                        fb *= 0.5;
                    }
                    side = 1;
                } else {
                    b = c;
                    fb = gc;
                    if side == -1 {
                        fa *= 0.5;
                    }
                    side = -1;
                }
            }
            best = best.min(b);
        }
        best
    }

    /// Fixed steps: one Runge-Kutta step per grid point (`substeps` per tick), split at clock corners
    /// and at located events.
    pub(super) fn advance_fixed(&mut self, t_end: f64, stop: StopAt) -> Stop {
        let per_tick = self.plant.substeps as u64;
        loop {
            if let Some(term) = self.status {
                return Stop::Terminated(term);
            }
            if self.t >= t_end {
                return Stop::Time;
            }
            let sub_t = self.grid_time(self.next_sub);
            let corner = self.clock.next_corner();
            let target = t_end.min(sub_t).min(corner);
            let h = target - self.t;
            let mut td1 = false;
            if h > 0.0 {
                let mut k1 = [0.0; DIM];
                self.rhs(self.t, &self.x, &mut k1);
                self.counters.rhs_evals += 1;
                let x_new = self.step(h, &k1);
                let g_end = self.guards(target, &x_new);
                let crossed = [0, 1, 2, 3].map(|k| self.crossed(k, self.guard[k], g_end[k]));
                self.counters.steps += 1;
                if crossed.iter().any(|&c| c) {
                    let h_ev = self.locate(h, &k1, g_end, crossed);
                    let x_ev = if h_ev == h { x_new } else { self.step(h_ev, &k1) };
                    self.accumulate_mode_time(h_ev);
                    self.t += h_ev;
                    if h_ev == h {
                        self.t = target;
                    }
                    self.x = x_ev;
                    let g_ev = self.guards(self.t, &x_ev);
                    for j in 0..2 {
                        if crossed[j] && g_ev[j] <= 0.0 {
                            td1 |= self.switch(j);
                        }
                    }
                    self.check_storm();
                    self.check_state();
                    self.refresh_guards();
                    td1 |= self.settle_jumps();
                    if self.t < target {
                        if td1 && stop.touchdown_1 {
                            return Stop::Touchdown1;
                        }
                        continue;
                    }
                } else {
                    self.accumulate_mode_time(h);
                    self.t = target;
                    self.x = x_new;
                    self.count_stretched();
                    self.guard = g_end;
                    self.check_state();
                    // The guards at this point are g_end: only arming is left to do.
                    self.arm_positive_guards();
                }
            }
            if target >= corner {
                match self.at_corner(stop, td1) {
                    Ok(jumped) => td1 |= jumped,
                    Err(s) => return s,
                }
            }
            if target >= sub_t {
                self.next_sub += 1;
                if (self.next_sub - 1).is_multiple_of(per_tick) {
                    self.counters.ticks += 1;
                    if self.plant.pd_mode == PdMode::ZeroOrderHold {
                        self.sample_voltages();
                        td1 |= self.settle_jumps();
                    }
                    self.push_sample();
                }
            }
            self.check_state();
            if td1 && stop.touchdown_1 {
                return Stop::Touchdown1;
            }
        }
    }
}
