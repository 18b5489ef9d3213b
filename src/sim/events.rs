//! Events: guards armed, fired and settled; the run's state checks.

use super::{Contact, Event, EventKind, Sim, Termination, Touchdown, DIVERGED_POSITION, DIVERGED_SPEED, NG};
use crate::integrator::State;
use crate::params::TouchdownRule;

impl Sim {
    /// Did switching function `k` cross inside the step that took it from `a` to `b`?
    pub(super) fn crossed(&self, k: usize, a: f64, b: f64) -> bool {
        if k < 2 {
            self.live(k) && a > 0.0 && b <= 0.0
        } else {
            (a > 0.0) != (b > 0.0)
        }
    }

    /// May tripod `j`'s guard fire now?
    pub(super) fn live(&self, j: usize) -> bool {
        let turn_ok = self.plant.touchdown == TouchdownRule::Clock || self.contact[j].in_stance() || self.td_turn == j;
        turn_ok && self.contact[j].armed()
    }

    pub(super) fn guards(&mut self, t: f64, x: &State) -> [f64; NG] {
        self.counters.guard_evals += NG as u64;
        self.switching_values(t, x)
    }

    /// Recomputes the guards at the current point and arms those that are positive.
    pub(super) fn refresh_guards(&mut self) {
        let (t, x) = (self.t, self.x);
        self.guard = self.guards(t, &x);
        self.arm_positive_guards();
    }

    /// Arms each contact guard that is positive at the current point.
    pub(super) fn arm_positive_guards(&mut self) {
        for j in 0..2 {
            let turn_ok =
                self.plant.touchdown == TouchdownRule::Clock || self.contact[j].in_stance() || self.td_turn == j;
            // The error-controlled stepper arms a flight guard only clear of the ground (see ARM_MARGIN),
            // as its root finders do; the fixed steps keep the original rule.
            let margin = match self.contact[j] {
                Contact::Flight { .. } if self.plant.integrator.is_adaptive() => super::flight::ARM_MARGIN,
                _ => 0.0,
            };
            if self.guard[j] > margin && turn_ok {
                self.contact[j].arm();
            }
        }
    }

    pub(super) fn touchdown_state(&self) -> Touchdown {
        let [y, z, vy, vz, ..] = self.x;
        let p_rel = match self.contact[1] {
            Contact::Stance { foot_y, .. } => Some(foot_y - y),
            Contact::Flight { .. } => None,
        };
        let [foot_y, ground] = self.contact[0].foot().unwrap_or([y, self.terrain.height(y)]);
        Touchdown {
            t: self.t,
            v: vy.hypot(vz),
            delta: vz.atan2(vy),
            tau: self.clock.phase_1(self.t),
            p_rel,
            y,
            z,
            foot_y,
            ground,
        }
    }

    /// Applies tripod `j`'s event at the current point. Returns true for a tripod-1 touchdown.
    pub(super) fn switch(&mut self, j: usize) -> bool {
        self.counters.events += 1;
        self.events_in_stride += 1;
        if let Some(log) = self.event_log.as_mut() {
            let kind = if self.contact[j].in_stance() { EventKind::Liftoff(j) } else { EventKind::Touchdown(j) };
            log.push(Event { t: self.t, kind });
        }
        match self.contact[j] {
            Contact::Flight { .. } => {
                let phi = self.flight_angle(j, self.t);
                let (l, [y, z, ..]) = (self.robot.leg_length, self.x);
                let [foot_y, foot_z] = self.terrain.foothold(y - l * phi.sin(), z - l * phi.cos());
                self.contact[j] = Contact::Stance { foot_y, foot_z, armed: false };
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
                if self.foot_clearance(self.flight_angle(j, self.t), self.x[0], self.x[1]) <= 0.0 {
                    self.counters.liftoff_below_ground += 1;
                }
            }
        }
        false
    }

    /// After a discontinuity of the right-hand side at `t` (corner, event, sampled voltage): fires every
    /// live guard that jumped from `> 0` to `<= 0`. Returns true if tripod 1 touched down.
    pub(super) fn settle_jumps(&mut self) -> bool {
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

    pub(super) fn check_storm(&mut self) -> bool {
        if self.events_in_stride > self.plant.max_events_per_stride && self.status.is_none() {
            self.status = Some(Termination::EventStorm);
        }
        self.status.is_some()
    }

    pub(super) fn check_state(&mut self) {
        if self.status.is_some() {
            return;
        }
        // Diverged: non-finite, or so far beyond any stride (1e9 m, 1e6 m/s) that the stepper's arithmetic
        // no longer resolves a step (a restored 1e12 m/s ended as `internal` by the stall guard).
        let bounded = self.x[..2].iter().all(|v| v.abs() <= DIVERGED_POSITION)
            && self.x[2..4].iter().all(|v| v.abs() <= DIVERGED_SPEED);
        if !(bounded && self.x.iter().all(|v| v.is_finite())) {
            self.status = Some(Termination::NonFinite);
            return;
        }
        if self.below_fall_height(self.x[0], self.x[1]) {
            self.status = Some(Termination::Fall);
            return;
        }
        for j in 0..2 {
            if let Contact::Stance { foot_y, foot_z, .. } = self.contact[j] {
                let (qy, qz) = (self.x[0] - foot_y, self.x[1] - foot_z);
                let zeta = qy.hypot(qz);
                if qz <= 0.0 || zeta < self.plant.min_leg_fraction * self.robot.leg_length {
                    self.status = Some(Termination::LegGeometry);
                    return;
                }
            }
        }
    }

    /// The COM at `(y, z)` is within `plant.min_height` of the ground under it (a fall).
    pub(super) fn below_fall_height(&self, y: f64, z: f64) -> bool {
        if self.terrain.is_flat() {
            return z < self.plant.min_height;
        }
        self.terrain.clearance(y, z - self.plant.min_height) < 0.0
    }

    /// The fall guard: the clearance of the COM at `(y, z)`, shifted down by `plant.min_height`, from
    /// the ground (negative: a fall, as `below_fall_height`).
    pub(super) fn fall_clearance(&self, y: f64, z: f64) -> f64 {
        let z = z - self.plant.min_height;
        if self.terrain.is_flat() {
            return z;
        }
        self.terrain.clearance(y, z)
    }

    /// The leg-geometry guard of the stance legs at `x`: the smallest of each stance leg's hip height
    /// above its foot and its length beyond `min_leg_fraction` of the rest length (`<= 0`: the
    /// `leg_geometry` end of `check_state`); `None` with no leg in stance.
    pub(super) fn leg_geometry_margin(&self, x: &State) -> Option<f64> {
        let zeta_min = self.plant.min_leg_fraction * self.robot.leg_length;
        self.contact
            .iter()
            .filter_map(|c| c.foot())
            .map(|[foot_y, foot_z]| {
                let (qy, qz) = (x[0] - foot_y, x[1] - foot_z);
                qz.min(qy.hypot(qz) - zeta_min)
            })
            .reduce(f64::min)
    }

    /// Counts an accepted step that ends with a stance leg longer than its rest length.
    pub(super) fn count_stretched(&mut self) {
        let stretched = (0..2).any(|j| match self.contact[j] {
            Contact::Stance { foot_y, foot_z, .. } => {
                (self.x[0] - foot_y).hypot(self.x[1] - foot_z) > self.robot.leg_length
            }
            Contact::Flight { .. } => false,
        });
        if stretched {
            self.counters.stretched_steps += 1;
        }
    }
}
