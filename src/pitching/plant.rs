//! The pitching plant's state and stepper: error-controlled DOP853 (`crate::ode`, on the 9-component
//! state) while any leg is in stance, closed-form flight (ballistic translation, constant pitch rate)
//! when none is, and every leg's touchdown and liftoff located as the first root of its switching
//! function.
//!
//! - Steps end on clock corners (the reference rate jumps) and on eq. (9)'s saturation kinks, located on
//!   the dense output and re-stepped to, as the point plant does.
//! - A flight foot's guard is searched on a grid proven root-free by a Lipschitz bound (`first_root`),
//!   so a foot that dips below the ground and back inside a step is not missed; a stance leg's liftoff
//!   guard (a force, without such a bound) is checked on a `LIFTOFF_GRID` grid of the dense output.
//! - Legs whose roots lie within `SIMULTANEOUS` of the first are switched together, in a fixed order
//!   (tripod, then front to rear): a pitched landing switches several legs within one step, and a
//!   level one (`lock_pitch`) switches a tripod's three legs at one instant.
//! - A guard that jumps through zero at a clock corner (a vertical-force guard, through the PD's
//!   derivative term) fires there.

use serde::{Deserialize, Serialize};

use super::body::Body;
use super::dynamics::{PState, DIM, LEGS, MIDDLE};
use crate::clock::{Clock, SegmentKind};
use crate::error::{Result, SimError};
use crate::ode::dop853::{Dop853, Step};
use crate::ode::{Controller, Crossing, DenseStep, Method, Tolerances};
use crate::params::{Config, Gait, Motor, Plant, Robot, TouchdownRule};
use crate::sim::{crossing_root, illinois, Stop as SimStop, StopAt, Termination};
use crate::terrain::{Terrain, MAX_HEIGHT};

/// Events are located to this, s (the point model's `ROOT_TIME_TOL`).
const ROOT_TIME_TOL: f64 = 1e-12;
/// Roots within this of the first are one event instant, s.
const SIMULTANEOUS: f64 = 1e-12;
const ROOT_MAX_ITER: usize = 100;
/// A flight guard must rise this far above zero to be armed, m.
const ARM_MARGIN: f64 = 1e-10;
/// Spacing of the dense-output grid on which a stance leg's liftoff guard is checked for a dip, s.
const LIFTOFF_GRID: f64 = 2e-3;
/// Re-steps allowed to converge on one saturation kink.
const KINK_ITER: usize = 8;
/// Passes of the loop without progress before it is taken for a bug.
const MAX_STALLED_PASSES: u32 = 10_000;
/// Safety factor on the Lipschitz bounds of the flight and fall guards.
const LIP_SAFETY: f64 = 2.0;

/// Contact state of one leg; `armed`: its guard has been positive since its last switch. A stance
/// foot is pinned at `(anchor + s_i, foot_z)`, `s_i` the hip's offset along the body: the anchor is where
/// the foot would be for a level body's middle hip, so that the legs of a level tripod (and of
/// `lock_pitch`) compute the same leg vector to the last bit (see `Pitching::hip_to_foot`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Contact {
    Flight { armed: bool },
    Stance { anchor: f64, foot_z: f64, armed: bool },
}

impl Contact {
    pub fn in_stance(&self) -> bool {
        matches!(self, Contact::Stance { .. })
    }
    pub fn armed(&self) -> bool {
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

/// What happened to a leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LegEventKind {
    Touchdown,
    Liftoff,
}

/// A leg's event: tripod `j` (0, 1), leg `i` (0 front, 1 middle, 2 rear), time, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LegEvent {
    pub t: f64,
    pub tripod: usize,
    pub leg: usize,
    pub kind: LegEventKind,
}

/// Tripod 1's middle-leg touchdown: the pitching stride map's section (docs/PITCHING.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Section {
    pub t: f64,
    /// COM speed, m/s, and heading above horizontal, rad.
    pub v: f64,
    pub delta: f64,
    /// Touchdown time minus the start of tripod 1's nearest slow sweep, s.
    pub tau: f64,
    /// Pitch, rad (counter-clockwise, nose up), and pitch rate, rad/s.
    pub theta: f64,
    pub omega: f64,
    pub y: f64,
    pub z: f64,
    /// Each stance leg's foot minus the COM, fore-aft, m (`None` in flight), `[tripod][leg]`.
    pub feet: [[Option<f64>; LEGS]; 2],
    /// Ground height at tripod 1's middle foot, m (0 on flat ground; the point model's `ground`).
    #[serde(default)]
    pub ground: f64,
}

impl Section {
    /// Tripod 2's middle foot minus the COM: the point model's `p_rel`.
    pub fn p_rel(&self) -> Option<f64> {
        self.feet[1][MIDDLE]
    }
}

/// Counters of the stepping, as `crate::sim::Counters` keeps them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    pub steps: u64,
    pub rejected_steps: u64,
    pub rhs_evals: u64,
    pub guard_evals: u64,
    pub events: u64,
    pub touchdowns: u64,
    pub liftoffs: u64,
    /// Time with 0, 1..=6 legs in stance, s.
    pub mode_time: [f64; 7],
}

impl Counters {
    /// What was counted since the snapshot `before` (a stride's counters, as `crate::sim::Counters::since`).
    pub fn since(&self, before: &Counters) -> Counters {
        let (a, b) = (before, self);
        Counters {
            steps: b.steps - a.steps,
            rejected_steps: b.rejected_steps - a.rejected_steps,
            rhs_evals: b.rhs_evals - a.rhs_evals,
            guard_evals: b.guard_evals - a.guard_evals,
            events: b.events - a.events,
            touchdowns: b.touchdowns - a.touchdowns,
            liftoffs: b.liftoffs - a.liftoffs,
            mode_time: std::array::from_fn(|i| b.mode_time[i] - a.mode_time[i]),
        }
    }
}

