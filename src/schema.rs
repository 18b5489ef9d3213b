//! The core's schema: every name the Python fronts use, written once here or in the core type it names,
//! with its default, allowed range, unit and one-line doc (`export`, as EnvPool's `DefaultConfig` and
//! `StateSpec` do); and a structural check of config and task input against the defaults
//! (`check_tables`): a table (struct) must be given as a table. serde's derived structs also accept a
//! sequence, read by position, so `robot = [9.8, 70.0]` would set `robot.mass = 70` silently, past
//! `deny_unknown_fields`.
//!
//! Where the names come from: the task's from `TASK_FIELDS` below, checked against `TaskSpec`'s
//! serialisation (a field of the spec without an entry fails `every_task_field_has_one_entry`); the
//! domain keys from `env::DomainOverride::KEYS`; the action from `params::GAIT_FIELDS`/`GAIT_BOUNDS`;
//! the liftoff rules from `LiftoffRule`'s `named_enum!` list (their docs from its doc comments); the
//! observation, reward terms and diagnostics from `records` (docs from the fields' comments).

use serde::Serialize;
use serde_json::{json, Value};

use crate::env::DomainOverride;
use crate::error::{Result, SimError};
use crate::params::{LiftoffRule, GAIT_BOUNDS, GAIT_FIELDS, PRESETS};
use crate::records::{Diagnostics, Observation, Rewards};
use crate::task::{limit, TaskSpec, DOMAIN_LIMITS, FALL_HEIGHT_LIMIT, MAX_STRIDES_LIMIT, TASK_LIMITS};

/// Version of the exported schema's layout (`rhex_gym._rhex.schema()["schema"]`).
pub const SCHEMA: &str = "rhex-gym.core-schema/1";

/// The task's fields as the env's keyword arguments: (kwarg, path in `TaskSpec`, unit, doc), in the
/// order of the env's signature. `max_strides` has no kwarg: the vector env's `max_episode_steps`
/// (or Gymnasium's TimeLimit for the single env) sets it.
pub const TASK_FIELDS: [(Option<&str>, &str, &str, &str); 27] = [
    (Some("target_speed"), "target_speed", "m/s", "Target forward speed, drawn per episode from the range"),
    (Some("speed_weight"), "speed_weight", "", "Weight of reward_speed = -w |mean speed - target|"),
    (Some("stability_weight"), "stability_weight", "", "Weight of reward_stability = -w min(10, |x_k - x_{k-1}|)"),
    (Some("energy_weight"), "energy_weight", "", "Weight of reward_energy = -w max(0, CoT)"),
    (Some("survive_bonus"), "survive_bonus", "", "reward_survive per stride that does not terminate"),
    (Some("fall_height"), "fall_height", "m", "A COM height below this ends the episode as a fall"),
    (None, "max_strides", "strides", "Strides before the episode is truncated"),
    (
        Some("perturbation_probability"),
        "perturbation.probability",
        "",
        "Probability per stride of a kick at tripod 1's touchdown",
    ),
    (Some("perturbation_speed"), "perturbation.speed", "m/s", "Speed kick, uniform in the range (a number x: [-x, x])"),
    (Some("perturbation_heading"), "perturbation.heading", "rad", "Heading kick, uniform in the range"),
    (Some("perturbation_phase"), "perturbation.phase", "s", "Clock kick, uniform in the range"),
    (Some("c"), "domain.c", "N s/m", "Leg damping c, drawn per episode (None: the config's)"),
    (Some("k"), "domain.k", "N/m", "Leg stiffness k, drawn per episode (None: the config's)"),
    (Some("mass"), "domain.mass", "kg", "Body mass, drawn per episode (None: the config's)"),
    (
        Some("supply_voltage"),
        "domain.supply_voltage",
        "V",
        "Motor supply voltage V_s, drawn per episode (None: the config's)",
    ),
    (
        Some("lo_rule"),
        "domain.lo_rule",
        "",
        "Liftoff rule per episode: a rule name or weights by rule name (None: the config's)",
    ),
    (
        Some("clock_jitter"),
        "domain.clock_jitter",
        "",
        "Std of the per-stride relative jitter of t_c, drawn per episode",
    ),
    (
        Some("initial_gait"),
        "initial_gait",
        "",
        "Gait of the warm-up from the starting touchdown to the first stride boundary",
    ),
    (Some("initial_speed"), "initial_speed", "m/s", "Starting speed at tripod 1's touchdown, drawn per episode"),
    (Some("initial_heading"), "initial_heading", "rad", "Starting heading, drawn per episode"),
    (Some("initial_phase"), "initial_phase", "s", "Starting touchdown phase, drawn per episode"),
    (Some("terrain"), "terrain", "", "The ground of every episode, a [terrain] table (None: the plant config's)"),
    (Some("terrain_height_std"), "domain.terrain_height_std", "m", "Rough ground: tread-height std, drawn per episode"),
    (
        Some("terrain_patch_length"),
        "domain.terrain_patch_length",
        "m",
        "Rough ground: mean tread length, drawn per episode",
    ),
    (
        Some("terrain_sensor"),
        "terrain_sensor",
        "",
        "Put the ground height at the predicted next foothold in the observation",
    ),
    (
        Some("inertia"),
        "domain.inertia",
        "kg m^2",
        "Pitching body only: pitch inertia I, drawn per episode (None: [body]'s)",
    ),
    (
        Some("hip_spacing"),
        "domain.hip_spacing",
        "m",
        "Pitching body only: hip spacing d, drawn per episode (None: [body]'s)",
    ),
];

