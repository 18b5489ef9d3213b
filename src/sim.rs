//! One robot: the hybrid RHex-SLIP plant stepped in control ticks, with touchdown and liftoff located
//! inside each step by re-stepping to the root of the switching function (eqs. 12-14).

use serde::{Deserialize, Serialize};

use crate::clock::{wrap_angle, Clock, SegmentKind};
use crate::error::{Result, SimError};
use crate::integrator::{self, State, DIM};
use crate::leg::{pd_voltage, stance, Drive, StanceLeg};
use crate::params::{Config, Gait, LiftoffRule, Motor, PdMode, Plant, Robot, TorqueModel, TouchdownRule};

/// Contact state of one tripod. `armed`: the tripod's guard has been positive since the last switch,
/// so a crossing to `<= 0` is an event (a direction filter that also stops chattering at a touch).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Contact {
    Flight { armed: bool },
    Stance { foot_y: f64, armed: bool },
}

impl Contact {
    pub fn in_stance(&self) -> bool {
        matches!(self, Contact::Stance { .. })
    }
    fn armed(&self) -> bool {
        match *self {
            Contact::Flight { armed } | Contact::Stance { armed, .. } => armed,
        }
    }
    fn arm(&mut self) {
        match self {
            Contact::Flight { armed } | Contact::Stance { armed, .. } => *armed = true,
        }
    }
}

/// Why a robot stopped for good.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Termination {
    /// The COM fell below `plant.min_height`.
    Fall = 1,
    /// A stance leg became impossible (hip at or below the foot, or shorter than `min_leg_fraction`).
    LegGeometry = 2,
    /// The state became non-finite.
    NonFinite = 3,
    /// More than `plant.max_events_per_stride` events in one stride.
    EventStorm = 4,
}

impl Termination {
    pub fn name(self) -> &'static str {
        match self {
            Termination::Fall => "fall",
            Termination::LegGeometry => "leg_geometry",
            Termination::NonFinite => "non_finite",
            Termination::EventStorm => "event_storm",
        }
    }
}

/// Integration counters (cumulative); differences of two snapshots describe a stride.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    pub ticks: u64,
    pub steps: u64,
    pub rhs_evals: u64,
    pub guard_evals: u64,
    pub events: u64,
    pub touchdowns: u64,
    pub liftoffs: u64,
    /// Liftoffs after which the clock put the foot below the ground.
    pub liftoff_below_ground: u64,
    /// Accepted steps that ended with a stance leg longer than its rest length.
    pub stretched_steps: u64,
    /// Spring energy released when a stretched or compressed leg lifts off, J.
    pub liftoff_spring_loss: f64,
    /// Time with 0, 1 and 2 tripods in stance, s.
    pub mode_time: [f64; 3],
}

/// Tripod 1's touchdown state, the stride map's section coordinates (Sec. 3.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Touchdown {
    pub t: f64,
    /// Speed |rdot|, m/s.
    pub v: f64,
    /// Velocity heading above horizontal, rad.
    pub delta: f64,
    /// Touchdown time minus the start of tripod 1's nearest slow sweep, s.
    pub tau: f64,
    /// Tripod 2's foot minus the COM, fore-aft, m, when tripod 2 is in stance.
    pub p_rel: Option<f64>,
    pub y: f64,
    pub z: f64,
}

/// A trajectory sample at the control rate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub t: f64,
    pub y: f64,
    pub z: f64,
    pub vy: f64,
    pub vz: f64,
    pub phi: [f64; 2],
    pub zeta: [f64; 2],
    pub stance: [bool; 2],
    pub tau: [f64; 2],
    /// Electrical power of all six motors, W.
    pub power: f64,
}

/// Tripod 2 at a starting touchdown of tripod 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tripod2 {
    /// In stance where its clock foot is below the ground (foot where the clock direction meets the
    /// ground), otherwise in flight: the `[initial]` rule of docs/MODEL.md.
    Auto,
    Flight,
    /// In stance with its foot at this fore-aft offset from the COM, m.
    Stance(f64),
}

/// Why `advance` returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    Time,
    Touchdown1,
    StrideBoundary,
    Terminated(Termination),
}

/// Where `advance` may stop early.
#[derive(Debug, Clone, Copy, Default)]
pub struct StopAt {
    pub touchdown_1: bool,
    pub stride_boundary: bool,
}

