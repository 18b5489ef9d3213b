//! The pitching plant's own invariants, checked on a state restored from bytes (an unpickled
//! `BatchSim` under the pitching body), as `crate::sim`'s invariants are for the point model: nothing
//! the plant could not have reached itself is ever stepped.

use super::dynamics::LEGS;
use super::plant::{Contact, Pitching};
use crate::error::{Result, SimError};
use crate::sim::MAX_STANCE_LEG;

fn invalid(msg: String) -> SimError {
    SimError::Config(msg)
}

impl Pitching {
    /// Finite state, a valid body (level under `lock_pitch`), a running robot above its fall guards
    /// (COM and both body ends), stance legs the geometry allows, a clock inside the gait
    /// limits within `clock_reach` seconds of the current time. Errors name the field by its path
    /// (`sim.x[4]`, `sim.legs[0][1]`, `sim.body.inertia`).
    pub fn check_invariants(&self, clock_reach: f64) -> Result<()> {
        if !self.t.is_finite() || !self.x.iter().all(|v| v.is_finite()) {
            return Err(invalid("sim.t and sim.x must be finite".into()));
        }
        self.body.validate().map_err(|e| match e {
            SimError::Config(m) => invalid(format!("sim.{m}")),
            other => other,
        })?;
        if self.body.lock_pitch && (self.x[4] != 0.0 || self.x[5] != 0.0) {
            return Err(invalid(format!(
                "sim.x[4], sim.x[5] (pitch, pitch rate) = ({}, {}) must be 0 with sim.body.lock_pitch",
                self.x[4], self.x[5]
            )));
        }
        if self.status.is_none() {
            self.check_running()?;
        }
        self.clock.check_invariants("sim.clock", self.t, clock_reach)?;
        if self.td_turn > 1 {
            return Err(invalid(format!("sim.td_turn = {} must be 0 or 1 (a tripod)", self.td_turn)));
        }
        Ok(())
    }

    /// A running robot has passed the plant's fall and leg checks after every step.
    fn check_running(&self) -> Result<()> {
        let falls = self.fall_values(&self.x);
        if let Some(k) = falls.iter().position(|&f| f < 0.0) {
            let what =
                ["the COM below plant.min_height", "the front end below the ground", "the rear end below the ground"];
            return Err(invalid(format!(
                "sim.x (z = {}, pitch = {}) has {} in a robot that has not fallen",
                self.x[1], self.x[4], what[k]
            )));
        }
        let l0 = self.robot.leg_length;
        let (lo, hi) = (self.plant.min_leg_fraction * l0, MAX_STANCE_LEG * l0);
        for j in 0..2 {
            for i in 0..LEGS {
                if let Contact::Stance { anchor, foot_z, .. } = self.legs[j][i] {
                    let [qy, qz] = self.hip_to_foot(i, anchor, foot_z, &self.x);
                    let zeta = qy.hypot(qz);
                    let grounded = foot_z.is_finite() && foot_z.abs() <= crate::terrain::MAX_HEIGHT;
                    if !(anchor.is_finite() && grounded && qz > 0.0 && zeta >= lo && zeta <= hi) {
                        return Err(invalid(format!(
                            "sim.legs[{j}][{i}]: a stance foot at anchor {anchor}, height {foot_z} gives a leg of \
                             length {zeta} m; allowed: the foot below the hip, within the terrain's heights \
                             (|height| <= {}), and a length in [{lo}, {hi}]",
                            crate::terrain::MAX_HEIGHT
                        )));
                    }
                }
            }
        }
        Ok(())
    }
}