/// Why `advance` returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    Time,
    Touchdown1,
    Terminated(Termination),
}

/// The switching values at one point.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
struct Guards {
    leg: [[f64; LEGS]; 2],
    margin: [[f64; LEGS]; 2],
    fall: [f64; 3],
}

/// What a located root does.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Root {
    Switch(usize, usize),
    Arm(usize, usize),
    Fall,
    /// A search spent its budget: the segment ends here, nothing fires.
    Resume,
}

/// The first root search's outcome.
enum Search {
    Root(f64),
    Clear,
    Until(f64),
}

/// The pitching RHex-SLIP plant.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Pitching {
    pub(crate) robot: Robot,
    pub(crate) motor: Motor,
    pub(crate) plant: Plant,
    pub(crate) body: Body,
    pub(crate) t: f64,
    pub(crate) x: PState,
    /// `[tripod][leg]`, legs front to rear.
    pub(crate) legs: [[Contact; LEGS]; 2],
    pub(crate) clock: Clock,
    /// The ground (`[terrain]`); flat unless configured.
    #[serde(default)]
    pub(crate) terrain: Terrain,
    guard: Guards,
    /// `fixed_angle`: the tripod allowed to touch down next.
    pub(crate) td_turn: usize,
    ctl: Controller,
    #[serde(skip)]
    fsal: Option<PState>,
    pub(crate) counters: Counters,
    pub(crate) status: Option<Termination>,
    pub(crate) events_in_stride: u32,
    /// Steps (accepted and rejected) since the stride began: past `plant.max_steps_per_stride` the
    /// stride ends as `step_budget`, as the point model's (a plant too stiff for the explicit stepper
    /// would otherwise crawl inside one call).
    #[serde(default)]
    pub(crate) steps_in_stride: u32,
    pub(crate) last_touchdown: Option<Section>,
    /// Smallest and largest pitch seen since `reset_pitch_range` (at step ends and events), rad.
    pub(crate) pitch_range: (f64, f64),
    #[serde(skip)]
    event_log: Option<Vec<LegEvent>>,
    /// Stopped exactly at a stride boundary, before the clock rolled over it (`advance_to`).
    #[serde(default)]
    pub(crate) paused_at_boundary: bool,
}

impl Pitching {
    /// The plant at the first touchdown of tripod 1 from `cfg.initial` (pitch and pitch rate 0).
    pub fn new(cfg: &Config, body: &Body) -> Result<Pitching> {
        cfg.validate()?;
        Pitching::at_touchdown(
            cfg,
            body,
            cfg.gait(),
            cfg.initial_speed(),
            cfg.initial.heading,
            cfg.initial.phase,
            0.0,
            0.0,
        )
    }

    /// The plant at a touchdown of tripod 1's middle leg with section coordinates `(v, delta, tau)`,
    /// pitch `theta` and rate `omega`, the clock with constant `gait` and tripod 1's cycle at t = 0. Every
    /// other leg whose clock foot is at or below the ground is in stance with its foot where the leg's
    /// direction meets the ground (the point model's `[initial]` rule, leg by leg); the rest are in flight.
    #[allow(clippy::too_many_arguments)]
    pub fn at_touchdown(
        cfg: &Config,
        body: &Body,
        gait: Gait,
        v: f64,
        delta: f64,
        tau: f64,
        theta: f64,
        omega: f64,
    ) -> Result<Pitching> {
        gait.validate("gait")?;
        for (name, val) in [("speed", v), ("heading", delta), ("phase", tau), ("theta", theta), ("omega", omega)] {
            if !val.is_finite() {
                return Err(SimError::Config(format!("initial.{name} = {val} must be finite")));
            }
        }
        let (theta, omega) = if body.lock_pitch { (0.0, 0.0) } else { (theta, omega) };
        let t0 = gait.t_c - gait.t_s() + tau;
        let clock = Clock::with_convention(gait, t0, 0.0, cfg.plant.sweep_convention());
        let mut p = Pitching::blank(cfg, body, clock, t0)?;
        let l = p.robot.leg_length;
        let phi1 = p.flight_hip_angle(0, t0) - theta;
        p.x = [0.0, l * phi1.cos(), v * delta.cos(), v * delta.sin(), theta, omega, 0.0, 0.0, 0.0];
        for j in 0..2 {
            for i in 0..LEGS {
                let hz = p.hip(i, &p.x)[1];
                let phi = p.flight_hip_angle(j, t0) - theta;
                let below = hz - l * phi.cos() <= 0.0 && phi.cos() > 0.0;
                let auto = j == 0 || p.plant.touchdown == TouchdownRule::Clock;
                let level = p.x[0] + p.level_offset(i, theta);
                p.legs[j][i] = if (j, i) == (0, MIDDLE) {
                    Contact::Stance { anchor: level - l * phi.sin(), foot_z: 0.0, armed: false }
                } else if below && auto {
                    Contact::Stance { anchor: level - hz * phi.tan(), foot_z: 0.0, armed: false }
                } else {
                    Contact::Flight { armed: false }
                };
            }
        }
        p.td_turn = 1;
        p.refresh_guards();
        p.last_touchdown = Some(p.section());
        p.reset_pitch_range();
        Ok(p)
    }

