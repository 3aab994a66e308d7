//! The baseline: ω̇ by differencing the gyro rate (paper eq. 9–11).

use crate::error::SolveError;
use nalgebra::{RealField, Vector3};

/// First-difference differentiator of the gyro rate (eq. 9): `ω̇_k = (ω_k − ω_{k−1}) / ΔT`.
///
/// With white gyro noise of variance `Q` per sample, the estimate's noise variance is
/// `2Q/ΔT²` (eq. 11, [`crate::budget::differentiation_variance`]): it grows as the sample
/// interval shrinks, which is why the paper solves ω̇ from accelerometers instead.
///
/// Configuration (the interval) is apart from state ([`DifferentiatorState`]); the first
/// sample, having no predecessor, yields zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroDifferentiator<T> {
    inv_dt: T,
    dt: T,
}

/// The previous gyro rate of a [`GyroDifferentiator`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DifferentiatorState<T> {
    previous: Option<Vector3<T>>,
}

impl<T: RealField + Copy> GyroDifferentiator<T> {
    /// A differentiator for sample interval `dt` (s).
    ///
    /// # Errors
    /// [`SolveError::InvalidParameter`] unless `dt` is finite and positive.
    pub fn new(dt: f64) -> Result<Self, SolveError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SolveError::InvalidParameter {
                name: "sample interval dt",
                value: dt,
            });
        }
        Ok(Self {
            inv_dt: nalgebra::convert(1.0 / dt),
            dt: nalgebra::convert(dt),
        })
    }

    /// The sample interval ΔT (s).
    pub fn dt(&self) -> T {
        self.dt
    }

    /// A fresh state (no previous sample).
    pub fn init(&self) -> DifferentiatorState<T> {
        DifferentiatorState { previous: None }
    }

    /// ω̇ (rad/s²) from the new gyro rate `omega` (rad/s). A non-finite rate does not replace
    /// the stored one, so one bad sample cannot poison the next; its own output is not finite.
    #[inline]
    pub fn step(&self, state: &mut DifferentiatorState<T>, omega: &Vector3<T>) -> Vector3<T> {
        let out = match state.previous {
            Some(p) => (omega - p) * self.inv_dt,
            None => Vector3::zeros(),
        };
        if omega.iter().all(|v| v.is_finite()) {
            state.previous = Some(*omega);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differentiates_a_ramp_exactly() {
        let d = GyroDifferentiator::<f64>::new(0.01).unwrap();
        let mut s = d.init();
        let alpha = Vector3::new(0.1, -0.2, 0.3);
        assert_eq!(d.step(&mut s, &Vector3::zeros()), Vector3::zeros());
        for k in 1..10 {
            let w = alpha * (k as f64 * 0.01);
            assert!((d.step(&mut s, &w) - alpha).norm() < 1e-12);
        }
    }

    #[test]
    fn rejects_bad_interval_and_survives_nan() {
        for bad in [0.0, -1.0, f64::NAN] {
            assert!(GyroDifferentiator::<f64>::new(bad).is_err());
        }
        let d = GyroDifferentiator::<f64>::new(0.1).unwrap();
        let mut s = d.init();
        d.step(&mut s, &Vector3::new(1.0, 1.0, 1.0));
        assert!(
            !d.step(&mut s, &Vector3::new(f64::NAN, 0.0, 0.0))
                .x
                .is_finite()
        );
        let next = d.step(&mut s, &Vector3::new(1.1, 1.0, 1.0));
        assert!((next.x - 1.0).abs() < 1e-9);
    }
}
