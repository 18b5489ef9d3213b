//! Python values to core types: configs and tasks given as a path, a dict or an object with
//! `to_dict()`, all parsed by the core's serde schema (unknown keys are errors).

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use super::errors::ConfigError;
use crate::params::Config;
use crate::task::TaskSpec;

fn to_json(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<String> {
    let py = obj.py();
    let value = if obj.is_instance_of::<PyDict>() {
        obj.clone()
    } else if obj.hasattr("to_dict")? {
        obj.call_method0("to_dict")?
    } else {
        return Err(ConfigError::new_err(format!(
            "{what} must be a path, a dict or an object with to_dict(); got {}",
            obj.get_type().name()?
        )));
    };
    let json = py.import("json")?;
    json.call_method1("dumps", (value,))
        .and_then(|s| s.extract::<String>())
        .map_err(|e| ConfigError::new_err(format!("{what} is not serialisable: {e}")))
}

fn serde_err(what: &str, e: serde_json::Error) -> PyErr {
    ConfigError::new_err(format!("{what}: {e}"))
}

pub fn config_from(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Config> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Config::default());
    };
    if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__")? {
        let os = obj.py().import("os")?;
        let path: String = os.call_method1("fspath", (obj,))?.extract()?;
        return Config::from_file(&path).map_err(super::errors::to_py);
    }
    let s = to_json(obj, "config")?;
    let c: Config = serde_json::from_str(&s).map_err(|e| serde_err("config", e))?;
    c.validate().map_err(super::errors::to_py)?;
    Ok(c)
}

pub fn task_from(obj: Option<&Bound<'_, PyAny>>) -> PyResult<TaskSpec> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(TaskSpec::default());
    };
    let s = to_json(obj, "task")?;
    let t: TaskSpec = serde_json::from_str(&s).map_err(|e| serde_err("task", e))?;
    t.validate().map_err(super::errors::to_py)?;
    Ok(t)
}
