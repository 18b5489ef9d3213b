//! One robot: the hybrid RHex-SLIP plant (eqs. 12-14), advanced in control ticks.
//!
//! - `dynamics`: the right-hand side, switching functions (contact guards, eq. 9's saturation margins)
//!   and the sampled PD voltage;
//! - `events`: arming, firing and settling guards, including guards that jump through zero at a
//!   discontinuity, and the run's state checks;
//! - `flight`: the ballistic flight phase in closed form, touchdown as the first root of the closed-form
//!   foot-height guard;
//! - `stepping`: the two steppers: error-controlled Dormand-Prince in stance with events located on its
//!   dense output (default), and one fixed Runge-Kutta step per tick with events located by re-stepping.

use serde::{Deserialize, Serialize};

use crate::clock::{wrap_angle, Clock};
use crate::error::{Result, SimError};
use crate::integrator::State;
use crate::ode::Controller;
use crate::params::{BodyModel, Config, Gait, Motor, PdMode, Plant, Robot, TouchdownRule};
use crate::terrain::Terrain;

mod adaptive;
mod dynamics;
mod events;
mod flight;
mod invariants;
mod stepping;

/// The root finders of the event location, shared with the pitching plant (`crate::pitching`).
pub(crate) use adaptive::crossing_root;
pub(crate) use flight::illinois;
pub use invariants::MAX_STANCE_LEG;

/// Contact state of one tripod. `armed`: the tripod's guard has been positive since the last switch,
/// so a crossing to `<= 0` is an event (a direction filter that also stops chattering at a touch).
/// A stance foot is pinned at `(foot_y, foot_z)`; `foot_z` is the ground height where it touched down
/// (0 on flat ground; see `crate::terrain`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Contact {
    Flight {
        armed: bool,
    },
    Stance {
        foot_y: f64,
        #[serde(default)]
        foot_z: f64,
        armed: bool,
    },
}

impl Contact {
    pub fn in_stance(&self) -> bool {
        matches!(self, Contact::Stance { .. })
    }
    /// The stance foot `(y, z)`, or `None` in flight.
    pub fn foot(&self) -> Option<[f64; 2]> {
        match *self {
            Contact::Stance { foot_y, foot_z, .. } => Some([foot_y, foot_z]),
            Contact::Flight { .. } => None,
        }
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

/// A COM this far from the origin, m, has diverged (`Termination::NonFinite`).
pub const DIVERGED_POSITION: f64 = 1e9;
/// A COM this fast, m/s, has diverged (`Termination::NonFinite`).
pub const DIVERGED_SPEED: f64 = 1e6;

/// Why a robot's episode ended for good: its code is `info["reason"]` (0: it has not ended). The
/// plant sets the first four; `Internal` is set by the env, never by the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Termination {
    /// The COM fell below `plant.min_height`.
    Fall = 1,
    /// A stance leg became impossible (hip at or below the foot, or shorter than `min_leg_fraction`).
    LegGeometry = 2,
    /// The state became non-finite, or diverged past `DIVERGED_POSITION` / `DIVERGED_SPEED`.
    NonFinite = 3,
    /// More than `plant.max_events_per_stride` events in one stride (a truncation, not a failure).
    EventStorm = 4,
    /// A bug caught at the boundary (a Rust panic inside one env's step); the env is ended alone.
    /// (Code 5 was a time limit, which `truncated` alone now reports, as Gymnasium's TimeLimit does.)
    Internal = 6,
    /// More than `plant.max_steps_per_stride` steps of the error-controlled stepper in one stride: a
    /// plant too stiff for it (a truncation, not a failure).
    StepBudget = 7,
}

impl Termination {
    pub fn name(self) -> &'static str {
        match self {
            Termination::Fall => "fall",
            Termination::LegGeometry => "leg_geometry",
            Termination::NonFinite => "non_finite",
            Termination::EventStorm => "event_storm",
            Termination::Internal => "internal",
            Termination::StepBudget => "step_budget",
        }
    }

    /// An absorbing failure (`terminated`) rather than a cut episode (`truncated`).
    pub fn is_terminal(self) -> bool {
        !matches!(self, Termination::EventStorm | Termination::StepBudget)
    }