const ROOT_TIME_TOL: f64 = 1e-12;
/// Switching functions tracked: two contact guards and two saturation margins.
const NG: usize = 4;
const ROOT_MAX_ITER: usize = 100;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sim {
    pub robot: Robot,
    pub motor: Motor,
    pub plant: Plant,
    pub t: f64,
    pub x: State,
    pub contact: [Contact; 2],
    pub clock: Clock,
    /// Switching values at `t` (right limit): per tripod its contact guard, then per tripod its
    /// saturation margin (a kink of eq. 9 that steps are split at to keep the integrator's order).
    guard: [f64; NG],
    /// Tick grid origin: ticks at `anchor + n / control_rate`.
    anchor: f64,
    /// Index of the next integrator grid point (`substeps` per tick).
    next_sub: u64,
    held_voltage: [f64; 2],
    /// `fixed_angle` touchdown: the tripod allowed to touch down next.
    td_turn: usize,
    pub counters: Counters,
    pub status: Option<Termination>,
    pub events_in_stride: u32,
    pub last_touchdown: Option<Touchdown>,
    pub record: Option<Vec<Sample>>,
    /// Stopped exactly at a stride boundary, before the clock rolled over it.
    pub paused_at_boundary: bool,
}

impl Sim {
    /// A robot at the first touchdown of tripod 1 given by `cfg.initial` (see docs/MODEL.md).
    pub fn new(cfg: &Config) -> Result<Sim> {
        cfg.validate()?;
        let gait = cfg.gait();
        Sim::at_touchdown(cfg, gait, cfg.initial_speed(), cfg.initial.heading, cfg.initial.phase, Tripod2::Auto)
    }

    /// A robot at a tripod-1 touchdown with section coordinates `(v, delta, tau)` and tripod 2 as
    /// given, clock with constant `gait` and tripod 1's cycle starting at t = 0.
    pub fn at_touchdown(cfg: &Config, gait: Gait, v: f64, delta: f64, tau: f64, tripod2: Tripod2) -> Result<Sim> {
        gait.validate("gait")?;
        for (name, val) in [("speed", v), ("heading", delta), ("phase", tau)] {
            if !val.is_finite() {
                return Err(SimError::Config(format!("initial.{name} = {val} must be finite")));
            }
        }
        let t0 = gait.t_c - gait.t_s() + tau;
        let clock = Clock::with_convention(gait, t0, 0.0, cfg.plant.sweep_convention());
        let (robot, plant) = (cfg.robot, cfg.plant);
        let flight_angle = |j: usize| match plant.touchdown {
            TouchdownRule::Clock => clock.angle(j, t0),
            TouchdownRule::FixedAngle => plant.touchdown_angle,
        };
        let phi1 = flight_angle(0);
        let z = robot.leg_length * phi1.cos();
        let x: State = [0.0, z, v * delta.cos(), v * delta.sin(), 0.0, 0.0, 0.0];
        let foot1 = -robot.leg_length * phi1.sin();
        let phi2 = flight_angle(1);
        let c2 = match (tripod2, plant.touchdown) {
            (Tripod2::Stance(p), _) => Contact::Stance { foot_y: p, armed: false },
            (Tripod2::Auto, TouchdownRule::Clock) if z - robot.leg_length * phi2.cos() <= 0.0 && phi2.cos() > 0.0 => {
                Contact::Stance { foot_y: -z * phi2.tan(), armed: false }
            }
            _ => Contact::Flight { armed: false },
        };
        // A digital controller samples on the clock's own time grid; with continuous PD the grid only
        // sets the integration steps, and anchoring it at the start keeps the stride map smooth.
        let (anchor, next_sub) = match plant.pd_mode {
            PdMode::Continuous => (t0, 1),
            PdMode::ZeroOrderHold => {
                let hs = 1.0 / (plant.control_rate * plant.substeps as f64);
                (0.0, (t0 / hs).floor() as u64 + 1)
            }
        };
        let mut sim = Sim {
            robot,
            motor: cfg.motor,
            plant,
            t: t0,
            x,
            contact: [Contact::Stance { foot_y: foot1, armed: false }, c2],
            clock,
            guard: [0.0; NG],
            anchor,
            next_sub,
            held_voltage: [0.0; 2],
            td_turn: 1,
            counters: Counters::default(),
            status: None,
            events_in_stride: 0,
            last_touchdown: None,
            record: None,
            paused_at_boundary: false,
        };
        sim.sample_voltages();
        sim.refresh_guards();
        sim.last_touchdown = Some(sim.touchdown_state());
        Ok(sim)
    }

    pub fn dt(&self) -> f64 {
        1.0 / self.plant.control_rate
    }

