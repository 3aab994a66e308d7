//! The calibration of a real accelerometer array with the `leverarm` library: the MIMU4444
//! board's logs (eight MPU-9150 chips, 24 accelerometer axes and 8 gyro triads at 62.5 Hz)
//! read from their binary format ([`reader`]), written as the `leverarm calibrate` command's
//! CSV and nominal layout, calibrated, cross-validated and diagnosed (`mimu4444/README.md`,
//! `docs/calibration.md`). A research artefact of the workspace, not published.

#![forbid(unsafe_code)]

pub mod board;
pub mod convert;
pub mod diagnosis;
mod error;
pub mod evaluate;
pub mod logs;
pub mod reader;
pub mod report;
pub mod run;

pub use error::MimuError;
pub use run::{RunOptions, run};
