//! Module functions of the stride control under the pitching body (rhex_gym.control): the linear design
//! at each named preset's pitching gait (`pitching::control::gait_designs`), as JSON.

use pyo3::prelude::*;

use super::convert::config_from;
use super::errors::{internal, to_py};
use crate::pitching::control::gait_designs;

/// The linear design (A, B_prev2, B_prev, B, controllability, the LQR gain, the closed and open loop's
/// eigenvalues and, with `kicks`, runs of both loops from kicked sections) at each preset of `gaits`
/// under the config's pitching body (`plant.body = "pitching"`; `pitching::control::gait_designs` checks
/// every input). `q` and `r` (None: `pitching::control::default_weights`) must fit each gait found.
#[pyfunction]
#[pyo3(signature = (gaits, config=None, q=None, r=None, kicks=true))]
pub fn pitching_control_json(
    py: Python<'_>,
    gaits: Vec<String>,
    config: Option<&Bound<'_, PyAny>>,
    q: Option<Vec<f64>>,
    r: Option<Vec<f64>>,
    kicks: bool,
) -> PyResult<String> {
    let cfg = config_from(config)?;
    let report = py.detach(|| gait_designs(&cfg, &gaits, q.as_deref(), r.as_deref(), kicks)).map_err(to_py)?;
    serde_json::to_string(&report).map_err(internal)
}