    /// Commands the clock and gains that each tripod takes at the start of its next recirculation.
    pub fn command(&mut self, gait: Gait) -> Result<()> {
        gait.validate("action")?;
        self.clock.commanded = gait;
        Ok(())
    }

    /// Mechanical energy: kinetic + gravitational + elastic in stance legs, J.
    pub fn mechanical_energy(&self) -> f64 {
        let [_, z, vy, vz, ..] = self.x;
        let mut e = 0.5 * self.robot.mass * (vy * vy + vz * vz) + self.robot.mass * self.robot.gravity * z;
        for j in 0..2 {
            if let Some(leg) = self.stance_leg(j, self.t, &self.x) {
                e += leg.spring_energy;
            }
        }
        e
    }

    /// The stance equations of tripod `j` at `(t, x)`, or `None` in flight.
    pub fn stance_leg(&self, j: usize, t: f64, x: &State) -> Option<StanceLeg> {
        match self.contact[j] {
            Contact::Flight { .. } => None,
            Contact::Stance { foot_y, .. } => Some(stance(&self.robot, &self.motor, self.drive(j, t), foot_y, &x[..4])),
        }
    }

    fn drive(&self, j: usize, t: f64) -> Drive {
        if self.plant.torque == TorqueModel::Off {
            return Drive::Off;
        }
        match self.plant.pd_mode {
            PdMode::ZeroOrderHold => Drive::Held { voltage: self.held_voltage[j] },
            PdMode::Continuous => {
                let g = &self.clock.active[j];
                Drive::Pd {
                    sign: self.plant.pd_sign,
                    k_p: g.k_p,
                    k_d: g.k_d,
                    phi_r: self.clock.angle(j, t),
                    phi_r_dot: self.clock.rate(j),
                }
            }
        }
    }

    /// The flight leg angle: on the clock (eq. 4) or held at the touchdown angle.
    fn flight_angle(&self, j: usize, t: f64) -> f64 {
        match self.plant.touchdown {
            TouchdownRule::Clock => self.clock.angle(j, t),
            TouchdownRule::FixedAngle => self.plant.touchdown_angle,
        }
    }

    /// Right-hand side of eq. (12), with the energy quadratures, for the current contacts and clock
    /// segment (public for the criterion benches, which time it alone).
    pub fn rhs(&self, t: f64, x: &State, d: &mut State) {
        let mut f = [0.0, 0.0];
        let (mut pw, mut pd, mut pe) = (0.0, 0.0, 0.0);
        for j in 0..2 {
            if let Some(leg) = self.stance_leg(j, t, x) {
                f[0] += leg.force[0];
                f[1] += leg.force[1];
                pw += leg.motor_power;
                pd += leg.damper_power;
                pe += leg.electrical_power;
            }
        }
        let m = self.robot.mass;
        *d = [x[2], x[3], f[0] / m, f[1] / m - self.robot.gravity, pw, pd, pe];
    }

    /// Switching function of tripod `j` (eqs. 13-14): foot height in flight, the liftoff rule in stance.
    fn guard_value(&self, j: usize, t: f64, x: &State) -> f64 {
        match self.contact[j] {
            Contact::Flight { .. } => x[1] - self.robot.leg_length * self.flight_angle(j, t).cos(),
            Contact::Stance { .. } => {
                let leg = self.stance_leg(j, t, x).unwrap_or_default();
                match self.plant.lo_rule {
                    LiftoffRule::VerticalForce => leg.force[1],
                    LiftoffRule::LegForce => leg.f_k,
                    LiftoffRule::LiteralEq14 => leg.force[1] - self.robot.mass * self.robot.gravity,
                    LiftoffRule::RestLength => self.robot.leg_length - leg.zeta,
                }
            }
        }
    }

    /// `V_s - |V|` for a stance tripod under continuous PD: where it changes sign, eq. (9) has a kink.
    fn saturation_margin(&self, j: usize, t: f64, x: &State) -> f64 {
        match (self.contact[j], self.plant.torque, self.plant.pd_mode) {
            (Contact::Stance { foot_y, .. }, TorqueModel::Motor, PdMode::Continuous) => {
                let g = &self.clock.active[j];
                let leg = stance(&self.robot, &self.motor, Drive::Off, foot_y, &x[..4]);
                let v = pd_voltage(
                    self.plant.pd_sign,
                    g.k_p,
                    g.k_d,
                    self.clock.angle(j, t),
                    self.clock.rate(j),
                    leg.phi,
                    leg.phi_dot,
                );
                self.motor.supply_voltage - v.abs()
            }
            _ => 1.0,
        }
    }

