//! The stride-to-stride Poincare map P (Sec. 3.1): from one tripod-1 touchdown to the next.
//!
//! Section coordinates: `(v, delta, tau)` in single stance at the section, `(v, delta, tau, p_rel)`
//! when tripod 2 is in stance there (walking). When the clock plays no part in the dynamics
//! (`touchdown = "fixed_angle"` and `torque = "off"`, the classic SLIP), `tau` is dropped: the
//! dynamics are then autonomous and `tau` would only add a trivial eigenvalue 1.

use crate::error::{check_range, SimError};
use crate::params::{Config, Gait, TorqueModel, TouchdownRule};
use crate::sim::{Counters, Sim, Touchdown, Tripod2};
use crate::stride::{next_stride, RunEnd};

/// What the map needs: the plant and the (constant) gait.
#[derive(Debug, Clone)]
pub struct MapSetup {
    pub cfg: Config,
    pub gait: Gait,
}

/// One evaluation of the map.
#[derive(Debug, Clone)]
pub struct MapStep {
    pub x: Vec<f64>,
    pub duration: f64,
    pub distance: f64,
    /// Whole clock cycles spanned by the stride (1 for an entrained period-1 gait).
    pub cycles: i64,
    pub counters: Counters,
}

impl MapSetup {
    pub fn new(cfg: &Config) -> MapSetup {
        MapSetup { cfg: cfg.clone(), gait: cfg.gait() }
    }

    /// Does the clock phase matter (and so belong in the section)?
    pub fn clock_driven(&self) -> bool {
        self.cfg.plant.touchdown == TouchdownRule::Clock || self.cfg.plant.torque == TorqueModel::Motor
    }

    pub fn labels(&self, dim: usize) -> Vec<&'static str> {
        let all: &[&'static str] =
            if self.clock_driven() { &["v", "delta", "tau", "p_rel"] } else { &["v", "delta", "p_rel"] };
        all[..dim].to_vec()
    }

    /// Section coordinates of a touchdown.
    pub fn section(&self, td: &Touchdown) -> Vec<f64> {
        let mut x = vec![td.v, td.delta];
        if self.clock_driven() {
            x.push(td.tau);
        }
        if let Some(p) = td.p_rel {
            x.push(p);
        }
        x
    }

    /// Checks a section state given from outside (a caller's `x`): its length, and each coordinate
    /// finite and within bounds no touchdown exceeds (v in [0, 20] m/s as `initial.speed`, delta in
    /// (-pi/2, pi/2), |tau| <= t_c, |p_rel| <= zeta_0), so a stride from it is meaningful.
    pub fn check_section(&self, x: &[f64]) -> Result<(), SimError> {
        let labels = self.labels(if self.clock_driven() { 4 } else { 3 });
        let n = labels.len();
        if x.len() != n - 1 && x.len() != n {
            let (short, long) = (labels[..n - 1].join(", "), labels.join(", "));
            return Err(SimError::Config(format!(
                "x has {} coordinates; a section state is ({short}), or ({long}) with tripod 2 in stance",
                x.len()
            )));
        }
        let half_pi = std::f64::consts::FRAC_PI_2;
        for (i, (&v, &name)) in x.iter().zip(&labels).enumerate() {
            let field = format!("x[{i}] ({name})");
            match name {
                "v" => check_range(&field, v, 0.0, 20.0, false, false)?,
                "delta" => check_range(&field, v, -half_pi, half_pi, true, true)?,
                "tau" => check_range(&field, v, -self.gait.t_c, self.gait.t_c, false, false)?,
                _ => check_range(&field, v, -self.cfg.robot.leg_length, self.cfg.robot.leg_length, false, false)?,
            }
        }
        Ok(())
    }

    /// Does the section state `x` have tripod 2 in stance?
    pub fn has_p(&self, x: &[f64]) -> bool {
        x.len() == if self.clock_driven() { 4 } else { 3 }
    }

    /// A robot at the touchdown with section coordinates `x`.
    pub fn start(&self, x: &[f64]) -> Result<Sim, RunEnd> {
        let (tau, rest) = if self.clock_driven() { (x[2], &x[3..]) } else { (self.cfg.initial.phase, &x[2..]) };
        let t2 = match rest.first() {
            Some(p) => Tripod2::Stance(*p),
            None => Tripod2::Flight,
        };
        Sim::at_touchdown(&self.cfg, self.gait, x[0], x[1], tau, t2).map_err(|_| RunEnd::NoTouchdown)
    }

    /// P(x): one stride from the touchdown `x`.
    pub fn step(&self, x: &[f64]) -> Result<MapStep, RunEnd> {
        let mut sim = self.start(x)?;
        let s = next_stride(&mut sim)?;
        let dtau = if self.clock_driven() { s.end.tau - s.start.tau } else { 0.0 };
        let cycles = ((s.duration() - dtau) / self.gait.t_c).round() as i64;
        Ok(MapStep {
            x: self.section(&s.end),
            duration: s.duration(),
            distance: s.distance(),
            cycles,
            counters: s.counters,
        })
    }

    /// P^k(x), with the total duration and distance.
    pub fn step_k(&self, x: &[f64], k: usize) -> Result<MapStep, RunEnd> {
        let mut cur = self.step(x)?;
        for _ in 1..k {
            let next = self.step(&cur.x)?;
            cur = MapStep {
                x: next.x,
                duration: cur.duration + next.duration,
                distance: cur.distance + next.distance,
                cycles: cur.cycles + next.cycles,
                counters: next.counters,
            };
        }
        Ok(cur)
    }
}

pub use crate::stride::distance;
