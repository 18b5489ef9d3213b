//! The terrain analysis under the pitching body (`crate::pitching::terrain`), as JSON for `rhex-gym terrain`
//! (rhex_gym/commands/terrain.py dispatches here when `plant.body = "pitching"`).

use pyo3::prelude::*;

use super::convert::config_from;
use super::errors::{internal, to_py, ConfigError};
use super::functions::with_rule;
use crate::params::{BodyModel, Config, GaitSpec};
use crate::pitching::terrain;

/// Per gait the largest single step down and up survived under the pitching body (bisection to
/// `tolerance`, m, and to half of it) beside the point model's, on `num_threads` threads (one gait
/// each), as JSON (schema `rhex-gym.terrain.pitching/1`). The config must have `plant.body = "pitching"`.
#[pyfunction]
#[pyo3(signature = (gaits, config=None, lo_rule=None, tolerance=1e-4, num_threads=None))]
pub fn pitching_terrain_json(
    py: Python<'_>,
    gaits: Vec<String>,
    config: Option<&Bound<'_, PyAny>>,
    lo_rule: Option<&str>,
    tolerance: f64,
    num_threads: Option<usize>,
) -> PyResult<String> {
    use rayon::prelude::*;
    crate::error::check_range("tolerance", tolerance, 1e-7, 0.01, false, false).map_err(to_py)?;
    let base = with_rule(config_from(config)?, lo_rule)?;
    if base.plant.body != BodyModel::Pitching {
        return Err(ConfigError::new_err(format!(
            "plant.body = {:?}: the pitching terrain analysis needs plant.body = \"pitching\"",
            base.plant.body.name()
        )));
    }
    let cfgs = gaits
        .iter()
        .map(|g| {
            let cfg = Config { gait: GaitSpec { preset: Some(g.clone()), ..Default::default() }, ..base.clone() };
            cfg.validate().map_err(to_py)?;
            Ok((cfg, g.clone()))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let threads = num_threads.unwrap_or_else(crate::batch::default_threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.clamp(1, 1024))
        .build()
        .map_err(|e| ConfigError::new_err(format!("num_threads = {threads}: {e}")))?;
    let rows = py.detach(|| {
        pool.install(|| cfgs.par_iter().map(|(c, n)| terrain::analyze_gait(c, n, tolerance)).collect::<Vec<_>>())
    });
    serde_json::to_string(&terrain::report(base.body, rows, tolerance)).map_err(internal)
}
