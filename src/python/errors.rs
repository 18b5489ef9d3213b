//! The exception tree: `RhexError`, with `ConfigError`, `ActionError` and `IntegrationError` below it.
//! Their module is the importable `rhex_gym._rhex` (not `_rhex`), so pickle finds them again and an error
//! raised in a Ray worker arrives as the same `rhex_gym.ConfigError` class.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyRuntimeError};
use pyo3::PyErr;

use crate::error::SimError;

create_exception!(rhex_gym._rhex, RhexError, PyException, "Root of every error raised by rhex-gym's core.");
create_exception!(
    rhex_gym._rhex,
    ConfigError,
    RhexError,
    "A configuration value is unknown, of the wrong type or out of range."
);
create_exception!(rhex_gym._rhex, ActionError, RhexError, "An action is malformed or outside its allowed range.");
create_exception!(rhex_gym._rhex, IntegrationError, RhexError, "The simulation could not continue.");

pub fn to_py(e: SimError) -> PyErr {
    match e {
        SimError::Config(m) => ConfigError::new_err(m),
        SimError::Action(m) => ActionError::new_err(m),
        SimError::Integration(m) => IntegrationError::new_err(m),
    }
}

/// A failure inside the binding that no input causes (a value that does not serialise): a
/// `RuntimeError`, not one of the tree's user errors.
pub fn internal(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(format!("rhex_gym internal error: {e}"))
}
