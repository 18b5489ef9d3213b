//! Many independent robots stepped together on a thread pool. Each env owns its state and RNG, so a
//! result never depends on the batch size, the env's neighbours or the thread count.

use rayon::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::env::{check_inputs, ResetOptions, RobotEnv, StepResult};
use crate::error::{Result, SimError};
use crate::params::{Config, Gait, GAIT_BOUNDS, GAIT_FIELDS};
use crate::task::TaskSpec;

/// When a batch step resets the envs that end: Gymnasium's autoreset modes (SB3's VecEnv resets as
/// `SameStep` does).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autoreset {
    /// An env that ended is reset by the next step, which ignores its action.
    NextStep,
    /// An env that ends is reset within the step that ended it.
    SameStep,
}

/// One env's row of an autoreset step: `row` gives the observation and the info (reward terms and
/// diagnostics), `reward` and the flags are the step's, and `last` is the result of a step that ended
/// the episode when the env was reset within it (`SameStep`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AutoresetRow {
    pub row: StepResult,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub last: Option<StepResult>,
}

impl AutoresetRow {
    fn stepped(r: StepResult, last: Option<StepResult>) -> AutoresetRow {
        AutoresetRow { row: r, reward: r.reward(), terminated: r.terminated, truncated: r.truncated, last }
    }
}

pub struct Batch {
    pub envs: Vec<RobotEnv>,
    pool: Option<rayon::ThreadPool>,
    threads: usize,
}

fn build_pool(threads: usize) -> Result<Option<rayon::ThreadPool>> {
    if threads <= 1 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Some)
        .map_err(|e| SimError::Config(format!("num_threads = {threads}: cannot start the thread pool: {e}")))
}

/// Threads of a batch whose `num_threads` is not given: the CPUs this process may use, so a BatchSim in
/// a 1-CPU Ray worker, under `taskset` or in a CPU-limited container does not oversubscribe its share.
/// `available_parallelism` reads the affinity mask and the cgroup quota; `OMP_NUM_THREADS`, the usual
/// per-process thread budget, which Ray sets to a task's or actor's CPU allotment, lowers it further.
pub fn default_threads() -> usize {
    let cpus = std::thread::available_parallelism().map(|v| v.get()).unwrap_or(1);
    threads_within(cpus, std::env::var("OMP_NUM_THREADS").ok().as_deref())
}

/// `cpus` capped by an `OMP_NUM_THREADS` value (ignored unless a whole number >= 1) and by 1024.
fn threads_within(cpus: usize, omp: Option<&str>) -> usize {
    let budget = omp.and_then(|v| v.trim().parse::<usize>().ok()).filter(|&n| n >= 1);
    budget.map_or(cpus, |n| n.min(cpus)).clamp(1, 1024)
}

/// The allowed batch sizes and thread counts (the binding checks its arguments here before it
/// converts them).
pub fn check_sizes(n: i64, threads: i64) -> Result<()> {
    if !(1..=1 << 20).contains(&n) {
        return Err(SimError::Config(format!("num_envs = {n} is outside the allowed range [1, 1048576]")));
    }
    if !(1..=1024).contains(&threads) {
        return Err(SimError::Config(format!("num_threads = {threads} is outside the allowed range [1, 1024]")));
    }
    Ok(())
}

fn check_mask(mask: Option<&[bool]>, n: usize) -> Result<()> {
    match mask {
        Some(m) if m.len() != n => Err(SimError::Config(format!("mask has {} entries; expected {n}", m.len()))),
        _ => Ok(()),
    }
}

/// An error with `prefix` before the field it names (`envs[3].` + `sim.robot.mass = ...`).
fn prefixed(prefix: &str, e: SimError) -> SimError {
    match e {
        SimError::Config(m) => SimError::Config(format!("{prefix}{m}")),
        SimError::Action(m) => SimError::Action(format!("{prefix}{m}")),
        SimError::Integration(m) => SimError::Integration(format!("{prefix}{m}")),
    }
}

/// Seed of env `i` for a batch seed: `seed + i`, Gymnasium's convention for vector envs, so env `i`
/// equals a single env seeded with `seed + i`. Each seed is expanded by ChaCha8's `seed_from_u64`
/// into an independent stream.
pub fn env_seed(seed: u64, i: usize) -> u64 {
    seed.wrapping_add(i as u64)
}

impl Batch {
    pub fn new(n: usize, base: Config, task: TaskSpec, seeds: &[u64], threads: usize) -> Result<Batch> {
        check_sizes(n as i64, threads as i64)?;
        if seeds.len() != n {
            return Err(SimError::Config(format!("seed: {} seeds given for num_envs = {n}", seeds.len())));
        }
        base.validate()?;
        task.validate()?;
        let pool = build_pool(threads)?;
        let mut envs = Vec::with_capacity(n);
        for s in seeds {
            envs.push(RobotEnv::new(base.clone(), task.clone(), *s)?);
        }
        Ok(Batch { envs, pool, threads })
    }