/// Units of the action fields, in `GAIT_FIELDS` order, and their one-line docs (Table 2's symbols).
const ACTION_UNITS: [&str; 6] = ["s", "", "rad", "rad", "V/rad", "V s/rad"];
const ACTION_DOCS: [&str; 6] = [
    "Clock period t_c",
    "Duty factor: the slow sweep's fraction of the period",
    "Slow-sweep angle phi_s",
    "Slow-sweep offset phi_o",
    "PD proportional gain K_p",
    "PD derivative gain K_d",
];

/// Units the observation's and diagnostics' docs end with (`..., m/s.`), longest first.
const UNITS: [&str; 9] = ["N s/m", "N/m", "m/s", "rad", "kg", "J", "V", "m", "s"];

/// An allowed interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
    pub lo_open: bool,
    pub hi_open: bool,
}

impl Interval {
    fn closed((lo, hi): (f64, f64)) -> Interval {
        Interval { lo, hi, lo_open: false, hi_open: false }
    }
}

/// One named input or output.
#[derive(Debug, Clone, Serialize)]
pub struct Field {
    pub name: String,
    /// Where the value sits in the core's input (`perturbation.probability` in a task dict).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// Task entries: whether the env takes it as a keyword argument (`max_strides` it does not).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kwarg: Option<bool>,
    pub default: Value,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range: Option<Interval>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub choices: Option<Vec<String>>,
    pub unit: String,
    pub doc: String,
}

/// Every section of the schema.
#[derive(Debug, Clone, Serialize)]
pub struct Schema {
    pub schema: &'static str,
    pub task: Vec<Field>,
    pub domain: Vec<Field>,
    pub action: Vec<Field>,
    pub lo_rules: Vec<Field>,
    pub observation: Vec<Field>,
    pub rewards: Vec<Field>,
    pub diagnostics: Vec<Field>,
}

/// The core's schema.
pub fn export() -> Schema {
    Schema {
        schema: SCHEMA,
        task: task_fields(),
        domain: domain_fields(),
        action: action_fields(),
        lo_rules: lo_rule_fields(),
        observation: record_fields(Observation::NAMES, Observation::DOCS),
        rewards: record_fields(Rewards::NAMES, Rewards::DOCS),
        diagnostics: record_fields(Diagnostics::NAMES, Diagnostics::DOCS),
    }
}

