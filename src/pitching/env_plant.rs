//! The plant an env steps (`crate::env::RobotEnv`): the point model's `Sim` (`[plant] body = "point"`)
//! or the pitching body (`"pitching"`), behind what the env needs of either: the command, advancing to
//! the next tripod-1 touchdown or stride boundary, the COM state, tripod 1's last touchdown, the
//! counters and the touchdown kick.
//!
//! Under the pitching body a tripod's touchdown and foot are its middle leg's (the pitching stride map's
//! section, `Pitching::section`): the env's stride runs from one stride boundary (the end of tripod 1's
//! slow sweep) to the next, as the point model's does. Serialised untagged, so a point env's state keeps
//! its layout (`sim.x`, `sim.contact`, ...).

use serde::{Deserialize, Serialize};

use super::dynamics::MIDDLE;
use super::plant::{Contact as LegContact, Pitching, Section};
use crate::clock::{wrap_angle, Clock};
use crate::error::Result;
use crate::params::{BodyModel, Config, Gait, Motor, Plant, Robot};
use crate::sim::{Contact, Sample, Sim, Stop, StopAt, Touchdown, Tripod2};
use crate::terrain::Terrain;

/// Both plants are of one size (about 1 kB; the pitching one 0.2 kB larger), so neither is boxed.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
#[allow(clippy::large_enum_variant)]
pub enum EnvPlant {
    Point(Sim),
    Pitching(Pitching),
}

/// What the env reports of a stride's counting (`info`'s `touchdowns`, `events`, ...): under the
/// pitching body every leg's touchdown and liftoff counts, and the point model's liftoff-below-ground
/// and stretched-step counts are 0.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnvCounts {
    pub touchdowns: u64,
    pub events: u64,
    pub rhs_evals: u64,
    pub liftoff_below_ground: u64,
    pub stretched_steps: u64,
}

impl EnvCounts {
    pub fn since(&self, before: &EnvCounts) -> EnvCounts {
        EnvCounts {
            touchdowns: self.touchdowns - before.touchdowns,
            events: self.events - before.events,
            rhs_evals: self.rhs_evals - before.rhs_evals,
            liftoff_below_ground: self.liftoff_below_ground - before.liftoff_below_ground,
            stretched_steps: self.stretched_steps - before.stretched_steps,
        }
    }
}

/// The pitching section as the point model's touchdown record: tripod 1's middle foot is the foothold.
fn as_touchdown(s: &Section) -> Touchdown {
    let foot = s.feet[0][MIDDLE].unwrap_or(0.0);
    Touchdown {
        t: s.t,
        v: s.v,
        delta: s.delta,
        tau: s.tau,
        p_rel: s.p_rel(),
        y: s.y,
        z: s.z,
        foot_y: s.y + foot,
        ground: s.ground,
    }
}

/// One tripod's leg as `BatchSim.get_state` shows it (under the pitching body: its middle leg).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LegView {
    pub stance: bool,
    /// Foot minus COM, fore-aft, m (0 in flight), and the stance foot's ground height, m.
    pub foot: f64,
    pub foot_z: f64,
    /// World leg angle, rad, and leg length, m.
    pub phi: f64,
    pub zeta: f64,
}

impl EnvPlant {
    /// The plant of `cfg` at a tripod-1 touchdown with section coordinates `(v, delta, tau)` (tripod 2 by
    /// the `[initial]` rule; a pitching body starts level and without pitch rate).
    pub fn at_touchdown(cfg: &Config, gait: Gait, v: f64, delta: f64, tau: f64) -> Result<EnvPlant> {
        Ok(match cfg.plant.body {
            BodyModel::Point => EnvPlant::Point(Sim::at_touchdown(cfg, gait, v, delta, tau, Tripod2::Auto)?),
            BodyModel::Pitching => {
                EnvPlant::Pitching(Pitching::at_touchdown(cfg, &cfg.body, gait, v, delta, tau, 0.0, 0.0)?)
            }
        })
    }

