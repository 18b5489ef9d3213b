//! Python values to core types: configs and tasks given as a path, a dict or an object with
//! `to_dict()`, all parsed by the core's serde schema (unknown keys are errors).

use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyList, PyString, PyTuple};

use super::errors::ConfigError;
use crate::params::Config;
use crate::sim::Sample;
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
    if let Some((path, v)) = non_finite(&value, what)? {
        return Err(ConfigError::new_err(format!("{path} = {v} must be finite")));
    }
    let json = py.import("json")?;
    json.call_method1("dumps", (value,))
        .and_then(|s| s.extract::<String>())
        .map_err(|e| ConfigError::new_err(format!("{what} is not serialisable: {e}")))
}

/// The first non-finite float in nested dicts and lists, with its key path (JSON has no NaN, so
/// serde's own message would only point at a column of the dumped text).
fn non_finite(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Option<(String, f64)>> {
    if let Ok(d) = obj.cast::<PyDict>() {
        for (k, v) in d.iter() {
            if let Some(hit) = non_finite(&v, &format!("{path}.{k}"))? {
                return Ok(Some(hit));
            }
        }
    } else if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        for (i, v) in obj.try_iter()?.enumerate() {
            if let Some(hit) = non_finite(&v?, &format!("{path}[{i}]"))? {
                return Ok(Some(hit));
            }
        }
    } else if let Ok(f) = obj.cast::<PyFloat>() {
        let v = f.value();
        if !v.is_finite() {
            return Ok(Some((path.to_string(), v)));
        }
    }
    Ok(None)
}

/// Parses JSON into a core type; the error names the path of the offending key (e.g. `robot.k`).
/// The type is read from the parsed value, so serde's messages carry no place in the dumped text.
fn parse<T: serde::de::DeserializeOwned + serde::Serialize + Default>(what: &str, s: &str) -> PyResult<T> {
    let value: serde_json::Value =
        serde_json::from_str(s).map_err(|e| ConfigError::new_err(format!("{what} is not valid JSON: {e}")))?;
    crate::schema::check_tables::<T>(what, &value).map_err(super::errors::to_py)?;
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        ConfigError::new_err(format!("{what}.{path}: {}", e.inner()))
    })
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
    let c: Config = parse("config", &s)?;
    c.validate().map_err(super::errors::to_py)?;
    Ok(c)
}

pub fn task_from(obj: Option<&Bound<'_, PyAny>>) -> PyResult<TaskSpec> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(TaskSpec::default());
    };
    let s = to_json(obj, "task")?;
    let t: TaskSpec = parse("task", &s)?;
    t.validate().map_err(super::errors::to_py)?;
    Ok(t)
}

/// Trajectory samples as a dict of numpy arrays.
pub fn samples_dict<'py>(py: Python<'py>, s: &[Sample]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&Sample) -> f64| s.iter().map(f).collect::<Vec<f64>>();
    d.set_item("t", col(&|x| x.t).into_pyarray(py))?;
    d.set_item("y", col(&|x| x.y).into_pyarray(py))?;
    d.set_item("z", col(&|x| x.z).into_pyarray(py))?;
    d.set_item("vy", col(&|x| x.vy).into_pyarray(py))?;
    d.set_item("vz", col(&|x| x.vz).into_pyarray(py))?;
    d.set_item("power", col(&|x| x.power).into_pyarray(py))?;
    let two =
        |f: &dyn Fn(&Sample, usize) -> f64| two_rows(py, s.len(), s.iter().flat_map(|x| [f(x, 0), f(x, 1)]).collect());
    d.set_item("phi", two(&|x, j| x.phi[j]))?;
    d.set_item("zeta", two(&|x, j| x.zeta[j]))?;
    d.set_item("stance", two(&|x, j| x.stance[j] as u8 as f64))?;
    d.set_item("tau", two(&|x, j| x.tau[j]))?;
    Ok(d)
}

fn two_rows<'py>(py: Python<'py>, n: usize, v: Vec<f64>) -> Bound<'py, numpy::PyArray2<f64>> {
    Array2::from_shape_vec((n, 2), v)
        .map(|a| a.into_pyarray(py))
        .unwrap_or_else(|_| numpy::PyArray2::zeros(py, [n, 2], false))
}
