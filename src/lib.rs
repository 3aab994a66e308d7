//! leverarm (crate docs are written in lib.rs; placeholder during scaffolding)
#![forbid(unsafe_code)]

pub mod array;
pub mod budget;
pub mod error;
pub mod kinematics;
pub mod model;
pub mod motion;

pub use error::{LayoutError, Mode, SensorError, SolveError};
pub mod solve;
