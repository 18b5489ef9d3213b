//! Checks of an env restored from bytes (an unpickled `BatchSim`). Pickled state crosses process and
//! machine boundaries (subprocess vector envs, Ray object transfer, checkpoints), so it is untrusted
//! input: every parameter is checked as construction checks it, with the same named errors, and the
//! simulator checks its own invariants (`Sim::check_invariants`), so that nothing it could not have
//! reached itself is ever stepped.

use crate::env::{check_inputs, RobotEnv, OBS_LIMIT};
use crate::error::{check_range, Result, SimError};
use crate::params::{BodyModel, Config, GAIT_BOUNDS};
use crate::task::{limit, DOMAIN_LIMITS, TASK_LIMITS};

fn invalid(msg: String) -> SimError {
    SimError::Config(msg)
}

/// How far from the current time a clock segment may start or end: two of the longest clock periods
/// plus the largest clock kick (`task.perturbation.phase`).
fn clock_reach() -> f64 {
    2.0 * GAIT_BOUNDS[0].1 + limit(&TASK_LIMITS, "perturbation.phase").1
}

impl RobotEnv {
    /// Checks an env restored from bytes; the error names the field by its path in the state.
    pub fn check_restored(&self) -> Result<()> {
        check_inputs(&self.base, &self.task)?;
        let d = &self.domain;
        let o = &self.overrides;
        for (name, value, forced) in [
            ("c", d.c, o.c),
            ("k", d.k, o.k),
            ("mass", d.mass, o.mass),
            ("supply_voltage", d.supply_voltage, o.supply_voltage),
            ("clock_jitter", d.clock_jitter, o.clock_jitter),
            ("inertia", d.inertia, o.inertia),
            ("hip_spacing", d.hip_spacing, o.hip_spacing),
        ] {
            let (lo, hi) = limit(&DOMAIN_LIMITS, name);
            check_range(&format!("domain.{name}"), value, lo, hi, false, false)?;
            if let Some(v) = forced {
                check_range(&format!("overrides.{name}"), v, lo, hi, false, false)?;
            }
        }
        self.check_overrides(o).map_err(|e| match e {
            SimError::Config(m) => invalid(format!("overrides.{m}")),
            other => other,
        })?;
        let (lo, hi) = limit(&TASK_LIMITS, "target_speed");
        check_range("target_speed", self.target_speed, lo, hi, false, false)?;
        if self.strides > self.task.max_strides {
            return Err(invalid(format!(
                "strides = {} is outside the allowed range [0, task.max_strides = {}]",
                self.strides, self.task.max_strides
            )));
        }
        for (i, v) in self.last.obs.to_array().iter().enumerate() {
            check_range(&format!("last.obs[{i}]"), *v, -OBS_LIMIT, OBS_LIMIT, false, false)?;
        }
        self.check_last_pitch()?;
        let (rewards, diag) = (self.last.rewards.to_array(), self.last.diag.to_array());
        if !rewards.iter().chain(diag.iter()).all(|v| v.is_finite()) {
            return Err(invalid("last: rewards and diagnostics must be finite".into()));
        }
        self.check_plant()?;
        self.sim.check_invariants(clock_reach())
    }

    /// The last observation's pitch entries exist exactly under the pitching body, within the bounds.
    fn check_last_pitch(&self) -> Result<()> {
        let pitching = self.sim.pitching().is_some();
        match (&self.last.pitch, pitching) {
            (None, false) => Ok(()),
            (Some(p), true) => {
                for (i, v) in p.to_array().iter().enumerate() {
                    check_range(&format!("last.pitch[{i}]"), *v, -OBS_LIMIT, OBS_LIMIT, false, false)?;
                }
                Ok(())
            }
            (_, true) => Err(invalid("last.pitch is missing under the pitching body".into())),
            (Some(_), false) => Err(invalid("last.pitch is given under the point body, which has no pitch".into())),
        }
    }

    /// The simulated plant is a valid config, and it is the base config with this episode's domain
    /// (under the pitching body, with the episode's body too); the plant is the body the config names.
    fn check_plant(&self) -> Result<()> {
        let sim = &self.sim;
        let body = self.base.plant.body;
        if sim.pitching().is_some() != (body == BodyModel::Pitching) {
            return Err(invalid(format!("sim is not a plant of base.plant.body = {:?}", body.name())));
        }
        let simulated = Config { robot: *sim.robot(), motor: *sim.motor(), plant: *sim.plant(), ..self.base.clone() };
        simulated.validate().map_err(|e| match e {
            SimError::Config(m) => invalid(format!("sim.{m}")),
            other => other,
        })?;
        if let Some(p) = sim.pitching() {
            p.body().validate().map_err(|e| match e {
                SimError::Config(m) => invalid(format!("sim.{m}")),
                other => other,
            })?;
        }
        let episode = self.episode_config()?;
        let same_body = sim.pitching().is_none_or(|p| *p.body() == episode.body);
        for (part, same) in [
            ("robot", *sim.robot() == episode.robot),
            ("motor", *sim.motor() == episode.motor),
            ("plant", *sim.plant() == episode.plant),
            ("body", same_body),
        ] {
            if !same {
                return Err(invalid(format!(
                    "sim.{part} differs from base.{part} with the episode's domain parameters applied"
                )));
            }
        }
        Ok(())
    }
}
