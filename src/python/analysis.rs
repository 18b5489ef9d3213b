//! Module functions of the stride-map analysis: each returns JSON (or arrays) for rhex_gym.analysis.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::{config_from, samples_dict};
use super::errors::{internal, to_py, ConfigError};
use super::functions::with_rule;
use crate::analysis::{atlas, attractor, MapSetup};
use crate::params::{BodyModel, Config, GaitSpec};
use crate::sim::Tripod2;
use crate::stride::run_strides;

/// The config with the named preset as its gait (replacing its `[gait]` table) and the rule set.
fn resolve(config: Option<&Bound<'_, PyAny>>, gait: Option<&str>, lo_rule: Option<&str>) -> PyResult<(Config, String)> {
    let mut cfg = with_rule(config_from(config)?, lo_rule)?;
    let name = match gait {
        Some(g) => {
            cfg.gait = GaitSpec { preset: Some(g.to_string()), ..Default::default() };
            g.to_string()
        }
        None => cfg.gait.preset.clone().unwrap_or_else(|| "config".into()),
    };
    cfg.validate().map_err(to_py)?;
    Ok((cfg, name))
}

fn json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(internal)
}

/// Periodic gait, eigenvalues and perturbation recovery of one configuration, as JSON; under
/// `plant.body = "pitching"` the pitching plant's record (`pitching::report`) instead.
#[pyfunction]
#[pyo3(signature = (config=None, gait=None, lo_rule=None))]
pub fn analyze_json(
    py: Python<'_>,
    config: Option<&Bound<'_, PyAny>>,
    gait: Option<&str>,
    lo_rule: Option<&str>,
) -> PyResult<String> {
    let (cfg, name) = resolve(config, gait, lo_rule)?;
    match cfg.plant.body {
        BodyModel::Point => json(&py.detach(|| crate::analysis::analyze(&cfg, &name))),
        BodyModel::Pitching => json(&py.detach(|| crate::pitching::report::analyze(&cfg, &name))),
    }
}

/// One stride of the pitching body beside the point model's, sampled every `dt` s, as JSON
/// (`pitching::report::stride_trace`; the config must have `plant.body = "pitching"`).
#[pyfunction]
#[pyo3(signature = (config=None, gait=None, dt=0.002))]
pub fn pitching_trace_json(
    py: Python<'_>,
    config: Option<&Bound<'_, PyAny>>,
    gait: Option<&str>,
    dt: f64,
) -> PyResult<String> {
    let (cfg, name) = resolve(config, gait, None)?;
    require_pitching(&cfg, "a pitching trace")?;
    let trace = py.detach(|| crate::pitching::report::stride_trace(&cfg, &name, dt)).map_err(to_py)?;
    json(&trace)
}

/// An error naming `plant.body` unless the config selects the pitching body.
fn require_pitching(cfg: &Config, what: &str) -> PyResult<()> {
    if cfg.plant.body != BodyModel::Pitching {
        return Err(ConfigError::new_err(format!(
            "plant.body = {:?}: {what} needs plant.body = \"pitching\"",
            cfg.plant.body.name()
        )));
    }
    Ok(())
}

/// What `rhex-gym claims` needs of one gait under the pitching body, as JSON: `{"analysis": analyze's
/// record, "recovery": the paper's eight perturbations of its gait}` (`pitching::report::claims_gait`).
#[pyfunction]
#[pyo3(signature = (config=None, gait=None, lo_rule=None))]
pub fn pitching_claims_json(
    py: Python<'_>,
    config: Option<&Bound<'_, PyAny>>,
    gait: Option<&str>,
    lo_rule: Option<&str>,
) -> PyResult<String> {
    let (cfg, name) = resolve(config, gait, lo_rule)?;
    require_pitching(&cfg, "the pitching claims' analysis")?;
    json(&py.detach(|| crate::pitching::report::claims_gait(&cfg, &name)))
}

