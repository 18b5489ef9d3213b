//! One tripod in stance: kinematics (eqs. 1-3), spring-damper (eqs. 5-6), PD voltage and DC motor
//! (eqs. 8-10), tangential force (eq. 7) and the tripod's resultant (eq. 11).

use crate::clock::wrap_angle;
use crate::params::{Motor, PdSign, Robot};

/// Everything the stance equations give for one tripod at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StanceLeg {
    /// Leg length zeta, m (eq. 2).
    pub zeta: f64,
    pub zeta_dot: f64,
    /// Leg angle from vertical phi, rad (eq. 3).
    pub phi: f64,
    pub phi_dot: f64,
    /// Radial force magnitude f_k of one leg, N (eq. 5).
    pub f_k: f64,
    /// Hip torque of one leg, N m (eq. 10).
    pub tau: f64,
    /// Resultant force of the tripod on the body, N (eq. 11).
    pub force: [f64; 2],
    /// Mechanical power of the tripod's motors, W (tau phidot, times legs).
    pub motor_power: f64,
    /// Power dissipated in the tripod's dampers, W.
    pub damper_power: f64,
    /// Electrical power the tripod's motors draw from the supply, W.
    pub electrical_power: f64,
    /// Elastic energy in the tripod's springs, J.
    pub spring_energy: f64,
}

/// Motor torque from the PD voltage, eqs. (9)-(10). Returns (tau, electrical power per motor).
pub fn motor_torque(m: &Motor, voltage: f64, phi_dot: f64) -> (f64, f64) {
    // eq. (9), 25 V = V_s: the duty cycle d = V / V_s, saturated at |d| = 1.
    let dv = voltage.clamp(-m.supply_voltage, m.supply_voltage);
    let d = dv / m.supply_voltage;
    let current = (dv - m.speed_constant * phi_dot) / (m.armature_resistance + d * d * m.amplifier_resistance);
    let tau = m.efficiency * m.gear_ratio * m.torque_constant * current; // eq. (10)
    (tau, dv * current)
}

/// PD voltage of eq. (8) with the chosen sign; `phi_r - phi` is wrapped to (-pi, pi].
pub fn pd_voltage(sign: PdSign, k_p: f64, k_d: f64, phi_r: f64, phi_r_dot: f64, phi: f64, phi_dot: f64) -> f64 {
    let v = k_p * wrap_angle(phi_r - phi) + k_d * (phi_r_dot - phi_dot);
    match sign {
        PdSign::Restoring => v,
        PdSign::AsPrinted => -v,
    }
}

/// Inputs of the hip torque for one tripod.
#[derive(Debug, Clone, Copy)]
pub enum Drive {
    Off,
    /// Continuous PD: gains and the clock reference (angle, rate).
    Pd {
        sign: PdSign,
        k_p: f64,
        k_d: f64,
        phi_r: f64,
        phi_r_dot: f64,
    },
    /// A voltage held over the tick.
    Held {
        voltage: f64,
    },
}