    /// The plant at a section state of the stride map (`pitching::periodic`): tripod 1's middle leg
    /// touching down with `(v, delta, tau, theta, omega)` as in `at_touchdown`, and every other leg in
    /// stance with its anchor at `anchors[j][i]` relative to the COM (`Some`: the foot's fore-aft position
    /// minus its hip's level position `y + s_i`, m; `Pitching::anchors` reads it back) or in flight
    /// (`None`). `anchors[0][MIDDLE]` is ignored (the touchdown places that foot). Legs are armed where
    /// their guard is positive, as after any event.
    #[allow(clippy::too_many_arguments)]
    pub fn at_section(
        cfg: &Config,
        body: &Body,
        gait: Gait,
        v: f64,
        delta: f64,
        tau: f64,
        theta: f64,
        omega: f64,
        anchors: &[[Option<f64>; LEGS]; 2],
    ) -> Result<Pitching> {
        let mut p = Pitching::at_touchdown(cfg, body, gait, v, delta, tau, theta, omega)?;
        for (j, row) in anchors.iter().enumerate() {
            for (i, a) in row.iter().enumerate() {
                if (j, i) == (0, MIDDLE) {
                    continue;
                }
                p.legs[j][i] = match a {
                    Some(a) if a.is_finite() => Contact::Stance { anchor: p.x[0] + a, foot_z: 0.0, armed: false },
                    Some(a) => return Err(SimError::Config(format!("anchor of leg ({j}, {i}) = {a} must be finite"))),
                    None => Contact::Flight { armed: false },
                };
            }
        }
        p.refresh_guards();
        p.last_touchdown = Some(p.section());
        p.reset_pitch_range();
        Ok(p)
    }

    /// Every stance leg's anchor relative to the COM (`anchor - y`, the coordinate `at_section` takes),
    /// `None` for a flight leg, `[tripod][leg]`.
    pub fn anchors(&self) -> [[Option<f64>; LEGS]; 2] {
        let y = self.x[0];
        self.legs.map(|row| {
            row.map(|c| match c {
                Contact::Stance { anchor, .. } => Some(anchor - y),
                Contact::Flight { .. } => None,
            })
        })
    }

    /// The plant in flight at time `t0` with `q = [y, z, vy, vz, theta, omega]`, the clock with constant
    /// `gait` and tripod 1's cycle at t = 0 (a test's pitched landing); under `fixed_angle` tripod 1
    /// touches down first.
    pub fn in_flight(cfg: &Config, body: &Body, gait: Gait, t0: f64, q: [f64; 6]) -> Result<Pitching> {
        gait.validate("gait")?;
        if !(t0.is_finite() && q.iter().all(|v| v.is_finite())) {
            return Err(SimError::Config("the flight state and time must be finite".into()));
        }
        let clock = Clock::with_convention(gait, t0, 0.0, cfg.plant.sweep_convention());
        let mut p = Pitching::blank(cfg, body, clock, t0)?;
        p.x[..6].copy_from_slice(&q);
        if body.lock_pitch {
            p.x[4] = 0.0;
            p.x[5] = 0.0;
        }
        p.td_turn = 0;
        p.refresh_guards();
        p.reset_pitch_range();
        Ok(p)
    }

    fn blank(cfg: &Config, body: &Body, clock: Clock, t0: f64) -> Result<Pitching> {
        cfg.validate()?;
        body.validate()?;
        super::body::check_supported(cfg)?;
        Ok(Pitching {
            robot: cfg.robot,
            motor: cfg.motor,
            plant: cfg.plant,
            body: *body,
            t: t0,
            x: [0.0; DIM],
            legs: [[Contact::Flight { armed: false }; LEGS]; 2],
            clock,
            terrain: Terrain::build(&cfg.terrain),
            guard: Guards::default(),
            td_turn: 0,
            ctl: Controller::default(),
            fsal: None,
            counters: Counters::default(),
            status: None,
            events_in_stride: 0,
            steps_in_stride: 0,
            last_touchdown: None,
            pitch_range: (0.0, 0.0),
            event_log: None,
            paused_at_boundary: false,
        })
    }

