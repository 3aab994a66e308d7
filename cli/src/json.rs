//! JSON output: [`to_json`] (the layout of [`crate::json_format`]) and the helpers that shape
//! library values for it.

use crate::error::CliError;
use nalgebra::Vector3;

/// `Some(x)` when `x` is finite, for JSON (which has no infinity or NaN: `None` → `null`).
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// A 3×3 matrix as an array of rows, for JSON.
pub fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
}

/// A 3-vector as an array, for JSON.
pub fn arr3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// [`crate::json_format::pretty`] with its error as a [`CliError::Compute`]: pretty JSON,
/// arrays of numbers on one line, shortest round-trip numbers. Non-finite numbers become
/// `null` (JSON has none), so map them to `None` first ([`finite`]) when that matters.
///
/// # Errors
/// [`CliError::Compute`] if `value` cannot be serialised.
pub fn to_json<T: serde::Serialize + ?Sized>(value: &T) -> Result<String, CliError> {
    crate::json_format::pretty(value).map_err(CliError::Compute)
}
