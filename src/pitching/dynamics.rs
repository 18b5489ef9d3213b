//! The pitching body's equations of motion, its legs' forces and its switching functions.
//!
//! # Coordinates and conventions
//! The state is `[y, z, vy, vz, theta, omega, motor work, damper loss, electrical energy]`: the COM
//! `r = (y, z)` (at the middle hip, as in the paper's Fig. 1b), the pitch angle `theta` (counter-clockwise
//! in the `(y, z)` plane, so `theta > 0` raises the front) and its rate, then the three energy quadratures
//! of the point plant. The body axis is `e = (cos theta, sin theta)`, its normal `n = (-sin theta, cos
//! theta)`; hip `i` of a tripod sits at `h_i = r + s_i e` with `s = (+d, 0, -d)` (front, middle, rear).
//!
//! A leg's world angle `phi` is eq. (3)'s (`phi > 0`: foot behind the hip, a clockwise rotation of the
//! leg), measured at its own hip from `q = h_i - foot`. Its hip angle, the angle the motor in the body
//! sees and eq. (8)'s PD acts on, is `psi = phi + theta` (the leg's angle relative to the body's down
//! axis: a body pitched up by `theta` with the leg fixed in it turns the leg's world angle by `-theta`).
//! Flight legs follow the clock in the body, `psi = phi_r(t)` (eq. 4), or are held at `psi =
//! touchdown_angle` (`fixed_angle`); with `theta = 0` both are the point model's world angles.
//!
//! # Leg forces (eqs. 5-7, 10, per leg)
//! Each stance leg is the paper's leg at its own hip: `f_k = k (zeta_0 - zeta) - c zeta_dot` (eq. 5, with
//! `robot.k`, `robot.c` per leg, as `crate::leg` reads Table 1 and eq. 11), and the force on the body at the
//! hip `F = f_k q / zeta + tau / zeta^2 (q_z, -q_y)` (eqs. 6-7) with `tau` from eqs. (8)-(10) on the hip
//! angle: `V = pd(phi_r, phi_r_dot, psi, psi_dot)`, `tau = motor(V, psi_dot)` (the back-EMF turns with the
//! motor shaft, i.e. relative to the body).
//!
//! # Newton-Euler, and the same from a Lagrangian
//! The legs are massless, so each passes its ground force to the hip: `F_i` at `h_i`, and the motor's
//! torque `tau_i` acts on the leg (clockwise, the sense of `phi`) and, reacting, on the body
//! (counter-clockwise, `+tau_i` in `theta`'s sense). With the COM at the middle hip:
//!
//! ```text
//!   m r''     = sum_i F_i - m g e_z
//!   I theta'' = sum_i [ (h_i - r) x F_i + tau_i ] = sum_i [ s_i n . F_i + tau_i ]
//! ```
//!
//! (`a x b = a_y b_z - a_z b_y`, and `(s e) x F = s n . F`). From a Lagrangian: with `L = m |r'|^2 / 2 +
//! I theta'^2 / 2 - m g z - sum_i k (zeta_0 - zeta_i)^2 / 2`, `zeta_i = |h_i(r, theta) - foot_i|`, the
//! damper and the motor enter as generalised forces through their virtual work `-c zeta_i' d zeta_i +
//! tau_i d psi_i`. `d zeta_i = q_hat . d h_i` and `d phi_i = (q_z, -q_y) / zeta^2 . d h_i` with `d h_i =
//! d r + s_i n d theta`, and `d psi_i = d phi_i + d theta`: the `r` components give `F_i`, the `theta`
//! component `s_i n . F_i + tau_i`, the equations above. Their power balance is the check
//! `tests/pitching.rs` runs: `F . h_i' + tau theta' = f_k zeta' + tau (phi' + theta') = -d/dt(spring) -
//! c zeta'^2 + tau psi'`, so `d/dt (m |r'|^2/2 + I theta'^2/2 + m g z + springs) = sum tau psi' - sum c
//! zeta'^2`: with the torque off and no damping the total energy is conserved, and in flight (no legs)
//! the angular momentum about the COM, `I theta'`, is constant.
//!
//! `lock_pitch` holds `theta = 0`, `omega = 0` (an infinite `I`): the three legs of a tripod then stay
//! parallel and equal, and their sum is eq. (11)'s `3 (f_k + f_tau)`, the point model.