    /// The point model's simulator, `None` under the pitching body.
    pub fn point(&self) -> Option<&Sim> {
        match self {
            EnvPlant::Point(s) => Some(s),
            EnvPlant::Pitching(_) => None,
        }
    }
    pub fn point_mut(&mut self) -> Option<&mut Sim> {
        match self {
            EnvPlant::Point(s) => Some(s),
            EnvPlant::Pitching(_) => None,
        }
    }
    /// The pitching plant, `None` under the point body.
    pub fn pitching(&self) -> Option<&Pitching> {
        match self {
            EnvPlant::Point(_) => None,
            EnvPlant::Pitching(p) => Some(p),
        }
    }

    /// Simulated time, s.
    pub fn t(&self) -> f64 {
        match self {
            EnvPlant::Point(s) => s.t,
            EnvPlant::Pitching(p) => p.t,
        }
    }
    /// The COM's `[y, z, vy, vz]`.
    pub fn com(&self) -> [f64; 4] {
        match self {
            EnvPlant::Point(s) => [s.x[0], s.x[1], s.x[2], s.x[3]],
            EnvPlant::Pitching(p) => [p.x[0], p.x[1], p.x[2], p.x[3]],
        }
    }
    /// Sets `[y, z, vy, vz, pitch, pitch rate]` (the env's `set_com`; the point body takes the first
    /// four; the plant's next `advance` starts afresh).
    pub fn set_coordinates(&mut self, q: [f64; 6]) {
        match self {
            EnvPlant::Point(s) => s.x[..4].copy_from_slice(&q[..4]),
            EnvPlant::Pitching(p) => p.set_coordinates(q),
        }
    }
    /// Pitch and pitch rate now, rad and rad/s (`None` under the point body).
    pub fn pitch(&self) -> Option<[f64; 2]> {
        self.pitching().map(|p| [p.x[4], p.x[5]])
    }
    /// Electrical energy drawn by the motors since the start, J.
    pub fn electrical_energy(&self) -> f64 {
        match self {
            EnvPlant::Point(s) => s.x[6],
            EnvPlant::Pitching(p) => p.x[8],
        }
    }
    pub fn counts(&self) -> EnvCounts {
        match self {
            EnvPlant::Point(s) => {
                let c = &s.counters;
                EnvCounts {
                    touchdowns: c.touchdowns,
                    events: c.events,
                    rhs_evals: c.rhs_evals,
                    liftoff_below_ground: c.liftoff_below_ground,
                    stretched_steps: c.stretched_steps,
                }
            }
            EnvPlant::Pitching(p) => {
                let c = &p.counters;
                EnvCounts { touchdowns: c.touchdowns, events: c.events, rhs_evals: c.rhs_evals, ..EnvCounts::default() }
            }
        }
    }
    /// Tripod 1's last touchdown (under the pitching body: its middle leg's, the section).
    pub fn last_touchdown(&self) -> Option<Touchdown> {
        match self {
            EnvPlant::Point(s) => s.last_touchdown,
            EnvPlant::Pitching(p) => p.last_touchdown.as_ref().map(as_touchdown),
        }
    }
    /// Pitch and pitch rate at tripod 1's last touchdown (`None` under the point body).
    pub fn touchdown_pitch(&self) -> Option<[f64; 2]> {
        self.pitching().map(|p| p.last_touchdown.map_or([p.x[4], p.x[5]], |s| [s.theta, s.omega]))
    }
    pub fn clock(&self) -> &Clock {
        match self {
            EnvPlant::Point(s) => &s.clock,
            EnvPlant::Pitching(p) => &p.clock,
        }
    }
    pub fn plant(&self) -> &Plant {
        match self {
            EnvPlant::Point(s) => &s.plant,
            EnvPlant::Pitching(p) => &p.plant,
        }
    }
    pub fn plant_mut(&mut self) -> &mut Plant {
        match self {
            EnvPlant::Point(s) => &mut s.plant,
            EnvPlant::Pitching(p) => &mut p.plant,
        }
    }
    pub fn robot(&self) -> &Robot {
        match self {
            EnvPlant::Point(s) => &s.robot,
            EnvPlant::Pitching(p) => &p.robot,
        }
    }
    pub fn motor(&self) -> &Motor {
        match self {
            EnvPlant::Point(s) => &s.motor,
            EnvPlant::Pitching(p) => &p.motor,
        }
    }
    pub fn gravity(&self) -> f64 {
        self.robot().gravity
    }

