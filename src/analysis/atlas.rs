//! Gait atlas: a grid over two gait parameters with the others fixed, mapping existence of a stable
//! periodic gait, its period, mean speed and largest |eigenvalue|.

use rayon::prelude::*;
use serde::Serialize;

use super::eigen::{eigen, EIGEN_FD_STEP};
use super::map::MapSetup;
use super::periodic::find_orbit;
use crate::error::{Result, SimError};
use crate::params::{Config, GaitSpec, GAIT_FIELDS};

/// Strides simulated before the orbit search in each cell.
pub const ATLAS_SETTLE: usize = 60;

#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    pub x: f64,
    pub y: f64,
    /// A periodic orbit was found.
    pub periodic: bool,
    pub stable: bool,
    pub period_strides: Option<usize>,
    pub mean_speed: Option<f64>,
    pub max_abs_eigenvalue: Option<f64>,
    pub note: String,
}

fn set_field(spec: &mut GaitSpec, name: &str, v: f64) -> Result<()> {
    let slot = match name {
        "t_c" => &mut spec.t_c,
        "duty" => &mut spec.duty,
        "phi_s" => &mut spec.phi_s,
        "phi_o" => &mut spec.phi_o,
        "k_p" => &mut spec.k_p,
        "k_d" => &mut spec.k_d,
        _ => {
            return Err(SimError::Config(format!(
                "atlas axis {name:?} is unknown; allowed: {}",
                GAIT_FIELDS.join(", ")
            )))
        }
    };
    *slot = Some(v);
    Ok(())
}

/// One cell: the base config with two gait values replaced, settled from its `[initial]` state.
pub fn cell(base: &Config, xn: &str, x: f64, yn: &str, y: f64) -> Result<Cell> {
    let mut cfg = base.clone();
    set_field(&mut cfg.gait, xn, x)?;
    set_field(&mut cfg.gait, yn, y)?;
    cfg.validate()?;
    let setup = MapSetup::new(&cfg);
    let empty = |note: String| Cell {
        x,
        y,
        periodic: false,
        stable: false,
        period_strides: None,
        mean_speed: None,
        max_abs_eigenvalue: None,
        note,
    };
    let orbit = match find_orbit(&setup, ATLAS_SETTLE) {
        Ok(o) => o,
        Err(e) => return Ok(empty(e)),
    };
    let ev = eigen(&setup, &orbit.points[0], orbit.period, EIGEN_FD_STEP);
    Ok(Cell {
        x,
        y,
        periodic: true,
        stable: ev.as_ref().is_ok_and(|e| e.stable),
        period_strides: Some(orbit.period),
        mean_speed: Some(orbit.mean_speed),
        max_abs_eigenvalue: ev.ok().and_then(|e| e.eigenvalues_abs.first().copied()),
        note: String::new(),
    })
}

/// Many cells in parallel on the current rayon pool (one result per `(x, y)`, in order).
pub fn cells(base: &Config, xn: &str, yn: &str, points: &[(f64, f64)]) -> Result<Vec<Cell>> {
    if xn == yn {
        // The y value would overwrite the x value in every cell.
        return Err(SimError::Config(format!("the atlas axes must be two different gait fields, got {xn} twice")));
    }
    points.par_iter().map(|(x, y)| cell(base, xn, *x, yn, *y)).collect()
}