/// The stance equations for a tripod with its foot at `foot = (y, z)` (on flat ground `z = 0`) and the body
/// at `x = [y, z, vy, vz]`: the leg is measured from the foot (eqs. 1-3).
#[inline]
pub fn stance(robot: &Robot, motor: &Motor, drive: Drive, foot: [f64; 2], x: &[f64]) -> StanceLeg {
    let (qy, qz, qyd, qzd) = (x[0] - foot[0], x[1] - foot[1], x[2], x[3]); // eq. (1)
    let zeta2 = qy * qy + qz * qz;
    let zeta = zeta2.sqrt();
    // One division for the four quotients below (the right-hand side is latency-bound on them).
    let inv_zeta2 = 1.0 / zeta2;
    let inv_zeta = zeta * inv_zeta2;
    let zeta_dot = (qy * qyd + qz * qzd) * inv_zeta; // eq. (2)
    let phi = qy.atan2(qz); // eq. (3)
    let phi_dot = (qz * qyd - qy * qzd) * inv_zeta2;
    let f_k = robot.k * (robot.leg_length - zeta) - robot.c * zeta_dot; // eq. (5)
    let (tau, p_el) = match drive {
        Drive::Off => (0.0, 0.0),
        Drive::Pd { sign, k_p, k_d, phi_r, phi_r_dot } => {
            motor_torque(motor, pd_voltage(sign, k_p, k_d, phi_r, phi_r_dot, phi, phi_dot), phi_dot)
        }
        Drive::Held { voltage } => motor_torque(motor, voltage, phi_dot),
    };
    let n = robot.legs_per_tripod;
    // eq. (11): 3 (f_k q/zeta + tau/zeta^2 (q_z, -q_y)), eqs. (6)-(7).
    let radial = f_k * inv_zeta;
    let tangential = tau * inv_zeta2;
    let force = [n * (radial * qy + tangential * qz), n * (radial * qz - tangential * qy)];
    let stretch = robot.leg_length - zeta;
    StanceLeg {
        zeta,
        zeta_dot,
        phi,
        phi_dot,
        f_k,
        tau,
        force,
        motor_power: n * tau * phi_dot,
        damper_power: n * robot.c * zeta_dot * zeta_dot,
        electrical_power: n * p_el,
        spring_energy: n * 0.5 * robot.k * stretch * stretch,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stall_torque_and_no_load_speed_match_eq10() {
        let m = Motor::default();
        let (stall, _) = motor_torque(&m, 1e3, 0.0);
        let expected = m.efficiency * m.gear_ratio * m.torque_constant * m.supply_voltage
            / (m.armature_resistance + m.amplifier_resistance);
        assert!((stall - expected).abs() < 1e-12);
        assert!((stall - 5.05).abs() < 0.01, "stall torque {stall}");
        let no_load = m.supply_voltage / m.speed_constant;
        assert!(motor_torque(&m, 25.0, no_load).0.abs() < 1e-12);
        assert!(motor_torque(&m, 25.0, no_load * 1.1).0 < 0.0);
        // Saturation at the supply: any voltage above V_s gives the same torque (eq. 9).
        assert_eq!(motor_torque(&m, 30.0, 3.0).0, motor_torque(&m, 80.0, 3.0).0);
        assert!(motor_torque(&m, 12.5, 0.0).0 < stall);
    }

    #[test]
    fn restoring_pd_drives_the_leg_towards_its_reference() {
        // Leg behind its reference (phi < phi_r): the torque must be positive, which by eq. (7) pushes
        // the body forward over the foot and so increases phi.
        let (r, m) = (Robot::default(), Motor::default());
        let x = [0.02, 0.16, 0.0, 0.0]; // foot at 0: phi > 0 small
        let phi = (0.02f64).atan2(0.16);
        let drive = Drive::Pd { sign: PdSign::Restoring, k_p: 30.0, k_d: 0.0, phi_r: phi + 0.2, phi_r_dot: 0.0 };
        let leg = stance(&r, &m, drive, [0.0, 0.0], &x);
        assert!(leg.tau > 0.0);
        // A positive torque's force component along d(phi)/dq is positive: the generalised force is tau.
        let dphi_dq = [x[1] / leg.zeta.powi(2), -x[0] / leg.zeta.powi(2)];
        let f_tan = [leg.force[0] - 3.0 * leg.f_k * x[0] / leg.zeta, leg.force[1] - 3.0 * leg.f_k * x[1] / leg.zeta];
        let gen = (f_tan[0] * dphi_dq[0] + f_tan[1] * dphi_dq[1]) * leg.zeta.powi(2);
        assert!((gen - 3.0 * leg.tau).abs() < 1e-9);
        let printed = stance(
            &r,
            &m,
            Drive::Pd { sign: PdSign::AsPrinted, k_p: 30.0, k_d: 0.0, phi_r: phi + 0.2, phi_r_dot: 0.0 },
            [0.0, 0.0],
            &x,
        );
        assert!(printed.tau < 0.0, "eq. (8) as printed pushes away from the reference");
    }

    #[test]
    fn kinematics_match_eqs_2_3() {
        let (r, m) = (Robot::default(), Motor::default());
        let x = [0.05, 0.15, 0.7, -0.2];
        let leg = stance(&r, &m, Drive::Off, [0.01, 0.0], &x);
        let (qy, qz): (f64, f64) = (0.04, 0.15);
        let z = (qy * qy + qz * qz).sqrt();
        assert!((leg.zeta - z).abs() < 1e-15);
        // eq. (3) with the sec^2 form.
        let phi = (qy / qz).atan();
        let phid = (qz * 0.7 - qy * -0.2) / (qz * qz / phi.cos().powi(2));
        assert!((leg.phi - phi).abs() < 1e-15 && (leg.phi_dot - phid).abs() < 1e-12);
        // Finite-difference check of zeta_dot.
        let h = 1e-7;
        let x2 = [x[0] + h * x[2], x[1] + h * x[3], x[2], x[3]];
        let l2 = stance(&r, &m, Drive::Off, [0.01, 0.0], &x2);
        assert!(((l2.zeta - leg.zeta) / h - leg.zeta_dot).abs() < 1e-6);
    }
}
