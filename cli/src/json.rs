//! JSON output: the helpers that shape library values for [`leverarm_tools::json::pretty`]
//! (the workspace's JSON layout).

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
