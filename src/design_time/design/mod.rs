//! Estimator design (feature `design`): from a layout and its noise, once, in `f64` with faer,
//! the identifiability and conditioning of ω̇ ([`Observability`]) and the gains of the
//! run-time estimators: the weighted-least-squares [`Design`] of either [`Mode`] and its
//! [`Estimator`], the fused maximum-likelihood [`FusedDesign`] and its
//! [`FusedEstimator`] (`docs/model.md`, `docs/fused.md`).
//!
//! [`Mode`]: crate::solve::Mode
//! [`Estimator`]: crate::solve::Estimator
//! [`FusedEstimator`]: crate::solve::FusedEstimator

mod fused;
mod linear;
mod noise;

pub(crate) use fused::subset_information;
pub use fused::{FusedDesign, FusedObservability, FusedOptions, GyroTriad};
pub use linear::{Design, DesignOptions, Observability};
pub use noise::AccelNoise;

#[cfg(test)]
mod tests;