use super::plant::{Contact, Pitching};
use crate::leg::{motor_torque, pd_voltage};
use crate::params::{LiftoffRule, TorqueModel, TouchdownRule};

/// Components of the pitching state.
pub const DIM: usize = 9;
/// `[y, z, vy, vz, theta, omega, motor work, damper loss, electrical energy]`.
pub type PState = [f64; DIM];
/// Legs per tripod, front to rear.
pub const LEGS: usize = 3;
/// The middle leg (its hip at the COM): its touchdown in tripod 1 is the stride map's section.
pub const MIDDLE: usize = 1;

/// One stance leg at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LegForce {
    /// Leg length zeta, m, and its rate.
    pub zeta: f64,
    pub zeta_dot: f64,
    /// World leg angle phi (eq. 3), rad, and its rate.
    pub phi: f64,
    pub phi_dot: f64,
    /// Hip angle psi = phi + theta (relative to the body), rad, and its rate.
    pub psi: f64,
    pub psi_dot: f64,
    /// Radial force f_k, N (eq. 5).
    pub f_k: f64,
    /// Hip torque on the leg, N m (eq. 10).
    pub tau: f64,
    /// PD voltage of eq. (8), V (0 with the torque off).
    pub voltage: f64,
    /// Force of the leg on the body at its hip, N.
    pub force: [f64; 2],
    /// Moment on the body about the COM, counter-clockwise, N m (`s n . F + tau`).
    pub moment: f64,
    /// Motor mechanical power tau psi_dot, W; damper loss, W; electrical power, W; spring energy, J.
    pub motor_power: f64,
    pub damper_power: f64,
    pub electrical_power: f64,
    pub spring_energy: f64,
}

impl Pitching {
    /// Fore-aft offset of hip `i` from the COM along the body, m.
    pub fn hip_offset(&self, i: usize) -> f64 {
        [self.body.hip_spacing, 0.0, -self.body.hip_spacing][i]
    }

    /// Hip `i`'s position and velocity `[y, z, vy, vz]` at `x`.
    #[inline]
    pub fn hip(&self, i: usize, x: &[f64]) -> [f64; 4] {
        let s = self.hip_offset(i);
        let (sn, cs) = x[4].sin_cos();
        [x[0] + s * cs, x[1] + s * sn, x[2] - s * sn * x[5], x[3] + s * cs * x[5]]
    }

    /// `s_i (cos theta - 1)`: hip `i`'s fore-aft offset from `y + s_i` (0 for a level body, exactly).
    #[inline]
    pub fn level_offset(&self, i: usize, theta: f64) -> f64 {
        let h = (0.5 * theta).sin();
        -2.0 * self.hip_offset(i) * h * h
    }

    /// The leg vector `q = hip - foot` of leg `i` with its foot at `(anchor + s_i, foot_z)`: formed as
    /// `(y - anchor) + s_i (cos theta - 1)`, so that a level body's three legs on one tripod's anchors
    /// give the same `q` to the last bit.
    #[inline]
    pub fn hip_to_foot(&self, i: usize, anchor: f64, foot_z: f64, x: &[f64]) -> [f64; 2] {
        let s = self.hip_offset(i);
        [(x[0] - anchor) + self.level_offset(i, x[4]), (x[1] - foot_z) + s * x[4].sin()]
    }

    /// A flight leg's hip angle: the clock's reference (eq. 4) or the fixed touchdown angle.
    pub fn flight_hip_angle(&self, j: usize, t: f64) -> f64 {
        match self.plant.touchdown {
            TouchdownRule::Clock => self.clock.angle(j, t),
            TouchdownRule::FixedAngle => self.plant.touchdown_angle,
        }
    }