/// A `TaskSpec` with every optional part present, so that its serialisation names every field.
fn full_task() -> Value {
    let mut v = serde_json::to_value(TaskSpec::default()).expect("a task spec serialises");
    v["terrain"] = Value::Null;
    v["terrain_sensor"] = json!(false);
    v
}

fn at<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    path.split('.').try_fold(v, |v, key| v.get(key))
}

/// The allowed range and choices of a task path, from the core's limit tables.
fn task_constraint(path: &str) -> (Option<Interval>, Option<Vec<String>>) {
    let names = |it: &mut dyn Iterator<Item = &str>| Some(it.map(String::from).collect());
    match path {
        "fall_height" => {
            let (lo, hi) = FALL_HEIGHT_LIMIT;
            (Some(Interval { lo, hi, lo_open: false, hi_open: true }), None)
        }
        "max_strides" => (Some(Interval::closed(MAX_STRIDES_LIMIT)), None),
        "domain.lo_rule" => (None, names(&mut LiftoffRule::NAMES.iter().copied())),
        "initial_gait" => (None, names(&mut PRESETS.iter().map(|p| p.name))),
        "terrain" | "terrain_sensor" => (None, None),
        _ => {
            let domain = path.strip_prefix("domain.");
            let table = if domain.is_some() { &DOMAIN_LIMITS[..] } else { &TASK_LIMITS[..] };
            let (lo, hi) = limit(table, domain.unwrap_or(path));
            (lo.is_finite().then_some(Interval::closed((lo, hi))), None)
        }
    }
}

fn task_fields() -> Vec<Field> {
    let defaults = full_task();
    TASK_FIELDS
        .iter()
        .map(|&(kwarg, path, unit, doc)| {
            let (range, choices) = task_constraint(path);
            Field {
                name: kwarg.unwrap_or(path).to_string(),
                path: Some(path.to_string()),
                kwarg: Some(kwarg.is_some()),
                default: at(&defaults, path).cloned().unwrap_or(Value::Null),
                range,
                choices,
                unit: unit.into(),
                doc: doc.into(),
            }
        })
        .collect()
}

fn domain_fields() -> Vec<Field> {
    let task = task_fields();
    DomainOverride::KEYS
        .iter()
        .map(|key| {
            let path = format!("domain.{key}");
            let mut f =
                task.iter().find(|f| f.path.as_deref() == Some(path.as_str())).cloned().unwrap_or_else(|| {
                    panic!("domain key {key} has no task field domain.{key} in schema::TASK_FIELDS")
                });
            f.name = key.to_string();
            f.path = None;
            f.kwarg = None;
            f
        })
        .collect()
}

fn action_fields() -> Vec<Field> {
    GAIT_FIELDS
        .iter()
        .zip(GAIT_BOUNDS)
        .enumerate()
        .map(|(i, (name, (lo, hi, lo_open, hi_open)))| Field {
            name: name.to_string(),
            path: None,
            kwarg: None,
            default: Value::Null,
            range: Some(Interval { lo, hi, lo_open, hi_open }),
            choices: None,
            unit: ACTION_UNITS[i].into(),
            doc: ACTION_DOCS[i].into(),
        })
        .collect()
}

fn lo_rule_fields() -> Vec<Field> {
    LiftoffRule::NAMES
        .iter()
        .zip(LiftoffRule::DOCS)
        .map(|(name, doc)| Field {
            name: name.to_string(),
            path: None,
            kwarg: None,
            default: json!(*name == LiftoffRule::VerticalForce.name()),
            range: None,
            choices: None,
            unit: String::new(),
            doc: one_line(doc),
        })
        .collect()
}

/// A doc comment as one line: its lines trimmed and joined by spaces.
fn one_line(doc: &str) -> String {
    doc.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
}

