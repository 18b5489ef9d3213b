//! The one error type of the core. The Python binding maps each variant to its own exception.

use thiserror::Error;

#[derive(Debug, Clone, Error, PartialEq)]
pub enum SimError {
    /// A configuration or parameter value outside its allowed range, or an unknown key.
    #[error("config error: {0}")]
    Config(String),
    /// A bad action (clock parameters for one stride).
    #[error("action error: {0}")]
    Action(String),
    /// The integration could not continue (non-finite state, event storm, fall).
    #[error("integration error: {0}")]
    Integration(String),
}

pub type Result<T> = std::result::Result<T, SimError>;

/// Checks `lo <= value <= hi` (with open ends where asked) and names the field in the error.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64, open_lo: bool, open_hi: bool) -> Result<()> {
    let ok_lo = if open_lo { value > lo } else { value >= lo };
    let ok_hi = if open_hi { value < hi } else { value <= hi };
    if value.is_finite() && ok_lo && ok_hi {
        return Ok(());
    }
    let l = if open_lo { "(" } else { "[" };
    let h = if open_hi { ")" } else { "]" };
    let (v, lo, hi) = (readable(value), readable(lo), readable(hi));
    Err(SimError::Config(format!("{field} = {v} is outside the allowed range {l}{lo}, {hi}{h}")))
}

/// A number as a message shows it: exponent form where the plain one runs to many digits (1e300, 1e-14).
pub fn readable(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-5..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
