//! The error-controlled stepper (`integrator = "dop853"`, the default, or `"dopri5"`): an embedded
//! Dormand-Prince pair in stance, closed-form flight, ticks sampled from the dense output.
//!
//! Steps never straddle a known discontinuity of the right-hand side: they end on clock corners (the
//! reference rate jumps), on ticks under `zero_order_hold` (the held voltage changes) and on eq. (9)'s
//! saturation kink, located on the dense output (of the step just short of it, continued past its end,
//! or of a step across it, which is then redone up to it). Contact events are
//! located on the dense output to `ROOT_TIME_TOL`; a flight tripod's foot-height guard is searched
//! on a grid fine enough for its curvature, so a foot that dips below the ground and back inside one
//! step is not missed. After every event, corner and sampled voltage the first-same-as-last stage is
//! stale and is recomputed.

use super::flight::{first_root, illinois, ARM_MARGIN};
use super::{Contact, Sim, Stop, StopAt, Termination, NG, ROOT_TIME_TOL};
use crate::integrator::{State, DIM};
use crate::ode::dop853::Dop853;
use crate::ode::dopri5::Dopri5;
use crate::ode::{Crossing, DenseStep, Method, Tolerances};
use crate::params::{Integrator, PdMode, TouchdownRule};

/// Longest `dopri5` step, s. It keeps a step short against the stance dynamics (the leg's spring
/// period is 0.1-0.3 s), so that a liftoff guard cannot cross zero and return inside one step unseen.
/// `Control::fit` halves a proposal between `H_MAX / 2` and `H_MAX`, so smooth stance steps settle near
/// 0.01 s. Measured (issue 12): a plain cap at 0.02 s saves 14% of the evaluations at jogging but moves the
/// map error at rtol 1e-10 from 2e-12 to 4e-10, and the finite-difference Jacobians of the analysis
/// (tests/control.rs, 1e-6 on the eigenvalues) see that noise; the halving stays.
const H_MAX: f64 = 0.02;
/// Passes of the stepping loop without progress in time or an event before it is taken for a bug.
const MAX_STALLED_PASSES: u32 = 10_000;
/// Re-steps allowed to converge on one saturation kink.
const KINK_ITER: usize = 8;
/// Safety factor on the stages' largest vertical acceleration when bounding a guard's curvature.
const CURVATURE_SAFETY: f64 = 2.0;
/// How far past a step aimed short of a kink its dense output is continued to find the kink, as a
/// fraction of the step (the aim is 2% short, `ode::KINK_SHORT_FIRST`).
const KINK_LOOKAHEAD: f64 = 0.1;

/// The root of `f` in `[a, b]`, where it changes sign from `fa` to `fb` either way (saturation margins
/// cross both ways): Illinois on the side that starts positive; returns the far side.
fn crossing_root(f: &impl Fn(f64) -> f64, a: f64, fa: f64, b: f64, fb: f64) -> f64 {
    if fa > 0.0 {
        illinois(f, a, fa, b, fb)
    } else {
        illinois(&|s| -f(s), a, -fa, b, -fb)
    }
}

/// What a contact guard does at its root inside a stance step.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Root {
    Fire(f64),
    Arm(f64),
}

impl Root {
    fn s(self) -> f64 {
        match self {
            Root::Fire(s) | Root::Arm(s) => s,
        }
    }
}

impl Sim {
    fn tolerances(&self) -> Tolerances {
        Tolerances { rtol: self.plant.rtol, atol: self.plant.atol, h_max: H_MAX }
    }

    /// Counts steps of this stride; past `plant.max_steps_per_stride` the stride ends as `step_budget`.
    fn count_step(&mut self, n: u64) {
        let n = u32::try_from(n).unwrap_or(u32::MAX);
        self.steps_in_stride = self.steps_in_stride.saturating_add(n);
        if self.steps_in_stride > self.plant.max_steps_per_stride && self.status.is_none() {
            self.status = Some(Termination::StepBudget);
        }
    }

