//! A structural check of config and task input against the schema's defaults: a table (struct) must be
//! given as a table. serde's derived structs also accept a sequence, read by position, so
//! `robot = [9.8, 70.0]` would set `robot.mass = 70` silently, past `deny_unknown_fields`.

use serde::Serialize;
use serde_json::Value;

use crate::error::{Result, SimError};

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