    /// The code of an episode's end in `info["reason"]`: 0 while it runs.
    pub fn code(end: Option<Termination>) -> f64 {
        end.map_or(0.0, |t| t as u8 as f64)
    }
}

/// Integration counters (cumulative); differences of two snapshots describe a stride.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    pub ticks: u64,
    /// Accepted integration steps (closed-form flight segments are not steps).
    pub steps: u64,
    /// Steps rejected by the error control (`dopri5`).
    pub rejected_steps: u64,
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

impl Counters {
    /// What was counted since the snapshot `before` (a stride's counters from two snapshots).
    pub fn since(&self, before: &Counters) -> Counters {
        let (a, b) = (before, self);
        Counters {
            ticks: b.ticks - a.ticks,
            steps: b.steps - a.steps,
            rejected_steps: b.rejected_steps - a.rejected_steps,
            rhs_evals: b.rhs_evals - a.rhs_evals,
            guard_evals: b.guard_evals - a.guard_evals,
            events: b.events - a.events,
            touchdowns: b.touchdowns - a.touchdowns,
            liftoffs: b.liftoffs - a.liftoffs,
            liftoff_below_ground: b.liftoff_below_ground - a.liftoff_below_ground,
            stretched_steps: b.stretched_steps - a.stretched_steps,
            liftoff_spring_loss: b.liftoff_spring_loss - a.liftoff_spring_loss,
            mode_time: [0, 1, 2].map(|i| b.mode_time[i] - a.mode_time[i]),
        }
    }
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
    /// Tripod 1's foothold: fore-aft position and ground height, m (height 0 on flat ground).
    #[serde(default)]
    pub foot_y: f64,
    #[serde(default)]
    pub ground: f64,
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

/// A discrete event of the hybrid model, as the event log keeps it (`Sim::start_event_log`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum EventKind {
    /// Tripod `0` or `1`'s foot met the ground (a tread, or a riser's face).
    Touchdown(usize),
    /// Tripod `0` or `1` left stance under the liftoff rule.
    Liftoff(usize),
    /// The run ended for good.
    End(Termination),
}

/// An event and its time, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub t: f64,
    pub kind: EventKind,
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

/// Events are located to this, s.
const ROOT_TIME_TOL: f64 = 1e-12;
/// Switching functions tracked: two contact guards and two saturation margins.
const NG: usize = 4;
const ROOT_MAX_ITER: usize = 100;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sim {
    pub(crate) robot: Robot,
    pub(crate) motor: Motor,
    pub(crate) plant: Plant,
    pub(crate) t: f64,
    pub(crate) x: State,
    pub(crate) contact: [Contact; 2],
    pub(crate) clock: Clock,
    /// The ground (`[terrain]`); flat unless configured.
    #[serde(default)]
    pub(crate) terrain: Terrain,
    /// Switching values at `t` (right limit): per tripod its contact guard, then per tripod its
    /// saturation margin (a kink of eq. 9 that steps are split at to keep the integrator's order).
    guard: [f64; NG],
    /// Tick grid origin: ticks at `anchor + n / control_rate`.
    anchor: f64,
    /// Index of the next grid point: integrator steps (`substeps` per tick) for the fixed-step
    /// integrators, ticks for `dopri5`.
    next_sub: u64,
    held_voltage: [f64; 2],
    /// `fixed_angle` touchdown: the tripod allowed to touch down next.
    td_turn: usize,
    pub(crate) counters: Counters,
    pub(crate) status: Option<Termination>,
    pub(crate) events_in_stride: u32,
    /// Steps of the error-controlled stepper since the stride began (`plant.max_steps_per_stride`).
    #[serde(default)]
    pub(crate) steps_in_stride: u32,
    pub(crate) last_touchdown: Option<Touchdown>,
    pub(crate) record: Option<Vec<Sample>>,
    /// Every touchdown, liftoff and end, when asked for (`start_event_log`).
    #[serde(skip)]
    pub(crate) event_log: Option<Vec<Event>>,
    /// Stopped exactly at a stride boundary, before the clock rolled over it.
    pub(crate) paused_at_boundary: bool,
    /// `dopri5`: the step-size controller's state.
    #[serde(default)]
    ctl: Controller,
    /// `dopri5`: `f(t, x)` when the last step ended with the right-hand side unchanged (first same as
    /// last); dropped at every event, corner, sampled voltage and `advance` call.
    #[serde(skip)]
    fsal: Option<State>,
    /// Where eq. (9)'s kink lies just ahead, and of which margin: the next stance step ends there (found
    /// by `adaptive`'s look-ahead; dropped like `fsal`).
    #[serde(skip)]
    kink_target: Option<(f64, usize)>,
}

