//! Module functions of the stride-map control (rhex_gym.control): the gait library and the linear
//! design at a gait, as JSON.

use nalgebra::{DMatrix, DVector};
use pyo3::prelude::*;

use super::convert::config_from;
use super::errors::{internal, to_py, ConfigError};
use crate::analysis::control::{
    basin_along, closed_loop, controllability, dlqr, feedback, linearise, GAIT_SCALE, STATE_SCALE, Z_LIMIT,
};
use crate::analysis::library::{entry, trace_branch};
use crate::analysis::MapSetup;
use crate::error::SimError;
use crate::params::Gait;

fn json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(internal)
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|r| m.row(r).iter().copied().collect()).collect()
}

/// Branches of period-1 gaits over t_c from each seed preset, and the library entry at each target
/// speed: `{"branches": [...], "entries": [...]}`.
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
    if let Some(v) = speeds.iter().find(|v| !v.is_finite() || **v <= 0.0 || **v > 20.0) {
        return Err(ConfigError::new_err(format!("speeds: {v} is outside the allowed range (0, 20] m/s")));
    }
    if !(t_lo.is_finite() && t_hi.is_finite() && 0.05 <= t_lo && t_lo < t_hi && t_hi <= 5.0) {
        return Err(ConfigError::new_err(format!("t_range = ({t_lo}, {t_hi}) must satisfy 0.05 <= lo < hi <= 5 s")));
    }
    let cfg = config_from(config)?;
    let out = py.detach(|| -> Result<serde_json::Value, String> {
        let mut branches = Vec::new();
        let mut failed = Vec::new();
        for s in &seeds {
            match trace_branch(&cfg, s, t_lo, t_hi) {
                Ok(b) => branches.push(b),
                Err(e) => failed.push(format!("{s}: {e}")),
            }
        }
        let entries: Vec<_> = speeds.iter().map(|v| entry(&cfg, &branches, *v)).collect();
        Ok(serde_json::json!({"branches": branches, "entries": entries, "failed_seeds": failed}))
    });
    json(&out.map_err(ConfigError::new_err)?)
}

