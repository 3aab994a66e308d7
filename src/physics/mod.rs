//! What every layer shares: the lever-arm physics, the sensors and their layouts, the
//! measurement model, and the angular motions of the paper (no_std; the heap-backed layouts
//! and regressors with `std`).

pub mod array;
pub mod kinematics;
pub mod model;
pub mod motion;
