//! One robot as an RL environment: one step is one stride between stride boundaries, the action is
//! that stride's gait, the observation is built from the stride map's touchdown state. All randomness
//! comes from the env's own RNG (ChaCha8, seeded once per `reset(seed)`).

use rand::distr::weighted::WeightedIndex;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{check_range, Result, SimError};
use crate::params::{preset, BodyModel, BodySpec, Config, Gait, LiftoffRule, Numerics, GAIT_BOUNDS};
use crate::pitching::{EnvCounts, EnvPlant};
pub use crate::records::{Diagnostics, Observation, PitchObservation, Rewards};
use crate::sim::{Stop, StopAt, Termination, Touchdown};
use crate::task::{limit, Range, TaskSpec, DOMAIN_LIMITS, TASK_LIMITS};
use crate::terrain::{TerrainKind, TerrainSpec};

/// Names of the observation entries, the reward terms and the diagnostics (`info` keys), in array
/// order: the records of `crate::records` own them.
pub const OBS_NAMES: &[&str] = Observation::NAMES;
pub const OBS_DIM: usize = Observation::LEN;
pub const REWARD_NAMES: &[&str] = Rewards::NAMES;
pub const DIAG_NAMES: &[&str] = Diagnostics::NAMES;
pub const DIAG_DIM: usize = Diagnostics::LEN;
/// The clock jitter's standard-normal draw is clamped to +-this (so t_c stays within a known band,
/// which the observation bounds use).
pub const JITTER_CLAMP: f64 = 3.0;
/// Observation entries are clamped to +-this (far beyond any physical value, finite in float32).
pub const OBS_LIMIT: f64 = 1e6;

/// An env stride (boundary to boundary) longer than this many clock periods is cut (the stride map's
/// touchdown-to-touchdown timeout is `stride::MAX_STRIDE_PERIODS`).
pub const ENV_STRIDE_TIMEOUT_PERIODS: f64 = 10.0;
/// `set_com`'s bounds: m of travel, m of height, m/s of speed.
pub const SET_STATE_MAX_Y: f64 = 1e6;
pub const SET_STATE_MAX_Z: f64 = 1e3;
pub const SET_STATE_MAX_SPEED: f64 = 100.0;

fn default_inertia() -> f64 {
    BodySpec::default().inertia
}
fn default_hip_spacing() -> f64 {
    BodySpec::default().hip_spacing
}

/// Plant parameters in force for the episode. `inertia` and `hip_spacing` are the pitching body's
/// (`[body]`); under the point body they keep the config's `[body]` values and act on nothing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DomainParams {
    pub c: f64,
    pub k: f64,
    pub mass: f64,
    pub supply_voltage: f64,
    pub lo_rule: LiftoffRule,
    pub clock_jitter: f64,
    /// Pitch moment of inertia about the COM, kg m^2.
    #[serde(default = "default_inertia")]
    pub inertia: f64,
    /// Front and rear hips' offset from the middle hip, m.
    #[serde(default = "default_hip_spacing")]
    pub hip_spacing: f64,
}

/// Per-field overrides of the domain parameters; `None` leaves a field to the randomisation spec.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct DomainOverride {
    pub c: Option<f64>,
    pub k: Option<f64>,
    pub mass: Option<f64>,
    pub supply_voltage: Option<f64>,
    pub lo_rule: Option<LiftoffRule>,
    pub clock_jitter: Option<f64>,
    #[serde(default)]
    pub inertia: Option<f64>,
    #[serde(default)]
    pub hip_spacing: Option<f64>,
}

/// A value given for one domain parameter: a number, or (for `lo_rule`) a liftoff rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DomainValue {
    Number(f64),
    Rule(LiftoffRule),
}

