//! rhex-gym core: the RHex-SLIP model of Seipel, Lin & Holmes as a hybrid simulator.
//!
//! Pure Rust; the Python binding lives in `python` behind the `python` feature.

// Index loops over the two tripods read like the paper's j = 1, 2.
#![allow(clippy::needless_range_loop)]

pub mod clock;
pub mod error;
pub mod integrator;
pub mod leg;
pub mod ode;
pub mod params;
pub mod pitching;
pub mod schema;
pub mod sim;
pub mod stride;
pub mod terrain;
pub mod tiers;

pub use error::{Result, SimError};
pub use params::{Config, Gait};
pub use sim::Sim;
pub mod batch;
pub mod env;
pub mod gaits;
pub mod records;
pub mod restore;
pub mod spaces;
pub mod task;

#[cfg(feature = "alloc-count")]
pub mod alloc_count;
pub mod analysis;
#[cfg(feature = "python")]
mod python;
