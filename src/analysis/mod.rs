//! The paper's stride-map analysis (Sec. 3): periodic gaits, eigenvalues, perturbation recovery,
//! long-run attractors and a gait atlas.

pub mod atlas;
pub mod attractor;
pub mod control;
pub mod eigen;
pub mod library;
pub mod map;
pub mod periodic;
pub mod recovery;
pub mod terrain;

use serde::Serialize;

use crate::params::{preset, Config, PdMode};
pub use eigen::{Eigen, EIGEN_FD_STEP};
pub use map::MapSetup;
pub use periodic::{find_orbit, Orbit};
pub use recovery::{paper_perturbations, recover, Recovery};

/// Strides simulated before the orbit search.
pub const SETTLE_STRIDES: usize = 100;

#[derive(Debug, Clone, Serialize)]
pub struct FixedPointReport {
    pub labels: Vec<&'static str>,
    pub values: Vec<f64>,
}

/// Everything `rhex-gym analyze --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct Analysis {
    pub gait: String,
    pub lo_rule: String,
    pub periodic: bool,
    pub period_strides: Option<usize>,
    pub mean_speed: Option<f64>,
    pub robot_speed: Option<f64>,
    pub stride_period: Option<f64>,
    pub fixed_point: Option<FixedPointReport>,
    pub residual: Option<f64>,
    pub newton_iters: Option<usize>,
    pub eigenvalues: Vec<[f64; 2]>,
    pub eigenvalues_abs: Vec<f64>,
    pub eigen_precision: Option<f64>,
    pub stable: bool,
    pub recovery: Vec<Recovery>,
    /// Why no periodic gait was found, when none was; or how it was found, when Newton needed tighter
    /// numerics than configured.
    pub note: String,
}

/// The full analysis of one configuration.
pub fn analyze(cfg: &Config, name: &str) -> Analysis {
    let setup = MapSetup::new(cfg);
    let robot_speed = cfg.gait.preset.as_deref().and_then(|p| preset(p).ok()).map(|p| p.robot_speed);
    let mut a = Analysis {
        gait: name.to_string(),
        lo_rule: cfg.plant.lo_rule.name().into(),
        periodic: false,
        period_strides: None,
        mean_speed: None,
        robot_speed,
        stride_period: None,
        fixed_point: None,
        residual: None,
        newton_iters: None,
        eigenvalues: vec![],
        eigenvalues_abs: vec![],
        eigen_precision: None,
        stable: false,
        recovery: vec![],
        note: String::new(),
    };
    let orbit = match find_orbit(&setup, SETTLE_STRIDES) {
        Ok(o) => o,
        Err(e) => {
            a.note = e;
            return a;
        }
    };
    // Eigenvalues and recovery on the numerics Newton converged with.
    let setup = match orbit.tightened {
        Some(p) => MapSetup::new(&Config { plant: p, ..cfg.clone() }),
        None => setup,
    };
    a.note = orbit.note.clone();
    let x = orbit.points[0].clone();
    a.periodic = true;
    a.period_strides = Some(orbit.period);
    a.mean_speed = Some(orbit.mean_speed);
    a.stride_period = Some(orbit.stride_period);
    a.residual = Some(orbit.residual);
    a.newton_iters = Some(orbit.newton_iters);
    a.fixed_point = Some(FixedPointReport { labels: setup.labels(x.len()), values: x.clone() });
    match eigen::eigen(&setup, &x, orbit.period, EIGEN_FD_STEP) {
        Ok(e) => {
            a.eigenvalues = e.eigenvalues;
            a.eigenvalues_abs = e.eigenvalues_abs;
            a.eigen_precision = Some(e.precision);
            a.stable = e.stable;
        }
        Err(e) => a.note = format!("eigenvalues: a perturbed stride failed ({})", e.name()),
    }
    a.recovery = paper_perturbations().into_iter().map(|p| recover(&setup, &orbit, p)).collect();
    if cfg.plant.pd_mode == PdMode::ZeroOrderHold {
        // The orbit is a fixed point of a map with jumps: say so rather than let the numbers stand alone.
        let zoh = "pd_mode = zero_order_hold: the stride map jumps where an event crosses a sampling instant, so \
                   the finite-difference eigenvalues may not describe the orbit and a run can leave it for another \
                   one nearby (analyse with pd_mode = continuous)";
        a.note = if a.note.is_empty() { zoh.to_string() } else { format!("{}; {zoh}", a.note) };
    }
    a
}
