//! `rhex_gym._rhex.BatchSim`: N robots in Rust, stepped one stride per call with the GIL released.

use std::sync::{Mutex, MutexGuard, TryLockError};

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use super::convert::{config_from, samples_dict, task_from};
use super::errors::{internal, to_py, ActionError, ConfigError};
use crate::batch::{check_sizes, env_seed, Autoreset, AutoresetRow, Batch};
use crate::env::{DomainOverride, DomainParams, DomainValue, ResetOptions, RobotEnv, StepResult};
use crate::params::LiftoffRule;
use crate::pitching::LegView;
use crate::records::{Diagnostics, Observation, PitchObservation, Rewards};

/// `frozen`: pyo3 keeps no borrow flag, and the batch sits behind a mutex instead, so that calls from
/// several Python threads are serialised rather than failing with "Already borrowed" (`step` releases
/// the GIL, so another thread can call in while it runs).
#[pyclass(module = "rhex_gym._rhex", name = "BatchSim", frozen)]
pub struct PyBatchSim {
    batch: Mutex<Batch>,
}

fn entropy_seed() -> u64 {
    use rand::Rng;
    rand::rng().random()
}

/// Reads a seed argument: None, an int (env i gets seed + i) or a list of ints/None per env.
fn seeds_arg(seed: Option<&Bound<'_, PyAny>>, n: usize) -> PyResult<Option<Vec<Option<u64>>>> {
    let Some(s) = seed.filter(|s| !s.is_none()) else {
        return Ok(None);
    };
    if let Ok(v) = s.extract::<u64>() {
        return Ok(Some((0..n).map(|i| Some(env_seed(v, i))).collect()));
    }
    if let Ok(list) = s.extract::<Vec<Option<u64>>>() {
        return Ok(Some(list)); // its length is the core's to check (`Batch::new`, `Batch::reset_with`)
    }
    Err(ConfigError::new_err(format!(
        "seed = {} must be None, a non-negative int, or a list of {n} ints or None",
        s.repr()?
    )))
}

/// Reads `(N, 6)` actions of float dtype, any strides.
fn actions_arg(actions: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    let describe = || -> String {
        let dt = actions.getattr("dtype").map(|d| d.to_string()).unwrap_or_else(|_| actions.get_type().to_string());
        let sh = actions.getattr("shape").map(|d| d.to_string()).unwrap_or_else(|_| "?".into());
        format!("dtype {dt}, shape {sh}")
    };
    let flat = if let Ok(a) = actions.extract::<PyReadonlyArray2<f64>>() {
        check_shape(a.shape(), n, &describe)?;
        a.as_array().iter().copied().collect::<Vec<f64>>()
    } else if let Ok(a) = actions.extract::<PyReadonlyArray2<f32>>() {
        check_shape(a.shape(), n, &describe)?;
        a.as_array().iter().map(|v| *v as f64).collect()
    } else {
        return Err(ActionError::new_err(format!(
            "actions must be a float32 or float64 numpy array of shape ({n}, 6); got {}",
            describe()
        )));
    };
    Ok(flat)
}

fn check_shape(shape: &[usize], n: usize, describe: &dyn Fn() -> String) -> PyResult<()> {
    if shape != [n, 6] {
        return Err(ActionError::new_err(format!("actions must have shape ({n}, 6); got {}", describe())));
    }
    Ok(())
}

fn rows<'py>(py: Python<'py>, n: usize, d: usize, v: Vec<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((n, d), v).map(|a| a.into_pyarray(py)).unwrap_or_else(|_| PyArray2::zeros(py, [n, d], false))
}

/// One env's observation row of `d` entries as float32: the observation, then under the pitching body
/// its pitch entries (`StepResult::pitch`).
fn obs_row(r: &StepResult, d: usize) -> impl Iterator<Item = f32> + '_ {
    let pitch = r.pitch.map(|p| p.to_array());
    r.obs
        .to_array()
        .into_iter()
        .chain(pitch.into_iter().flatten())
        .chain(std::iter::repeat(0.0))
        .take(d)
        .map(|v| v as f32)
}

