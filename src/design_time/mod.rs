//! Design time (feature `design`): what is computed once on the desktop, in `f64`, with faer
//! where it factors, allocating as it likes — estimator design, error budgets, the
//! calibration of an array from its own data, the placement of sensors, the analysis of the
//! rectification residuals and the threshold.

pub mod budget;
pub mod calibration;
pub mod design;
pub mod placement;
pub mod rectification;