    /// Time of tick `n` (ticks at `anchor + n / control_rate`).
    pub(super) fn tick_time(&self, n: u64) -> f64 {
        self.anchor + n as f64 / self.plant.control_rate
    }

    /// Counts every tick strictly before `t_new` and records its sample from `state_at`.
    pub(super) fn pass_ticks(&mut self, t_new: f64, state_at: impl Fn(f64) -> State) {
        loop {
            let tk = self.tick_time(self.next_sub);
            if tk >= t_new {
                break;
            }
            self.next_sub += 1;
            self.counters.ticks += 1;
            if self.record.is_some() {
                let x = state_at(tk);
                self.push_sample_at(tk, &x);
            }
        }
    }

    /// Ticks at the current point, after its events and corner: a held voltage is sampled here.
    fn ticks_here(&mut self) -> bool {
        let mut td1 = false;
        while self.tick_time(self.next_sub) <= self.t {
            self.next_sub += 1;
            self.counters.ticks += 1;
            if self.plant.pd_mode == PdMode::ZeroOrderHold {
                self.sample_voltages();
                self.fsal = None;
                td1 |= self.settle_jumps();
            }
            self.push_sample();
        }
        td1
    }

    /// Advances to `t_end` or to the first requested stop, whichever comes first.
    pub(super) fn advance_adaptive(&mut self, t_end: f64, stop: StopAt) -> Stop {
        match self.plant.integrator {
            Integrator::Dopri5 => self.advance_with::<Dopri5>(t_end, stop),
            _ => self.advance_with::<Dop853>(t_end, stop),
        }
    }

    fn advance_with<M: Method>(&mut self, t_end: f64, stop: StopAt) -> Stop {
        // The caller may have changed the state or the clock since the last step.
        self.fsal = None;
        self.kink_target = None;
        let mut stalled = 0;
        loop {
            if let Some(term) = self.status {
                return Stop::Terminated(term);
            }
            // Every pass moves time on or handles an event (whose storms `check_storm` ends); passes that do
            // neither would be a bug in the stepping, which ends this env alone rather than spinning.
            stalled += 1;
            if stalled > MAX_STALLED_PASSES {
                self.status = Some(Termination::Internal);
                continue;
            }
            if self.t >= t_end {
                return Stop::Time;
            }
            let corner = self.clock.next_corner();
            let mut target = t_end.min(corner);
            if self.plant.pd_mode == PdMode::ZeroOrderHold {
                target = target.min(self.tick_time(self.next_sub));
            }
            match self.kink_target {
                Some((tk, _)) if tk > self.t => target = target.min(tk),
                _ => self.kink_target = None,
            }
            let (t_before, events_before) = (self.t, self.events_in_stride);
            let mut td1 = if self.contact.iter().any(|c| c.in_stance()) {
                self.stance_step::<M>(target)
            } else {
                self.flight_segment(target)
            };
            if self.status.is_none() && self.t >= corner {
                self.fsal = None;
                self.kink_target = None;
                match self.at_corner(stop, td1) {
                    Ok(jumped) => td1 |= jumped,
                    Err(s) => return s,
                }
            }
            td1 |= self.ticks_here();
            if self.t > t_before || self.events_in_stride != events_before {
                stalled = 0;
            }
            self.check_state();
            if td1 && stop.touchdown_1 {
                return Stop::Touchdown1;
            }
        }
    }

    /// The first root in the step of switching function `k` (which crossed), on the dense output.
    fn root_on_step<S: DenseStep>(&self, k: usize, st: &S, g_end: f64) -> f64 {
        let t0 = st.t0();
        let f = |s: f64| self.switching_value(k, t0 + s, &st.at(t0 + s));
        crossing_root(&f, 0.0, self.guard[k], st.h(), g_end)
    }

