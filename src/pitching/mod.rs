//! The pitching (3-DOF) RHex-SLIP plant of issue 25: a rigid body of mass `m` and pitch inertia `I` with
//! the COM at the middle hip, each tripod's three legs at hips `+d, 0, -d` along the body, each leg with
//! its own spring, damper, PD and motor (eqs. 5-10) on its tripod's clock, and its own touchdown and
//! liftoff. The paper's point model is its limit (`Body::lock_pitch`, or `I -> infinity`):
//! tests/pitching.rs holds it to that, to energy conservation in the conservative limit, and to
//! closed-form event times in flight.
//!
//! - `body`: the `[body]` parameters and their reader;
//! - `dynamics`: the legs' forces, Newton-Euler (derived in its doc comment), switching functions;
//! - `plant`: the state, the stepper and the events;
//! - `stride`: strides from one section (tripod 1's middle-leg touchdown) to the next;
//! - `control`: the stride-to-stride linear design (LQR) at a pitching gait;
//! - `periodic`: the stride map's period-1 gaits (Newton) and their eigenvalues;
//! - `report`: the `rhex-gym analyze` record of a gait under the pitching body, its recovery, long run and
//!   traces (`claims`, `attractor`, `render`);
//! - `atlas`: the gait table and the atlas under the pitching body;
//! - `terrain`: the largest step down and up each gait survives (`rhex-gym terrain`), on any `[terrain]`
//!   the plant runs (each leg's foot and both body ends against the ground under them);
//! - `env_plant`: the plant an env steps, the point model's `Sim` or this body (`crate::env`);
//! - `env_inputs`: the env's inputs checked against its body (the pitching body's domain keys);
//! - `invariants`: the checks of a restored pitching state.
//!
//! `[plant] body = "pitching"` and `[body]` select it in a config (`crate::params::BodySpec`); the env
//! (`RobotEnv`, `Batch`, `BatchSim`) runs it, the point-model `Sim` refuses it by name.

pub mod atlas;
mod body;
pub mod control;
mod dynamics;
mod env_inputs;
mod env_plant;
mod invariants;
pub mod library;
pub mod periodic;
mod plant;
pub mod report;
mod stride;
pub mod terrain;

pub use body::{check_supported, from_toml_str, Body, BodyModel};
pub use dynamics::{LegForce, PState, DIM, LEGS, MIDDLE};
pub use env_inputs::{check_env_inputs, check_env_overrides};
pub use env_plant::{EnvCounts, EnvPlant, LegView};
pub use plant::{Contact, Counters, LegEvent, LegEventKind, Pitching, Section, Stop};
pub use stride::{next_stride, run_strides, PitchStride};
