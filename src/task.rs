//! The RL task over the plant: target speed, reward weights, perturbations, episode limits, starting
//! states, and the domain randomisation spec. Plain serde data, validated with named errors.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use crate::error::{check_range, Result, SimError};
use crate::params::{preset, LiftoffRule};
use crate::terrain::{TerrainSpec, MAX_HEIGHT_STD, MIN_LENGTH};

/// Allowed values of the domain parameters (closed ranges), for randomisation specs and overrides.
pub const DOMAIN_LIMITS: [(&str, f64, f64); 9] = [
    ("c", 0.0, 1e4),
    ("k", 1.0, 1e6),
    ("mass", 0.1, 100.0),
    ("supply_voltage", 0.1, 100.0),
    ("clock_jitter", 0.0, 0.2),
    // The pitching body's (`[body]`): pitch inertia, kg m^2, and hip spacing, m (also at most half the
    // configured body length, checked against the config: `pitching::check_env_inputs`).
    ("inertia", 1e-3, 1e3),
    ("hip_spacing", 0.0, 5.0),
    ("terrain_height_std", 0.0, MAX_HEIGHT_STD),
    // Treads are drawn in [0.5, 1.5] of the mean length, each at least `terrain::MIN_LENGTH`.
    ("terrain_patch_length", 2.0 * MIN_LENGTH, 100.0),
];

/// Allowed values of the task's numbers and ranges (closed; `fall_height` is `FALL_HEIGHT_LIMIT`).
pub const TASK_LIMITS: [(&str, f64, f64); 12] = [
    ("target_speed", 0.0, 10.0),
    ("speed_weight", 0.0, 1e6),
    ("stability_weight", 0.0, 1e6),
    ("energy_weight", 0.0, 1e6),
    ("survive_bonus", 0.0, 1e6),
    ("perturbation.probability", 0.0, 1.0),
    ("perturbation.speed", -5.0, 5.0),
    ("perturbation.heading", -1.5, 1.5),
    ("perturbation.phase", -1.0, 1.0),
    ("initial_speed", 0.0, 10.0),
    ("initial_heading", -1.5, 1.5),
    ("initial_phase", -0.5, 0.5),
];

/// `fall_height`, m: `[0, 0.17)`, below Table 1's rest leg length (a fall height at or above it would
/// end every stance).
pub const FALL_HEIGHT_LIMIT: (f64, f64) = (0.0, 0.17);

/// `max_strides`: `[1, 1e9]` (the single env's core runs at the top, leaving truncation to TimeLimit).
pub const MAX_STRIDES_LIMIT: (f64, f64) = (1.0, 1e9);

/// The limits of a named entry of one of the tables above.
pub fn limit(table: &[(&str, f64, f64)], name: &str) -> (f64, f64) {
    table.iter().find(|e| e.0 == name).map_or((f64::NEG_INFINITY, f64::INFINITY), |e| (e.1, e.2))
}

/// A closed interval `[lo, hi]`, sampled uniformly; `lo == hi` is a fixed value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range(pub f64, pub f64);

impl Range {
    pub fn fixed(v: f64) -> Range {
        Range(v, v)
    }
    pub fn check(&self, field: &str, lo: f64, hi: f64) -> Result<()> {
        check_range(&format!("{field}[0]"), self.0, lo, hi, false, false)?;
        check_range(&format!("{field}[1]"), self.1, lo, hi, false, false)?;
        if self.0 > self.1 {
            return Err(SimError::Config(format!("{field} = [{}, {}] has lo > hi", self.0, self.1)));
        }
        Ok(())
    }
}

/// Random touchdown perturbations (Sec. 3: 0.4 m/s, 0.4 rad, 0.04 s are the paper's magnitudes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Perturbation {
    /// Probability per stride of perturbing the state at tripod 1's touchdown (default `0`).
    pub probability: f64,
    /// Speed change, m/s, uniform in the range (default `[-0.4, 0.4]`).
    pub speed: Range,
    /// Heading change, rad (default `[-0.4, 0.4]`).
    pub heading: Range,
    /// Clock shift, s (default `[-0.04, 0.04]`).
    pub phase: Range,
}