    /// The saturation margin of eq. (9) that changed sign over a (rejected) step, if one did (the one whose
    /// secant puts its root first). `ode::controlled` retries the step up to the kink.
    fn kink_crossing<S: DenseStep>(&self, st: &S) -> Option<Crossing> {
        (2..NG)
            .filter_map(|k| {
                let (g0, g1) = (self.guard[k], self.switching_value(k, st.t1(), st.x1()));
                ((g0 > 0.0) != (g1 > 0.0)).then_some(Crossing { which: k, g0, g1 })
            })
            .min_by(|a, b| (a.g0 / (a.g0 - a.g1)).total_cmp(&(b.g0 / (b.g0 - b.g1))))
    }

    /// Tripod `j`'s contact root inside the step, if any (the dense output is built only when the
    /// guard's end values and curvature bound leave room for one).
    fn contact_root<S: DenseStep>(&mut self, j: usize, st: &mut S, g_end: f64) -> Option<Root> {
        let turn_ok = self.plant.touchdown == TouchdownRule::Clock || self.contact[j].in_stance() || self.td_turn == j;
        if !turn_ok {
            return None;
        }
        let g0 = self.guard[j];
        let h = st.h();
        match self.contact[j] {
            Contact::Stance { armed, .. } => {
                if !(armed && g0 > 0.0 && g_end <= 0.0) {
                    return None;
                }
                self.counters.rhs_evals += st.prepare(&*self);
                Some(Root::Fire(self.root_on_step(j, st, g_end)))
            }
            Contact::Flight { armed } => {
                let m = self.flight_guard_curvature(j, CURVATURE_SAFETY * st.max_accel_z());
                let dip = 0.125 * m * h * h;
                let may_fire = armed && g0 > 0.0 && g0.min(g_end) - dip <= 0.0;
                let may_arm = !armed && g0.max(g_end) + dip >= ARM_MARGIN;
                if !(may_fire || may_arm) {
                    return None;
                }
                self.counters.rhs_evals += st.prepare(&*self);
                let t0 = st.t0();
                let f = |s: f64| self.guard_value(j, t0 + s, &st.at(t0 + s));
                if may_fire {
                    first_root(f, g0, m, h).map(Root::Fire)
                } else {
                    first_root(|s| ARM_MARGIN - f(s), (ARM_MARGIN - g0).max(f64::MIN_POSITIVE), m, h).map(Root::Arm)
                }
            }
        }
    }

