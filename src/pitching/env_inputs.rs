//! The env's inputs against its body: what the pitching body's env takes (the pitching stepper's
//! options, a hip spacing that fits the body; any terrain and the rough-ground randomisation, which
//! reach the plant through `[terrain]` as under the point body) and the pitching body's domain keys (`inertia`,
//! `hip_spacing`), which the point body refuses by name.

use crate::error::{Result, SimError};
use crate::params::{BodyModel, Config};
use crate::task::TaskSpec;

fn refused(m: String) -> Result<()> {
    Err(SimError::Config(m))
}

/// The construction checks of an env that depend on `[plant] body` (`env::check_inputs`).
pub fn check_env_inputs(base: &Config, task: &TaskSpec) -> Result<()> {
    let d = &task.domain;
    let given = [("inertia", d.inertia.is_some()), ("hip_spacing", d.hip_spacing.is_some())];
    if base.plant.body == BodyModel::Point {
        if let Some((key, _)) = given.iter().find(|(_, g)| *g) {
            return refused(format!(
                "task.domain.{key} randomises the pitching body (plant.body = \"pitching\"); the point body \
                 has none (allowed with plant.body = \"point\": c, k, mass, supply_voltage, lo_rule, \
                 clock_jitter, terrain_height_std, terrain_patch_length)"
            ));
        }
        return Ok(());
    }
    super::check_supported(base)?;
    if let Some(r) = d.hip_spacing {
        check_fits(base, "task.domain.hip_spacing[1]", r.1)?;
    }
    Ok(())
}

/// A hip spacing of `value` fits the body: at most half its length, `body.length / 2`.
fn check_fits(base: &Config, field: &str, value: f64) -> Result<()> {
    let half = 0.5 * base.body.length;
    if value > half {
        return refused(format!(
            "{field} = {value} is outside the allowed range [0, body.length / 2 = {half}] (the hips lie on the body)"
        ));
    }
    Ok(())
}

/// Domain overrides against the body: `keys` (the pitching body's keys given) are refused by name under
/// the point body; a `hip_spacing` must fit the pitching body.
pub fn check_env_overrides(base: &Config, keys: &[&str], hip_spacing: Option<f64>) -> Result<()> {
    if base.plant.body == BodyModel::Point {
        if let Some(key) = keys.first() {
            return refused(format!(
                "{key} is a domain parameter of the pitching body (plant.body = \"pitching\"); the point body \
                 has none (allowed with plant.body = \"point\": c, k, mass, supply_voltage, lo_rule, \
                 clock_jitter)"
            ));
        }
        return Ok(());
    }
    hip_spacing.map_or(Ok(()), |v| check_fits(base, "hip_spacing", v))
}
