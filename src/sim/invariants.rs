//! The simulator's own invariants, checked on a state restored from bytes (an unpickled `BatchSim`):
//! nothing the simulator could not have reached itself (a foot above the hip, a clock outside the gait
//! limits, a clock or tick grid far from the current time, which would take millions of steps to catch
//! up) is ever stepped.

use super::{Contact, Sim};
use crate::error::{Result, SimError};

/// A stance leg longer than this many rest lengths is refused: it is also the observation's bound on a
/// foot offset (`env_spaces::FOOT_LIMIT`); a stance leg lifts off near its rest length.
pub const MAX_STANCE_LEG: f64 = 3.0;

fn invalid(msg: String) -> SimError {
    SimError::Config(msg)
}

impl Sim {
    /// Finite state, stance legs that the geometry allows, a running robot above its fall height, a
    /// clock inside the gait limits and within `clock_reach` seconds of the current time, and the
    /// integrator grid one step ahead. Errors name the field by its path (`sim.x[1]`, `sim.clock.seg[0]`).
    pub fn check_invariants(&self, clock_reach: f64) -> Result<()> {
        if !self.t.is_finite() || !self.x.iter().all(|v| v.is_finite()) {
            return Err(invalid("sim.t and sim.x must be finite".into()));
        }
        let l0 = self.robot.leg_length;
        if self.status.is_none() {
            // A running robot has passed the simulator's own fall and leg checks after every step.
            // Heights against the local ground (see `crate::terrain`), as the fall check measures them.
            if self.below_fall_height(self.x[0], self.x[1]) {
                return Err(invalid(format!(
                    "sim.x[1] (height) = {} is within plant.min_height = {} of the ground under it \
                     (at {}) in a robot that has not fallen",
                    self.x[1],
                    self.plant.min_height,
                    self.terrain.height(self.x[0])
                )));
            }
            for (j, contact) in self.contact.iter().enumerate() {
                if let Contact::Stance { foot_y, foot_z, .. } = *contact {
                    let zeta = (self.x[0] - foot_y).hypot(self.x[1] - foot_z);
                    let (lo, hi) = (self.plant.min_leg_fraction * l0, MAX_STANCE_LEG * l0);
                    let grounded = foot_z.is_finite() && foot_z.abs() <= crate::terrain::MAX_HEIGHT;
                    if !(foot_y.is_finite() && grounded && self.x[1] > foot_z && zeta >= lo && zeta <= hi) {
                        return Err(invalid(format!(
                            "sim.contact[{j}]: a stance foot at (y, z) = ({foot_y}, {foot_z}) gives a leg of \
                             length {zeta} m; allowed: the hip above the foot, the foot within the terrain's \
                             heights and a length in [{lo}, {hi}]"
                        )));
                    }
                }
            }
        }
        self.clock.check_invariants("sim.clock", self.t, clock_reach)?;
        let rate = self.plant.control_rate * self.plant.substeps as f64;
        let grid = self.anchor + self.next_sub as f64 / rate;
        let h = 1.0 / rate;
        let tol = 1e-9 * (1.0 + self.t.abs());
        if !(grid >= self.t - h - tol && grid <= self.t + 2.0 * h + tol) {
            return Err(invalid(format!(
                "sim.next_sub = {}, sim.anchor = {}: the next integrator step ends at {grid}, not within one \
                 step ({h} s) of sim.t = {}",
                self.next_sub, self.anchor, self.t
            )));
        }
        if self.td_turn > 1 {
            return Err(invalid(format!("sim.td_turn = {} must be 0 or 1 (a tripod)", self.td_turn)));
        }
        Ok(())
    }
}
