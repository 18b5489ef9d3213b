//! The gait table: every preset simulated for a number of strides and reported as what it is.

use serde::Serialize;

use crate::error::Result;
use crate::params::{Config, Gait, GaitSpec, PRESETS};
use crate::sim::Sim;
use crate::stride::{run_strides, summarise, Fractions};

/// Two touchdowns this close (max-norm of the section coordinates) count as the same state.
pub const PERIODIC_TOL: f64 = 1e-6;

#[derive(Debug, Clone, Serialize)]
pub struct GaitRow {
    pub gait: String,
    pub lo_rule: String,
    pub periodic: bool,
    pub period_strides: Option<usize>,
    pub mean_speed: f64,
    /// RHex's measured mean speed at this operating point (Table 3), m/s.
    pub robot_speed: Option<f64>,
    pub stride_period: f64,
    pub fractions: Fractions,
    /// How the run ended: `completed`, or why it stopped (`fall`, `leg_geometry`, ...).
    pub end: String,
    pub strides: usize,
    pub residual: f64,
    pub events_per_stride: f64,
    pub rhs_evals_per_stride: f64,
    pub params: Gait,
}

/// Simulates one configuration for `strides` strides from its `[initial]` state.
pub fn gait_row(cfg: &Config, name: &str, robot_speed: Option<f64>, strides: usize) -> Result<GaitRow> {
    let mut sim = Sim::new(cfg)?;
    let (s, end) = run_strides(&mut sim, strides);
    let g = summarise(&s, end, PERIODIC_TOL);
    Ok(GaitRow {
        gait: name.to_string(),
        lo_rule: cfg.plant.lo_rule.name().to_string(),
        periodic: g.periodic,
        period_strides: g.period_strides,
        mean_speed: g.mean_speed,
        robot_speed,
        stride_period: g.stride_period,
        fractions: g.fractions,
        end: g.end,
        strides: g.strides,
        residual: g.residual,
        events_per_stride: g.events_per_stride,
        rhs_evals_per_stride: g.rhs_evals_per_stride,
        params: cfg.gait(),
    })
}

/// Every preset with `base`'s robot, motor, plant and initial heading/phase; a preset starts at its
/// robot speed unless `base` sets `initial.speed`. A base config that sets gait values explicitly
/// adds a row named `config`.
pub fn gait_table(base: &Config, strides: usize) -> Result<Vec<GaitRow>> {
    let mut rows = Vec::new();
    for p in PRESETS.iter() {
        let mut cfg = base.clone();
        cfg.gait = GaitSpec { preset: Some(p.name.to_string()), ..Default::default() };
        cfg.validate()?;
        rows.push(gait_row(&cfg, p.name, Some(p.robot_speed), strides)?);
    }
    let g = &base.gait;
    let explicit = [g.t_c, g.duty, g.phi_s, g.phi_o, g.k_p, g.k_d].iter().any(|v| v.is_some());
    if explicit {
        rows.push(gait_row(base, "config", None, strides)?);
    }
    Ok(rows)
}
