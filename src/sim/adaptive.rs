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

use super::flight::{first_root, illinois, keeps_sign, GuardBounds, Probe, Search, ARM_MARGIN};
use super::{Contact, Sim, Stop, StopAt, Termination, NG, ROOT_TIME_TOL};
use crate::integrator::{State, DIM};
use crate::ode::dop853::Dop853;
use crate::ode::dopri5::Dopri5;
use crate::ode::{Crossing, DenseStep, Method, Tolerances};
use crate::params::{Integrator, LiftoffRule, PdMode, TouchdownRule};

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
pub(crate) fn crossing_root(f: &impl Fn(f64) -> f64, a: f64, fa: f64, b: f64, fb: f64) -> f64 {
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
    /// A fall guard reaches zero: the stride ends here with this reason.
    End(f64, Termination),
    /// A search spent its budget (`Search::Until`): the step ends here, nothing fires.
    Until(f64),
}

impl Root {
    fn s(self) -> f64 {
        match self {
            Root::Fire(s) | Root::Arm(s) | Root::End(s, _) | Root::Until(s) => s,
        }
    }

    /// A search's outcome as a root that does `hit` at its zero.
    fn of(found: Search, hit: impl Fn(f64) -> Root) -> Option<Root> {
        match found {
            Search::Root(s) => Some(hit(s)),
            Search::Until(s) => Some(Root::Until(s)),
            Search::Clear => None,
        }
    }
}

/// Bound on the COM's speed (max-norm) over a step from `x0` to `x1` whose acceleration is bounded by
/// `accel` (each component): from either end it changes by at most `accel` times the time from it.
fn com_speed_bound(x0: &State, x1: &State, accel: f64, h: f64) -> f64 {
    x0[2].abs().max(x0[3].abs()).max(x1[2].abs()).max(x1[3].abs()) + 0.5 * accel * h
}

impl Sim {
    fn tolerances(&self) -> Tolerances {
        let s = self.plant.stepping();
        Tolerances { rtol: s.rtol, atol: s.atol, h_max: s.max_step, halve_at_cap: s.halve_at_cap }
    }

