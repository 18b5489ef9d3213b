//! Module-level functions: presets, configs and the gait table.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::config_from;
use super::errors::{internal, to_py, ConfigError};
use crate::gaits::gait_table;
use crate::params::{Config, LiftoffRule, PRESETS};
use crate::records::Observation;

/// The preset gaits (Table 3): a list of dicts with `name`, the six parameters, `robot_speed`, `note`.
#[pyfunction]
pub fn presets<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    PRESETS
        .iter()
        .map(|p| {
            let d = PyDict::new(py);
            d.set_item("name", p.name)?;
            for (k, v) in crate::params::GAIT_FIELDS.iter().zip(p.gait.to_array()) {
                d.set_item(*k, v)?;
            }
            d.set_item("robot_speed", p.robot_speed)?;
            d.set_item("note", p.note)?;
            Ok(d)
        })
        .collect()
}

/// Parses and validates a config (path, dict or object with `to_dict()`); returns it as TOML with
/// every default filled in.
#[pyfunction]
#[pyo3(signature = (config=None))]
pub fn load_config(config: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    Ok(config_from(config)?.to_toml_string())
}

/// Parses and validates a config (path, dict or object with `to_dict()`); returns it as JSON with
/// every default filled in (what a command reports as the settings it ran with).
#[pyfunction]
#[pyo3(signature = (config=None))]
pub fn config_json(config: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    serde_json::to_string(&config_from(config)?).map_err(internal)
}

/// The task spec's defaults as JSON (`BatchSim(task=...)`'s schema with every default): the Python
/// fronts build their defaults from it, and a test compares the env's kwargs with it.
#[pyfunction]
pub fn task_defaults_json() -> PyResult<String> {
    serde_json::to_string(&crate::task::TaskSpec::default()).map_err(internal)
}

pub fn with_rule(mut cfg: Config, lo_rule: Option<&str>) -> PyResult<Config> {
    if let Some(r) = lo_rule {
        cfg.plant.lo_rule = LiftoffRule::parse(r).map_err(to_py)?;
    }
    Ok(cfg)
}

/// Simulates every preset gait for `strides` strides; returns the rows as JSON.
#[pyfunction]
#[pyo3(signature = (config=None, strides=100, lo_rule=None))]
pub fn gait_table_json(
    py: Python<'_>,
    config: Option<&Bound<'_, PyAny>>,
    strides: i64,
    lo_rule: Option<&str>,
) -> PyResult<String> {
    if !(1..=1_000_000).contains(&strides) {
        return Err(ConfigError::new_err(format!("strides = {strides} is outside the allowed range [1, 1000000]")));
    }
    let cfg = with_rule(config_from(config)?, lo_rule)?;
    let rows = py.detach(|| gait_table(&cfg, strides as usize)).map_err(to_py)?;
    serde_json::to_string(&rows).map_err(internal)
}

/// The core's limits: `gait` {field: (lo, hi)} (closed ranges of the six action fields), `domain`
/// {name: (lo, hi)}, `task` {name: (lo, hi)}, `domain_keys` (the domain parameters, in order: those of
/// `set_domain`), `max_stride_periods` (a stride longer than this many clock periods is cut),
/// `clock_jitter_clamp` (the jitter's normal draw is clamped to +-this) and `terrain_max_height` (the
/// largest |ground height| of any terrain, m).
#[pyfunction]
pub fn limits<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let gait = PyDict::new(py);
    for (name, (lo, hi, _, _)) in crate::params::GAIT_FIELDS.iter().zip(crate::params::GAIT_BOUNDS) {
        gait.set_item(*name, (lo, hi))?;
    }
    d.set_item("gait", gait)?;
    for (key, table) in [("domain", &crate::task::DOMAIN_LIMITS[..]), ("task", &crate::task::TASK_LIMITS[..])] {
        let t = PyDict::new(py);
        for (name, lo, hi) in table {
            t.set_item(*name, (*lo, *hi))?;
        }
        d.set_item(key, t)?;
    }
    d.set_item("domain_keys", crate::env::DomainOverride::KEYS.to_vec())?;
    d.set_item("lo_rules", LiftoffRule::NAMES.to_vec())?;
    d.set_item("max_stride_periods", crate::env::ENV_STRIDE_TIMEOUT_PERIODS)?;
    d.set_item("clock_jitter_clamp", crate::env::JITTER_CLAMP)?;
    d.set_item("terrain_max_height", crate::terrain::MAX_HEIGHT)?;
    Ok(d)
}

/// The observation bounds (`crate::spaces::observation_bounds`) for physical action bounds `low`,
/// `high` (six values each) and rest leg length: `{name: (lo, hi)}` in observation order.
#[pyfunction]
pub fn observation_bounds<'py>(
    py: Python<'py>,
    low: [f64; 6],
    high: [f64; 6],
    leg_length: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (lo, hi) = crate::spaces::observation_bounds(low, high, leg_length).map_err(to_py)?;
    let d = PyDict::new(py);
    for (name, (a, b)) in Observation::NAMES.iter().zip(lo.to_array().into_iter().zip(hi.to_array())) {
        d.set_item(*name, (a, b))?;
    }
    Ok(d)
}

/// `{"allocations", "frees", "live_bytes"}` of the core's heap (built with the `alloc-count` feature).
#[cfg(feature = "alloc-count")]
#[pyfunction]
pub fn alloc_stats<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let (allocs, frees, live) = crate::alloc_count::stats();
    let d = PyDict::new(py);
    d.set_item("allocations", allocs)?;
    d.set_item("frees", frees)?;
    d.set_item("live_bytes", live)?;
    Ok(d)
}

/// The core's schema (`crate::schema::export`) as JSON: for the task (as the env's kwargs), the domain
/// keys, the action fields, the liftoff rules, the observation, the reward terms and the diagnostics,
/// each name with its default, allowed range or choices, unit and one-line doc.
#[pyfunction]
pub fn schema_json() -> PyResult<String> {
    serde_json::to_string(&crate::schema::export()).map_err(internal)
}