    /// After a step aimed short of a kink (`Stats::kink_ahead`): the kink's time and margin on the step's
    /// dense output continued past its end, where the right-hand side is still on the step's branch.
    fn kink_ahead<S: DenseStep>(&mut self, st: &mut S, g_end: &[f64; NG]) -> Option<(f64, usize)> {
        self.counters.rhs_evals += st.prepare(&*self);
        let (t0, h) = (st.t0(), st.h());
        let far = h * (1.0 + KINK_LOOKAHEAD);
        (2..NG)
            .filter_map(|k| {
                let f = |s: f64| self.switching_value(k, t0 + s, &st.extrapolated(t0 + s));
                let (g0, g_far) = (g_end[k], f(far));
                if (g0 > 0.0) == (g_far > 0.0) {
                    return None;
                }
                let s = crossing_root(&f, h, g0, far, g_far);
                (t0 + s > st.t1()).then_some((t0 + s, k))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// One accepted step in stance towards `target` (a corner, tick, `t_end` or a kink found ahead), cut
    /// at the first contact event. Returns true if tripod 1 touched down.
    fn stance_step<M: Method>(&mut self, target: f64) -> bool {
        let (t0, x0) = (self.t, self.x);
        if target <= t0 {
            return false;
        }
        let k1 = match self.fsal.take() {
            Some(k) => k,
            None => {
                let mut k = [0.0; DIM];
                self.rhs(t0, &x0, &mut k);
                self.counters.rhs_evals += 1;
                k
            }
        };
        let at_kink = self.kink_target.take().filter(|&(tk, _)| tk == target);
        let tol = self.tolerances();
        let mut ctl = self.ctl;
        let (mut st, stats) = M::step(&*self, &mut ctl, &tol, t0, &x0, &k1, target - t0, |st| self.kink_crossing(st));
        self.ctl = ctl;
        self.counters.rhs_evals += stats.evals;
        self.counters.rejected_steps += stats.rejected;
        self.counters.steps += 1;
        self.count_step(1 + stats.rejected);
        let mut reached = st.h() >= target - t0;
        let mut g_end = self.guards(st.t1(), st.x1());
        // Eq. (9)'s kink: the stages beyond it saw the other branch, so the step is redone up to it.
        let mut kinked = None;
        for _ in 0..KINK_ITER {
            let crossed = [2, 3].map(|k| self.crossed(k, self.guard[k], g_end[k]));
            if !(crossed[0] || crossed[1]) {
                break;
            }
            self.counters.rhs_evals += st.prepare(&*self);
            let (k_first, kink) = (2..NG)
                .filter(|&k| crossed[k - 2])
                .map(|k| (k, self.root_on_step(k, &st, g_end[k])))
                .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
            if st.h() - kink <= ROOT_TIME_TOL {
                break;
            }
            kinked = Some(k_first);
            let (re, stats) = M::step_exact(&*self, t0, &x0, &k1, kink);
            self.counters.rhs_evals += stats.evals;
            self.counters.steps += 1;
            self.count_step(1);
            st = re;
            reached = false;
            g_end = self.guards(st.t1(), st.x1());
        }
        // A re-step to a located kink ends on it up to the root's tolerance; where rounding left the margin
        // on the near side, it is taken as crossed, or the next step would re-step again by 1e-11 s.
        // So does a step that lands on a kink found ahead.
        let landed = at_kink.filter(|_| reached && kinked.is_none()).map(|(_, k)| k);
        if let Some(k) = kinked.or(landed) {
            if !self.crossed(k, self.guard[k], g_end[k]) {
                g_end[k] = if self.guard[k] > 0.0 { 0.0 } else { f64::MIN_POSITIVE };
            }
        }
        if at_kink.is_some() && !reached && kinked.is_none() {
            self.kink_target = at_kink; // not there yet
        }
        let roots = [self.contact_root(0, &mut st, g_end[0]), self.contact_root(1, &mut st, g_end[1])];
        let first = roots.iter().flatten().map(|r| r.s()).fold(f64::INFINITY, f64::min);
        let ticks_inside = self.record.is_some() && self.tick_time(self.next_sub) < st.t1();
        if ticks_inside {
            self.counters.rhs_evals += st.prepare(&*self);
        }
        if first.is_finite() && first < st.h() {
            // A contact event inside the step: continue from the located state on the dense output.
            let t_ev = t0 + first;
            let x_ev = st.at(t_ev);
            self.pass_ticks(t_ev, |t| st.at(t));
            self.accumulate_mode_time(first);
            self.t = t_ev;
            self.x = x_ev;
        } else {
            self.pass_ticks(st.t1(), |t| st.at(t));
            self.accumulate_mode_time(st.h());
            self.t = if reached { target } else { st.t1() };
            self.x = *st.x1();
        }
        self.count_stretched();
        if !first.is_finite() {
            self.guard = g_end;
            self.check_state();
            self.arm_positive_guards();
            // Unless a corner, tick or t_end comes next, the right-hand side is unchanged here.
            if !reached {
                self.fsal = Some(*st.k_end());
                if stats.kink_ahead && kinked.is_none() {
                    self.kink_target = self.kink_ahead(&mut st, &g_end);
                }
            }
            return false;
        }
        // A contact event changes the right-hand side: a kink found ahead no longer stands.
        self.kink_target = None;
        let (t, x) = (self.t, self.x);
        let g_ev = self.guards(t, &x);
        let mut td1 = false;
        for j in 0..2 {
            match roots[j] {
                Some(Root::Fire(s)) if s <= first + ROOT_TIME_TOL && g_ev[j] <= 0.0 => td1 |= self.switch(j),
                Some(Root::Arm(s)) if s <= first + ROOT_TIME_TOL && g_ev[j] > 0.0 => self.contact[j].arm(),
                _ => {}
            }
        }
        self.check_storm();
        self.check_state();
        self.refresh_guards();
        td1 |= self.settle_jumps();
        td1
    }
}