    /// A batch of envs restored from bytes (an unpickled `BatchSim`): checked as `new` checks its
    /// arguments, each env as `RobotEnv::check_restored` does, and the envs must share one config and
    /// task as a constructed batch does. Errors start with `BatchSim state:` and name the env and field.
    pub fn from_envs(envs: Vec<RobotEnv>, threads: usize) -> Result<Batch> {
        let named = |e: SimError| match e {
            SimError::Config(m) => SimError::Config(format!("BatchSim state: {m}")),
            other => other,
        };
        let n = envs.len();
        check_sizes(n as i64, threads as i64).map_err(named)?;
        for (i, env) in envs.iter().enumerate() {
            env.check_restored().map_err(|e| named(prefixed(&format!("envs[{i}]."), e)))?;
            if env.base != envs[0].base || env.task != envs[0].task {
                return Err(named(SimError::Config(format!(
                    "envs[{i}] has another config or task than envs[0]; the envs of a batch share both"
                ))));
            }
        }
        Ok(Batch { envs, pool: build_pool(threads)?, threads })
    }

    /// Checks `task` as construction checks it, against the batch's plant config.
    pub fn check_task(&self, task: &TaskSpec) -> Result<()> {
        match self.envs.first() {
            Some(env) => check_inputs(&env.base, task),
            None => task.validate(),
        }
    }

