//! Self-calibration of an accelerometer array (with or without gyros) from its own data
//! (feature `design`; `docs/calibration.md`).
//!
//! The nominal geometry is never exactly true: each accelerometer `i` reads
//!
//! ```text
//! y_i = s_i u_iᵀ (f + ω̇ × r_i + ω × (ω × r_i)) + b_i + ε_i
//! ```
//!
//! with its own position `r_i`, unit axis `u_i`, scale `s_i` and bias `b_i` (each axis of a
//! triad is its own sensor), and each gyro triad `j` reads `g_j = G_j ω + c_j + η_j` in its
//! chip's axes. [`calibrate`] finds all of them at once by maximum likelihood from a log
//! that holds the array still in several orientations and then turns it briskly: the
//! per-sample `(f, ω̇, ω)` are nuisances, eliminated exactly at every step (the Schur
//! complement of bundle adjustment), so the cost is linear in the number of samples. It
//! reports every parameter with its Cramér–Rao σ, the exact gauges (the common translation
//! of the positions, the rotation of the frame, the scale between positions and gyro
//! gains) and how each was fixed, the directions the data cannot determine (held at their
//! nominal values, in words), and which motion would determine the weak ones better.
//!
//! ```no_run
//! use leverarm::array::Layout;
//! use leverarm::calibration::{CalibrationLog, CalibrationOptions, calibrate};
//! # fn get() -> (Layout, CalibrationLog) { unimplemented!() }
//! let (nominal, log) = get(); // a layout with its gyros, and a log of its readings
//! let cal = calibrate(&nominal, &log, &CalibrationOptions::default(), &mut |_| true)?;
//! for (i, a) in cal.layout.sensors().iter().enumerate() {
//!     let sigma = a.uncertainty().map(|u| u.position_std);
//!     println!("a{}: {:?} ± {:?} m", i + 1, a.position(), sigma);
//! }
//! # Ok::<(), leverarm::calibration::CalibrationError>(())
//! ```

mod assess;
mod calibrate;
mod closure;
mod covariance;
mod error;
mod forward;
mod init;
mod log;
mod nominal;
mod normal;
mod params;
mod problem;
mod report;
mod residuals;
mod rest;
mod solver;
mod subspace;
mod sufficiency;

pub use assess::{Assessment, assess};
pub use calibrate::{CalibrationOptions, EXCITING_RATE, STANDARD_GRAVITY, calibrate};
pub use error::CalibrationError;
pub use log::CalibrationLog;
pub use report::{
    Calibration, CalibrationReport, Closure, Finding, Gauge, HeldDirection, Noise, Residuals,
    SampleCounts,
};
pub use rest::{RestDetection, RestIntervals, RestSummary};
pub use solver::Stage;
pub use subspace::Tolerances;