/// Packs step results into four arrays and an info table: `info` maps each reward term and
/// diagnostic to a row of one `(terms + diagnostics, N)` array (a view, no copy), so a step hands
/// out five numpy arrays, not one per key. With `as_table` the table itself is handed out (rows in
/// `BatchSim.info_rows` order): building the 31 views costs more than a one-env step's own packing.
fn pack<'py>(
    py: Python<'py>,
    res: &[StepResult],
    d: usize,
    as_table: bool,
) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
    let n = res.len();
    let rows = Rewards::LEN + Diagnostics::LEN;
    let mut obs = Vec::with_capacity(n * d);
    let mut rew = Vec::with_capacity(n);
    let mut term = Vec::with_capacity(n);
    let mut trunc = Vec::with_capacity(n);
    let mut table = vec![0.0; rows * n];
    for (i, r) in res.iter().enumerate() {
        obs.extend(obs_row(r, d));
        rew.push(r.reward());
        term.push(r.terminated);
        trunc.push(r.truncated);
        for (k, v) in r.rewards.to_array().into_iter().chain(r.diag.to_array()).enumerate() {
            table[k * n + i] = v;
        }
    }
    let internal = |e: numpy::ndarray::ShapeError| PyRuntimeError::new_err(format!("BatchSim.step: {e}"));
    let table = Array2::from_shape_vec((rows, n), table).map_err(internal)?.into_pyarray(py);
    let obs = Array2::from_shape_vec((n, d), obs).map_err(internal)?;
    if as_table {
        return (obs.into_pyarray(py), rew.into_pyarray(py), term.into_pyarray(py), trunc.into_pyarray(py), table)
            .into_pyobject(py);
    }
    let info = PyDict::new(py);
    for (k, name) in Rewards::NAMES.iter().chain(Diagnostics::NAMES).enumerate() {
        info.set_item(*name, table.as_any().get_item(k)?)?;
    }
    (obs.into_pyarray(py), rew.into_pyarray(py), term.into_pyarray(py), trunc.into_pyarray(py), info).into_pyobject(py)
}

/// Packs the rows of an autoreset step: `(obs, reward, terminated, truncated, table, final_mask,
/// final_obs, final_table)`, the first five as `step_table` has them; `final_mask[i]` is true where env
/// `i` ended and was reset within the step, with that step's own observation in `final_obs[i]` and its
/// reward terms and diagnostics in column `i` of `final_table` (zeros elsewhere).
fn pack_autoreset<'py>(py: Python<'py>, res: &[AutoresetRow], d: usize) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
    let n = res.len();
    let rows = Rewards::LEN + Diagnostics::LEN;
    let mut obs = Vec::with_capacity(n * d);
    let mut rew = Vec::with_capacity(n);
    let mut term = Vec::with_capacity(n);
    let mut trunc = Vec::with_capacity(n);
    let mut table = vec![0.0; rows * n];
    let mut final_mask = vec![false; n];
    let mut final_obs = vec![0.0f32; n * d];
    let mut final_table = vec![0.0; rows * n];
    let column = |t: &mut [f64], i: usize, r: &StepResult| {
        for (k, v) in r.rewards.to_array().into_iter().chain(r.diag.to_array()).enumerate() {
            t[k * n + i] = v;
        }
    };
    for (i, a) in res.iter().enumerate() {
        obs.extend(obs_row(&a.row, d));
        rew.push(a.reward);
        term.push(a.terminated);
        trunc.push(a.truncated);
        column(&mut table, i, &a.row);
        if let Some(last) = &a.last {
            final_mask[i] = true;
            for (o, v) in final_obs[i * d..(i + 1) * d].iter_mut().zip(obs_row(last, d)) {
                *o = v;
            }
            column(&mut final_table, i, last);
        }
    }
    let internal = |e: numpy::ndarray::ShapeError| PyRuntimeError::new_err(format!("BatchSim.step_autoreset: {e}"));
    let table = Array2::from_shape_vec((rows, n), table).map_err(internal)?.into_pyarray(py);
    let final_table = Array2::from_shape_vec((rows, n), final_table).map_err(internal)?.into_pyarray(py);
    let obs = Array2::from_shape_vec((n, d), obs).map_err(internal)?.into_pyarray(py);
    let final_obs = Array2::from_shape_vec((n, d), final_obs).map_err(internal)?.into_pyarray(py);
    (
        obs,
        rew.into_pyarray(py),
        term.into_pyarray(py),
        trunc.into_pyarray(py),
        table,
        final_mask.into_pyarray(py),
        final_obs,
        final_table,
    )
        .into_pyobject(py)
}