    /// Gives every env `task` (checked first). It takes effect at once, so a caller that changes the
    /// task between episodes resets the envs next, as the Python envs' `set_task` does.
    pub fn set_task(&mut self, task: &TaskSpec) -> Result<()> {
        self.check_task(task)?;
        for env in &mut self.envs {
            env.task = task.clone();
        }
        Ok(())
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Observation entries per env (the envs of a batch share one config, so one body).
    pub fn obs_dim(&self) -> usize {
        self.envs.first().map_or(crate::records::Observation::LEN, RobotEnv::obs_dim)
    }

    /// Checks a flat `(N, 6)` row-major array of physical actions; every env is checked before any
    /// moves, and the error names the env, the field, the value and the range. The rows of envs that
    /// `mask` leaves out are not used and not checked (they stand for the env's current gait).
    pub fn validate_actions(&self, flat: &[f64], mask: Option<&[bool]>) -> Result<Vec<Gait>> {
        let n = self.envs.len();
        if flat.len() != n * 6 {
            return Err(SimError::Action(format!("actions has {} values; expected shape ({n}, 6)", flat.len())));
        }
        check_mask(mask, n)?;
        let mut out = Vec::with_capacity(n);
        for (i, row) in flat.chunks_exact(6).enumerate() {
            if mask.is_some_and(|m| !m[i]) {
                out.push(self.envs[i].sim.clock().commanded);
                continue;
            }
            for (f, v) in row.iter().enumerate() {
                let (lo, hi, ol, oh) = GAIT_BOUNDS[f];
                let ok =
                    v.is_finite() && (if ol { *v > lo } else { *v >= lo }) && (if oh { *v < hi } else { *v <= hi });
                if !ok {
                    let (l, h) = (if ol { "(" } else { "[" }, if oh { ")" } else { "]" });
                    return Err(SimError::Action(format!(
                        "actions[{i}].{} = {v} is outside the allowed range {l}{lo}, {hi}{h}",
                        GAIT_FIELDS[f]
                    )));
                }
            }
            out.push(Gait::from_array([row[0], row[1], row[2], row[3], row[4], row[5]]));
        }
        Ok(out)
    }

    fn run<F>(&mut self, f: F) -> Vec<StepResult>
    where
        F: Fn(usize, &mut RobotEnv) -> StepResult + Sync + Send,
    {
        self.run_with(f, |r| r)
    }

    /// `f` on every env on the pool; a panic inside one env (a bug) ends that env's episode alone, its
    /// output made by `failed` from the env's `fail_internal` result.
    fn run_with<T, F, G>(&mut self, f: F, failed: G) -> Vec<T>
    where
        T: Send,
        F: Fn(usize, &mut RobotEnv) -> T + Sync + Send,
        G: Fn(StepResult) -> T + Sync + Send,
    {
        let guarded = |(i, env): (usize, &mut RobotEnv)| match catch_unwind(AssertUnwindSafe(|| f(i, env))) {
            Ok(r) => r,
            Err(_) => failed(env.fail_internal()),
        };
        let envs = &mut self.envs;
        match &self.pool {
            Some(pool) if envs.len() > 1 => pool.install(|| envs.par_iter_mut().enumerate().map(guarded).collect()),
            // One env gains nothing from the pool and would pay its hand-off (302 us vs 172 us a stride).
            _ => envs.iter_mut().enumerate().map(guarded).collect(),
        }
    }

    /// One stride of every env where `mask` is true (all when `None`); the others neither move nor
    /// draw from their RNG and repeat their last result, as does a finished env until it is reset.
    pub fn step(&mut self, gaits: &[Gait], mask: Option<&[bool]>) -> Vec<StepResult> {
        self.run(|i, env| if mask.is_some_and(|m| !m[i]) { env.last } else { env.step(gaits[i]) })
    }

    /// One step with Gymnasium's autoreset in the same pass over the envs, so that a step in which envs
    /// end is one call. `NextStep`: the envs of `pending` (those that ended at the previous step) are
    /// reset instead of stepped; their rows carry the reset's observation and info with reward 0 and
    /// both flags false. `SameStep`: every env is stepped, and one that ends is reset at once; its row
    /// carries the step's reward and flags with the reset's observation and info, and `last` holds the
    /// step's own result (the final observation and info). Resets draw from each env's own stream,
    /// exactly as a separate `reset` of the ended envs after the step does. An error of a reset (none
    /// is known for a batch that was constructed) is returned for the first env it hit, as `reset` does.
    pub fn step_autoreset(
        &mut self,
        gaits: &[Gait],
        mode: Autoreset,
        pending: Option<&[bool]>,
    ) -> Result<Vec<AutoresetRow>> {
        let n = self.envs.len();
        check_mask(pending, n)?;
        let errors = std::sync::Mutex::new(Vec::new());
        let reset = |i: usize, env: &mut RobotEnv| match env.reset(None) {
            Ok(r) => r,
            Err(e) => {
                if let Ok(mut v) = errors.lock() {
                    v.push((i, e));
                }
                env.fail_internal()
            }
        };
        let out = self.run_with(
            |i, env| match mode {
                Autoreset::NextStep if pending.is_some_and(|m| m[i]) => {
                    AutoresetRow { row: reset(i, env), reward: 0.0, terminated: false, truncated: false, last: None }
                }
                Autoreset::NextStep => AutoresetRow::stepped(env.step(gaits[i]), None),
                Autoreset::SameStep => {
                    let r = env.step(gaits[i]);
                    if r.terminated || r.truncated {
                        AutoresetRow { row: reset(i, env), ..AutoresetRow::stepped(r, Some(r)) }
                    } else {
                        AutoresetRow::stepped(r, None)
                    }
                }
            },
            |r| AutoresetRow::stepped(r, None),
        );
        let mut errs = errors.into_inner().unwrap_or_default();
        errs.sort_by_key(|(i, _)| *i);
        if let Some((i, e)) = errs.into_iter().next() {
            return Err(prefixed(&format!("env {i}: "), e));
        }
        Ok(out)
    }

    /// Resets the envs selected by `mask` (all when `None`), reseeding those with a seed.
    pub fn reset(&mut self, seeds: Option<&[Option<u64>]>, mask: Option<&[bool]>) -> Result<Vec<StepResult>> {
        self.reset_with(seeds, mask, &ResetOptions::default())
    }

    /// `reset` with one-shot options for the selected envs (`RobotEnv::reset_with`).
    pub fn reset_with(
        &mut self,
        seeds: Option<&[Option<u64>]>,
        mask: Option<&[bool]>,
        once: &ResetOptions,
    ) -> Result<Vec<StepResult>> {
        let n = self.envs.len();
        if let Some(s) = seeds {
            if s.len() != n {
                return Err(SimError::Config(format!("seed: {} seeds given for num_envs = {n}", s.len())));
            }
        }
        check_mask(mask, n)?;
        once.validate()?;
        let errors = std::sync::Mutex::new(Vec::new());
        let out = self.run(|i, env| {
            if mask.is_some_and(|m| !m[i]) {
                return env.last;
            }
            match env.reset_with(seeds.and_then(|s| s[i]), once) {
                Ok(r) => r,
                Err(e) => {
                    if let Ok(mut v) = errors.lock() {
                        v.push((i, e));
                    }
                    env.fail_internal()
                }
            }
        });
        let mut errs = errors.into_inner().unwrap_or_default();
        errs.sort_by_key(|(i, _)| *i);
        if let Some((i, e)) = errs.into_iter().next() {
            return Err(prefixed(&format!("env {i}: "), e));
        }
        Ok(out)
    }

    /// Advances every env by `ticks` control ticks with its current gait (no rewards).
    pub fn advance(&mut self, ticks: u64) {
        let _ = self.run(|_, env| {
            let t_end = env.sim.t() + ticks as f64 * env.sim.dt();
            let _ = env.sim.advance(t_end, Default::default());
            env.last
        });
    }
}

#[cfg(test)]
mod tests {
    use super::threads_within;

    #[test]
    fn default_threads_follow_the_cpu_budget() {
        assert_eq!(threads_within(8, None), 8);
        assert_eq!(threads_within(8, Some("2")), 2);
        assert_eq!(threads_within(2, Some("16")), 2); // a budget above the CPUs allowed does not raise it
        assert_eq!(threads_within(4, Some("0")), 4); // 0, junk and fractions are not budgets
        assert_eq!(threads_within(4, Some("two")), 4);
        assert_eq!(threads_within(4, Some("1.5")), 4);
        assert_eq!(threads_within(4096, None), 1024);
    }
}