/// Sec. 3.2's long run under the pitching body, as JSON (`pitching::report::attractor`: the point model's
/// attractor record and `td_theta`).
#[pyfunction]
#[pyo3(signature = (config=None, gait=None, lo_rule=None, strides=6000))]
pub fn pitching_attractor_json(
    py: Python<'_>,
    config: Option<&Bound<'_, PyAny>>,
    gait: Option<&str>,
    lo_rule: Option<&str>,
    strides: i64,
) -> PyResult<String> {
    if !(10..=10_000_000).contains(&strides) {
        return Err(ConfigError::new_err(format!("strides = {strides} is outside the allowed range [10, 10000000]")));
    }
    let (cfg, _) = resolve(config, gait, lo_rule)?;
    require_pitching(&cfg, "a pitching attractor")?;
    json(&py.detach(|| crate::pitching::report::attractor(&cfg, strides as usize)))
}

/// `strides` strides of the pitching body after `settle`, sampled every `dt` s (COM, pitch, hips, feet), as
/// JSON (`pitching::report::run_trace`), for `rhex-gym render`.
#[pyfunction]
#[pyo3(signature = (config=None, gait=None, settle=6, strides=8, dt=0.04))]
pub fn pitching_run_trace_json(
    py: Python<'_>,
    config: Option<&Bound<'_, PyAny>>,
    gait: Option<&str>,
    settle: usize,
    strides: usize,
    dt: f64,
) -> PyResult<String> {
    if settle > 1000 || !(1..=1000).contains(&strides) {
        return Err(ConfigError::new_err(format!(
            "settle = {settle}, strides = {strides}: allowed 0-1000 settling and 1-1000 recorded strides"
        )));
    }
    crate::error::check_range("dt", dt, 1e-4, 0.1, false, false).map_err(to_py)?;
    let (cfg, name) = resolve(config, gait, None)?;
    require_pitching(&cfg, "a pitching run trace")?;
    let trace = py.detach(|| crate::pitching::report::run_trace(&cfg, &name, settle, strides, dt)).map_err(to_py)?;
    json(&trace)
}

/// The cost of a stride of each body at `gait`'s periodic gait, as JSON (`pitching::report::stride_cost`;
/// `null` when either body has none), for `rhex-gym perf`.
#[pyfunction]
#[pyo3(signature = (config=None, gait=None, strides=200, rounds=3))]
pub fn pitching_cost_json(
    py: Python<'_>,
    config: Option<&Bound<'_, PyAny>>,
    gait: Option<&str>,
    strides: usize,
    rounds: usize,
) -> PyResult<String> {
    let (cfg, name) = resolve(config, gait, None)?;
    if !(1..=100_000).contains(&strides) || !(1..=100).contains(&rounds) {
        return Err(ConfigError::new_err(format!(
            "strides = {strides}, rounds = {rounds}: allowed 1-100000 strides and 1-100 rounds"
        )));
    }
    json(&py.detach(|| crate::pitching::report::stride_cost(&cfg, &name, strides, rounds)))
}

/// A long run classified as periodic, quasi-periodic or chaotic, with its touchdown sequence, as JSON.
#[pyfunction]
#[pyo3(signature = (config=None, gait=None, lo_rule=None, strides=6000))]
pub fn attractor_json(
    py: Python<'_>,
    config: Option<&Bound<'_, PyAny>>,
    gait: Option<&str>,
    lo_rule: Option<&str>,
    strides: i64,
) -> PyResult<String> {
    if !(10..=10_000_000).contains(&strides) {
        return Err(ConfigError::new_err(format!("strides = {strides} is outside the allowed range [10, 10000000]")));
    }
    let (cfg, _) = resolve(config, gait, lo_rule)?;
    let a = py.detach(|| attractor::attractor(&MapSetup::new(&cfg), strides as usize));
    json(&a)
}

/// Atlas cells at `points` (pairs of x, y values of the two named gait fields), computed in parallel
/// on `num_threads` threads, as JSON.
#[pyfunction]
#[pyo3(signature = (points, x_name, y_name, config=None, gait=None, lo_rule=None, num_threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn atlas_json(
    py: Python<'_>,
    points: Vec<(f64, f64)>,
    x_name: &str,
    y_name: &str,
    config: Option<&Bound<'_, PyAny>>,
    gait: Option<&str>,
    lo_rule: Option<&str>,
    num_threads: Option<usize>,
) -> PyResult<String> {
    let (cfg, _) = resolve(config, gait, lo_rule)?;
    let threads = num_threads.unwrap_or_else(crate::batch::default_threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.clamp(1, 1024))
        .build()
        .map_err(|e| ConfigError::new_err(format!("num_threads = {threads}: {e}")))?;
    let cells = py.detach(|| pool.install(|| atlas::cells(&cfg, x_name, y_name, &points))).map_err(to_py)?;
    json(&cells)
}