    pub fn t(&self) -> f64 {
        self.t
    }
    /// `[y, z, vy, vz, theta, omega, motor work, damper loss, electrical energy]`.
    pub fn state(&self) -> &PState {
        &self.x
    }
    pub fn legs(&self) -> &[[Contact; LEGS]; 2] {
        &self.legs
    }
    pub fn body(&self) -> &Body {
        &self.body
    }
    pub fn clock(&self) -> &Clock {
        &self.clock
    }
    /// The ground.
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }
    /// Replaces the ground and re-evaluates the guards on it.
    pub fn set_terrain(&mut self, terrain: Terrain) {
        self.terrain = terrain;
        self.fsal = None;
        self.refresh_guards();
    }
    pub fn counters(&self) -> &Counters {
        &self.counters
    }
    pub fn status(&self) -> Option<Termination> {
        self.status
    }
    pub fn last_touchdown(&self) -> Option<Section> {
        self.last_touchdown
    }
    /// Pitch range since the last `reset_pitch_range`, rad.
    pub fn pitch_range(&self) -> (f64, f64) {
        self.pitch_range
    }
    pub fn reset_pitch_range(&mut self) {
        self.pitch_range = (self.x[4], self.x[4]);
    }
    /// Starts logging every leg's touchdown and liftoff.
    pub fn start_event_log(&mut self) {
        self.event_log = Some(Vec::new());
    }
    pub fn event_log(&self) -> Option<&[LegEvent]> {
        self.event_log.as_deref()
    }

    /// Total mechanical energy: translational and rotational kinetic, gravitational, and the stance
    /// legs' springs, J.
    pub fn mechanical_energy(&self) -> f64 {
        let [_, z, vy, vz, _, omega, ..] = self.x;
        let (m, g) = (self.robot.mass, self.robot.gravity);
        let rot = if self.body.lock_pitch { 0.0 } else { 0.5 * self.body.inertia * omega * omega };
        let mut e = 0.5 * m * (vy * vy + vz * vz) + rot + m * g * z;
        for j in 0..2 {
            for i in 0..LEGS {
                if let Some(l) = self.stance_force(j, i, self.t, &self.x) {
                    e += l.spring_energy;
                }
            }
        }
        e
    }

    /// Angular momentum about the COM, kg m^2/s (the legs are massless).
    pub fn angular_momentum(&self) -> f64 {
        self.body.inertia * self.x[5]
    }

    /// The section state at the current point.
    pub(crate) fn section(&self) -> Section {
        let [y, z, vy, vz, theta, omega, ..] = self.x;
        let feet = [0, 1].map(|j| {
            [0, 1, 2].map(|i| match self.legs[j][i] {
                Contact::Stance { anchor, .. } => Some(anchor + self.hip_offset(i) - y),
                Contact::Flight { .. } => None,
            })
        });
        Section {
            t: self.t,
            v: vy.hypot(vz),
            delta: vz.atan2(vy),
            tau: self.clock.phase_1(self.t),
            theta,
            omega,
            y,
            z,
            feet,
            ground: match self.legs[0][MIDDLE] {
                Contact::Stance { foot_z, .. } => foot_z,
                Contact::Flight { .. } => self.terrain.height(y),
            },
        }
    }

    fn tolerances(&self) -> Tolerances {
        let s = self.plant.stepping();
        Tolerances { rtol: s.rtol, atol: s.atol, h_max: s.max_step, halve_at_cap: s.halve_at_cap }
    }

    fn any_stance(&self, j: usize) -> bool {
        self.legs[j].iter().any(|c| c.in_stance())
    }

    /// May tripod `j`'s flight legs touch down (`fixed_angle`: in turn, and the rest of a tripod whose
    /// stance has begun)?
    fn turn_ok(&self, j: usize) -> bool {
        self.plant.touchdown == TouchdownRule::Clock || self.td_turn == j || self.any_stance(j)
    }

    fn guards(&mut self, t: f64, x: &PState) -> Guards {
        self.counters.guard_evals += 1;
        let mut g = Guards { fall: self.fall_values(x), ..Guards::default() };
        for j in 0..2 {
            for i in 0..LEGS {
                g.leg[j][i] = self.leg_guard(j, i, t, x);
                g.margin[j][i] = self.saturation_margin(j, i, t, x);
            }
        }
        g
    }

    fn refresh_guards(&mut self) {
        let (t, x) = (self.t, self.x);
        self.guard = self.guards(t, &x);
        self.arm_positive();
    }

    fn arm_positive(&mut self) {
        for j in 0..2 {
            let ok = self.turn_ok(j);
            for i in 0..LEGS {
                let c = &mut self.legs[j][i];
                let margin = if c.in_stance() { 0.0 } else { ARM_MARGIN };
                if self.guard.leg[j][i] > margin && (ok || c.in_stance()) {
                    c.arm();
                }
            }
        }
    }

    fn note_pitch(&mut self) {
        let th = self.x[4];
        self.pitch_range = (self.pitch_range.0.min(th), self.pitch_range.1.max(th));
    }

    fn stance_count(&self) -> usize {
        self.legs.iter().flatten().filter(|c| c.in_stance()).count()
    }

    /// Applies leg `(j, i)`'s event at the current point; true for tripod 1's middle-leg touchdown.
    fn switch(&mut self, j: usize, i: usize) -> bool {
        self.counters.events += 1;
        self.events_in_stride += 1;
        let kind = if self.legs[j][i].in_stance() { LegEventKind::Liftoff } else { LegEventKind::Touchdown };
        if let Some(log) = self.event_log.as_mut() {
            log.push(LegEvent { t: self.t, tripod: j, leg: i, kind });
        }
        match kind {
            LegEventKind::Touchdown => {
                let l = self.robot.leg_length;
                let level = self.x[0] + self.level_offset(i, self.x[4]);
                let ([foot_y, foot_z], phi) = self.clock_foot(j, i, self.t, &self.x);
                let first = !self.any_stance(j);
                // Pinned where it meets the ground (`Terrain::foothold`, the point model's rule): on a tread
                // at its height, the anchor formed as on flat ground; on a riser's face where it met it.
                let (anchor, foot_z) = match self.terrain.foothold(foot_y, foot_z) {
                    [y, z] if y == foot_y => (level - l * phi.sin(), z),
                    [y, z] => (y - self.hip_offset(i), z),
                };
                self.legs[j][i] = Contact::Stance { anchor, foot_z, armed: false };
                self.counters.touchdowns += 1;
                if self.plant.touchdown == TouchdownRule::FixedAngle && first {
                    self.td_turn = 1 - j;
                }
                if (j, i) == (0, MIDDLE) {
                    self.last_touchdown = Some(self.section());
                    return true;
                }
            }
            LegEventKind::Liftoff => {
                self.legs[j][i] = Contact::Flight { armed: false };
                self.counters.liftoffs += 1;
            }
        }
        false
    }

    /// Counts `n` steps of this stride; past `plant.max_steps_per_stride` the stride ends as `step_budget`.
    fn count_steps(&mut self, n: u64) {
        let n = u32::try_from(n).unwrap_or(u32::MAX);
        self.steps_in_stride = self.steps_in_stride.saturating_add(n);
        if self.steps_in_stride > self.plant.max_steps_per_stride && self.status.is_none() {
            self.status = Some(Termination::StepBudget);
        }
    }

    fn check_storm(&mut self) {
        if self.events_in_stride > self.plant.max_events_per_stride && self.status.is_none() {
            self.status = Some(Termination::EventStorm);
        }
    }

    /// Non-finite state, a fall (COM or a body end), or an impossible stance leg.
    fn check_state(&mut self) {
        if self.status.is_some() {
            return;
        }
        // Diverged, as the point model reads it: non-finite, or so far beyond any stride (1e9 m, 1e6 m/s)
        // that the stepper's arithmetic has stopped meaning anything.
        let bounded = self.x[..2].iter().all(|v| v.abs() <= crate::sim::DIVERGED_POSITION)
            && self.x[2..4].iter().all(|v| v.abs() <= crate::sim::DIVERGED_SPEED);
        if !self.x.iter().all(|v| v.is_finite()) || !bounded {
            self.status = Some(Termination::NonFinite);
            return;
        }
        if self.fall_values(&self.x).iter().any(|&f| f < 0.0) {
            self.status = Some(Termination::Fall);
            return;
        }
        for j in 0..2 {
            for i in 0..LEGS {
                if let Contact::Stance { anchor, foot_z, .. } = self.legs[j][i] {
                    let [qy, qz] = self.hip_to_foot(i, anchor, foot_z, &self.x);
                    let zeta = qy.hypot(qz);
                    if qz <= 0.0 || zeta < self.plant.min_leg_fraction * self.robot.leg_length {
                        self.status = Some(Termination::LegGeometry);
                        return;
                    }
                }
            }
        }
    }

    /// Advances to `t_end`, or to tripod 1's next middle-leg touchdown when `stop_at_touchdown`.
    pub fn advance(&mut self, t_end: f64, stop_at_touchdown: bool) -> Stop {
        let stop = StopAt { touchdown_1: stop_at_touchdown, stride_boundary: false };
        match self.advance_to(t_end, stop) {
            SimStop::Touchdown1 => Stop::Touchdown1,
            SimStop::Terminated(t) => Stop::Terminated(t),
            // Only asked for with `stride_boundary`.
            SimStop::Time | SimStop::StrideBoundary => Stop::Time,
        }
    }

    /// Advances to `t_end` or to the first requested stop, as the point model's `Sim::advance` does
    /// (the env's stepping): a stride boundary (the end of tripod 1's slow sweep) stops before the
    /// clock rolls over it, so that a gait commanded there is the one tripod 1's recirculation takes;
    /// a touchdown at that corner is reported first and the corner is handled on the next call. Without
    /// `stride_boundary` the stepping is `advance`'s, unchanged.
    pub fn advance_to(&mut self, t_end: f64, stop: StopAt) -> SimStop {
        self.fsal = None;
        let mut stalled = 0;
        loop {
            if let Some(term) = self.status {
                return SimStop::Terminated(term);
            }
            stalled += 1;
            if stalled > MAX_STALLED_PASSES {
                self.status = Some(Termination::Internal);
                continue;
            }
            if self.t >= t_end {
                return SimStop::Time;
            }
            let corner = self.clock.next_corner();
            let target = t_end.min(corner);
            let (t_before, ev_before) = (self.t, self.events_in_stride);
            let mut td1 = if self.legs.iter().flatten().any(|c| c.in_stance()) {
                self.stance_step(target)
            } else {
                self.flight_segment(target)
            };
            if self.status.is_none() && self.t >= corner {
                if let Some(early) = self.pause_at_corner(stop, td1) {
                    self.note_pitch();
                    return early;
                }
                self.fsal = None;
                if self.clock.roll(self.t).stride_boundary {
                    self.events_in_stride = 0;
                    self.steps_in_stride = 0;
                }
                td1 |= self.settle_jumps();
            }
            if self.t > t_before || self.events_in_stride != ev_before {
                stalled = 0;
            }
            self.note_pitch();
            self.check_state();
            if td1 && stop.touchdown_1 && self.status.is_none() {
                return SimStop::Touchdown1;
            }
        }
    }

    /// At a clock corner under `stride_boundary` stops: the stop to report before the clock rolls (a
    /// touchdown of tripod 1 here, then once the stride boundary), as `Sim::at_corner` orders them.
    fn pause_at_corner(&mut self, stop: StopAt, td1: bool) -> Option<SimStop> {
        if !stop.stride_boundary {
            return None;
        }
        if td1 && stop.touchdown_1 {
            return Some(SimStop::Touchdown1);
        }
        let s = self.clock.seg[0];
        let at_boundary = s.kind == SegmentKind::SlowSweep && s.t1 <= self.t;
        if at_boundary && !self.paused_at_boundary {
            self.paused_at_boundary = true;
            return Some(SimStop::StrideBoundary);
        }
        self.paused_at_boundary = false;
        None
    }

    /// Sets `[y, z, vy, vz, theta, omega]` (the env's `set_com`), the guards re-evaluated there.
    pub fn set_coordinates(&mut self, q: [f64; 6]) {
        self.x[..6].copy_from_slice(&q);
        self.fsal = None;
        self.refresh_guards();
    }

    /// The env's perturbation at tripod 1's touchdown (`crate::env`): the COM speed changed by `dv` (not
    /// below 0) and its heading by `dh`, the clock delayed by `dt`; the recorded section takes the new
    /// speed, heading and phase, and the guards are re-evaluated on the changed state.
    pub fn kick(&mut self, dv: f64, dh: f64, dt: f64) {
        let (vy, vz) = (self.x[2], self.x[3]);
        let v = (vy.hypot(vz) + dv).max(0.0);
        let h = vz.atan2(vy) + dh;
        self.x[2] = v * h.cos();
        self.x[3] = v * h.sin();
        self.clock.shift(dt);
        if let Some(td) = self.last_touchdown.as_mut() {
            td.v = v;
            td.delta = h;
            td.tau = self.clock.phase_1(td.t);
        }
        self.fsal = None;
        self.refresh_guards();
    }

    /// After a discontinuity of the right-hand side (a clock corner): fires each armed stance leg
    /// whose liftoff guard jumped from `> 0` to `<= 0` (flight guards are continuous in time).
    fn settle_jumps(&mut self) -> bool {
        let before = self.guard;
        let (t, x) = (self.t, self.x);
        let now = self.guards(t, &x);
        for j in 0..2 {
            for i in 0..LEGS {
                let c = self.legs[j][i];
                if c.in_stance() && c.armed() && before.leg[j][i] > 0.0 && now.leg[j][i] <= 0.0 {
                    self.switch(j, i);
                }
            }
        }
        self.check_storm();
        self.refresh_guards();
        false
    }

    /// The saturation margin that changed sign over a (rejected) attempt, for `ode::controlled`'s retry.
    fn kink_crossing(&self, st: &Step<DIM>) -> Option<Crossing> {
        let mut best: Option<Crossing> = None;
        for j in 0..2 {
            for i in 0..LEGS {
                let g0 = self.guard.margin[j][i];
                let g1 = self.saturation_margin(j, i, st.t1(), st.x1());
                if (g0 > 0.0) != (g1 > 0.0) {
                    let c = Crossing { which: 3 * j + i, g0, g1 };
                    if best.is_none_or(|b| c.g0 / (c.g0 - c.g1) < b.g0 / (b.g0 - b.g1)) {
                        best = Some(c);
                    }
                }
            }
        }
        best
    }

    /// A Lipschitz bound on `|g'|` over a step for a point at fore-aft offset `s` along the body whose
    /// height is measured, plus `extra` (a flight leg's `zeta_0 |psi' - omega|`). `vy`: a bound on the
    /// COM's fore-aft speed where the guard is a clearance from a riser in reach (`riser_in_reach`; the
    /// clearance is 1-Lipschitz in the max-norm of the point's motion), else 0.
    fn height_lipschitz(x0: &[f64], x1: &[f64], accel: f64, h: f64, s: f64, omega_extra: f64, vy: f64) -> f64 {
        let vz = x0[3].abs().max(x1[3].abs()) + 0.5 * accel * h;
        let w = x0[5].abs().max(x1[5].abs());
        LIP_SAFETY * (vz.max(vy) + s.abs() * w + omega_extra) + 1e-9
    }

    /// Is a riser within reach of any guard's point (a foot or a body end) while the COM's fore-aft
    /// position stays in `[y0, y1]` and its height below `z_max` in magnitude? Away from risers every
    /// guard is a vertical gap `u` to the tread under its point (the clearance is `u` wherever no riser
    /// lies within `|u|` of the point), whose rate the vertical bounds bound; `|u|` is at most the COM's
    /// height, the point's reach along the body and the leg, the fall height and `MAX_HEIGHT`. On flat
    /// ground never, so flat runs keep their arithmetic.
    fn riser_in_reach(&self, y0: f64, y1: f64, z_max: f64) -> bool {
        if self.terrain.is_flat() {
            return false;
        }
        let arm = (0.5 * self.body.length).max(self.body.hip_spacing) + self.robot.leg_length;
        let gap = z_max + arm + self.plant.min_height + MAX_HEIGHT;
        let reach = arm + gap;
        self.terrain.has_riser_within(y0.min(y1) - reach, y0.max(y1) + reach)
    }

    /// One accepted step in stance towards `target`, cut at the first event. True for tripod 1's
    /// middle-leg touchdown.
    fn stance_step(&mut self, target: f64) -> bool {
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
        let tol = self.tolerances();
        let mut ctl = self.ctl;
        let (mut st, stats) =
            <Dop853 as Method<DIM>>::step(&*self, &mut ctl, &tol, t0, &x0, &k1, target - t0, |s| self.kink_crossing(s));
        self.ctl = ctl;
        self.counters.rhs_evals += stats.evals;
        self.counters.rejected_steps += stats.rejected;
        self.counters.steps += 1;
        self.count_steps(1 + stats.rejected);
        let mut reached = st.h() >= target - t0;
        let mut g1 = self.guards(st.t1(), st.x1());
        // Eq. (9)'s kink: the stages beyond it saw the other branch, so the step is redone up to it.
        let mut kinked: Option<(usize, usize)> = None;
        for _ in 0..KINK_ITER {
            let g0 = self.guard.margin;
            let crossed: Vec<(usize, usize)> = (0..2)
                .flat_map(|j| (0..LEGS).map(move |i| (j, i)))
                .filter(|&(j, i)| (g0[j][i] > 0.0) != (g1.margin[j][i] > 0.0))
                .collect();
            if crossed.is_empty() {
                break;
            }
            let n = st.prepare(&*self);
            self.counters.rhs_evals += n;
            let (mut first, mut which) = (f64::INFINITY, (0, 0));
            for &(j, i) in &crossed {
                let f = |s: f64| self.saturation_margin(j, i, t0 + s, &st.at(t0 + s));
                let r = crossing_root(&f, 0.0, g0[j][i], st.h(), g1.margin[j][i]);
                if r < first {
                    (first, which) = (r, (j, i));
                }
            }
            if st.h() - first <= ROOT_TIME_TOL {
                break;
            }
            kinked = Some(which);
            let (re, stats) = <Dop853 as Method<DIM>>::step_exact(&*self, t0, &x0, &k1, first);
            self.counters.rhs_evals += stats.evals;
            self.counters.steps += 1;
            self.count_steps(1);
            st = re;
            reached = false;
            g1 = self.guards(st.t1(), st.x1());
        }
        if let Some((j, i)) = kinked {
            // Landed on the kink to the root's tolerance: take the margin as crossed.
            let g0 = self.guard.margin[j][i];
            if (g0 > 0.0) == (g1.margin[j][i] > 0.0) {
                g1.margin[j][i] = if g0 > 0.0 { 0.0 } else { f64::MIN_POSITIVE };
            }
        }
        let roots = self.step_roots(&mut st, &g1);
        let h = st.h();
        let first = roots.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
        let n_stance = self.stance_count();
        if first.is_finite() && first <= h {
            let x_ev = st.at(t0 + first);
            self.counters.mode_time[n_stance] += first;
            self.t = t0 + first;
            self.x = x_ev;
            self.fire(&roots, first)
        } else {
            self.counters.mode_time[n_stance] += h;
            self.t = if reached { target } else { st.t1() };
            self.x = *st.x1();
            self.guard = g1;
            self.arm_positive();
            if !reached {
                self.fsal = Some(*st.k_end());
            }
            false
        }
    }

    /// Every root inside the step `st` of a guard that may reach zero, with what it does.
    fn step_roots(&mut self, st: &mut Step<DIM>, g1: &Guards) -> Vec<(f64, Root)> {
        let (t0, h, x0, x1) = (st.t0(), st.h(), self.x, *st.x1());
        let accel = LIP_SAFETY * st.max_accel_z();
        let l0 = self.robot.leg_length;
        // Near a riser the guards move with the points' fore-aft speed too: bounded by the COM's speed at
        // the step's ends and its stages, widened by the vertical acceleration bound over half the step
        // (the stance forces' fore-aft part is below their vertical part plus the weight on this robot).
        let vy = if self.terrain.is_flat() {
            0.0
        } else {
            let probes = st.probes();
            let vmax = probes.iter().map(|p| p.1[2].abs()).fold(x0[2].abs().max(x1[2].abs()), f64::max);
            let vy = LIP_SAFETY * vmax + 0.5 * accel * h;
            let zmax = x0[1].abs().max(x1[1].abs()) + (x0[3].abs().max(x1[3].abs()) + accel * h) * h;
            if self.riser_in_reach(x0[0] - vy * h, x1[0] + vy * h, zmax) {
                vy
            } else {
                0.0
            }
        };
        // Which guards need the dense output: a sign change at the end, a liftoff guard over a long step,
        // or a flight or fall guard whose Lipschitz cones from the ends do not prove it positive.
        let mut todo: Vec<(usize, usize, f64)> = Vec::new(); // (j, i, Lipschitz or 0 for a liftoff grid)
        for j in 0..2 {
            let ok = self.turn_ok(j);
            for i in 0..LEGS {
                let c = self.legs[j][i];
                let (ga, gb) = (self.guard.leg[j][i], g1.leg[j][i]);
                match c {
                    Contact::Stance { armed, .. } => {
                        if armed && ga > 0.0 && (gb <= 0.0 || h > 2.0 * LIFTOFF_GRID) {
                            todo.push((j, i, 0.0));
                        }
                    }
                    Contact::Flight { armed } => {
                        if !ok {
                            continue;
                        }
                        let extra = l0 * (self.flight_hip_rate(j).abs() + x0[5].abs().max(x1[5].abs()));
                        let lip = Self::height_lipschitz(&x0, &x1, accel, h, self.hip_offset(i), extra, vy);
                        let (a, b) = if armed { (ga, gb) } else { (ARM_MARGIN - ga, ARM_MARGIN - gb) };
                        if a > 0.0 && (b <= 0.0 || a + b <= lip * h) {
                            todo.push((j, i, lip));
                        }
                    }
                }
            }
        }
        let half = 0.5 * self.body.length;
        let fall_lip = [0.0, half, half].map(|s| Self::height_lipschitz(&x0, &x1, accel, h, s, 0.0, vy));
        let falls: Vec<usize> = (0..3)
            .filter(|&k| {
                let (a, b) = (self.guard.fall[k], g1.fall[k]);
                a > 0.0 && (b <= 0.0 || a + b <= fall_lip[k] * h)
            })
            .collect();
        if todo.is_empty() && falls.is_empty() {
            return Vec::new();
        }
        let n = st.prepare(&*self);
        self.counters.rhs_evals += n;
        let st = &*st;
        let mut roots = Vec::new();
        for &(j, i, lip) in &todo {
            let armed = self.legs[j][i].armed();
            let ga = self.guard.leg[j][i];
            let f = |s: f64| self.leg_guard(j, i, t0 + s, &st.at(t0 + s));
            let found = if self.legs[j][i].in_stance() {
                grid_root(&f, ga, h, g1.leg[j][i])
            } else if armed {
                first_root(&f, ga, h, lip)
            } else {
                first_root(&|s| ARM_MARGIN - f(s), ARM_MARGIN - ga, h, lip)
            };
            let what = if armed { Root::Switch(j, i) } else { Root::Arm(j, i) };
            match found {
                Search::Root(s) => roots.push((s, what)),
                Search::Until(s) => roots.push((s, Root::Resume)),
                Search::Clear => {}
            }
        }
        for &k in &falls {
            let f = |s: f64| self.fall_values(&st.at(t0 + s))[k];
            match first_root(&f, self.guard.fall[k], h, fall_lip[k]) {
                Search::Root(s) => roots.push((s, Root::Fall)),
                Search::Until(s) => roots.push((s, Root::Resume)),
                Search::Clear => {}
            }
        }
        roots
    }

    /// Applies the roots at `first` (the current point): a fall ends the run; legs switch (or arm) in
    /// tripod-then-leg order. True for tripod 1's middle-leg touchdown.
    fn fire(&mut self, roots: &[(f64, Root)], first: f64) -> bool {
        self.fsal = None;
        let now: Vec<Root> = roots.iter().filter(|r| r.0 <= first + SIMULTANEOUS).map(|r| r.1).collect();
        if now.contains(&Root::Fall) {
            self.status = self.status.or(Some(Termination::Fall));
            return false;
        }
        let mut td1 = false;
        for j in 0..2 {
            for i in 0..LEGS {
                if now.contains(&Root::Switch(j, i)) {
                    td1 |= self.switch(j, i);
                } else if now.contains(&Root::Arm(j, i)) {
                    self.legs[j][i].arm();
                }
            }
        }
        self.check_storm();
        self.check_state();
        self.refresh_guards();
        td1
    }

    /// The state `s` seconds into flight from `x0`: ballistic translation, constant pitch rate.
    fn ballistic(&self, x0: &PState, s: f64) -> PState {
        let g = self.robot.gravity;
        let mut x = *x0;
        x[0] = x0[0] + x0[2] * s;
        x[1] = x0[1] + (x0[3] - 0.5 * g * s) * s;
        x[3] = x0[3] - g * s;
        x[4] = x0[4] + x0[5] * s;
        x
    }

    /// Flight, exactly, to `target` or to the first event before it (no leg in stance).
    fn flight_segment(&mut self, target: f64) -> bool {
        let (t0, x0) = (self.t, self.x);
        let span = target - t0;
        let g = self.robot.gravity;
        let l0 = self.robot.leg_length;
        let vz = x0[3].abs().max((x0[3] - g * span).abs());
        let w = x0[5].abs();
        // Near a riser the guards move with the fore-aft speed too (see `height_lipschitz`).
        let z_max = x0[1].abs() + vz * span;
        let vz = if self.riser_in_reach(x0[0], x0[0] + x0[2] * span, z_max) { vz.max(x0[2].abs()) } else { vz };
        let mut roots: Vec<(f64, Root)> = Vec::new();
        for j in 0..2 {
            if !self.turn_ok(j) {
                continue;
            }
            for i in 0..LEGS {
                self.counters.guard_evals += 1;
                let g0 = self.foot_height(j, i, t0, &x0);
                if !self.legs[j][i].armed() && g0 > ARM_MARGIN {
                    self.legs[j][i].arm();
                }
                let lip =
                    LIP_SAFETY * (vz + self.hip_offset(i).abs() * w + l0 * (self.flight_hip_rate(j).abs() + w)) + 1e-9;
                let f = |s: f64| self.foot_height(j, i, t0 + s, &self.ballistic(&x0, s));
                let (found, what) = if self.legs[j][i].armed() {
                    if g0 <= 0.0 {
                        continue;
                    }
                    (first_root(&f, g0, span, lip), Root::Switch(j, i))
                } else {
                    (first_root(&|s| ARM_MARGIN - f(s), ARM_MARGIN - g0, span, lip), Root::Arm(j, i))
                };
                match found {
                    Search::Root(s) => roots.push((s, what)),
                    Search::Until(s) => roots.push((s, Root::Resume)),
                    Search::Clear => {}
                }
            }
        }
        let half = 0.5 * self.body.length;
        for k in 0..3 {
            let lip = LIP_SAFETY * (vz + if k == 0 { 0.0 } else { half * w }) + 1e-9;
            let f = |s: f64| self.fall_values(&self.ballistic(&x0, s))[k];
            match first_root(&f, self.fall_values(&x0)[k], span, lip) {
                Search::Root(s) => roots.push((s, Root::Fall)),
                Search::Until(s) => roots.push((s, Root::Resume)),
                Search::Clear => {}
            }
        }
        let first = roots.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
        if first.is_finite() && first <= span {
            self.counters.mode_time[0] += first;
            self.t = t0 + first;
            self.x = self.ballistic(&x0, first);
            self.fire(&roots, first)
        } else {
            self.counters.mode_time[0] += span;
            self.t = target;
            self.x = self.ballistic(&x0, span);
            self.refresh_guards();
            false
        }
    }
}