/// Domain parameter changes from a dict (`c`, `k`, `mass`, `supply_voltage`, `lo_rule`,
/// `clock_jitter`; a value of `None` clears that field's override), converted for the core, which
/// checks them (`DomainOverride::set`).
fn domain_changes(d: &Bound<'_, PyDict>) -> PyResult<Vec<(String, Option<DomainValue>)>> {
    let mut out = Vec::with_capacity(d.len());
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        DomainOverride::check_key(&key).map_err(to_py)?;
        let value = if v.is_none() {
            None
        } else if key == "lo_rule" {
            let name: String = v.extract().map_err(|_| ConfigError::new_err("lo_rule must be a string"))?;
            Some(DomainValue::Rule(LiftoffRule::parse(&name).map_err(to_py)?))
        } else {
            Some(DomainValue::Number(v.extract().map_err(|_| {
                ConfigError::new_err(format!(
                    "{key} = {} must be a number",
                    v.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            })?))
        };
        out.push((key, value));
    }
    Ok(out)
}

/// The one-shot options of `reset(options=...)`: `target_speed` and domain changes.
fn reset_options(opts: Option<&Bound<'_, PyDict>>) -> PyResult<ResetOptions> {
    let mut once = ResetOptions::default();
    let Some(opts) = opts else {
        return Ok(once);
    };
    let domain = PyDict::new(opts.py());
    for (k, v) in opts.iter() {
        if k.extract::<String>()? == "target_speed" {
            once.target_speed = Some(v.extract()?);
        } else {
            domain.set_item(k, v)?;
        }
    }
    once.domain = domain_changes(&domain)?;
    once.validate().map_err(to_py)?;
    Ok(once)
}

/// The domain parameters in force (under the pitching body, with `inertia` and `hip_spacing`).
fn domain_dict<'py>(py: Python<'py>, p: &DomainParams, pitching: bool) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("c", p.c)?;
    d.set_item("k", p.k)?;
    d.set_item("mass", p.mass)?;
    d.set_item("supply_voltage", p.supply_voltage)?;
    d.set_item("lo_rule", p.lo_rule.name())?;
    d.set_item("clock_jitter", p.clock_jitter)?;
    if pitching {
        d.set_item("inertia", p.inertia)?;
        d.set_item("hip_spacing", p.hip_spacing)?;
    }
    Ok(d)
}

/// Env `i`'s point-model simulator, for what only it has (trajectory capture); refused by name under the
/// pitching body.
fn point_sim<'a>(batch: &'a mut Batch, i: usize, what: &str) -> PyResult<&'a mut crate::sim::Sim> {
    batch.envs[i].sim.point_mut().ok_or_else(|| {
        ConfigError::new_err(format!(
            "{what}: trajectory capture (the renderer's frames) is not supported with plant.body = \"pitching\" \
             (allowed: plant.body = \"point\")"
        ))
    })
}

fn index_of(batch: &Batch, i: i64) -> PyResult<usize> {
    match usize::try_from(i) {
        Ok(u) if u < batch.len() => Ok(u),
        _ => Err(ConfigError::new_err(format!("index = {i} is outside the allowed range [0, {})", batch.len()))),
    }
}

impl PyBatchSim {
    /// The batch, for the whole of one call. A call made while another thread's call runs waits for it,
    /// with the GIL released so that the other call can finish (it needs the GIL to return).
    fn lock<'a>(&'a self, py: Python<'_>) -> MutexGuard<'a, Batch> {
        loop {
            match self.batch.try_lock() {
                Ok(guard) => return guard,
                // A panic in an earlier call was reported to Python; the envs it touched ended alone.
                Err(TryLockError::Poisoned(p)) => return p.into_inner(),
                Err(TryLockError::WouldBlock) => py.detach(|| drop(self.batch.lock())),
            }
        }
    }

    /// `step` and `step_table`: the actions checked, one stride, the results packed (see `pack`).
    fn step_packed<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        mask: Option<Vec<bool>>,
        as_table: bool,
    ) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let mut guard = self.lock(py);
        let batch: &mut Batch = &mut guard;
        let flat = actions_arg(actions, batch.len())?;
        let gaits = batch.validate_actions(&flat, mask.as_deref()).map_err(to_py)?;
        let res = py.detach(|| batch.step(&gaits, mask.as_deref()));
        pack(py, &res, batch.obs_dim(), as_table)
    }
}