    /// The plant's own invariants, on a state restored from bytes (`Sim::check_invariants`,
    /// `Pitching::check_invariants`).
    pub fn check_invariants(&self, clock_reach: f64) -> Result<()> {
        match self {
            EnvPlant::Point(s) => s.check_invariants(clock_reach),
            EnvPlant::Pitching(p) => p.check_invariants(clock_reach),
        }
    }
    /// The ground.
    pub fn terrain(&self) -> &Terrain {
        match self {
            EnvPlant::Point(s) => &s.terrain,
            EnvPlant::Pitching(p) => &p.terrain,
        }
    }
    /// Control tick, s.
    pub fn dt(&self) -> f64 {
        1.0 / self.plant().control_rate
    }

    /// Commands the clock and gains that each tripod takes at the start of its next recirculation.
    pub fn command(&mut self, gait: Gait) -> Result<()> {
        match self {
            EnvPlant::Point(s) => s.command(gait),
            EnvPlant::Pitching(p) => {
                gait.validate("action")?;
                p.clock.commanded = gait;
                Ok(())
            }
        }
    }

    /// Advances to `t_end` or to the first requested stop.
    pub fn advance(&mut self, t_end: f64, stop: StopAt) -> Stop {
        match self {
            EnvPlant::Point(s) => s.advance(t_end, stop),
            EnvPlant::Pitching(p) => p.advance_to(t_end, stop),
        }
    }

    /// Each tripod's stance foot minus the COM, fore-aft, m (under the pitching body: the middle leg's),
    /// `None` in flight.
    pub fn feet(&self) -> [Option<f64>; 2] {
        match self {
            EnvPlant::Point(s) => s.contact.map(|c| match c {
                Contact::Stance { foot_y, .. } => Some(foot_y - s.x[0]),
                Contact::Flight { .. } => None,
            }),
            EnvPlant::Pitching(p) => [0, 1].map(|j| match p.legs[j][MIDDLE] {
                LegContact::Stance { anchor, .. } => Some(anchor + p.hip_offset(MIDDLE) - p.x[0]),
                LegContact::Flight { .. } => None,
            }),
        }
    }

    /// Each tripod's leg now.
    pub fn leg_views(&self) -> [LegView; 2] {
        match self {
            EnvPlant::Point(s) => {
                let sample = s.sample();
                [0, 1].map(|j| {
                    let c = s.contact[j];
                    let foot = match c {
                        Contact::Stance { foot_y, .. } => foot_y - s.x[0],
                        Contact::Flight { .. } => 0.0,
                    };
                    let foot_z = c.foot().map_or(0.0, |f| f[1]);
                    LegView { stance: c.in_stance(), foot, foot_z, phi: sample.phi[j], zeta: sample.zeta[j] }
                })
            }
            EnvPlant::Pitching(p) => [0, 1].map(|j| p.middle_leg_view(j)),
        }
    }

    /// The recorded trajectory (the point model's capture; the pitching body records none).
    pub fn take_record(&mut self) -> Option<Vec<Sample>> {
        self.point_mut().and_then(|s| s.record.take())
    }
    /// Continues a capture on this plant from its current point (point body only).
    pub fn resume_record(&mut self, record: Option<Vec<Sample>>) {
        if let (Some(mut r), EnvPlant::Point(s)) = (record, self) {
            r.push(s.sample());
            s.record = Some(r);
        }
    }
}

impl Pitching {
    /// Tripod `j`'s middle leg now, as `EnvPlant::leg_views` shows it.
    fn middle_leg_view(&self, j: usize) -> LegView {
        let (t, x) = (self.t, &self.x);
        match (self.legs[j][MIDDLE], self.stance_force(j, MIDDLE, t, x)) {
            (LegContact::Stance { anchor, foot_z, .. }, Some(l)) => LegView {
                stance: true,
                foot: anchor + self.hip_offset(MIDDLE) - x[0],
                foot_z,
                phi: l.phi,
                zeta: l.zeta,
            },
            _ => LegView {
                phi: wrap_angle(self.flight_hip_angle(j, t) - x[4]),
                zeta: self.robot.leg_length,
                ..LegView::default()
            },
        }
    }
}