/// The unit a doc ends with (`..., m/s.`), or the action field's unit for a gait entry (`t_c`,
/// `prev_t_c`); empty for a dimensionless entry.
fn unit_of(name: &str, doc: &str) -> String {
    let field = name.strip_prefix("prev_").unwrap_or(name);
    if let Some(i) = GAIT_FIELDS.iter().position(|f| *f == field) {
        return ACTION_UNITS[i].into();
    }
    // The first ", UNIT" that ends a clause (".", ":", ";", " (" or the end) and is not one of a list
    // ("..., m and m/s." names two: not guessed).
    for (i, _) in doc.match_indices(", ") {
        let rest = &doc[i + 2..];
        for u in UNITS {
            let Some(after) = rest.strip_prefix(u) else { continue };
            let ends_clause = after.is_empty() || [".", ":", ";", " ("].iter().any(|p| after.starts_with(p));
            if ends_clause {
                return u.to_string();
            }
        }
    }
    String::new()
}

/// A record's entries: an entry without its own comment shares the one above it (`vy`, `vz`).
fn record_fields(names: &[&str], docs: &[&str]) -> Vec<Field> {
    let mut last = String::new();
    names
        .iter()
        .zip(docs)
        .map(|(name, doc)| {
            if !doc.trim().is_empty() {
                last = one_line(doc);
            }
            Field {
                name: name.to_string(),
                path: None,
                kwarg: None,
                default: Value::Null,
                range: None,
                choices: None,
                unit: unit_of(name, &last),
                doc: last.clone(),
            }
        })
        .collect()
}

/// Checks that wherever `T::default()` has a table, `input` has a table too (recursively).
/// `what` names the root in the message (`config`, `task`).
pub fn check_tables<T: Serialize + Default>(what: &str, input: &Value) -> Result<()> {
    let schema = serde_json::to_value(T::default()).map_err(|e| SimError::Config(format!("{what}: {e}")))?;
    walk(what, input, &schema)
}