/// The linear design at the period-1 gait `gait` with touchdown state `x`: A, B_prev, B, their
/// precision, controllability, and with diagonal weights `q` (one per section coordinate, then
/// optionally one per field of the gait in force, in `GAIT_SCALE` units) and `r` (one per gait field,
/// in `GAIT_SCALE` units) the LQR gain K of the augmented state
/// (x - x*, u_prev - u*) and the closed-loop eigenvalues it predicts. With `basin`, also the basins of
/// the open and the closed loop along the paper's combined kick (a few hundred strides more).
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
    let u = Gait::from_array(gait);
    u.validate("gait").map_err(to_py)?;
    let setup = MapSetup { cfg, gait: u };
    setup.check_section(&x).map_err(to_py)?;
    if (q.len() != x.len() && q.len() != x.len() + 6) || r.len() != 6 {
        return Err(ConfigError::new_err(format!(
            "q has {} weights for a {}-dimensional section state (give {} or, with the gait in force, {}) \
             and r has {} for 6 gait fields",
            q.len(),
            x.len(),
            x.len(),
            x.len() + 6,
            r.len()
        )));
    }
    if let Some(w) = q.iter().chain(&r).find(|w| !w.is_finite() || **w < 0.0) {
        return Err(ConfigError::new_err(format!("weights must be finite and >= 0, got {w}")));
    }
    if r.contains(&0.0) {
        return Err(ConfigError::new_err("r: every input weight must be > 0".to_string()));
    }
    let out = py.detach(|| -> Result<serde_json::Value, SimError> {
        // A stride that fails is the integration's failure; a gain that cannot be designed is the inputs'.
        let lin = linearise(&setup, &x)
            .map_err(|e| SimError::Integration(format!("a perturbed stride failed ({})", e.name())))?;
        let labels = setup.labels(x.len());
        let ctrl = controllability(&lin, &labels);
        let (a, b) = lin.augmented();
        let n = x.len();
        let mut qm = DMatrix::zeros(n + 6, n + 6);
        // State weights in their own units; weights of the gait in force in `GAIT_SCALE` units.
        for (i, w) in q.iter().enumerate() {
            qm[(i, i)] = if i < n { *w } else { w / (GAIT_SCALE[i - n] * GAIT_SCALE[i - n]) };
        }
        let rm =
            DMatrix::from_diagonal(&DVector::from_iterator(6, (0..6).map(|i| r[i] / (GAIT_SCALE[i] * GAIT_SCALE[i]))));
        let k = dlqr(&a, &b, &qm, &rm).map_err(SimError::Config)?;
        // Basin along the paper's combined kick (0.4 m/s, 0.4 rad, 0.04 s) of both signs, in multiples
        // of it, for the open and the closed loop (bisection to 0.01, up to 3).
        let basins: Vec<serde_json::Value> = if !basin {
            Vec::new()
        } else {
            [-1.0, 1.0]
                .iter()
                .map(|sign| {
                    let mut d = vec![0.4 * sign, 0.4 * sign, 0.04 * sign];
                    d.resize(n, 0.0);
                    serde_json::json!({
                        "direction": d,
                        "open_loop": basin_along(&setup, &x, None, &d, 3.0, 0.01),
                        "closed_loop": basin_along(&setup, &x, Some(&k), &d, 3.0, 0.01),
                    })
                })
                .collect()
        };
        Ok(serde_json::json!({
            "basin": basins,
            "labels": labels,
            "x": x,
            "gait": gait,
            "A": rows(&lin.a),
            "B_prev": rows(&lin.b_prev),
            "B": rows(&lin.b),
            "precision": lin.precision,
            "controllability": ctrl,
            "K": rows(&k),
            "closed_loop": closed_loop(&a, &b, &k),
            "open_loop": crate::analysis::eigen::eigenvalues(&a),
        }))
    });
    json(&out.map_err(to_py)?)
}

/// The controller's constants: `state_scale` (v, delta, tau, p_rel), `gait_scale` (the six fields) and
/// `z_limit` (the feedback's saturation, in scale units).
#[pyfunction]
pub fn control_constants(py: Python<'_>) -> PyResult<Bound<'_, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    d.set_item("state_scale", STATE_SCALE.to_vec())?;
    d.set_item("gait_scale", GAIT_SCALE.to_vec())?;
    d.set_item("z_limit", Z_LIMIT)?;
    Ok(d)
}

/// The stride controller's law (`control::feedback`): the gait `u* - K sat(z)` for the augmented
/// deviation `z` (section state minus x*, then gait in force minus u*; 3 or 4 + 6 entries) and the gain
/// `K` (6 rows of `len(z)`), each entry of z saturated at `Z_LIMIT` of its scale, the gait clipped to
/// the gait bounds.
#[pyfunction]
pub fn stride_feedback(u_star: [f64; 6], k: Vec<Vec<f64>>, z: Vec<f64>) -> PyResult<[f64; 6]> {
    let m = z.len();
    if !(m == 9 || m == 10) || k.len() != 6 || k.iter().any(|row| row.len() != m) {
        return Err(ConfigError::new_err(format!(
            "stride_feedback: z has {m} entries (allowed: 9 or 10) and K must be 6 rows of {m}; got {} rows of {:?}",
            k.len(),
            k.iter().map(Vec::len).collect::<Vec<_>>()
        )));
    }
    if let Some(v) = u_star.iter().chain(k.iter().flatten()).chain(&z).find(|v| !v.is_finite()) {
        return Err(ConfigError::new_err(format!("stride_feedback: every value must be finite, got {v}")));
    }
    let km = DMatrix::from_fn(6, m, |r, c| k[r][c]);
    Ok(feedback(&Gait::from_array(u_star), &km, &DVector::from_vec(z)).to_array())
}
