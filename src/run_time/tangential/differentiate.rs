//! The baseline: ω̇ by differencing the gyro rate (paper eq. 9–11).

use crate::error::{ParameterError, Requirement};
use crate::process::Process;
use nalgebra::{RealField, Vector3};

/// First-difference differentiator of the gyro rate (eq. 9): `ω̇_k = (ω_k − ω_{k−1}) / ΔT`.
///
/// With white gyro noise of variance `Q` per sample, the estimate's noise variance is
/// `2Q/ΔT²` (eq. 11, `budget::differentiation_variance`): it grows as the sample interval
/// shrinks, which is why the paper solves ω̇ from accelerometers instead.
///
/// A [`Process`] from the gyro rate (rad/s) to `Option<ω̇>` (rad/s²): the first sample has
/// no predecessor and gives `None` (not a made-up zero); a dropped sample
/// ([`Process::skip`]) is bridged, the next difference spanning the whole gap,
/// `(ω_k − ω_j) / ((k − j) ΔT)`, so one bad sample neither poisons the state nor doubles the
/// next estimate.
///
/// ```
/// use leverarm::process::Process;
/// use leverarm::tangential::GyroDifferentiator;
/// use nalgebra::Vector3;
///
/// let d = GyroDifferentiator::<f64>::new(0.01)?;
/// let mut s = d.init();
/// assert_eq!(d.step(&mut s, Vector3::zeros()), None); // nothing to difference yet
/// let wd = d.step(&mut s, Vector3::new(0.01, 0.0, 0.0)).unwrap();
/// assert!((wd.x - 1.0).abs() < 1e-12);
/// # Ok::<(), leverarm::error::ParameterError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroDifferentiator<T> {
    inv_dt: T,
    dt: T,
}

/// The previous gyro rate of a [`GyroDifferentiator`], and how many samples were dropped
/// since it arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DifferentiatorState<T: RealField + Copy> {
    previous: Option<Vector3<T>>,
    gap: u32,
}

impl<T: RealField + Copy> Default for DifferentiatorState<T> {
    fn default() -> Self {
        Self {
            previous: None,
            gap: 0,
        }
    }
}

impl<T: RealField + Copy> DifferentiatorState<T> {
    /// The last rate differenced from, `None` before the first sample. Body frame.
    pub fn previous(&self) -> Option<Vector3<T>> {
        self.previous
    }
}

impl<T: RealField + Copy> GyroDifferentiator<T> {
    /// A differentiator for sample interval `dt` (s).
    ///
    /// # Errors
    /// A [`ParameterError`] (`dt`) unless `dt` is finite and positive.
    pub fn new(dt: f64) -> Result<Self, ParameterError> {
        Requirement::Positive.check("dt", dt)?;
        Ok(Self {
            inv_dt: nalgebra::convert(1.0 / dt),
            dt: nalgebra::convert(dt),
        })
    }

    /// The sample interval ΔT (s).
    pub fn dt(&self) -> T {
        self.dt
    }
}

impl<T: RealField + Copy> Process for GyroDifferentiator<T> {
    type Input<'a> = Vector3<T>;
    type Output = Option<Vector3<T>>;
    type State = DifferentiatorState<T>;

    fn init(&self) -> DifferentiatorState<T> {
        DifferentiatorState::default()
    }

    /// ω̇ (rad/s²) from the new gyro rate `omega` (rad/s), sampled ΔT after the previous one
    /// (plus the dropped ones); `None` for the first sample.
    #[inline]
    fn step(&self, state: &mut DifferentiatorState<T>, omega: Vector3<T>) -> Option<Vector3<T>> {
        let out = state.previous.map(|p| {
            if state.gap == 0 {
                (omega - p) * self.inv_dt
            } else {
                let span: T = nalgebra::convert(f64::from(state.gap) + 1.0);
                (omega - p) * (self.inv_dt / span)
            }
        });
        state.previous = Some(omega);
        state.gap = 0;
        out
    }

    /// A sample was dropped: the next difference spans one more interval.
    #[inline]
    fn skip(&self, state: &mut DifferentiatorState<T>) {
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
        assert_eq!(d.step(&mut s, Vector3::zeros()), None);
        for k in 1..10 {
            let w = alpha * (k as f64 * 0.01);
            assert!((d.step(&mut s, w).unwrap() - alpha).norm() < 1e-12);
        }
    }

    #[test]
    fn rejects_bad_interval_and_bridges_drops() {
        for bad in [0.0, -1.0, f64::NAN] {
            assert_eq!(GyroDifferentiator::<f64>::new(bad).unwrap_err().field, "dt");
        }
        let d = GyroDifferentiator::<f64>::new(0.1).unwrap();
        let mut s = d.init();
        // a drop before the first sample changes nothing
        d.skip(&mut s);
        assert_eq!(d.step(&mut s, Vector3::new(1.0, 1.0, 1.0)), None);
        let first = d.step(&mut s, Vector3::new(1.1, 1.0, 1.0)).unwrap();
        assert!((first.x - 1.0).abs() < 1e-9);
        d.skip(&mut s);
        let next = d.step(&mut s, Vector3::new(1.3, 1.0, 1.0)).unwrap();
        assert!(
            (next.x - 1.0).abs() < 1e-9,
            "differenced over two intervals: {next:?}"
        );
    }
}
