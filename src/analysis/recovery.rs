//! Perturbation recovery (Sec. 3): perturb the touchdown state on the periodic gait and count the
//! strides until it is back within 1% and stays there.

use serde::Serialize;

use super::map::MapSetup;
use super::periodic::Orbit;

/// Strides followed after a perturbation.
pub const RECOVERY_HORIZON: usize = 100;
/// "Back within 1%": every coordinate within 1% of its scale of the nearest orbit point.
pub const RECOVERY_TOL: f64 = 0.01;

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Perturbation {
    /// Speed change, m/s.
    pub speed: f64,
    /// Heading change, rad.
    pub heading: f64,
    /// Clock change: touchdown phase shift, s.
    pub phase: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Recovery {
    pub perturbation: Perturbation,
    /// Strides until back within 1% for good; `None` for a fall (or no return within the horizon).
    pub strides: Option<usize>,
    /// `recovered`, `fell` (with the reason) or `not_within_horizon`.
    pub outcome: String,
    /// Scaled distance to the orbit after each stride.
    pub errors: Vec<f64>,
}

/// The paper's perturbations: the combined case (0.4 m/s, 0.4 rad, 0.04 s) of both signs, and
/// each component alone.
pub fn paper_perturbations() -> Vec<Perturbation> {
    let p = |speed, heading, phase| Perturbation { speed, heading, phase };
    vec![
        p(0.4, 0.4, 0.04),
        p(-0.4, -0.4, -0.04),
        p(0.4, 0.0, 0.0),
        p(-0.4, 0.0, 0.0),
        p(0.0, 0.4, 0.0),
        p(0.0, -0.4, 0.0),
        p(0.0, 0.0, 0.04),
        p(0.0, 0.0, -0.04),
    ]
}

/// Scales that make "1%" meaningful per coordinate: speed to the orbit's speed, heading to 1 rad,
/// phase to t_c, foot offset to the leg length.
fn scales(setup: &MapSetup, x: &[f64]) -> Vec<f64> {
    let mut s = vec![x[0].abs().max(1e-3), 1.0];
    if setup.clock_driven() {
        s.push(setup.gait.t_c);
    }
    if setup.has_p(x) {
        s.push(setup.cfg.robot.leg_length);
    }
    s
}

/// Scaled distance of `x` to the nearest orbit point.
pub fn orbit_error(setup: &MapSetup, orbit: &Orbit, x: &[f64]) -> f64 {
    orbit
        .points
        .iter()
        .map(|p| {
            if p.len() != x.len() {
                return f64::INFINITY;
            }
            let s = scales(setup, p);
            x.iter().zip(p).zip(&s).map(|((a, b), c)| (a - b).abs() / c).fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min)
}

pub fn perturbed(setup: &MapSetup, x: &[f64], p: &Perturbation) -> Vec<f64> {
    let mut y = x.to_vec();
    y[0] = (y[0] + p.speed).max(0.0);
    y[1] += p.heading;
    if setup.clock_driven() {
        y[2] += p.phase;
    }
    y
}

pub fn recover(setup: &MapSetup, orbit: &Orbit, p: Perturbation) -> Recovery {
    let mut x = perturbed(setup, &orbit.points[0], &p);
    let mut errors = Vec::new();
    for _ in 0..RECOVERY_HORIZON {
        match setup.step(&x) {
            Ok(s) => {
                x = s.x;
                errors.push(orbit_error(setup, orbit, &x));
            }
            Err(e) => {
                return Recovery { perturbation: p, strides: None, outcome: format!("fell ({})", e.name()), errors };
            }
        }
    }
    // The first stride after which every error stays within tolerance.
    let last_bad = errors.iter().rposition(|e| *e > RECOVERY_TOL);
    match last_bad {
        None => Recovery { perturbation: p, strides: Some(1.min(errors.len())), outcome: "recovered".into(), errors },
        Some(i) if i + 1 < errors.len() => {
            Recovery { perturbation: p, strides: Some(i + 2), outcome: "recovered".into(), errors }
        }
        Some(_) => Recovery { perturbation: p, strides: None, outcome: "not_within_horizon".into(), errors },
    }
}
