//! Module functions of the pitching body's gait table and atlas (`crate::pitching::atlas`), as JSON for
//! rhex_gym.analysis (`gait_table` and `atlas_row` dispatch here when `plant.body = "pitching"`).

use pyo3::prelude::*;

use super::convert::config_from;
use super::errors::{internal, to_py, ConfigError};
use super::functions::with_rule;
use crate::params::{Config, GaitSpec};
use crate::pitching::atlas;

/// The config with the named preset as its gait (replacing its `[gait]` table) and the rule set, as
/// `super::analysis` resolves it.
fn resolve(config: Option<&Bound<'_, PyAny>>, gait: Option<&str>, lo_rule: Option<&str>) -> PyResult<Config> {
    let mut cfg = with_rule(config_from(config)?, lo_rule)?;
    if let Some(g) = gait {
        cfg.gait = GaitSpec { preset: Some(g.to_string()), ..Default::default() };
    }
    cfg.validate().map_err(to_py)?;
    Ok(cfg)
}

fn pool(num_threads: Option<usize>) -> PyResult<rayon::ThreadPool> {
    let threads = num_threads.unwrap_or_else(crate::batch::default_threads);
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.clamp(1, 1024))
        .build()
        .map_err(|e| ConfigError::new_err(format!("num_threads = {threads}: {e}")))
}

/// Every preset under the config's pitching body for `strides` strides, as JSON (`pitching::atlas::gait_table`:
/// the point table's keys, then the pitching ones).
#[pyfunction]
#[pyo3(signature = (config=None, strides=100, lo_rule=None))]
pub fn pitching_gait_table_json(
    py: Python<'_>,
    config: Option<&Bound<'_, PyAny>>,
    strides: i64,
    lo_rule: Option<&str>,
) -> PyResult<String> {
    if !(1..=1_000_000).contains(&strides) {
        return Err(ConfigError::new_err(format!("strides = {strides} is outside the allowed range [1, 1000000]")));
    }
    let cfg = resolve(config, None, lo_rule)?;
    let rows = py.detach(|| atlas::gait_table(&cfg, strides as usize)).map_err(to_py)?;
    serde_json::to_string(&rows).map_err(internal)
}

/// Atlas cells under the pitching body at `points` (pairs of x, y values of the two named gait fields),
/// computed in parallel on `num_threads` threads, as JSON (`pitching::atlas::cells`).
#[pyfunction]
#[pyo3(signature = (points, x_name, y_name, config=None, gait=None, lo_rule=None, num_threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn pitching_atlas_json(
    py: Python<'_>,
    points: Vec<(f64, f64)>,
    x_name: &str,
    y_name: &str,
    config: Option<&Bound<'_, PyAny>>,
    gait: Option<&str>,
    lo_rule: Option<&str>,
    num_threads: Option<usize>,
) -> PyResult<String> {
    let cfg = resolve(config, gait, lo_rule)?;
    let pool = pool(num_threads)?;
    let cells = py.detach(|| pool.install(|| atlas::cells(&cfg, x_name, y_name, &points))).map_err(to_py)?;
    serde_json::to_string(&cells).map_err(internal)
}

/// The config's pitching body (`[body]` with every default filled in) as JSON; the config must have
/// `plant.body = "pitching"`. For the atlas's result file, which names the body it ran.
#[pyfunction]
#[pyo3(signature = (config=None))]
pub fn pitching_body_json(config: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    let cfg = config_from(config)?;
    if cfg.plant.body != crate::params::BodyModel::Pitching {
        return Err(ConfigError::new_err(format!(
            "plant.body = {:?}: a pitching body needs plant.body = \"pitching\"",
            cfg.plant.body.name()
        )));
    }
    serde_json::to_string(&cfg.body).map_err(internal)
}