/// The first `s` in `(0, span]` with `g(s) <= 0`, given `g(0) = g0 > 0` and `|g'| <= lip`: a grid on
/// which two cones of slope `lip` from neighbouring probes meet above zero (so no root lies between
/// them), refined by Illinois iteration at the first probe at or below zero.
fn first_root(f: &impl Fn(f64) -> f64, g0: f64, span: f64, lip: f64) -> Search {
    if g0 <= 0.0 {
        return Search::Root(0.0);
    }
    let (mut a, mut ga, mut h) = (0.0, g0, span);
    for _ in 0..4 * ROOT_MAX_ITER {
        if a >= span {
            return Search::Clear;
        }
        let b = (a + h).min(span);
        let gb = f(b);
        if gb <= 0.0 {
            return Search::Root(illinois(f, a, ga, b, gb));
        }
        if ga + gb > lip * (b - a) || b - a <= ROOT_TIME_TOL {
            (a, ga) = (b, gb);
            h *= 2.0;
        } else {
            h *= 0.5;
        }
    }
    if a >= span {
        Search::Clear
    } else {
        Search::Until(a)
    }
}

/// A liftoff guard's first root over a step: at its end (`g_end <= 0`), or at a dip through zero on a
/// grid of `LIFTOFF_GRID`.
fn grid_root(f: &impl Fn(f64) -> f64, g0: f64, h: f64, g_end: f64) -> Search {
    let n = (h / LIFTOFF_GRID).ceil().max(1.0) as usize;
    let (mut a, mut fa) = (0.0, g0);
    for k in 1..=n {
        let b = h * k as f64 / n as f64;
        let fb = if k == n { g_end } else { f(b) };
        if fb <= 0.0 {
            return Search::Root(illinois(f, a, fa, b, fb));
        }
        (a, fa) = (b, fb);
    }
    Search::Clear
}