fn walk(path: &str, input: &Value, schema: &Value) -> Result<()> {
    let Value::Object(fields) = schema else {
        return Ok(());
    };
    let Value::Object(given) = input else {
        let kind = match input {
            Value::Array(_) => "an array",
            Value::String(_) => "a string",
            Value::Number(_) => "a number",
            Value::Bool(_) => "a boolean",
            Value::Null => "null",
            Value::Object(_) => unreachable!(),
        };
        return Err(SimError::Config(format!("{path} must be a table of named keys, got {kind}")));
    };
    for (key, value) in given {
        if let Some(sub) = fields.get(key) {
            walk(&format!("{path}.{key}"), value, sub)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Config;
    use crate::task::TaskSpec;
    use serde_json::json;

    /// The leaves of the task spec's serialisation (a `Range` is a leaf: a two-number array).
    fn leaves(prefix: &str, v: &Value, out: &mut Vec<String>) {
        match v {
            Value::Object(m) if prefix != "terrain" => {
                for (k, sub) in m {
                    let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    leaves(&p, sub, out);
                }
            }
            _ => out.push(prefix.to_string()),
        }
    }

    #[test]
    fn every_task_field_has_one_entry() {
        let mut spec = Vec::new();
        leaves("", &full_task(), &mut spec);
        let mut listed: Vec<String> = TASK_FIELDS.iter().map(|f| f.1.to_string()).collect();
        let n = listed.len();
        listed.sort();
        listed.dedup();
        assert_eq!(listed.len(), n, "a path listed twice");
        spec.sort();
        assert_eq!(listed, spec, "schema::TASK_FIELDS against TaskSpec's fields");
        let kwargs: Vec<&str> = TASK_FIELDS.iter().filter_map(|f| f.0).collect();
        let mut k2 = kwargs.clone();
        k2.sort();
        k2.dedup();
        assert_eq!(k2.len(), kwargs.len(), "a kwarg listed twice");
    }

    #[test]
    fn every_numeric_task_field_has_a_range() {
        // A weight without a range would take any sign silently (a penalty turned into a bonus).
        for f in export().task {
            let path = f.path.as_deref().unwrap();
            let named = f.choices.is_some() || ["terrain", "terrain_sensor"].contains(&path);
            assert!(named || f.range.is_some(), "task field {path} has no allowed range in task.rs's limit tables");
        }
    }

    #[test]
    fn every_range_in_the_schema_is_the_one_the_core_checks() {
        // Each numeric task field: its bounds pass validation and just outside them fail, naming the path.
        for f in export().task {
            let Some(r) = f.range else { continue };
            let path = f.path.unwrap();
            let set = |x: f64| {
                let mut v = serde_json::to_value(TaskSpec::default()).unwrap();
                let keys: Vec<&str> = path.split('.').collect();
                let leaf = keys.iter().take(keys.len() - 1).fold(&mut v, |v, k| {
                    if v[*k].is_null() {
                        v[*k] = json!({});
                    }
                    &mut v[*k]
                });
                let is_range = f.default.is_array() || path.starts_with("domain.");
                leaf[keys[keys.len() - 1]] = if is_range {
                    json!([x, x])
                } else if f.default.is_u64() {
                    json!(x as i64)
                } else {
                    json!(x)
                };
                serde_json::from_value::<TaskSpec>(v).unwrap().validate()
            };
            let inside_lo = if r.lo_open { r.lo + 1e-9 } else { r.lo };
            let inside_hi = if r.hi_open { r.hi - 1e-9 } else { r.hi };
            set(inside_lo).unwrap_or_else(|e| panic!("{path} = {inside_lo}: {e}"));
            set(inside_hi).unwrap_or_else(|e| panic!("{path} = {inside_hi}: {e}"));
            let below = r.lo - 1.0f64.max(r.lo.abs());
            let e = set(below).expect_err(&path).to_string();
            assert!(e.contains(&path), "{path}: {e}");
            let above = if r.hi_open { r.hi } else { r.hi + 1.0f64.max(r.hi.abs()) };
            let e = set(above).expect_err(&path).to_string();
            assert!(e.contains(&path), "{path}: {e}");
        }
    }

    #[test]
    fn every_record_entry_and_rule_has_a_doc_and_the_units_are_read() {
        let s = export();
        for f in s.observation.iter().chain(&s.rewards).chain(&s.diagnostics).chain(&s.lo_rules) {
            assert!(!f.doc.is_empty(), "{} has no doc", f.name);
        }
        let unit = |name: &str| s.observation.iter().find(|f| f.name == name).unwrap().unit.clone();
        assert_eq!(unit("td_speed"), "m/s");
        assert_eq!(unit("vz"), "m/s"); // shares vy's comment
        assert_eq!(unit("td_phase"), "s");
        assert_eq!(unit("prev_k_p"), "V/rad");
        assert_eq!(unit("stance_1"), "");
        assert_eq!(unit("z"), "m"); // "..., m (on flat ground: above the ground)."
        let diag = |name: &str| s.diagnostics.iter().find(|f| f.name == name).unwrap().unit.clone();
        assert_eq!(diag("x_velocity"), ""); // "..., m and m/s.": not guessed
        assert_eq!(unit("td_ground_change"), "m"); // "..., m: what the legs feel (...)."
        assert_eq!(unit("ground_ahead"), "m"); // "..., m; 0 unless ..."
        assert_eq!(s.lo_rules.len(), LiftoffRule::COUNT);
        assert_eq!(s.domain.iter().map(|f| f.name.as_str()).collect::<Vec<_>>(), DomainOverride::KEYS);
    }

    #[test]
    fn a_table_given_as_an_array_is_refused_and_named() {
        let e = check_tables::<Config>("config", &json!({"robot": [9.8, 70.0]})).unwrap_err();
        assert!(e.to_string().contains("config.robot must be a table of named keys, got an array"), "{e}");
        let e = check_tables::<TaskSpec>("task", &json!({"perturbation": [1]})).unwrap_err();
        assert!(e.to_string().contains("task.perturbation must be a table"), "{e}");
        // Tables, arrays where the schema has arrays, and unknown keys (serde's to refuse) pass here.
        let ok = json!({"robot": {"mass": 7.0}, "terrain": {"lengths": [0.3]}, "nope": 1});
        check_tables::<Config>("config", &ok).unwrap();
    }
}