impl Sim {
    /// A robot at the first touchdown of tripod 1 given by `cfg.initial` (see docs/MODEL.md).
    /// This simulator is the point model's: a pitching config is refused by name, not run as a point.
    fn check_point_body(cfg: &Config) -> Result<()> {
        if cfg.plant.body != BodyModel::Point {
            return Err(SimError::Config(format!(
                "plant.body = {:?} runs on the pitching plant (`crate::pitching`, docs/PITCHING.md): the point-model \
                 simulator and the analyses built on it take only plant.body = \"point\"",
                cfg.plant.body.name()
            )));
        }
        Ok(())
    }

    pub fn new(cfg: &Config) -> Result<Sim> {
        cfg.validate()?;
        Sim::check_point_body(cfg)?;
        let gait = cfg.gait();
        Sim::at_touchdown(cfg, gait, cfg.initial_speed(), cfg.initial.heading, cfg.initial.phase, Tripod2::Auto)
    }

    /// A robot at a tripod-1 touchdown with section coordinates `(v, delta, tau)` and tripod 2 as
    /// given, clock with constant `gait` and tripod 1's cycle starting at t = 0.
    pub fn at_touchdown(cfg: &Config, gait: Gait, v: f64, delta: f64, tau: f64, tripod2: Tripod2) -> Result<Sim> {
        Sim::check_point_body(cfg)?;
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
            (Tripod2::Stance(p), _) => Contact::Stance { foot_y: p, foot_z: 0.0, armed: false },
            (Tripod2::Auto, TouchdownRule::Clock) if z - robot.leg_length * phi2.cos() <= 0.0 && phi2.cos() > 0.0 => {
                Contact::Stance { foot_y: -z * phi2.tan(), foot_z: 0.0, armed: false }
            }
            _ => Contact::Flight { armed: false },
        };
        // A digital controller samples on the clock's own time grid; with continuous PD the grid only
        // sets the integration steps, and anchoring it at the start keeps the stride map smooth.
        // `dopri5` keeps the tick grid only (its steps are its own); the fixed steppers step on it.
        let per_tick = if plant.integrator.is_adaptive() { 1.0 } else { plant.substeps as f64 };
        let (anchor, next_sub) = match plant.pd_mode {
            PdMode::Continuous => (t0, 1),
            PdMode::ZeroOrderHold => {
                let hs = 1.0 / (plant.control_rate * per_tick);
                (0.0, (t0 / hs).floor() as u64 + 1)
            }
        };
        let mut sim = Sim {
            robot,
            motor: cfg.motor,
            plant,
            t: t0,
            x,
            contact: [Contact::Stance { foot_y: foot1, foot_z: 0.0, armed: false }, c2],
            clock,
            // The start is level at height 0 (`TerrainSpec::validate` keeps every profile's first riser
            // at least two leg lengths ahead).
            terrain: Terrain::build(&cfg.terrain),
            guard: [0.0; NG],
            anchor,
            next_sub,
            held_voltage: [0.0; 2],
            td_turn: 1,
            counters: Counters::default(),
            status: None,
            events_in_stride: 0,
            steps_in_stride: 0,
            last_touchdown: None,
            record: None,
            event_log: None,
            paused_at_boundary: false,
            ctl: Controller::default(),
            fsal: None,
            kink_target: None,
        };
        sim.sample_voltages();
        sim.refresh_guards();
        sim.last_touchdown = Some(sim.touchdown_state());
        Ok(sim)
    }

    pub fn dt(&self) -> f64 {
        1.0 / self.plant.control_rate
    }

    // Read access for users outside the crate; the simulator alone writes its state.

    /// Simulated time, s.
    pub fn t(&self) -> f64 {
        self.t
    }
    /// The state `[y, z, vy, vz, motor work, damper energy, electrical energy]`.
    pub fn state(&self) -> &State {
        &self.x
    }
    pub fn contact(&self) -> [Contact; 2] {
        self.contact
    }
    pub fn clock(&self) -> &Clock {
        &self.clock
    }
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
    pub fn plant(&self) -> &Plant {
        &self.plant
    }
    /// The ground.
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }
    pub fn counters(&self) -> &Counters {
        &self.counters
    }
    /// Why the robot stopped for good, if it did.
    pub fn status(&self) -> Option<Termination> {
        self.status
    }
    pub fn events_in_stride(&self) -> u32 {
        self.events_in_stride
    }
    /// Tripod 1's last touchdown (the stride map's section).
    pub fn last_touchdown(&self) -> Option<Touchdown> {
        self.last_touchdown
    }
    /// Starts recording a trajectory sample at every control tick (and at every event).
    pub fn start_recording(&mut self) {
        self.record = Some(Vec::new());
    }
    /// Starts logging every touchdown, liftoff and the run's end with its time.
    pub fn start_event_log(&mut self) {
        self.event_log = Some(Vec::new());
    }
    /// The events logged so far (the end, once the run has ended), if logging.
    pub fn event_log(&self) -> Option<Vec<Event>> {
        let mut log = self.event_log.clone()?;
        if let Some(end) = self.status {
            log.push(Event { t: self.t, kind: EventKind::End(end) });
        }
        Some(log)
    }
    /// The samples recorded so far, if recording.
    pub fn record(&self) -> Option<&[Sample]> {
        self.record.as_deref()
    }

    /// Puts both tripods in flight with the COM at height `z` (m) and vertical velocity `vz` (m/s), the
    /// rest of the state unchanged (a test's starting point: an apex or a launch). The switching values
    /// are recomputed there, so a guard clear of the ground is armed at once.
    pub fn launch(&mut self, z: f64, vz: f64) {
        self.launch_at([self.x[0], z, self.x[2], vz]);
    }

    /// As `launch`, from the mechanical state `[y, z, vy, vz]`.
    pub fn launch_at(&mut self, q: [f64; 4]) {
        self.contact = [Contact::Flight { armed: false }; 2];
        self.x[..4].copy_from_slice(&q);
        self.fsal = None;
        self.refresh_guards();
    }

    /// Replaces the ground (the stride map's ground input) and re-evaluates the contact guards on it.
    pub fn set_terrain(&mut self, terrain: Terrain) {
        self.terrain = terrain;
        self.fsal = None;
        self.refresh_guards();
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

    pub(super) fn accumulate_mode_time(&mut self, h: f64) {
        let n = self.contact.iter().filter(|c| c.in_stance()).count();
        self.counters.mode_time[n] += h;
    }

    /// Advances to `t_end` or to the first requested stop, whichever comes first.
    pub fn advance(&mut self, t_end: f64, stop: StopAt) -> Stop {
        if self.plant.integrator.is_adaptive() {
            self.advance_adaptive(t_end, stop)
        } else {
            self.advance_fixed(t_end, stop)
        }
    }

    /// A trajectory sample of the current point.
    pub fn sample(&self) -> Sample {
        self.sample_at(self.t, &self.x)
    }

    /// A trajectory sample of `(t, x)` with the current contacts and clock segment.
    fn sample_at(&self, t: f64, x: &State) -> Sample {
        let mut s = Sample { t, y: x[0], z: x[1], vy: x[2], vz: x[3], ..Default::default() };
        for j in 0..2 {
            match self.stance_leg(j, t, x) {
                Some(leg) => {
                    s.phi[j] = leg.phi;
                    s.zeta[j] = leg.zeta;
                    s.stance[j] = true;
                    s.tau[j] = leg.tau;
                    s.power += leg.electrical_power;
                }
                None => {
                    s.phi[j] = wrap_angle(self.flight_angle(j, t));
                    s.zeta[j] = self.robot.leg_length;
                }
            }
        }
        s
    }

    fn push_sample(&mut self) {
        let (t, x) = (self.t, self.x);
        self.push_sample_at(t, &x);
    }

    fn push_sample_at(&mut self, t: f64, x: &State) {
        if self.record.is_some() {
            let s = self.sample_at(t, x);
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