    /// The rate of a flight leg's hip angle on the current clock segment.
    pub fn flight_hip_rate(&self, j: usize) -> f64 {
        match self.plant.touchdown {
            TouchdownRule::Clock => self.clock.rate(j),
            TouchdownRule::FixedAngle => 0.0,
        }
    }

    /// Leg `(j, i)` in stance with its foot at `(anchor + s_i, foot_z)` (`Contact`), at `(t, x)`.
    #[inline]
    pub fn leg_force(&self, j: usize, i: usize, anchor: f64, foot_z: f64, t: f64, x: &[f64]) -> LegForce {
        let (r, m) = (&self.robot, &self.motor);
        let [_, _, qyd, qzd] = self.hip(i, x);
        let [qy, qz] = self.hip_to_foot(i, anchor, foot_z, x); // eq. (1) at hip i
        let zeta2 = qy * qy + qz * qz;
        let zeta = zeta2.sqrt();
        let inv_zeta2 = 1.0 / zeta2;
        let inv_zeta = zeta * inv_zeta2;
        let zeta_dot = (qy * qyd + qz * qzd) * inv_zeta; // eq. (2)
        let phi = qy.atan2(qz); // eq. (3)
        let phi_dot = (qz * qyd - qy * qzd) * inv_zeta2;
        let (psi, psi_dot) = (phi + x[4], phi_dot + x[5]);
        let f_k = r.k * (r.leg_length - zeta) - r.c * zeta_dot; // eq. (5)
        let (voltage, tau, p_el) = match self.plant.torque {
            TorqueModel::Off => (0.0, 0.0, 0.0),
            TorqueModel::Motor => {
                let g = &self.clock.active[j];
                let (phi_r, phi_r_dot) = self.clock.reference(j, t);
                let v = pd_voltage(self.plant.pd_sign, g.k_p, g.k_d, phi_r, phi_r_dot, psi, psi_dot); // eq. (8)
                let (tau, p) = motor_torque(m, v, psi_dot); // eqs. (9)-(10)
                (v, tau, p)
            }
        };
        let radial = f_k * inv_zeta;
        let tangential = tau * inv_zeta2;
        let force = [radial * qy + tangential * qz, radial * qz - tangential * qy]; // eqs. (6)-(7)
        let s = self.hip_offset(i);
        let (sn, cs) = x[4].sin_cos();
        let moment = s * (-sn * force[0] + cs * force[1]) + tau;
        let stretch = r.leg_length - zeta;
        LegForce {
            zeta,
            zeta_dot,
            phi,
            phi_dot,
            psi,
            psi_dot,
            f_k,
            tau,
            voltage,
            force,
            moment,
            motor_power: tau * psi_dot,
            damper_power: r.c * zeta_dot * zeta_dot,
            electrical_power: p_el,
            spring_energy: 0.5 * r.k * stretch * stretch,
        }
    }

    /// Leg `(j, i)`'s stance force, or `None` in flight.
    pub fn stance_force(&self, j: usize, i: usize, t: f64, x: &[f64]) -> Option<LegForce> {
        match self.legs[j][i] {
            Contact::Stance { anchor, foot_z, .. } => Some(self.leg_force(j, i, anchor, foot_z, t, x)),
            Contact::Flight { .. } => None,
        }
    }

    /// The right-hand side: Newton-Euler above, with the energy quadratures.
    pub fn rhs(&self, t: f64, x: &PState, d: &mut PState) {
        let (mut fy, mut fz, mut mom) = (0.0, 0.0, 0.0);
        let (mut pw, mut pd, mut pe) = (0.0, 0.0, 0.0);
        for j in 0..2 {
            for i in 0..LEGS {
                if let Some(l) = self.stance_force(j, i, t, x) {
                    fy += l.force[0];
                    fz += l.force[1];
                    mom += l.moment;
                    pw += l.motor_power;
                    pd += l.damper_power;
                    pe += l.electrical_power;
                }
            }
        }
        let m = self.robot.mass;
        let (dtheta, domega) = if self.body.lock_pitch { (0.0, 0.0) } else { (x[5], mom / self.body.inertia) };
        *d = [x[2], x[3], fy / m, fz / m - self.robot.gravity, dtheta, domega, pw, pd, pe];
    }