impl Default for Perturbation {
    fn default() -> Self {
        Perturbation { probability: 0.0, speed: Range(-0.4, 0.4), heading: Range(-0.4, 0.4), phase: Range(-0.04, 0.04) }
    }
}

/// Per-episode domain randomisation; `None` keeps the config's value.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DomainSpec {
    /// Leg damping c, N s/m.
    pub c: Option<Range>,
    /// Leg stiffness k, N/m.
    pub k: Option<Range>,
    /// Body mass, kg.
    pub mass: Option<Range>,
    /// Motor supply voltage V_s, V.
    pub supply_voltage: Option<Range>,
    /// Liftoff rule mix: weights by rule name (e.g. `{vertical_force = 0.7, leg_force = 0.3}`).
    pub lo_rule: Option<BTreeMap<String, f64>>,
    /// Per-stride relative jitter of t_c: its standard deviation, sampled per episode from the range.
    pub clock_jitter: Option<Range>,
    /// Rough ground: with this or `terrain_patch_length` set, every episode runs on `random_steps`
    /// ground (seeded from the env's stream) whose tread-height standard deviation, m, is drawn from
    /// the range (default when only the length is given: the terrain spec's `height_std`).
    pub terrain_height_std: Option<Range>,
    /// Rough ground: mean tread length, m, drawn per episode; treads are uniform in [0.5, 1.5] of it
    /// (default when only the height is given: the terrain spec's `patch_length`).
    pub terrain_patch_length: Option<Range>,
    /// Pitch moment of inertia about the COM, kg m^2 (pitching body only).
    pub inertia: Option<Range>,
    /// Hip spacing d, m: front and rear hips at +-d from the middle hip (pitching body only).
    pub hip_spacing: Option<Range>,
}

impl DomainSpec {
    pub fn validate(&self) -> Result<()> {
        let opt = |r: &Option<Range>, f: &str| {
            let (lo, hi) = limit(&DOMAIN_LIMITS, f);
            r.map_or(Ok(()), |r| r.check(&format!("domain.{f}"), lo, hi))
        };
        opt(&self.c, "c")?;
        opt(&self.k, "k")?;
        opt(&self.mass, "mass")?;
        opt(&self.supply_voltage, "supply_voltage")?;
        opt(&self.clock_jitter, "clock_jitter")?;
        opt(&self.terrain_height_std, "terrain_height_std")?;
        opt(&self.terrain_patch_length, "terrain_patch_length")?;
        opt(&self.inertia, "inertia")?;
        opt(&self.hip_spacing, "hip_spacing")?;
        self.lo_rule_weights()?;
        Ok(())
    }

    /// The rule mix as weights in `LiftoffRule::ALL` order, or `None`.
    pub fn lo_rule_weights(&self) -> Result<Option<[f64; LiftoffRule::COUNT]>> {
        let Some(m) = &self.lo_rule else {
            return Ok(None);
        };
        let mut w = [0.0; LiftoffRule::COUNT];
        for (name, v) in m {
            let r = LiftoffRule::parse(name).map_err(|_| {
                SimError::Config(format!(
                    "domain.lo_rule key {name:?} is unknown; allowed: {}",
                    LiftoffRule::NAMES.join(", ")
                ))
            })?;
            check_range(&format!("domain.lo_rule.{name}"), *v, 0.0, 1e6, false, false)?;
            w[r.index()] = *v;
        }
        if w.iter().sum::<f64>() <= 0.0 {
            return Err(SimError::Config("domain.lo_rule weights must not all be zero".into()));
        }
        Ok(Some(w))
    }
}

