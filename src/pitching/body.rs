//! The pitching plant's body: `[plant] body = "pitching"` selects it and `[body]` holds its parameters
//! (`crate::params::{BodyModel, BodySpec}`; values and sources: configs/pitching.toml, docs/PITCHING.md).
//! Here: which of the point model's plant options the pitching stepper supports, and a reader. Every
//! `[terrain]` profile is supported: each leg's foot and both body ends are measured against the
//! ground under them (`pitching::dynamics`, docs/PITCHING.md "The pitching body on uneven ground").

use crate::error::{Result, SimError};
pub use crate::params::{BodyModel, BodySpec as Body};
use crate::params::{Config, Integrator, PdMode};

impl Body {
    /// The default pitching body (configs/pitching.toml's values).
    pub fn pitching() -> Body {
        Body::default()
    }
}

/// The plant options the pitching stepper runs; anything else is refused by name with what is allowed.
pub fn check_supported(cfg: &Config) -> Result<()> {
    let unsupported = |m: String| Err(SimError::Config(m));
    if cfg.robot.legs_per_tripod != 3.0 {
        return unsupported(format!(
            "robot.legs_per_tripod = {} with plant.body = \"pitching\": the pitching body has three legs \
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
            cfg.plant.integrator.name()
        ));
    }
    Ok(())
}

/// A config and its body (configs/pitching.toml): `Config::from_toml_str`, with the pitching plant's
/// support checked when `plant.body = "pitching"`.
pub fn from_toml_str(s: &str) -> Result<(Config, Body)> {
    let cfg = Config::from_toml_str(s)?;
    if cfg.plant.body == BodyModel::Pitching {
        check_supported(&cfg)?;
    }
    let body = cfg.body;
    Ok((cfg, body))
}