    /// The clock foot's clearance from the ground for flight leg `(j, i)` (eq. 13 at its own hip): on
    /// flat ground its height; on a profile `Terrain::clearance` of the foot, as the point model's
    /// `foot_clearance` measures its foot (zero on a tread or a riser, negative inside the ground).
    pub fn foot_height(&self, j: usize, i: usize, t: f64, x: &[f64]) -> f64 {
        let [hy, hz, ..] = self.hip(i, x);
        let l = self.robot.leg_length;
        let phi = self.flight_hip_angle(j, t) - x[4];
        let zf = hz - l * phi.cos();
        if self.terrain.is_flat() {
            return zf;
        }
        self.terrain.clearance(hy - l * phi.sin(), zf)
    }

    /// Where flight leg `(j, i)`'s clock foot is at `(t, x)`, `[y, z]` (world), and the leg's world angle.
    pub fn clock_foot(&self, j: usize, i: usize, t: f64, x: &[f64]) -> ([f64; 2], f64) {
        let [hy, hz, ..] = self.hip(i, x);
        let l = self.robot.leg_length;
        let phi = self.flight_hip_angle(j, t) - x[4];
        ([hy - l * phi.sin(), hz - l * phi.cos()], phi)
    }

    /// The liftoff rule's value for one leg: per-leg readings of eq. (14) (docs/PITCHING.md).
    pub fn liftoff_value(&self, l: &LegForce) -> f64 {
        match self.plant.lo_rule {
            LiftoffRule::VerticalForce => l.force[1],
            LiftoffRule::LegForce => l.f_k,
            // The leg's share of the weight: the tripod's F_z - m g split over its three legs.
            LiftoffRule::LiteralEq14 => l.force[1] - self.robot.mass * self.robot.gravity / LEGS as f64,
            LiftoffRule::RestLength => self.robot.leg_length - l.zeta,
        }
    }

    /// Switching function of leg `(j, i)`: foot height in flight, the liftoff rule in stance.
    pub fn leg_guard(&self, j: usize, i: usize, t: f64, x: &[f64]) -> f64 {
        match self.stance_force(j, i, t, x) {
            None => self.foot_height(j, i, t, x),
            Some(l) => self.liftoff_value(&l),
        }
    }

    /// `V_s - |V|` of a stance leg under the motor model (eq. 9's kink where it changes sign), else 1.
    pub fn saturation_margin(&self, j: usize, i: usize, t: f64, x: &[f64]) -> f64 {
        match (self.plant.torque, self.stance_force(j, i, t, x)) {
            (TorqueModel::Motor, Some(l)) => self.motor.supply_voltage - l.voltage.abs(),
            _ => 1.0,
        }
    }

    /// The fall guards at `x`: COM above `plant.min_height`, front end and rear end above the ground.
    /// On a profile each is the clearance (`Terrain::clearance`) of its point from the ground under
    /// it, the COM's shifted down by `plant.min_height` as the point model's `fall_clearance`: a body
    /// end inside a raised tread or against a riser's face is a fall.
    pub fn fall_values(&self, x: &[f64]) -> [f64; 3] {
        let (sn, cs) = x[4].sin_cos();
        let half = 0.5 * self.body.length * sn;
        let com = x[1] - self.plant.min_height;
        if self.terrain.is_flat() {
            return [com, x[1] + half, x[1] - half];
        }
        let along = 0.5 * self.body.length * cs;
        let t = &self.terrain;
        [t.clearance(x[0], com), t.clearance(x[0] + along, x[1] + half), t.clearance(x[0] - along, x[1] - half)]
    }
}

impl crate::ode::System<DIM> for Pitching {
    /// `[y, z, vy, vz, theta, omega]`: the energies are integrals along the motion.
    const READS: usize = 6;
    /// Pitch and pitch rate are error-controlled with the translation.
    const NORM: usize = 6;
    #[inline]
    fn rhs(&self, t: f64, x: &PState, dx: &mut PState) {
        Pitching::rhs(self, t, x, dx)
    }
}
