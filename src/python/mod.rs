//! The Python binding (`rhex_gym._rhex`), built only with the `python` feature.

mod analysis;
mod batch_sim;
mod control;
mod convert;
mod errors;
mod functions;
mod pitching;
mod pitching_control;
mod pitching_library;
mod pitching_terrain;

use pyo3::prelude::*;

#[pymodule]
fn _rhex(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<batch_sim::PyBatchSim>()?;
    m.add_function(wrap_pyfunction!(functions::presets, m)?)?;
    m.add_function(wrap_pyfunction!(functions::load_config, m)?)?;
    m.add_function(wrap_pyfunction!(functions::config_json, m)?)?;
    m.add_function(wrap_pyfunction!(functions::task_defaults_json, m)?)?;
    m.add_function(wrap_pyfunction!(functions::schema_json, m)?)?;
    #[cfg(feature = "alloc-count")]
    m.add_function(wrap_pyfunction!(functions::alloc_stats, m)?)?;
    m.add_function(wrap_pyfunction!(functions::limits, m)?)?;
    m.add_function(wrap_pyfunction!(functions::observation_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(functions::gait_table_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::analyze_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::pitching_trace_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::pitching_cost_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::pitching_claims_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::pitching_attractor_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::pitching_run_trace_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::attractor_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::atlas_json, m)?)?;
    m.add_function(wrap_pyfunction!(pitching::pitching_atlas_json, m)?)?;
    m.add_function(wrap_pyfunction!(pitching::pitching_gait_table_json, m)?)?;
    m.add_function(wrap_pyfunction!(pitching::pitching_body_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::section_trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::slow_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::terrain_json, m)?)?;
    m.add_function(wrap_pyfunction!(control::gait_library_json, m)?)?;
    m.add_function(wrap_pyfunction!(control::linear_design_json, m)?)?;
    m.add_function(wrap_pyfunction!(control::control_constants, m)?)?;
    m.add_function(wrap_pyfunction!(control::stride_feedback, m)?)?;
    m.add_function(wrap_pyfunction!(pitching_control::pitching_control_json, m)?)?;
    m.add_function(wrap_pyfunction!(pitching_terrain::pitching_terrain_json, m)?)?;
    m.add_function(wrap_pyfunction!(pitching_library::pitching_library_json, m)?)?;
    m.add("RhexError", py.get_type::<errors::RhexError>())?;
    m.add("ConfigError", py.get_type::<errors::ConfigError>())?;
    m.add("ActionError", py.get_type::<errors::ActionError>())?;
    m.add("IntegrationError", py.get_type::<errors::IntegrationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