    /// Counts steps of this stride; past `plant.max_steps_per_stride` the stride ends as `step_budget`.
    pub(super) fn count_step(&mut self, n: u64) {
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
            Integrator::Dop853 => self.advance_with::<Dop853>(t_end, stop),
            Integrator::Dopri5 => self.advance_with::<Dopri5>(t_end, stop),
            // `Sim::advance` routes the fixed-tick methods by `Integrator::is_adaptive`; the arm keeps this
            // match exhaustive, so a new method is a compile error here rather than a silent DOP853.
            Integrator::Rk2 | Integrator::Rk4 | Integrator::Rk5 => self.advance_fixed(t_end, stop),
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
                if !(armed && g0 > 0.0) {
                    return None;
                }
                if g_end <= 0.0 {
                    self.counters.rhs_evals += st.prepare(&*self);
                    return Some(Root::Fire(self.root_on_step(j, st, g_end)));
                }
                // Positive at both ends: a liftoff guard (a force, or the leg's compression) has no curvature
                // bound, so a dip through zero and back inside the step is looked for at the step's stage
                // probes (free in single stance under `vertical_force`, where the guard is m (z'' + g) and the
                // stages hold z''). A grid of the dense output every 2 ms on top of them found no liftoff more
                // in tests/events.rs (the 128 kHz fixed-step reference) and cost 16% of a jogging stride's
                // evaluations (docs/EVENTS.md), so there is none.
                let t0 = st.t0();
                let single = !self.contact[1 - j].in_stance() && self.plant.lo_rule == LiftoffRule::VerticalForce;
                let probed = match st.probe_accel_z().filter(|_| single) {
                    Some(acc) => {
                        let (m, g) = (self.robot.mass, self.robot.gravity);
                        acc.into_iter().find(|(_, a)| m * (a + g) <= 0.0).map(|(c, _)| c)
                    }
                    None => st
                        .probes()
                        .into_iter()
                        .find(|(c, x)| {
                            self.counters.guard_evals += 1;
                            self.guard_value(j, t0 + c * h, x) <= 0.0
                        })
                        .map(|(c, _)| c),
                };
                let c = probed?;
                self.counters.rhs_evals += st.prepare(&*self);
                let f = |s: f64| self.guard_value(j, t0 + s, &st.at(t0 + s));
                let (s, gs) = (c * h, f(c * h));
                // On the dense output the dip may not reach zero (the probe's state is of lower order).
                (gs <= 0.0).then(|| Root::Fire(crossing_root(&f, 0.0, g0, s, gs)))
            }
            Contact::Flight { armed } => {
                let accel = CURVATURE_SAFETY * st.max_accel_z();
                let bounds = self.flight_foot_bounds(j, accel, accel, com_speed_bound(&self.x, st.x1(), accel, h));
                let (t0, t1) = (st.t0(), st.t1());
                let (y0, y1) = (self.flight_foot_y(j, t0, &self.x), self.flight_foot_y(j, t1, st.x1()));
                let up0 = (ARM_MARGIN - g0).max(f64::MIN_POSITIVE);
                let may_fire = armed && g0 > 0.0 && !keeps_sign(&self.terrain, &bounds, (g0, y0), (g_end, y1), h);
                let may_arm = !armed && !keeps_sign(&self.terrain, &bounds, (up0, y0), (ARM_MARGIN - g_end, y1), h);
                if !(may_fire || may_arm) {
                    return None;
                }
                self.counters.rhs_evals += st.prepare(&*self);
                let terrain = &self.terrain;
                let proven = |a: Probe, b: Probe, h: f64| keeps_sign(terrain, &bounds, a, b, h);
                let f = |s: f64| {
                    let x = st.at(t0 + s);
                    (self.guard_value(j, t0 + s, &x), self.flight_foot_y(j, t0 + s, &x))
                };
                if may_fire {
                    Root::of(first_root(f, (g0, y0), h, proven), Root::Fire)
                } else {
                    let up = |s: f64| {
                        let (v, y) = f(s);
                        (ARM_MARGIN - v, y)
                    };
                    Root::of(first_root(up, (up0, y0), h, proven), Root::Arm)
                }
            }
        }
    }

    /// The first fall inside the step, located on the dense output like a touchdown: the COM's fall
    /// guard (`fall_clearance`, bounded as a flight foot's guard by the stages' acceleration) or a
    /// stance leg's geometry margin (`leg_geometry_margin`, 1-Lipschitz in the COM's path, so bounded by
    /// its speed) reaching zero. `check_state` at the step's end sees only a lasting fall; a COM that
    /// passes a riser's corner within the fall height for a millisecond is found here.
    fn fall_root<S: DenseStep>(&mut self, st: &mut S) -> Option<Root> {
        let (t0, h, x0, x1) = (st.t0(), st.h(), self.x, *st.x1());
        let accel = CURVATURE_SAFETY * st.max_accel_z();
        let speed = com_speed_bound(&x0, &x1, accel, h);
        let height = GuardBounds { curvature: accel, accel_y: accel, speed };
        let (f0, f1) = ((self.fall_clearance(x0[0], x0[1]), x0[0]), (self.fall_clearance(x1[0], x1[1]), x1[0]));
        let fall_open = f0.0 > 0.0 && !keeps_sign(&self.terrain, &height, f0, f1, h);
        // Each term of the leg margin moves no faster than the COM (Euclidean norm).
        let v_leg = std::f64::consts::SQRT_2 * speed;
        let leg_proven = |a: Probe, b: Probe, h: f64| a.0 > 0.0 && b.0 > 0.0 && a.0 + b.0 - v_leg * h > 0.0;
        let margin = |x: &State| self.leg_geometry_margin(x).unwrap_or(f64::INFINITY);
        let (l0, l1) = ((margin(&x0), x0[0]), (margin(&x1), x1[0]));
        let leg_open = l0.0.is_finite() && l0.0 > 0.0 && !leg_proven(l0, l1, h);
        if !(fall_open || leg_open) {
            return None;
        }
        self.counters.rhs_evals += st.prepare(&*self);
        let terrain = &self.terrain;
        let fall = |x: &State| (self.fall_clearance(x[0], x[1]), x[0]);
        let leg = |x: &State| (self.leg_geometry_margin(x).unwrap_or(f64::INFINITY), x[0]);
        let mut best: Option<Root> = None;
        if fall_open {
            let proven = |a: Probe, b: Probe, h: f64| keeps_sign(terrain, &height, a, b, h);
            best = Root::of(first_root(|s| fall(&st.at(t0 + s)), f0, h, proven), |s| Root::End(s, Termination::Fall));
        }
        if leg_open {
            let found = first_root(|s| leg(&st.at(t0 + s)), l0, h, leg_proven);
            if let Some(r) = Root::of(found, |s| Root::End(s, Termination::LegGeometry)) {
                if best.is_none_or(|b| r.s() < b.s()) {
                    best = Some(r);
                }
            }
        }
        best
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
        let roots =
            [self.contact_root(0, &mut st, g_end[0]), self.contact_root(1, &mut st, g_end[1]), self.fall_root(&mut st)];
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
        if let Some(Root::End(s, term)) = roots[2] {
            if s <= first + ROOT_TIME_TOL {
                self.status = self.status.or(Some(term));
                return false;
            }
        }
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