    fn switching_value(&self, k: usize, t: f64, x: &State) -> f64 {
        if k < 2 {
            self.guard_value(k, t, x)
        } else {
            self.saturation_margin(k - 2, t, x)
        }
    }

    /// Did switching function `k` cross inside the step that took it from `a` to `b`?
    fn crossed(&self, k: usize, a: f64, b: f64) -> bool {
        if k < 2 {
            self.live(k) && a > 0.0 && b <= 0.0
        } else {
            (a > 0.0) != (b > 0.0)
        }
    }

    /// May tripod `j`'s guard fire now?
    fn live(&self, j: usize) -> bool {
        let turn_ok = self.plant.touchdown == TouchdownRule::Clock || self.contact[j].in_stance() || self.td_turn == j;
        turn_ok && self.contact[j].armed()
    }

    fn guards(&mut self, t: f64, x: &State) -> [f64; NG] {
        self.counters.guard_evals += NG as u64;
        [0, 1, 2, 3].map(|k| self.switching_value(k, t, x))
    }

    /// Recomputes the guards at the current point and arms those that are positive.
    fn refresh_guards(&mut self) {
        let (t, x) = (self.t, self.x);
        self.guard = self.guards(t, &x);
        self.arm_positive_guards();
    }

    /// Arms each contact guard that is positive at the current point.
    fn arm_positive_guards(&mut self) {
        for j in 0..2 {
            let turn_ok =
                self.plant.touchdown == TouchdownRule::Clock || self.contact[j].in_stance() || self.td_turn == j;
            if self.guard[j] > 0.0 && turn_ok {
                self.contact[j].arm();
            }
        }
    }

    fn sample_voltages(&mut self) {
        for j in 0..2 {
            self.held_voltage[j] = match self.contact[j] {
                Contact::Flight { .. } => 0.0,
                Contact::Stance { foot_y, .. } => {
                    let g = &self.clock.active[j];
                    let leg = stance(&self.robot, &self.motor, Drive::Off, foot_y, &self.x[..4]);
                    pd_voltage(
                        self.plant.pd_sign,
                        g.k_p,
                        g.k_d,
                        self.clock.angle(j, self.t),
                        self.clock.rate(j),
                        leg.phi,
                        leg.phi_dot,
                    )
                }
            };
        }
    }

    fn touchdown_state(&self) -> Touchdown {
        let [y, z, vy, vz, ..] = self.x;
        let p_rel = match self.contact[1] {
            Contact::Stance { foot_y, .. } => Some(foot_y - y),
            Contact::Flight { .. } => None,
        };
        Touchdown { t: self.t, v: vy.hypot(vz), delta: vz.atan2(vy), tau: self.clock.phase_1(self.t), p_rel, y, z }
    }

    /// Applies tripod `j`'s event at the current point. Returns true for a tripod-1 touchdown.
    fn switch(&mut self, j: usize) -> bool {
        self.counters.events += 1;
        self.events_in_stride += 1;
        match self.contact[j] {
            Contact::Flight { .. } => {
                let phi = self.flight_angle(j, self.t);
                self.contact[j] =
                    Contact::Stance { foot_y: self.x[0] - self.robot.leg_length * phi.sin(), armed: false };
                self.counters.touchdowns += 1;
                if self.plant.touchdown == TouchdownRule::FixedAngle {
                    self.td_turn = 1 - j;
                }
                if j == 0 {
                    self.last_touchdown = Some(self.touchdown_state());
                    return true;
                }
            }
            Contact::Stance { .. } => {
                if let Some(leg) = self.stance_leg(j, self.t, &self.x) {
                    self.counters.liftoff_spring_loss += leg.spring_energy;
                }
                self.contact[j] = Contact::Flight { armed: false };
                self.counters.liftoffs += 1;
                if self.x[1] - self.robot.leg_length * self.flight_angle(j, self.t).cos() <= 0.0 {
                    self.counters.liftoff_below_ground += 1;
                }
            }
        }
        false
    }

