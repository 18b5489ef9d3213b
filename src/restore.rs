//! Checks of an env restored from bytes (an unpickled `BatchSim`). Pickled state crosses process and
//! machine boundaries (subprocess vector envs, Ray object transfer, checkpoints), so it is untrusted
//! input: every parameter is checked as construction checks it, with the same named errors, and the
//! state's own invariants are checked, so that nothing the simulator could not have reached itself
//! (a foot above the hip, a clock outside the gait limits, a clock or tick grid far from the current
//! time, which would take millions of steps to catch up) is ever stepped.

use std::f64::consts::TAU;

use serde_json::Value;

use crate::clock::SegmentKind;
use crate::env::{check_inputs, RobotEnv, OBS_LIMIT};
use crate::error::{check_range, Result, SimError};
use crate::params::{Config, GAIT_BOUNDS};
use crate::sim::{Contact, Sim};
use crate::task::{limit, DOMAIN_LIMITS, TASK_LIMITS};

/// A stance leg restored longer than this many rest lengths is refused: it is also the observation's
/// bound on a foot offset (`FOOT_LIMIT` in rhex_gym/envs/spaces.py); a stance leg lifts off near its
/// rest length.
const MAX_STANCE_LEG: f64 = 3.0;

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
        ] {
            let (lo, hi) = limit(&DOMAIN_LIMITS, name);
            check_range(&format!("domain.{name}"), value, lo, hi, false, false)?;
            if let Some(v) = forced {
                check_range(&format!("overrides.{name}"), v, lo, hi, false, false)?;
            }
        }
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
        let (rewards, diag) = (self.last.rewards.to_array(), self.last.diag.to_array());
        if !rewards.iter().chain(diag.iter()).all(|v| v.is_finite()) {
            return Err(invalid("last: rewards and diagnostics must be finite".into()));
        }
        self.check_plant()?;
        check_sim_state(&self.sim)
    }

    /// The simulated plant is a valid config, and it is the base config with this episode's domain.
    fn check_plant(&self) -> Result<()> {
        let sim = &self.sim;
        let simulated = Config { robot: sim.robot, motor: sim.motor, plant: sim.plant, ..self.base.clone() };
        simulated.validate().map_err(|e| match e {
            SimError::Config(m) => invalid(format!("sim.{m}")),
            other => other,
        })?;
        let episode = self.episode_config()?;
        for (part, same) in [
            ("robot", sim.robot == episode.robot),
            ("motor", sim.motor == episode.motor),
            ("plant", sim.plant == episode.plant),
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

/// The simulator's own invariants: finite state, stance legs that the geometry allows, a clock inside
/// the gait limits and near the current time, and the integrator grid one step ahead.
fn check_sim_state(sim: &Sim) -> Result<()> {
    if !sim.t.is_finite() || !sim.x.iter().all(|v| v.is_finite()) {
        return Err(invalid("sim.t and sim.x must be finite".into()));
    }
    let l0 = sim.robot.leg_length;
    if sim.status.is_none() {
        // A running robot has passed the simulator's own fall and leg checks after every step.
        if sim.x[1] < sim.plant.min_height {
            return Err(invalid(format!(
                "sim.x[1] (height) = {} is below plant.min_height = {} in a robot that has not fallen",
                sim.x[1], sim.plant.min_height
            )));
        }
        for (j, contact) in sim.contact.iter().enumerate() {
            if let Contact::Stance { foot_y, .. } = *contact {
                let zeta = (sim.x[0] - foot_y).hypot(sim.x[1]);
                let (lo, hi) = (sim.plant.min_leg_fraction * l0, MAX_STANCE_LEG * l0);
                if !(foot_y.is_finite() && sim.x[1] > 0.0 && zeta >= lo && zeta <= hi) {
                    return Err(invalid(format!(
                        "sim.contact[{j}]: a stance foot at y = {foot_y} gives a leg of length {zeta} m; \
                         allowed: the hip above the foot and a length in [{lo}, {hi}]"
                    )));
                }
            }
        }
    }
    let clock = &sim.clock;
    clock.commanded.validate("sim.clock.commanded")?;
    let reach = clock_reach();
    for j in 0..2 {
        let g = clock.active[j];
        g.validate(&format!("sim.clock.active[{j}]"))?;
        let s = clock.seg[j];
        let f = format!("sim.clock.seg[{j}]");
        let finite = [s.t0, s.t1, s.a0, s.a1].iter().all(|v| v.is_finite());
        if !(finite && s.t1 > s.t0 && s.a1 >= s.a0) {
            return Err(invalid(format!("{f} = {s:?} must run forward in time and angle")));
        }
        let (dt, da) = (s.t1 - s.t0, s.a1 - s.a0);
        let ok = match s.kind {
            SegmentKind::SlowSweep => {
                (dt - g.t_s()).abs() <= 1e-9 * (1.0 + s.t0.abs()) && (da - g.phi_s).abs() <= 1e-9 * (1.0 + s.a0.abs())
            }
            // A recirculation runs to the first copy of the next sweep's start angle above its own.
            SegmentKind::Recirculation => dt <= reach && da <= TAU * (1.0 + 1e-12),
        };
        if !ok {
            return Err(invalid(format!(
                "{f} = {s:?} is not a segment of sim.clock.active[{j}] (a slow sweep lasts t_s and sweeps phi_s)"
            )));
        }
        if s.t1 < sim.t - reach || s.t0 > sim.t + reach {
            return Err(invalid(format!("{f} = {s:?} is more than {reach} s from sim.t = {}", sim.t)));
        }
    }
    check_private_fields(sim, reach)
}

/// The fields `Sim` keeps private (the tick grid, tripod 1's sweep start, the fixed-angle turn), read
/// through its serde form.
fn check_private_fields(sim: &Sim, reach: f64) -> Result<()> {
    let v = serde_json::to_value(sim).map_err(|e| invalid(format!("sim: {e}")))?;
    let number = |path: &str, x: Option<&Value>| {
        x.and_then(Value::as_f64).ok_or_else(|| invalid(format!("sim.{path} is missing or not a number")))
    };
    let anchor = number("anchor", v.get("anchor"))?;
    let next_sub =
        v.get("next_sub").and_then(Value::as_u64).ok_or_else(|| invalid("sim.next_sub is missing".into()))?;
    let rate = sim.plant.control_rate * sim.plant.substeps as f64;
    let grid = anchor + next_sub as f64 / rate;
    let h = 1.0 / rate;
    let tol = 1e-9 * (1.0 + sim.t.abs());
    if !(grid >= sim.t - h - tol && grid <= sim.t + 2.0 * h + tol) {
        return Err(invalid(format!(
            "sim.next_sub = {next_sub}, sim.anchor = {anchor}: the next integrator step ends at {grid}, not within \
             one step ({h} s) of sim.t = {}",
            sim.t
        )));
    }
    let sweep = number("clock.sweep_start_1", v.get("clock").and_then(|c| c.get("sweep_start_1")))?;
    if (sweep - sim.t).abs() > reach {
        return Err(invalid(format!(
            "sim.clock.sweep_start_1 = {sweep} is more than {reach} s from sim.t = {}",
            sim.t
        )));
    }
    let turn = v.get("td_turn").and_then(Value::as_u64).ok_or_else(|| invalid("sim.td_turn is missing".into()))?;
    if turn > 1 {
        return Err(invalid(format!("sim.td_turn = {turn} must be 0 or 1 (a tripod)")));
    }
    Ok(())
}