/// Everything about the task except the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskSpec {
    /// Target forward speed, m/s, sampled per episode (default `[0.8, 0.8]`).
    pub target_speed: Range,
    /// Weight of `reward_speed = -w |mean speed - target|` (default `1.0`).
    pub speed_weight: f64,
    /// Weight of `reward_stability = -w |x_k - x_{k-1}|`, the stride-to-stride change of the
    /// touchdown state (speed m/s, heading rad, phase in clock periods) (default `0.5`).
    pub stability_weight: f64,
    /// Weight of `reward_energy = -w CoT`, the cost of transport of the stride (default `0.05`).
    pub energy_weight: f64,
    /// `reward_survive` per stride survived (default `1.0`).
    pub survive_bonus: f64,
    /// A COM height below this ends the episode as a fall, m (default `0.05`).
    pub fall_height: f64,
    /// Strides before the episode is truncated (default `200`).
    pub max_strides: u32,
    pub perturbation: Perturbation,
    pub domain: DomainSpec,
    /// Gait of the warm-up from the starting touchdown to the first stride boundary (default
    /// `"jogging"`).
    pub initial_gait: String,
    /// Starting speed at tripod 1's touchdown, m/s (default `[0.6, 1.0]`).
    pub initial_speed: Range,
    /// Starting heading, rad (default `[-0.3, 0.0]`).
    pub initial_heading: Range,
    /// Starting touchdown phase, s (default `[-0.01, 0.01]`).
    pub initial_phase: Range,
    /// The ground of every episode, in place of the plant config's `[terrain]` (default: the plant's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub terrain: Option<TerrainSpec>,
    /// Put the ground height under the predicted next foothold in the observation (`ground_ahead`), as
    /// a terrain sensor would give it (default `false`: the observation has only what the legs feel,
    /// the change of ground height between touchdowns).
    #[serde(skip_serializing_if = "is_false")]
    pub terrain_sensor: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

impl Default for TaskSpec {
    fn default() -> Self {
        TaskSpec {
            // Near jogging's model speed (0.54 m/s); the Table 3 gaits run at 0.33-0.58 m/s.
            target_speed: Range::fixed(0.55),
            speed_weight: 1.0,
            stability_weight: 0.5,
            energy_weight: 0.05,
            survive_bonus: 1.0,
            fall_height: 0.05,
            max_strides: 200,
            perturbation: Perturbation::default(),
            domain: DomainSpec::default(),
            initial_gait: "jogging".into(),
            initial_speed: Range(0.6, 1.0),
            initial_heading: Range(-0.3, 0.0),
            initial_phase: Range(-0.01, 0.01),
            terrain: None,
            terrain_sensor: false,
        }
    }
}

impl TaskSpec {
    pub fn validate(&self) -> Result<()> {
        let check = |r: &Range, f: &str| {
            let (lo, hi) = limit(&TASK_LIMITS, f);
            r.check(&format!("task.{f}"), lo, hi)
        };
        check(&self.target_speed, "target_speed")?;
        let p = &self.perturbation;
        for (f, v) in [
            ("speed_weight", self.speed_weight),
            ("stability_weight", self.stability_weight),
            ("energy_weight", self.energy_weight),
            ("survive_bonus", self.survive_bonus),
            ("perturbation.probability", p.probability),
        ] {
            let (lo, hi) = limit(&TASK_LIMITS, f);
            check_range(&format!("task.{f}"), v, lo, hi, false, false)?;
        }
        let (lo, hi) = FALL_HEIGHT_LIMIT;
        check_range("task.fall_height", self.fall_height, lo, hi, false, true)?;
        let (lo, hi) = MAX_STRIDES_LIMIT;
        check_range("task.max_strides", self.max_strides as f64, lo, hi, false, false)?;
        check(&p.speed, "perturbation.speed")?;
        check(&p.heading, "perturbation.heading")?;
        check(&p.phase, "perturbation.phase")?;
        self.domain.validate()?;
        preset(&self.initial_gait).map_err(|e| SimError::Config(format!("task.initial_gait: {e}")))?;
        check(&self.initial_speed, "initial_speed")?;
        check(&self.initial_heading, "initial_heading")?;
        check(&self.initial_phase, "initial_phase")?;
        Ok(())
    }
}