#[pymethods]
impl PyBatchSim {
    #[new]
    #[pyo3(signature = (num_envs, config=None, seed=None, num_threads=None, task=None))]
    fn new(
        py: Python<'_>,
        num_envs: i64,
        config: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
        num_threads: Option<i64>,
        task: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let threads = match num_threads {
            None => crate::batch::default_threads() as i64,
            Some(t) => t,
        };
        check_sizes(num_envs, threads).map_err(to_py)?;
        let (n, threads) = (num_envs as usize, threads as usize);
        let cfg = config_from(config)?;
        let task = task_from(task)?;
        let seeds: Vec<u64> = match seeds_arg(seed, n)? {
            Some(s) => {
                let base = entropy_seed();
                s.into_iter().enumerate().map(|(i, v)| v.unwrap_or_else(|| env_seed(base, i))).collect()
            }
            None => {
                let base = entropy_seed();
                (0..n).map(|i| env_seed(base, i)).collect()
            }
        };
        let batch = py.detach(|| Batch::new(n, cfg, task, &seeds, threads)).map_err(to_py)?;
        Ok(PyBatchSim { batch: Mutex::new(batch) })
    }

    #[getter]
    fn num_envs(&self, py: Python<'_>) -> usize {
        self.lock(py).len()
    }

    #[getter]
    fn num_threads(&self, py: Python<'_>) -> usize {
        self.lock(py).threads()
    }

    /// Observation entries per env: `len(obs_names)`, plus `pitch` and `pitch_rate` under the pitching
    /// body (`observation_names`).
    #[getter]
    fn obs_dim(&self, py: Python<'_>) -> usize {
        self.lock(py).obs_dim()
    }