    /// After a discontinuity of the right-hand side at `t` (corner, event, sampled voltage): fires every
    /// live guard that jumped from `> 0` to `<= 0`. Returns true if tripod 1 touched down.
    fn settle_jumps(&mut self) -> bool {
        let mut td1 = false;
        loop {
            let before = self.guard;
            let live = [self.live(0), self.live(1)];
            let (t, x) = (self.t, self.x);
            let now = self.guards(t, &x);
            let fire = [0, 1].map(|j| live[j] && before[j] > 0.0 && now[j] <= 0.0);
            self.guard = now;
            if !(fire[0] || fire[1]) || self.check_storm() {
                break;
            }
            for j in 0..2 {
                if fire[j] {
                    td1 |= self.switch(j);
                }
            }
        }
        self.refresh_guards();
        td1
    }

    fn check_storm(&mut self) -> bool {
        if self.events_in_stride > self.plant.max_events_per_stride && self.status.is_none() {
            self.status = Some(Termination::EventStorm);
        }
        self.status.is_some()
    }

    fn check_state(&mut self) {
        if self.status.is_some() {
            return;
        }
        if !self.x.iter().all(|v| v.is_finite()) {
            self.status = Some(Termination::NonFinite);
            return;
        }
        if self.x[1] < self.plant.min_height {
            self.status = Some(Termination::Fall);
            return;
        }
        for j in 0..2 {
            if let Contact::Stance { foot_y, .. } = self.contact[j] {
                let (qy, qz) = (self.x[0] - foot_y, self.x[1]);
                let zeta = qy.hypot(qz);
                if qz <= 0.0 || zeta < self.plant.min_leg_fraction * self.robot.leg_length {
                    self.status = Some(Termination::LegGeometry);
                    return;
                }
            }
        }
    }

    /// Counts an accepted step that ends with a stance leg longer than its rest length.
    fn count_stretched(&mut self) {
        let stretched = (0..2).any(|j| match self.contact[j] {
            Contact::Stance { foot_y, .. } => (self.x[0] - foot_y).hypot(self.x[1]) > self.robot.leg_length,
            Contact::Flight { .. } => false,
        });
        if stretched {
            self.counters.stretched_steps += 1;
        }
    }

    fn grid_time(&self, n: u64) -> f64 {
        self.anchor + n as f64 / (self.plant.control_rate * self.plant.substeps as f64)
    }

    fn step(&mut self, h: f64, k1: &State) -> State {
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
    fn locate(&mut self, h: f64, k1: &State, g_end: [f64; NG], crossed: [bool; NG]) -> f64 {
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

    fn accumulate_mode_time(&mut self, h: f64) {
        let n = self.contact.iter().filter(|c| c.in_stance()).count();
        self.counters.mode_time[n] += h;
    }

    /// Advances to `t_end` or to the first requested stop, whichever comes first.
    pub fn advance(&mut self, t_end: f64, stop: StopAt) -> Stop {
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
                // Stop before rolling at a stride boundary, so that a gait commanded now is the one
                // tripod 1's recirculation takes.
                let at_boundary = self.clock.seg[0].kind == SegmentKind::SlowSweep && self.clock.seg[0].t1 <= self.t;
                if td1 && stop.touchdown_1 {
                    return Stop::Touchdown1;
                }
                if at_boundary && stop.stride_boundary && !self.paused_at_boundary {
                    self.paused_at_boundary = true;
                    return Stop::StrideBoundary;
                }
                self.paused_at_boundary = false;
                if self.clock.roll(self.t).stride_boundary {
                    self.events_in_stride = 0;
                }
                td1 |= self.settle_jumps();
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

    /// A trajectory sample of the current point.
    pub fn sample(&self) -> Sample {
        let mut s =
            Sample { t: self.t, y: self.x[0], z: self.x[1], vy: self.x[2], vz: self.x[3], ..Default::default() };
        for j in 0..2 {
            match self.stance_leg(j, self.t, &self.x) {
                Some(leg) => {
                    s.phi[j] = leg.phi;
                    s.zeta[j] = leg.zeta;
                    s.stance[j] = true;
                    s.tau[j] = leg.tau;
                    s.power += leg.electrical_power;
                }
                None => {
                    s.phi[j] = wrap_angle(self.flight_angle(j, self.t));
                    s.zeta[j] = self.robot.leg_length;
                }
            }
        }
        s
    }

    fn push_sample(&mut self) {
        if self.record.is_some() {
            let s = self.sample();
            if let Some(r) = self.record.as_mut() {
                r.push(s);
            }
        }
    }

    /// Runs to the next tripod-1 touchdown (the stride map's section), at most `max_time` seconds.
    pub fn to_next_touchdown(&mut self, max_time: f64) -> Stop {
        let t_end = self.t + max_time;
        self.advance(t_end, StopAt { touchdown_1: true, stride_boundary: false })
    }
}
