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

/// The previous gyro rate of a [`GyroDifferentiator`], and how many samples were skipped
/// since it arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DifferentiatorState<T> {
    previous: Option<Vector3<T>>,
    gap: u32,
    last: Vector3<T>,
}

impl<T: RealField + Copy> Default for DifferentiatorState<T> {
    fn default() -> Self {
        Self {
            previous: None,
            gap: 0,
            last: Vector3::zeros(),
        }
    }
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
        DifferentiatorState::default()
    }

    /// ω̇ (rad/s²) from the new gyro rate `omega` (rad/s), sampled ΔT after the previous one.
    ///
    /// A rate with a non-finite component is skipped: the state keeps the last good rate,
    /// counts the gap, and the previous output is returned again; the next good rate is
    /// differenced over the whole gap (`(ω_k − ω_j)/((k − j)ΔT)`), so one bad sample neither
    /// poisons the state nor doubles the next estimate.
    #[inline]
    pub fn step(&self, state: &mut DifferentiatorState<T>, omega: &Vector3<T>) -> Vector3<T> {
        if !omega.iter().all(|v| v.is_finite()) {
            state.gap = state.gap.saturating_add(1);
            return state.last;
        }
        let out = match state.previous {
            Some(p) => {
                let span: T = nalgebra::convert(f64::from(state.gap) + 1.0);
                (omega - p) * (self.inv_dt / span)
            }
            None => Vector3::zeros(),
        };
        state.previous = Some(*omega);
        state.gap = 0;
        state.last = out;
        out
    }

    /// Tell the differentiator that a sample was dropped (e.g. because another input of the
    /// same sample was not finite): the next difference spans one more interval.
    #[inline]
    pub fn skip(&self, state: &mut DifferentiatorState<T>) {
        if state.previous.is_some() {
            state.gap = state.gap.saturating_add(1);
        }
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
        let first = d.step(&mut s, &Vector3::new(1.1, 1.0, 1.0));
        assert!((first.x - 1.0).abs() < 1e-9);
        // a NaN sample returns the previous output and is bridged
        let held = d.step(&mut s, &Vector3::new(f64::NAN, 0.0, 0.0));
        assert_eq!(held, first);
        let next = d.step(&mut s, &Vector3::new(1.3, 1.0, 1.0));
        assert!(
            (next.x - 1.0).abs() < 1e-9,
            "differenced over two intervals: {next:?}"
        );
        // an explicit skip bridges too
        d.skip(&mut s);
        let next = d.step(&mut s, &Vector3::new(1.5, 1.0, 1.0));
        assert!((next.x - 1.0).abs() < 1e-9);
    }
}
