//! Module functions of the stride-map control (rhex_gym.control): the gait library and the linear
//! design at a gait, as JSON.

use pyo3::prelude::*;

use super::convert::config_from;
use super::errors::{internal, to_py};
use crate::analysis::control::{checked_feedback, gait_library, linear_design, GAIT_SCALE, STATE_SCALE, Z_LIMIT};
use crate::params::Gait;

fn json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(internal)
}

/// Branches of period-1 gaits over t_c from each seed preset, and the library entry at each target
/// speed (`analysis::control::gait_library`, which checks every input), as JSON.
#[pyfunction]
#[pyo3(signature = (speeds, seeds, t_lo=0.25, t_hi=1.0, config=None))]
pub fn gait_library_json(
    py: Python<'_>,
    speeds: Vec<f64>,
    seeds: Vec<String>,
    t_lo: f64,
    t_hi: f64,
    config: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    let cfg = config_from(config)?;
    let library = py.detach(|| gait_library(&cfg, &speeds, &seeds, t_lo, t_hi));
    json(&library.map_err(to_py)?)
}

/// The linear design at the period-1 gait `gait` with touchdown state `x` (`analysis::control::
/// linear_design`, which checks every input), as JSON.
#[pyfunction]
#[pyo3(signature = (x, gait, q, r, config=None, basin=true))]
pub fn linear_design_json(
    py: Python<'_>,
    x: Vec<f64>,
    gait: [f64; 6],
    q: Vec<f64>,
    r: Vec<f64>,
    config: Option<&Bound<'_, PyAny>>,
    basin: bool,
) -> PyResult<String> {
    let cfg = config_from(config)?;
    let design = py.detach(|| linear_design(&cfg, &x, &Gait::from_array(gait), &q, &r, basin));
    json(&design.map_err(to_py)?)
}

/// The controller's constants: `state_scale` (v, delta, tau, p_rel), `gait_scale` (the six fields) and
/// `z_limit` (the feedback's saturation, in scale units) and `paper_kick` (Sec. 3.3's combined kick:
/// speed m/s, heading rad, phase s).
#[pyfunction]
pub fn control_constants(py: Python<'_>) -> PyResult<Bound<'_, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    d.set_item("state_scale", STATE_SCALE.to_vec())?;
    d.set_item("gait_scale", GAIT_SCALE.to_vec())?;
    d.set_item("z_limit", Z_LIMIT)?;
    d.set_item("paper_kick", crate::params::PAPER_KICK.to_vec())?;
    Ok(d)
}

/// The stride controller's law (`control::feedback`): the gait `u* - K sat(z)` for the augmented
/// deviation `z` (section state minus x*, then the gait in force minus u* and optionally the gait
/// before it minus u*; 3 or 4, + 6 or 12 entries) and the gain
/// `K` (6 rows of `len(z)`), each entry of z saturated at `Z_LIMIT` of its scale, the gait clipped to
/// the gait bounds.
#[pyfunction]
pub fn stride_feedback(u_star: [f64; 6], k: Vec<Vec<f64>>, z: Vec<f64>) -> PyResult<[f64; 6]> {
    Ok(checked_feedback(&u_star, &k, &z).map_err(to_py)?.to_array())
}