impl DomainOverride {
    /// The domain parameters of every body, in `DomainParams` order (`limits()["domain_keys"]`, which
    /// the Python envs' `set_domain` fills from `get_domain`).
    pub const KEYS: [&'static str; 6] = ["c", "k", "mass", "supply_voltage", "lo_rule", "clock_jitter"];
    /// The pitching body's own domain parameters (`[body]`), after `KEYS`: refused by name under the
    /// point body (`RobotEnv::check_overrides`, `pitching::check_env_inputs`).
    pub const PITCHING_KEYS: [&'static str; 2] = ["inertia", "hip_spacing"];

    /// Checks that `key` names a domain parameter.
    pub fn check_key(key: &str) -> Result<()> {
        if Self::KEYS.contains(&key) || Self::PITCHING_KEYS.contains(&key) {
            return Ok(());
        }
        Err(SimError::Config(format!(
            "unknown domain parameter {key:?}; allowed: {} (and with plant.body = \"pitching\": {})",
            Self::KEYS.join(", "),
            Self::PITCHING_KEYS.join(", ")
        )))
    }

    /// Sets the override of `key` to `value` (None clears it), checked against `DOMAIN_LIMITS`.
    pub fn set(&mut self, key: &str, value: Option<DomainValue>) -> Result<()> {
        Self::check_key(key)?;
        if key == "lo_rule" {
            self.lo_rule = match value {
                None => None,
                Some(DomainValue::Rule(r)) => Some(r),
                Some(DomainValue::Number(_)) => return Err(SimError::Config("lo_rule must be a string".into())),
            };
            return Ok(());
        }
        let slot = match key {
            "c" => &mut self.c,
            "k" => &mut self.k,
            "mass" => &mut self.mass,
            "supply_voltage" => &mut self.supply_voltage,
            "inertia" => &mut self.inertia,
            "hip_spacing" => &mut self.hip_spacing,
            _ => &mut self.clock_jitter,
        };
        *slot = match value {
            None => None,
            Some(DomainValue::Number(x)) => {
                let (lo, hi) = limit(&DOMAIN_LIMITS, key);
                if !(x.is_finite() && x >= lo && x <= hi) {
                    return Err(SimError::Config(format!("{key} = {x} is outside the allowed range [{lo}, {hi}]")));
                }
                Some(x)
            }
            Some(DomainValue::Rule(_)) => return Err(SimError::Config(format!("{key} must be a number"))),
        };
        Ok(())
    }

    /// These overrides with `changes` applied in order.
    pub fn with(mut self, changes: &[(String, Option<DomainValue>)]) -> Result<DomainOverride> {
        for (key, value) in changes {
            self.set(key, *value)?;
        }
        Ok(self)
    }

    fn apply(&self, d: DomainParams) -> DomainParams {
        DomainParams {
            c: self.c.unwrap_or(d.c),
            k: self.k.unwrap_or(d.k),
            mass: self.mass.unwrap_or(d.mass),
            supply_voltage: self.supply_voltage.unwrap_or(d.supply_voltage),
            lo_rule: self.lo_rule.unwrap_or(d.lo_rule),
            clock_jitter: self.clock_jitter.unwrap_or(d.clock_jitter),
            inertia: self.inertia.unwrap_or(d.inertia),
            hip_spacing: self.hip_spacing.unwrap_or(d.hip_spacing),
        }
    }

    /// The pitching body's keys given here, by name.
    fn pitching_keys(&self) -> Vec<&'static str> {
        let given = [self.inertia.is_some(), self.hip_spacing.is_some()];
        Self::PITCHING_KEYS.iter().zip(given).filter(|(_, g)| *g).map(|(k, _)| *k).collect()
    }
}

/// One-shot options of a reset: domain overrides and a target speed for this episode only (the env's
/// own overrides and task apply again from the next reset).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ResetOptions {
    /// Changes to the env's domain overrides, in order (`None` clears that field's override).
    pub domain: Vec<(String, Option<DomainValue>)>,
    pub target_speed: Option<f64>,
}

