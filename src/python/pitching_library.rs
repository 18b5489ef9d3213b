//! The gait library over speed under the pitching body (rhex_gym.control): branches of period-1
//! pitching gaits continued in t_c from each seed, and the entry at each target speed
//! (`pitching::library::pitching_library`), as JSON.

use pyo3::prelude::*;

use super::convert::config_from;
use super::errors::{internal, to_py};
use crate::pitching::library::pitching_library;

/// Branches from each preset of `seeds` over t_c in `[t_lo, t_hi]` and the entry at each of `speeds`
/// (with `design`, the linear design there) under the config's pitching body (`plant.body = "pitching"`;
/// `pitching::library::pitching_library` checks every input).
#[pyfunction]
#[pyo3(signature = (speeds, seeds, t_lo=0.25, t_hi=1.0, config=None, design=true))]
pub fn pitching_library_json(
    py: Python<'_>,
    speeds: Vec<f64>,
    seeds: Vec<String>,
    t_lo: f64,
    t_hi: f64,
    config: Option<&Bound<'_, PyAny>>,
    design: bool,
) -> PyResult<String> {
    let cfg = config_from(config)?;
    let lib = py.detach(|| pitching_library(&cfg, &speeds, &seeds, t_lo, t_hi, design)).map_err(to_py)?;
    serde_json::to_string(&lib).map_err(internal)
}
