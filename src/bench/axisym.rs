//! Benchmarks of the exact axisymmetric engine and the closed-form error table.

use crate::error::{Result, TrimerError};

/// Time per bridge and for a 10,000-bridge look-up table.
pub fn run() -> Result<String> {
    Err(TrimerError::NoSolution("axisym bench not implemented yet".into()))
}

/// Error of each closed form against the exact engine over s, V, theta.
pub fn closed_form_errors() -> Result<String> {
    Err(TrimerError::NoSolution("closed-form error table not implemented yet".into()))
}