impl ResetOptions {
    pub fn validate(&self) -> Result<()> {
        DomainOverride::default().with(&self.domain)?;
        if let Some(x) = self.target_speed {
            let (lo, hi) = limit(&TASK_LIMITS, "target_speed");
            check_range("target_speed", x, lo, hi, false, false)?;
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StepResult {
    pub obs: Observation,
    /// Under the pitching body: the entries appended to `obs` (pitch and pitch rate at tripod 1's
    /// last touchdown); `None` under the point body.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch: Option<PitchObservation>,
    pub rewards: Rewards,
    pub terminated: bool,
    pub truncated: bool,
    pub diag: Diagnostics,
}

impl StepResult {
    pub fn reward(&self) -> f64 {
        self.rewards.to_array().iter().sum()
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RobotEnv {
    pub base: Config,
    pub task: TaskSpec,
    pub rng: ChaCha8Rng,
    /// The plant: the point model's `Sim` or the pitching body (`[plant] body`).
    pub sim: EnvPlant,
    pub domain: DomainParams,
    /// Values forced by the user for the next resets, field by field (override the randomisation).
    pub overrides: DomainOverride,
    pub target_speed: f64,
    pub strides: u32,
    /// Touchdown state after any perturbation, at the previous stride.
    pub(crate) prev_td: Option<Touchdown>,
    pub last: StepResult,
    pub done: bool,
    /// The ground of this episode (a `random_steps` one with its seed drawn from `rng`).
    #[serde(default)]
    pub terrain: TerrainSpec,
}

/// What `RobotEnv::run_stride` saw of one env stride: the plant at its start, tripod 1's touchdown before
/// any perturbation, the perturbation drawn and how the stride ended.
#[derive(Debug, Clone, Copy)]
struct StrideRun {
    /// Time (s), fore-aft position (m), electrical energy drawn (J) and the plant's counters at the start.
    t0: f64,
    y0: f64,
    energy0: f64,
    counters0: EnvCounts,
    td_pre: Option<Touchdown>,
    /// `[perturbed (0 or 1), speed kick (m/s), heading kick (rad), clock kick (s)]`.
    perturbation: [f64; 4],
    /// `None` at the stride boundary.
    end: Option<Termination>,
    /// The episode's stride limit is reached (Gymnasium's TimeLimit).
    at_limit: bool,
}

/// One env stride (boundary to boundary), summarised at its end: what the reward
/// (`RobotEnv::rewards`), the observation (`RobotEnv::observation`) and the diagnostics
/// (`RobotEnv::diagnostics`) are built from.
#[derive(Debug, Clone, Copy)]
struct StrideSummary {
    /// s, at least 0.
    duration: f64,
    /// Mean fore-aft speed over the stride, m/s (0 for a stride of no duration).
    speed: f64,
    /// Electrical energy drawn over the stride, J.
    energy: f64,
    /// `energy / (m g max(distance, 0.01 m))`, clamped to [-10, 10].
    cost_of_transport: f64,
    /// Tripod 1's last touchdown (after any perturbation); without one, a stand-in at the stride's start.
    td: Touchdown,
    /// |dv| + |d delta| + |d tau| / period between this stride's unperturbed touchdown and the previous
    /// stride's; 1 when either is missing.
    deviation: f64,
    /// The foothold's ground height minus the previous stride's, m (0 at the first).
    ground_change: f64,
    /// The ground height one commanded clock period ahead of the foothold at the stride's speed, m.
    next_ground: f64,
    perturbation: [f64; 4],
    /// What the plant counted during the stride.
    counts: EnvCounts,
    end: Option<Termination>,
    /// `end` is a termination (a fall, a divergence, ...), not a cut.
    terminal: bool,
    /// At the stride limit, or cut for a reason that is not terminal.
    truncated: bool,
}

fn sample(rng: &mut ChaCha8Rng, r: Range) -> f64 {
    if r.0 == r.1 {
        r.0
    } else {
        rng.random_range(r.0..=r.1)
    }
}

/// An observation entry as the env hands it out: a non-finite value (a diverged, terminated state)
/// becomes 0, and values are bounded so that they stay finite as float32.
fn bounded(v: f64) -> f64 {
    if v.is_finite() {
        v.clamp(-OBS_LIMIT, OBS_LIMIT)
    } else {
        0.0
    }
}

/// The checks of construction: each input valid, and the task's fall height below the leg length.
pub(crate) fn check_inputs(base: &Config, task: &TaskSpec) -> Result<()> {
    base.validate()?;
    task.validate()?;
    if let Some(t) = &task.terrain {
        t.validate(base.robot.leg_length).map_err(|e| match e {
            SimError::Config(m) => SimError::Config(format!("task.{m}")),
            other => other,
        })?;
    }
    if task.fall_height >= base.robot.leg_length {
        return Err(SimError::Config(format!(
            "task.fall_height = {} must be below robot.leg_length = {}",
            task.fall_height, base.robot.leg_length
        )));
    }
    crate::pitching::check_env_inputs(base, task)
}

impl RobotEnv {
    pub fn new(mut base: Config, task: TaskSpec, seed: u64) -> Result<RobotEnv> {
        check_inputs(&base, &task)?;
        // An env steps in the env numerics tier unless its config names one (`params::Numerics`).
        base.plant = base.plant.with_default_numerics(Numerics::Env);
        let domain = DomainParams {
            c: base.robot.c,
            k: base.robot.k,
            mass: base.robot.mass,
            supply_voltage: base.motor.supply_voltage,
            lo_rule: base.plant.lo_rule,
            clock_jitter: 0.0,
            inertia: base.body.inertia,
            hip_spacing: base.body.hip_spacing,
        };
        let initial = (base.initial_speed(), base.initial.heading, base.initial.phase);
        let sim = EnvPlant::at_touchdown(&base, base.gait(), initial.0, initial.1, initial.2)?;
        let mut env = RobotEnv {
            base,
            task,
            rng: ChaCha8Rng::seed_from_u64(seed),
            sim,
            domain,
            overrides: DomainOverride::default(),
            target_speed: 0.0,
            strides: 0,
            prev_td: None,
            last: StepResult::default(),
            done: false,
            terrain: TerrainSpec::default(),
        };
        env.reset(None)?;
        Ok(env)
    }

    /// Draws the episode's plant parameters. Every field is drawn even when overridden, so an
    /// override never shifts the other draws of the episode.
    fn sample_domain(&mut self) -> Result<DomainParams> {
        let d = self.task.domain.clone();
        let mut pick = |r: Option<Range>, v: f64| r.map_or(v, |r| sample(&mut self.rng, r));
        let c = pick(d.c, self.base.robot.c);
        let k = pick(d.k, self.base.robot.k);
        let mass = pick(d.mass, self.base.robot.mass);
        let supply_voltage = pick(d.supply_voltage, self.base.motor.supply_voltage);
        let clock_jitter = pick(d.clock_jitter, 0.0);
        let lo_rule = match d.lo_rule_weights()? {
            Some(w) => {
                let idx = WeightedIndex::new(w).map(|dist| dist.sample(&mut self.rng)).unwrap_or(0);
                LiftoffRule::ALL[idx]
            }
            None => self.base.plant.lo_rule,
        };
        // The pitching body's parameters are drawn last, and only when randomised, so that the point
        // body's streams are those of before the pitching body existed.
        let body = self.base.body;
        let inertia = d.inertia.map_or(body.inertia, |r| sample(&mut self.rng, r));
        let hip_spacing = d.hip_spacing.map_or(body.hip_spacing, |r| sample(&mut self.rng, r));
        let drawn = DomainParams { c, k, mass, supply_voltage, lo_rule, clock_jitter, inertia, hip_spacing };
        Ok(self.overrides.apply(drawn))
    }

    /// Checks domain overrides against this env's body: the pitching body's keys are refused by name
    /// under the point body, and a hip spacing must fit the body (`body.length / 2`).
    pub fn check_overrides(&self, o: &DomainOverride) -> Result<()> {
        crate::pitching::check_env_overrides(&self.base, &o.pitching_keys(), o.hip_spacing)
    }

    /// The episode's ground: the task's (or the plant's) profile, made `random_steps` by the rough-ground
    /// randomisation; a `random_steps` ground gets a seed from the env's stream, so that its draws
    /// follow from the env's seed alone (not from the batch it runs in). Nothing is drawn otherwise,
    /// so flat-ground episodes see the same streams as before terrain existed.
    fn sample_terrain(&mut self) -> TerrainSpec {
        let mut spec = self.task.terrain.clone().unwrap_or_else(|| self.base.terrain.clone());
        let d = &self.task.domain;
        if d.terrain_height_std.is_some() || d.terrain_patch_length.is_some() {
            spec.kind = TerrainKind::RandomSteps;
            if let Some(r) = d.terrain_height_std {
                spec.height_std = sample(&mut self.rng, r);
            }
            if let Some(r) = d.terrain_patch_length {
                let l = sample(&mut self.rng, r);
                spec.patch_length = [0.5 * l, 1.5 * l];
            }
        }
        if spec.kind == TerrainKind::RandomSteps {
            spec.seed = self.rng.random::<u64>();
        }
        spec
    }

    /// Starts an episode: a new seed reseeds the env's RNG; then domain, target and starting state are
    /// drawn, and the robot runs from its starting touchdown to the first stride boundary.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<StepResult> {
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        self.domain = self.sample_domain()?;
        self.terrain = self.sample_terrain();
        self.target_speed = sample(&mut self.rng, self.task.target_speed);
        let cfg = self.episode_config()?;
        let gait = preset(&self.task.initial_gait)?.gait;
        let v = sample(&mut self.rng, self.task.initial_speed);
        let heading = sample(&mut self.rng, self.task.initial_heading);
        let phase =
            sample(&mut self.rng, self.task.initial_phase).clamp(-(gait.t_c - gait.t_s()) + 1e-6, gait.t_s() - 1e-6);
        // Trajectory capture continues across episodes, from the new starting touchdown.
        let record = self.sim.take_record();
        self.sim = EnvPlant::at_touchdown(&cfg, gait, v, heading, phase)?;
        self.sim.resume_record(record);
        self.strides = 0;
        self.done = false;
        self.prev_td = self.sim.last_touchdown();
        let mut r = self.run_stride(None);
        self.strides = 0;
        r.rewards = Rewards::default();
        r.diag.strides = 0.0;
        self.last = r;
        Ok(r)
    }

    /// The plant of this episode: the base config with the episode's domain parameters.
    pub(crate) fn episode_config(&self) -> Result<Config> {
        let mut cfg = self.base.clone();
        cfg.robot.c = self.domain.c;
        cfg.robot.k = self.domain.k;
        cfg.robot.mass = self.domain.mass;
        cfg.motor.supply_voltage = self.domain.supply_voltage;
        cfg.plant.lo_rule = self.domain.lo_rule;
        cfg.body.inertia = self.domain.inertia;
        cfg.body.hip_spacing = self.domain.hip_spacing;
        cfg.plant.min_height = cfg.plant.min_height.max(self.task.fall_height);
        cfg.terrain = self.terrain.clone();
        cfg.validate()?;
        Ok(cfg)
    }

    /// A reset with one-shot options: they apply to this episode's draw and are then undone.
    pub fn reset_with(&mut self, seed: Option<u64>, once: &ResetOptions) -> Result<StepResult> {
        let (overrides, target) = (self.overrides, self.task.target_speed);
        let once_overrides = overrides.with(&once.domain)?;
        self.check_overrides(&once_overrides)?;
        self.overrides = once_overrides;
        if let Some(x) = once.target_speed {
            self.task.target_speed = Range::fixed(x);
        }
        let r = self.reset(seed);
        self.overrides = overrides;
        self.task.target_speed = target;
        r
    }

    /// Sets components of the COM state (`y`, `z`, `vy`, `vz`), and under the pitching body its
    /// attitude (`pitch`, `pitch_rate`), each checked before any is written: |y| <= 1e6 m, 0 < z <= 1e3
    /// m, |vy|, |vz| <= 100 m/s, |pitch| <= pi rad, |pitch_rate| <= 100 rad/s (`spaces::PITCH_LIMIT`,
    /// `PITCH_RATE_LIMIT`).
    pub fn set_com(&mut self, values: &[(String, f64)]) -> Result<()> {
        let [y, z, vy, vz] = self.sim.com();
        let [pitch, rate] = self.sim.pitch().unwrap_or_default();
        let mut q = [y, z, vy, vz, pitch, rate];
        for (key, val) in values {
            // Bounds far outside any stride, which keep the stepper's arithmetic meaningful: a speed of
            // 1e12 m/s is finite but left no time step to take (the env ended as `internal`).
            let (i, lo, hi, lo_open) = match key.as_str() {
                "y" => (0, -SET_STATE_MAX_Y, SET_STATE_MAX_Y, false),
                "z" => (1, 0.0, SET_STATE_MAX_Z, true),
                "vy" => (2, -SET_STATE_MAX_SPEED, SET_STATE_MAX_SPEED, false),
                "vz" => (3, -SET_STATE_MAX_SPEED, SET_STATE_MAX_SPEED, false),
                "pitch" | "pitch_rate" => self.attitude_key(key)?,
                other => {
                    return Err(SimError::Config(format!(
                        "unknown state key {other:?}; allowed: y, z, vy, vz (and pitch, pitch_rate with \
                         plant.body = \"pitching\")"
                    )));
                }
            };
            check_range(&format!("state.{key}"), *val, lo, hi, lo_open, false)?;
            q[i] = *val;
        }
        self.sim.set_coordinates(q);
        Ok(())
    }

    /// `set_com`'s index and bounds of an attitude key, under a pitching body whose pitch is free.
    fn attitude_key(&self, key: &str) -> Result<(usize, f64, f64, bool)> {
        let Some(p) = self.sim.pitching() else {
            return Err(SimError::Config(format!(
                "state.{key}: the point body has no pitch (allowed with plant.body = \"point\": y, z, vy, vz)"
            )));
        };
        if p.body().lock_pitch {
            return Err(SimError::Config(format!("state.{key}: the pitch is held at 0 with body.lock_pitch = true")));
        }
        Ok(match key {
            "pitch" => (4, -crate::spaces::PITCH_LIMIT, crate::spaces::PITCH_LIMIT, false),
            _ => (5, -crate::spaces::PITCH_RATE_LIMIT, crate::spaces::PITCH_RATE_LIMIT, false),
        })
    }

    /// Applies a perturbation at tripod 1's touchdown: speed and heading of the COM, and a clock kick
    /// that delays the reference by `dt` and keeps the body where it is (`analyze`'s phase
    /// perturbation instead moves the touchdown along the section and rebuilds the state there). The
    /// recorded touchdown phase is read back from the shifted clock: the touchdown now comes `dt`
    /// earlier relative to tripod 1's slow sweep.
    /// The pitching body is kicked alike (`Pitching::kick`); its pitch and pitch rate are not kicked.
    fn perturb(&mut self, dv: f64, dh: f64, dt: f64) {
        let sim = match &mut self.sim {
            EnvPlant::Point(sim) => sim,
            EnvPlant::Pitching(p) => return p.kick(dv, dh, dt),
        };
        let (vy, vz) = (sim.x[2], sim.x[3]);
        let v = (vy.hypot(vz) + dv).max(0.0);
        let h = vz.atan2(vy) + dh;
        sim.x[2] = v * h.cos();
        sim.x[3] = v * h.sin();
        sim.clock.shift(dt);
        if let Some(td) = sim.last_touchdown.as_mut() {
            td.v = v;
            td.delta = h;
            td.tau = sim.clock.phase_1(td.t);
        }
    }

    /// One stride with `gait` commanded (or the current gait when `None`, for the reset warm-up).
    fn run_stride(&mut self, gait: Option<Gait>) -> StepResult {
        let mut pert = [0.0; 4];
        if let Some(mut g) = gait {
            if self.domain.clock_jitter > 0.0 {
                let xi: f64 = StandardNormal.sample(&mut self.rng);
                let (lo, hi, _, _) = GAIT_BOUNDS[0];
                let xi = xi.clamp(-JITTER_CLAMP, JITTER_CLAMP);
                g.t_c = (g.t_c * (1.0 + self.domain.clock_jitter * xi)).clamp(lo, hi);
            }
            // The gait was validated by the caller; jitter stays inside the bounds.
            let _ = self.sim.command(g);
        }
        let p = self.task.perturbation;
        let will_perturb = gait.is_some() && p.probability > 0.0 && self.rng.random::<f64>() < p.probability;
        if will_perturb {
            pert =
                [1.0, sample(&mut self.rng, p.speed), sample(&mut self.rng, p.heading), sample(&mut self.rng, p.phase)];
        }
        let (t0, y0) = (self.sim.t(), self.sim.com()[0]);
        let (energy0, counters0) = (self.sim.electrical_energy(), self.sim.counts());
        let mut td_pre: Option<Touchdown> = None;
        let clock = self.sim.clock();
        let t_end = t0 + ENV_STRIDE_TIMEOUT_PERIODS * clock.commanded.t_c.max(clock.active[0].t_c);
        let stop = loop {
            match self.sim.advance(t_end, StopAt { touchdown_1: true, stride_boundary: true }) {
                Stop::Touchdown1 => {
                    if td_pre.is_none() {
                        td_pre = self.sim.last_touchdown();
                        if pert[0] > 0.0 {
                            self.perturb(pert[1], pert[2], pert[3]);
                        }
                    }
                }
                other => break other,
            }
        };
        self.strides += 1;
        let end = match stop {
            Stop::Terminated(t) => Some(t),
            Stop::StrideBoundary => None,
            // The boundary always comes within 10 periods unless the plant terminated.
            _ => Some(Termination::EventStorm),
        };
        // Gymnasium's TimeLimit rule: truncated at the limit, also when the episode terminates there;
        // the warm-up stride of a reset does not count.
        let at_limit = gait.is_some() && self.strides >= self.task.max_strides;
        self.finish(StrideRun { t0, y0, energy0, counters0, td_pre, perturbation: pert, end, at_limit })
    }

    /// The step's result from the stride just run: its summary, then the reward, the observation and
    /// the diagnostics built from it; the env remembers this stride's touchdown and result.
    fn finish(&mut self, run: StrideRun) -> StepResult {
        let s = self.summarise(&run);
        self.prev_td = self.sim.last_touchdown();
        let rewards = self.rewards(&s);
        let obs = self.observation(&s);
        let pitch = self.pitch_observation();
        let diag = self.diagnostics(&s);
        // As in the observation: a diverged state (terminated as non_finite) leaves no NaN or inf in
        // the reward or the diagnostics; finite values are untouched.
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        let (rewards, diag) = (rewards.map(finite), diag.map(finite));
        let r = StepResult { obs, pitch, rewards, terminated: s.terminal, truncated: s.truncated, diag };
        self.done = r.terminated || r.truncated;
        self.last = r;
        r
    }

    /// How the stride of `run` went, read off the plant at its end (and the previous stride's
    /// touchdown, `prev_td`, not yet replaced by this one's).
    fn summarise(&self, run: &StrideRun) -> StrideSummary {
        let sim = &self.sim;
        let [y, z, ..] = sim.com();
        let duration = (sim.t() - run.t0).max(0.0);
        let dist = y - run.y0;
        let speed = if duration > 0.0 { dist / duration } else { 0.0 };
        let energy = sim.electrical_energy() - run.energy0;
        let mg = self.domain.mass * sim.gravity();
        let cost_of_transport = (energy / (mg * dist.max(0.01))).clamp(-10.0, 10.0);
        let td = sim.last_touchdown().unwrap_or(Touchdown {
            t: run.t0,
            v: 0.0,
            delta: 0.0,
            tau: 0.0,
            p_rel: None,
            y: run.y0,
            z,
            foot_y: run.y0,
            ground: sim.terrain().height(run.y0),
        });
        let period = sim.clock().active[0].t_c;
        // Steadiness: the unperturbed touchdown state of this stride against the previous stride's.
        let deviation = match (run.td_pre, self.prev_td) {
            (Some(a), Some(b)) => (a.v - b.v).abs() + (a.delta - b.delta).abs() + ((a.tau - b.tau) / period).abs(),
            _ => 1.0,
        };
        let prev_ground = self.prev_td.map_or(td.ground, |p| p.ground);
        let next_ground = sim.terrain().height(td.foot_y + speed.max(0.0) * sim.clock().commanded.t_c);
        let terminal = run.end.is_some_and(Termination::is_terminal);
        StrideSummary {
            duration,
            speed,
            energy,
            cost_of_transport,
            td,
            deviation,
            ground_change: td.ground - prev_ground,
            next_ground,
            perturbation: run.perturbation,
            counts: sim.counts().since(&run.counters0),
            end: run.end,
            terminal,
            truncated: run.at_limit || (run.end.is_some() && !terminal),
        }
    }

    /// The stride's reward terms (`TaskSpec`'s weights).
    fn rewards(&self, s: &StrideSummary) -> Rewards {
        let t = &self.task;
        Rewards {
            reward_speed: -t.speed_weight * (s.speed - self.target_speed).abs(),
            reward_stability: -t.stability_weight * s.deviation.min(10.0),
            reward_energy: -t.energy_weight * s.cost_of_transport.max(0.0),
            reward_survive: if s.terminal { 0.0 } else { t.survive_bonus },
        }
    }

    /// The stride's diagnostics (the `info` entries): the summary, the plant's counts and the episode's
    /// domain and terrain.
    fn diagnostics(&self, s: &StrideSummary) -> Diagnostics {
        let (sim, td, c, d) = (&self.sim, &s.td, &s.counts, &self.domain);
        let rough = self.terrain.kind == TerrainKind::RandomSteps;
        let spec = &self.terrain;
        Diagnostics {
            x_position: sim.com()[0],
            x_velocity: s.speed,
            stride_duration: s.duration,
            td_speed: td.v,
            td_heading: td.delta,
            td_phase: td.tau,
            td_height: td.z,
            touchdowns: c.touchdowns as f64,
            events: c.events as f64,
            rhs_evals: c.rhs_evals as f64,
            electrical_energy: s.energy,
            cost_of_transport: s.cost_of_transport,
            perturbed: s.perturbation[0],
            perturb_speed: s.perturbation[1],
            perturb_heading: s.perturbation[2],
            perturb_phase: s.perturbation[3],
            c: d.c,
            k: d.k,
            mass: d.mass,
            supply_voltage: d.supply_voltage,
            lo_rule: d.lo_rule.index() as f64,
            clock_jitter: d.clock_jitter,
            reason: Termination::code(s.end),
            strides: self.strides as f64,
            liftoff_below_ground: c.liftoff_below_ground as f64,
            time: sim.t(),
            stretched_steps: c.stretched_steps as f64,
            td_ground: td.ground,
            next_ground: s.next_ground,
            terrain_height_std: if rough { spec.height_std } else { 0.0 },
            terrain_patch_length: if rough { 0.5 * (spec.patch_length[0] + spec.patch_length[1]) } else { 0.0 },
        }
    }

    /// The observation; heights are measured from tripod 1's last foothold (on flat ground, from the
    /// ground), so that they stay bounded on any terrain.
    fn observation(&self, s: &StrideSummary) -> Observation {
        let (sim, td) = (&self.sim, &s.td);
        let [_, z, vy, vz] = sim.com();
        let feet = sim.feet();
        let foot = |j: usize| feet[j].map_or((0.0, 0.0), |f| (1.0, f));
        let ((stance_1, foot_1), (stance_2, foot_2)) = (foot(0), foot(1));
        let g = sim.clock().commanded;
        // The gait in force one stride earlier: the last observation's gait in force, or for the first
        // two strides of an episode (the warm-up and the first step) the warm-up gait, in force
        // throughout the warm-up's steady clock.
        let prev = if self.strides >= 2 {
            let p = &self.last.obs;
            Gait::from_array([p.t_c, p.duty, p.phi_s, p.phi_o, p.k_p, p.k_d])
        } else {
            preset(&self.task.initial_gait).map_or(g, |p| p.gait)
        };
        let o = Observation {
            td_speed: td.v,
            td_heading: td.delta,
            td_phase: td.tau,
            td_height: td.z - td.ground,
            td_other_foot: td.p_rel.unwrap_or(0.0),
            td_double_stance: if td.p_rel.is_some() { 1.0 } else { 0.0 },
            vy,
            vz,
            z: z - td.ground,
            stance_1,
            stance_2,
            foot_1,
            foot_2,
            stride_mean_speed: s.speed,
            stride_duration: s.duration,
            t_c: g.t_c,
            duty: g.duty,
            phi_s: g.phi_s,
            phi_o: g.phi_o,
            k_p: g.k_p,
            k_d: g.k_d,
            target_speed: self.target_speed,
            td_ground_change: s.ground_change,
            ground_ahead: if self.task.terrain_sensor { s.next_ground - td.ground } else { 0.0 },
            prev_t_c: prev.t_c,
            prev_duty: prev.duty,
            prev_phi_s: prev.phi_s,
            prev_phi_o: prev.phi_o,
            prev_k_p: prev.k_p,
            prev_k_d: prev.k_d,
        };
        // A diverged state never leaks a NaN or an inf into an observation (the episode is
        // terminated): non-finite values become 0, and values are bounded so that they stay finite
        // as float32.
        o.map(bounded)
    }

    /// Under the pitching body, the observation's appended entries: pitch and pitch rate at tripod 1's
    /// last touchdown (the section), bounded as the observation is.
    fn pitch_observation(&self) -> Option<PitchObservation> {
        let [pitch, pitch_rate] = self.sim.touchdown_pitch()?;
        Some(PitchObservation { pitch, pitch_rate }.map(bounded))
    }

    /// The number of observation entries of this env (the point model's, plus pitch and pitch rate
    /// under the pitching body).
    pub fn obs_dim(&self) -> usize {
        Observation::LEN + if self.base.plant.body == BodyModel::Pitching { PitchObservation::LEN } else { 0 }
    }

    /// One env step. `gait` must have been validated.
    pub fn step(&mut self, gait: Gait) -> StepResult {
        if self.done {
            // Stepping a finished episode repeats its last result (the vector envs reset first).
            return self.last;
        }
        self.run_stride(Some(gait))
    }

    /// Ends this env's episode after an internal error, leaving the others untouched.
    pub fn fail_internal(&mut self) -> StepResult {
        let mut r = self.last;
        r.terminated = true;
        r.truncated = false;
        r.rewards = Rewards::default();
        r.diag.reason = Termination::code(Some(Termination::Internal));
        self.done = true;
        self.last = r;
        r
    }
}
