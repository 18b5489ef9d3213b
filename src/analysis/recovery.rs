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
    /// The same for 10%.
    pub strides_within_10pct: Option<usize>,
    /// `recovered`, `fell` (with the reason) or `not_within_horizon`.
    pub outcome: String,
    /// Scaled distance to the orbit after each stride (null in JSON where tripod 2's contact at the
    /// section differs from the orbit's).
    pub errors: Vec<f64>,
}

/// The paper's perturbations: the combined case (0.4 m/s, 0.4 rad, 0.04 s) of both signs, and
/// each component alone.
pub fn paper_perturbations() -> Vec<Perturbation> {
    let [v, d, t] = crate::params::PAPER_KICK;
    let p = |speed, heading, phase| Perturbation { speed, heading, phase };
    vec![
        p(v, d, t),
        p(-v, -d, -t),
        p(v, 0.0, 0.0),
        p(-v, 0.0, 0.0),
        p(0.0, d, 0.0),
        p(0.0, -d, 0.0),
        p(0.0, 0.0, t),
        p(0.0, 0.0, -t),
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
    if !setup.clock_driven() && p.speed == 0.0 && p.heading == 0.0 {
        // No clock in the dynamics (the classic SLIP): a clock perturbation does nothing.
        return Recovery {
            perturbation: p,
            strides: None,
            strides_within_10pct: None,
            outcome: "not_applicable".into(),
            errors: vec![],
        };
    }
    let mut x = perturbed(setup, &orbit.points[0], &p);
    let mut errors = Vec::new();
    for _ in 0..RECOVERY_HORIZON {
        match setup.step(&x) {
            Ok(s) => {
                x = s.x;
                errors.push(orbit_error(setup, orbit, &x));
            }
            Err(e) => {
                let outcome = format!("fell ({})", e.name());
                return Recovery { perturbation: p, strides: None, strides_within_10pct: None, outcome, errors };
            }
        }
    }
    let strides = strides_within(&errors, RECOVERY_TOL);
    let outcome = if strides.is_some() { "recovered" } else { "not_within_horizon" };
    Recovery {
        perturbation: p,
        strides,
        strides_within_10pct: strides_within(&errors, 0.1),
        outcome: outcome.into(),
        errors,
    }
}

/// The first stride after which every error stays within `tol` (`None` if the last one is not).
pub(crate) fn strides_within(errors: &[f64], tol: f64) -> Option<usize> {
    match errors.iter().rposition(|e| e.is_nan() || *e > tol) {
        None => (!errors.is_empty()).then_some(1),
        Some(i) if i + 1 < errors.len() => Some(i + 2),
        Some(_) => None,
    }
}
