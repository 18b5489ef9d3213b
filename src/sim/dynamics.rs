//! The right-hand side of eq. (12) and the switching functions of eqs. (9), (13), (14).

use super::{Contact, Sim, NG};
use crate::integrator::State;
use crate::leg::{pd_voltage, stance, Drive, StanceLeg};
use crate::params::{LiftoffRule, PdMode, TorqueModel, TouchdownRule};

impl Sim {
    /// The stance equations of tripod `j` at `(t, x)`, or `None` in flight.
    pub fn stance_leg(&self, j: usize, t: f64, x: &State) -> Option<StanceLeg> {
        match self.contact[j] {
            Contact::Flight { .. } => None,
            Contact::Stance { foot_y, foot_z, .. } => {
                Some(stance(&self.robot, &self.motor, self.drive(j, t), [foot_y, foot_z], &x[..4]))
            }
        }
    }

    pub(super) fn drive(&self, j: usize, t: f64) -> Drive {
        if self.plant.torque == TorqueModel::Off {
            return Drive::Off;
        }
        match self.plant.pd_mode {
            PdMode::ZeroOrderHold => Drive::Held { voltage: self.held_voltage[j] },
            PdMode::Continuous => {
                let g = &self.clock.active[j];
                let (phi_r, phi_r_dot) = self.clock.reference(j, t);
                Drive::Pd { sign: self.plant.pd_sign, k_p: g.k_p, k_d: g.k_d, phi_r, phi_r_dot }
            }
        }
    }

    /// The flight leg angle: on the clock (eq. 4) or held at the touchdown angle.
    pub(super) fn flight_angle(&self, j: usize, t: f64) -> f64 {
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

    /// The clock foot's clearance from the ground (eq. 13's foot height on flat ground).
    pub(super) fn foot_clearance(&self, phi: f64, y: f64, z: f64) -> f64 {
        let l = self.robot.leg_length;
        let zf = z - l * phi.cos();
        if self.terrain.is_flat() {
            return zf;
        }
        self.terrain.clearance(y - l * phi.sin(), zf)
    }

    /// Switching function of tripod `j` (eqs. 13-14): foot clearance in flight, the liftoff rule in stance.
    pub(super) fn guard_value(&self, j: usize, t: f64, x: &State) -> f64 {
        match self.contact[j] {
            Contact::Flight { .. } => self.foot_clearance(self.flight_angle(j, t), x[0], x[1]),
            Contact::Stance { .. } => self.liftoff_value(&self.stance_leg(j, t, x).unwrap_or_default()),
        }
    }

    /// The liftoff rule's switching value (eq. 14 and its readings) for a stance tripod's leg.
    fn liftoff_value(&self, leg: &StanceLeg) -> f64 {
        match self.plant.lo_rule {
            LiftoffRule::VerticalForce => leg.force[1],
            LiftoffRule::LegForce => leg.f_k,
            LiftoffRule::LiteralEq14 => leg.force[1] - self.robot.mass * self.robot.gravity,
            LiftoffRule::RestLength => self.robot.leg_length - leg.zeta,
        }
    }

    /// `V_s - |V|` for a stance tripod under continuous PD: where it changes sign, eq. (9) has a kink.
    pub(super) fn saturation_margin(&self, j: usize, t: f64, x: &State) -> f64 {
        match self.contact[j] {
            Contact::Stance { foot_y, foot_z, .. } if self.has_saturation_kink() => {
                let leg = stance(&self.robot, &self.motor, Drive::Off, [foot_y, foot_z], &x[..4]);
                self.margin_of(j, t, &leg)
            }
            _ => 1.0,
        }
    }

    /// Whether eq. (9)'s saturation is a kink of the right-hand side (a held voltage is constant
    /// over its tick, and no torque has none).
    fn has_saturation_kink(&self) -> bool {
        self.plant.torque == TorqueModel::Motor && self.plant.pd_mode == PdMode::Continuous
    }

    /// The saturation margin from a stance leg's angle and rate (`saturation_margin`).
    fn margin_of(&self, j: usize, t: f64, leg: &StanceLeg) -> f64 {
        self.motor.supply_voltage - self.pd_voltage_of(j, t, leg).abs()
    }

    /// Eq. (8)'s PD voltage for tripod `j`'s leg at `t`, from its gains and clock reference.
    fn pd_voltage_of(&self, j: usize, t: f64, leg: &StanceLeg) -> f64 {
        let g = &self.clock.active[j];
        let (phi_r, phi_r_dot) = self.clock.reference(j, t);
        pd_voltage(self.plant.pd_sign, g.k_p, g.k_d, phi_r, phi_r_dot, leg.phi, leg.phi_dot)
    }

    /// Every switching value at `(t, x)`: per tripod its contact guard, then per tripod its saturation
    /// margin, from one stance evaluation per stance tripod (the same values as `switching_value`).
    pub(super) fn switching_values(&self, t: f64, x: &State) -> [f64; NG] {
        let mut g = [0.0, 0.0, 1.0, 1.0];
        for j in 0..2 {
            match self.stance_leg(j, t, x) {
                None => g[j] = self.guard_value(j, t, x),
                Some(leg) => {
                    g[j] = self.liftoff_value(&leg);
                    if self.has_saturation_kink() {
                        g[2 + j] = self.margin_of(j, t, &leg);
                    }
                }
            }
        }
        g
    }

    pub(super) fn switching_value(&self, k: usize, t: f64, x: &State) -> f64 {
        if k < 2 {
            self.guard_value(k, t, x)
        } else {
            self.saturation_margin(k - 2, t, x)
        }
    }

    pub(super) fn sample_voltages(&mut self) {
        for j in 0..2 {
            self.held_voltage[j] = match self.contact[j] {
                Contact::Flight { .. } => 0.0,
                Contact::Stance { foot_y, foot_z, .. } => {
                    let leg = stance(&self.robot, &self.motor, Drive::Off, [foot_y, foot_z], &self.x[..4]);
                    self.pd_voltage_of(j, self.t, &leg)
                }
            };
        }
    }
}

impl crate::ode::System for Sim {
    /// `[y, z, vy, vz]`: the energies are integrals along the motion.
    const READS: usize = 4;
    #[inline]
    fn rhs(&self, t: f64, x: &State, dx: &mut State) {
        Sim::rhs(self, t, x, dx)
    }
}

#[cfg(test)]
mod tests {
    use super::super::StopAt;
    use super::*;
    use crate::params::{Config, PRESETS};

    #[test]
    fn switching_values_are_each_switching_value() {
        // `guards` takes all four from one stance evaluation per tripod; they must be the values one by one,
        // in flight, single and double stance (walking), every few milliseconds of a stride.
        for p in PRESETS.iter() {
            let mut sim = Sim::new(&Config::for_preset(p.name).unwrap()).unwrap();
            let mut compared = 0;
            for n in 1..200 {
                if sim.advance(n as f64 * 0.004, StopAt::default()) != super::super::Stop::Time {
                    break;
                }
                let (t, x) = (sim.t, sim.x);
                let one_by_one: Vec<f64> = (0..NG).map(|k| sim.switching_value(k, t, &x)).collect();
                assert_eq!(sim.switching_values(t, &x).to_vec(), one_by_one, "{} at t = {t}", p.name);
                compared += 1;
            }
            assert!(compared > 150, "{}: {compared} points", p.name);
        }
    }
}
