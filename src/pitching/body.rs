//! The body of the pitching plant (`[body]`): its model, pitch inertia, hip spacing and length. Values
//! and their sources: configs/pitching.toml and docs/PITCHING.md.

use serde::{Deserialize, Serialize};

use crate::error::{check_range, Result, SimError};
use crate::params::{Config, Integrator, PdMode};

/// Which body the plant has.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyModel {
    /// The paper's non-pitching body: a point mass with one effective leg per tripod (`crate::sim`).
    #[default]
    Point,
    /// A rigid body that pitches, three legs per tripod at their own hips (`crate::pitching`).
    Pitching,
}

/// The rigid body of the 3-DOF plant. The COM sits at the middle hip (the paper's Fig. 1b).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Body {
    /// `"point"` (the paper's model, default) or `"pitching"`.
    pub model: BodyModel,
    /// Pitch moment of inertia about the COM, kg m^2 (default `0.177`: a uniform 7 kg box 0.53 m long and
    /// 0.15 m high, m (L^2 + h^2) / 12; a reading, docs/PITCHING.md).
    pub inertia: f64,
    /// Fore-aft distance d from the middle hip to the front and rear hips, m (default `0.20`; a reading).
    pub hip_spacing: f64,
    /// Body length, m: its ends at +-length/2 from the COM are a fall if they touch the ground (default
    /// `0.53`, RHex 0.0's body, Saranli, Buehler & Koditschek 2001, Table 1).
    pub length: f64,
    /// Hold theta = 0 and omega = 0 (the point model's limit, I -> infinity) (default `false`).
    pub lock_pitch: bool,
}

impl Default for Body {
    fn default() -> Self {
        Body { model: BodyModel::Point, inertia: 0.177, hip_spacing: 0.20, length: 0.53, lock_pitch: false }
    }
}

impl Body {
    /// The default body with `model = "pitching"`.
    pub fn pitching() -> Body {
        Body { model: BodyModel::Pitching, ..Body::default() }
    }

    /// Every field in range (errors name `body.<field>`, the value and the range), and a plant the
    /// pitching stepper supports.
    pub fn validate(&self, cfg: &Config) -> Result<()> {
        check_range("body.inertia", self.inertia, 0.0, 1e6, true, false)?;
        check_range("body.length", self.length, 0.0, 10.0, true, false)?;
        check_range("body.hip_spacing", self.hip_spacing, 0.0, 0.5 * self.length, false, false)?;
        let unsupported = |m: String| Err(SimError::Config(m));
        if cfg.robot.legs_per_tripod != 3.0 {
            return unsupported(format!(
                "robot.legs_per_tripod = {} with body.model = \"pitching\": the pitching body has three legs \
                 per tripod (allowed: 3)",
                cfg.robot.legs_per_tripod
            ));
        }
        if cfg.plant.pd_mode != PdMode::Continuous {
            return unsupported(
                "plant.pd_mode = \"zero_order_hold\" is not supported by the pitching body yet \
                 (allowed: \"continuous\")"
                    .into(),
            );
        }
        if cfg.plant.integrator != Integrator::Dop853 {
            return unsupported(format!(
                "plant.integrator = {:?} is not supported by the pitching body (allowed: \"dop853\")",
                cfg.plant.integrator
            ));
        }
        if cfg.terrain.kind != crate::terrain::TerrainKind::Flat {
            return unsupported(
                "terrain: the pitching body runs on flat ground only (allowed: kind = \"flat\")".into(),
            );
        }
        Ok(())
    }
}

/// Reads a config with a `[body]` table (configs/pitching.toml): the body from `[body]`, the rest as
/// `Config::from_toml_str` reads it (`Config` itself does not know `[body]` yet).
pub fn from_toml_str(s: &str) -> Result<(Config, Body)> {
    let err = |e: &dyn std::fmt::Display| SimError::Config(e.to_string().trim().to_string());
    let mut table: toml::Table = toml::from_str(s).map_err(|e| err(&e))?;
    let body = match table.remove("body") {
        Some(v) => v.try_into::<Body>().map_err(|e| SimError::Config(format!("body: {}", e.to_string().trim())))?,
        None => Body::default(),
    };
    let rest = toml::to_string(&table).map_err(|e| err(&e))?;
    let cfg = Config::from_toml_str(&rest)?;
    if body.model == BodyModel::Pitching {
        body.validate(&cfg)?;
    }
    Ok((cfg, body))
}