    /// The point body's observation entries (the first entries under any body).
    #[classattr]
    fn obs_names() -> Vec<&'static str> {
        Observation::NAMES.to_vec()
    }

    /// This batch's observation entries, in array order: `obs_names`, then `pitch` and `pitch_rate`
    /// under the pitching body.
    #[getter]
    fn observation_names(&self, py: Python<'_>) -> Vec<&'static str> {
        Observation::NAMES.iter().chain(PitchObservation::NAMES).take(self.lock(py).obs_dim()).copied().collect()
    }

    /// Bounds `{name: (lo, hi)}` of the entries this batch appends to `obs_names` (empty under the point
    /// body; `crate::spaces::pitch_bounds`).
    #[getter]
    fn extra_obs_bounds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if self.lock(py).obs_dim() > Observation::LEN {
            let (lo, hi) = crate::spaces::pitch_bounds();
            for (k, name) in PitchObservation::NAMES.iter().enumerate() {
                d.set_item(*name, (lo.to_array()[k], hi.to_array()[k]))?;
            }
        }
        Ok(d)
    }

    /// The body the envs run: `"point"` or `"pitching"` (`[plant] body`).
    #[getter]
    fn body(&self, py: Python<'_>) -> &'static str {
        self.lock(py).envs.first().map_or("point", |e| e.base.plant.body.name())
    }

    #[classattr]
    fn info_names() -> Vec<&'static str> {
        Diagnostics::NAMES.to_vec()
    }

    #[classattr]
    fn reward_names() -> Vec<&'static str> {
        Rewards::NAMES.to_vec()
    }

    /// The rows of `step_table`'s info table: the reward terms, then the diagnostics.
    #[classattr]
    fn info_rows() -> Vec<&'static str> {
        Rewards::NAMES.iter().chain(Diagnostics::NAMES).copied().collect()
    }

    /// Resets the selected envs; returns `(obs, info)`.
    #[pyo3(signature = (seed=None, mask=None, options=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
        mask: Option<Vec<bool>>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let mut guard = self.lock(py);
        let batch: &mut Batch = &mut guard;
        let seeds = seeds_arg(seed, batch.len())?;
        let once = reset_options(options)?;
        let out = py.detach(|| batch.reset_with(seeds.as_deref(), mask.as_deref(), &once));
        let res = out.map_err(to_py)?;
        let packed = pack(py, &res, batch.obs_dim(), false)?;
        let obs = packed.get_item(0)?;
        let info = packed.get_item(4)?;
        (obs, info).into_pyobject(py)
    }

    /// One stride of every env where `mask` is true (all when None); masked-out envs neither move
    /// nor draw from their RNG, their rows repeat their last result and their actions are not
    /// checked. Returns `(obs, reward, terminated, truncated, info)`.
    #[pyo3(signature = (actions, mask=None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        self.step_packed(py, actions, mask, false)
    }

    /// As `step`, with the info as one `(len(info_rows), N)` float64 array, row `k` the entry
    /// `info_rows[k]`: `(obs, reward, terminated, truncated, table)`. For callers that read a few
    /// envs' info (a single env), where building a view per key would cost more than the stride's
    /// packing.
    #[pyo3(signature = (actions, mask=None))]
    fn step_table<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        self.step_packed(py, actions, mask, true)
    }

    /// One step with Gymnasium's autoreset inside it (one call, however many envs end): `autoreset` is
    /// `"next_step"` (the envs of `reset_mask`, those that ended at the previous step, are reset instead
    /// of stepped: their rows hold the reset's observation and info, reward 0, flags false; their actions
    /// are not checked) or `"same_step"` (an env that ends is reset within the step: its row holds the
    /// step's reward and flags with the reset's observation and info). Returns `(obs, reward,
    /// terminated, truncated, table, final_mask, final_obs, final_table)`: the table as `step_table`'s,
    /// and for `same_step` the ended envs' own last observation and info (`final_mask` true there).
    #[pyo3(signature = (actions, autoreset, reset_mask=None))]
    fn step_autoreset<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        autoreset: &str,
        reset_mask: Option<Vec<bool>>,
    ) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let mode = match autoreset {
            "next_step" => Autoreset::NextStep,
            "same_step" => Autoreset::SameStep,
            other => {
                return Err(ConfigError::new_err(format!(
                    "autoreset = {other:?}; allowed: \"next_step\", \"same_step\""
                )))
            }
        };
        if mode == Autoreset::SameStep && reset_mask.is_some() {
            return Err(ConfigError::new_err("reset_mask is for autoreset = \"next_step\" only"));
        }
        let mut guard = self.lock(py);
        let batch: &mut Batch = &mut guard;
        let flat = actions_arg(actions, batch.len())?;
        let checked: Option<Vec<bool>> = reset_mask.as_ref().map(|m| m.iter().map(|r| !r).collect());
        let gaits = batch.validate_actions(&flat, checked.as_deref()).map_err(to_py)?;
        let res = py.detach(|| batch.step_autoreset(&gaits, mode, reset_mask.as_deref())).map_err(to_py)?;
        pack_autoreset(py, &res, batch.obs_dim())
    }

    /// Advances every env by `ticks` control ticks with its current gait.
    fn advance(&self, py: Python<'_>, ticks: i64) -> PyResult<()> {
        if !(0..=10_000_000).contains(&ticks) {
            return Err(ConfigError::new_err(format!("ticks = {ticks} is outside the allowed range [0, 10000000]")));
        }
        let mut guard = self.lock(py);
        let batch: &mut Batch = &mut guard;
        py.detach(|| batch.advance(ticks as u64));
        Ok(())
    }

    /// The body state of every env: `t`, `y`, `z`, `vy`, `vz` (N,); `stance`, `foot` (foot minus
    /// COM), `foot_z` (a stance foot's ground height), `phi` (leg angle) and `zeta` (leg length) (N, 2),
    /// each tripod's (under the pitching body its middle leg's), and under the pitching body `pitch` and
    /// `pitch_rate` (N,).
    fn get_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let guard = self.lock(py);
        let e = &guard.envs;
        let n = e.len();
        let coms: Vec<[f64; 4]> = e.iter().map(|v| v.sim.com()).collect();
        d.set_item("t", e.iter().map(|v| v.sim.t()).collect::<Vec<f64>>().into_pyarray(py))?;
        for (k, name) in ["y", "z", "vy", "vz"].iter().enumerate() {
            d.set_item(*name, coms.iter().map(|q| q[k]).collect::<Vec<f64>>().into_pyarray(py))?;
        }
        let legs: Vec<[LegView; 2]> = e.iter().map(|v| v.sim.leg_views()).collect();
        let two =
            |f: &dyn Fn(&LegView) -> f64| rows(py, n, 2, legs.iter().flat_map(|l| [f(&l[0]), f(&l[1])]).collect());
        d.set_item("stance", two(&|l| l.stance as u8 as f64))?;
        d.set_item("phi", two(&|l| l.phi))?;
        d.set_item("zeta", two(&|l| l.zeta))?;
        d.set_item("foot", two(&|l| l.foot))?;
        d.set_item("foot_z", two(&|l| l.foot_z))?;
        if guard.obs_dim() > Observation::LEN {
            let pitch: Vec<[f64; 2]> = e.iter().map(|v| v.sim.pitch().unwrap_or_default()).collect();
            d.set_item("pitch", pitch.iter().map(|p| p[0]).collect::<Vec<f64>>().into_pyarray(py))?;
            d.set_item("pitch_rate", pitch.iter().map(|p| p[1]).collect::<Vec<f64>>().into_pyarray(py))?;
        }
        Ok(d)
    }

    /// The ground of env `index` over `[y0, y1]` (at most 100 m): its treads as rows `(start, end,
    /// height)`, m.
    fn ground<'py>(&self, py: Python<'py>, index: i64, y0: f64, y1: f64) -> PyResult<Bound<'py, PyArray2<f64>>> {
        if !(y0.is_finite() && y1.is_finite() && y0 < y1 && y1 - y0 <= 100.0) {
            return Err(ConfigError::new_err(format!(
                "ground: [y0, y1] = [{y0}, {y1}] must be finite with y0 < y1 <= y0 + 100"
            )));
        }
        let batch = self.lock(py);
        let i = index_of(&batch, index)?;
        let treads = batch.envs[i].sim.terrain().treads_between(y0, y1);
        Ok(rows(py, treads.len(), 3, treads.iter().flat_map(|&(a, b, h)| [a, b, h]).collect()))
    }

    /// Sets the COM state of env `index` (keys among `y`, `z`, `vy`, `vz`; with the pitching body also
    /// `pitch`, `pitch_rate`).
    fn set_state(&self, py: Python<'_>, index: i64, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut batch = self.lock(py);
        let i = index_of(&batch, index)?;
        let mut values = Vec::with_capacity(state.len());
        for (k, v) in state.iter() {
            let key: String =
                k.extract().map_err(|_| ConfigError::new_err(format!("state key {k:?} must be a string")))?;
            let val: f64 =
                v.extract().map_err(|_| ConfigError::new_err(format!("state.{key} = {v:?} must be a number")))?;
            values.push((key, val));
        }
        batch.envs[i].set_com(&values).map_err(to_py)
    }

    /// Checks a task spec (as `BatchSim(task=...)` takes it) against this batch's config, as
    /// construction does, without applying it.
    fn check_task(&self, py: Python<'_>, task: &Bound<'_, PyAny>) -> PyResult<()> {
        let task = task_from(Some(task))?;
        self.lock(py).check_task(&task).map_err(to_py)
    }

    /// Gives every env this task spec, at once (the envs' next reset draws from it).
    fn set_task(&self, py: Python<'_>, task: &Bound<'_, PyAny>) -> PyResult<()> {
        let task = task_from(Some(task))?;
        self.lock(py).set_task(&task).map_err(to_py)
    }

    /// The domain parameters in force in env `index` (`get_params` is the same).
    fn get_domain<'py>(&self, py: Python<'py>, index: i64) -> PyResult<Bound<'py, PyDict>> {
        let batch = self.lock(py);
        let i = index_of(&batch, index)?;
        let env = &batch.envs[i];
        domain_dict(py, &env.domain, env.sim.pitching().is_some())
    }

    /// Fixes plant parameters of env `index` for its following episodes (overrides randomisation).
    /// `None` clears the override.
    #[pyo3(signature = (index, params=None))]
    fn set_domain(&self, py: Python<'_>, index: i64, params: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let mut batch = self.lock(py);
        let i = index_of(&batch, index)?;
        let env = &mut batch.envs[i];
        let overrides = match params {
            None => DomainOverride::default(),
            Some(p) => env.overrides.with(&domain_changes(p)?).map_err(to_py)?,
        };
        env.check_overrides(&overrides).map_err(to_py)?;
        env.overrides = overrides;
        Ok(())
    }

    /// The first name of `get_domain`.
    fn get_params<'py>(&self, py: Python<'py>, index: i64) -> PyResult<Bound<'py, PyDict>> {
        self.get_domain(py, index)
    }

    /// The first name of `set_domain`.
    #[pyo3(signature = (index, params=None))]
    fn set_params(&self, py: Python<'_>, index: i64, params: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        self.set_domain(py, index, params)
    }

    /// Starts (or with `enabled=False` stops) trajectory capture at the control rate for `indices`.
    #[pyo3(signature = (indices, enabled=true))]
    fn capture(&self, py: Python<'_>, indices: Vec<i64>, enabled: bool) -> PyResult<()> {
        let mut batch = self.lock(py);
        let indices = indices.into_iter().map(|i| index_of(&batch, i)).collect::<PyResult<Vec<usize>>>()?;
        for i in indices {
            point_sim(&mut batch, i, "capture")?.record = if enabled { Some(Vec::new()) } else { None };
        }
        Ok(())
    }

    /// The captured trajectory of env `index` since capture started (or the last call with
    /// `clear=True`): `t`, `y`, `z`, `vy`, `vz`, `power` (N,), `phi`, `zeta`, `stance`, `tau` (N, 2).
    #[pyo3(signature = (index, clear=true))]
    fn trajectory<'py>(&self, py: Python<'py>, index: i64, clear: bool) -> PyResult<Bound<'py, PyDict>> {
        let mut batch = self.lock(py);
        let i = index_of(&batch, index)?;
        let rec = &mut point_sim(&mut batch, i, "trajectory")?.record;
        let samples = match rec {
            Some(v) if clear => std::mem::take(v),
            Some(v) => v.clone(),
            None => return Err(ConfigError::new_err(format!("env {i} is not capturing; call capture([{i}]) first"))),
        };
        samples_dict(py, &samples)
    }

    /// The plant config shared by the envs, as TOML.
    #[getter]
    fn config_toml(&self, py: Python<'_>) -> String {
        self.lock(py).envs.first().map(|e| e.base.to_toml_string()).unwrap_or_default()
    }

    /// The plant config shared by the envs, as JSON (every default filled in).
    #[getter]
    fn config_json(&self, py: Python<'_>) -> String {
        self.lock(py).envs.first().and_then(|e| serde_json::to_string(&e.base).ok()).unwrap_or_default()
    }

    /// `robot.leg_length` of the plant config, m (the rest leg length the observation bounds and the
    /// renderer scale with).
    #[getter]
    fn leg_length(&self, py: Python<'_>) -> f64 {
        self.lock(py).envs.first().map_or(0.0, |e| e.base.robot.leg_length)
    }

    /// The task spec, as JSON.
    #[getter]
    fn task_json(&self, py: Python<'_>) -> String {
        self.lock(py).envs.first().and_then(|e| serde_json::to_string(&e.task).ok()).unwrap_or_default()
    }

    fn __getstate__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let batch = self.lock(py);
        let s = serde_json::to_vec(&(&batch.envs, batch.threads())).map_err(internal)?;
        Ok(PyBytes::new(py, &s))
    }

    /// Restores a pickled batch. The bytes are untrusted input: they are parsed by the core's schema
    /// and checked as construction checks its arguments (`Batch::from_envs`), or a `ConfigError`
    /// naming the field is raised and the object keeps its state.
    fn __setstate__(&self, py: Python<'_>, state: &Bound<'_, PyBytes>) -> PyResult<()> {
        let (envs, threads): (Vec<RobotEnv>, usize) = serde_json::from_slice(state.as_bytes())
            .map_err(|e| ConfigError::new_err(format!("BatchSim state: not a valid state: {e}")))?;
        let restored = py.detach(|| Batch::from_envs(envs, threads)).map_err(to_py)?;
        *self.lock(py) = restored;
        Ok(())
    }

    fn __getnewargs__(&self) -> (usize,) {
        (1,)
    }

    fn __len__(&self, py: Python<'_>) -> usize {
        self.lock(py).len()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let batch = self.lock(py);
        format!("BatchSim(num_envs={}, num_threads={})", batch.len(), batch.threads())
    }
}