/// The control-rate trajectory of `strides` strides from the section state `x` (v, delta, tau[, p_rel]).
#[pyfunction]
#[pyo3(signature = (x, strides, config=None, gait=None, lo_rule=None))]
pub fn section_trajectory<'py>(
    py: Python<'py>,
    x: Vec<f64>,
    strides: usize,
    config: Option<&Bound<'py, PyAny>>,
    gait: Option<&str>,
    lo_rule: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let (cfg, _) = resolve(config, gait, lo_rule)?;
    let setup = MapSetup::new(&cfg);
    if !setup.clock_driven() {
        return Err(ConfigError::new_err("section_trajectory needs a clock-driven plant (x = v, delta, tau[, p_rel])"));
    }
    setup.check_section(&x).map_err(to_py)?;
    let t2 = x.get(3).map_or(Tripod2::Flight, |p| Tripod2::Stance(*p));
    let mut sim = crate::Sim::at_touchdown(&setup.cfg, setup.gait, x[0], x[1], x[2], t2).map_err(to_py)?;
    sim.record = Some(vec![sim.sample()]);
    // A run that ends early (a fall) is drawn up to where it ended.
    py.detach(|| run_strides(&mut sim, strides.min(100_000)));
    let samples = sim.record.take().unwrap_or_default();
    samples_dict(py, &samples)
}

/// The terrain analysis (`rhex-gym terrain`): per gait dP/dh, the largest survivable step down and up
/// (bisection to `tolerance`, m) and the recovery after a `recovery_step` (m), on `num_threads`
/// threads (one gait each), as JSON (schema `rhex-gym.terrain/1`).
#[pyfunction]
#[pyo3(signature = (gaits, config=None, lo_rule=None, tolerance=1e-4, recovery_step=-0.03, num_threads=None))]
pub fn terrain_json(
    py: Python<'_>,
    gaits: Vec<String>,
    config: Option<&Bound<'_, PyAny>>,
    lo_rule: Option<&str>,
    tolerance: f64,
    recovery_step: f64,
    num_threads: Option<usize>,
) -> PyResult<String> {
    use crate::analysis::terrain;
    use rayon::prelude::*;
    crate::error::check_range("tolerance", tolerance, 1e-7, 0.01, false, false).map_err(to_py)?;
    let h = crate::terrain::MAX_HEIGHT;
    crate::error::check_range("recovery_step", recovery_step, -h, h, false, false).map_err(to_py)?;
    let cfgs = gaits.iter().map(|g| resolve(config, Some(g), lo_rule)).collect::<PyResult<Vec<_>>>()?;
    let threads = num_threads.unwrap_or_else(crate::batch::default_threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.clamp(1, 1024))
        .build()
        .map_err(|e| ConfigError::new_err(format!("num_threads = {threads}: {e}")))?;
    let rows = py.detach(|| {
        pool.install(|| {
            cfgs.par_iter().map(|(c, n)| terrain::analyze_gait(c, n, tolerance, recovery_step)).collect::<Vec<_>>()
        })
    });
    json(&terrain::report(rows, tolerance, recovery_step))
}

/// The clock's slow sweep `(start, end)` in rad (leg angle from vertical, positive = foot behind the
/// hip) for the config's gait as its `[plant]` reads `phi_o` (`phi_o_positive`, `sweep_anchor`).
#[pyfunction]
#[pyo3(signature = (config=None, gait=None))]
pub fn slow_sweep(config: Option<&Bound<'_, PyAny>>, gait: Option<&str>) -> PyResult<(f64, f64)> {
    let (cfg, _) = resolve(config, gait, None)?;
    let g = cfg.gait();
    let start = cfg.plant.sweep_convention().sweep_start(&g);
    Ok((start, start + g.phi_s))
}
