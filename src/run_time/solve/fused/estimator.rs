//! The fused estimator, one type for every sensor and triad count ([`Count`]).

use super::kernel::{FusedCore, Gyro, solve};
use super::{FusedEstimate, FusedInput, FusedSolver, FusedState, GyroModel, PROJECTOR_ROWS};
use crate::error::ShapeError;
use crate::process::Process;
use crate::solve::{AngularAccelSolver, Count, Mode};
#[cfg(feature = "std")]
use nalgebra::Dyn;
use nalgebra::{Const, RealField, SMatrix, Vector3};
use simba::scalar::SupersetOf;

/// The fused estimator of `N` accelerometers and `G` gyro triads (counts as types,
/// [`Count`]): the run-time product of a [`FusedDesign`](crate::design::FusedDesign).
/// Applying it ([`FusedEstimator::estimate`], [`FusedSolver::estimate`], or
/// [`Process::step`] with a [`FusedState`]) is allocation-free and infallible on finite
/// input; [`Self::cast`] gives the `f32` form, [`Self::to_fixed`] the heap-free one, with the
/// same bits.
pub struct FusedEstimator<T: RealField + Copy, N: Count, G: Count> {
    /// 12 scalars per sensor (a column of the 12 × N projector).
    projector: N::List<[T; PROJECTOR_ROWS]>,
    core: FusedCore<T>,
    gyros: G::List<GyroModel<T>>,
}

/// The fused estimator of `N` accelerometers and `G` triads known at compile time: `Copy`, no
/// heap, usable in a `#![no_std]` build.
pub type FixedFusedEstimator<T, const N: usize, const G: usize> =
    FusedEstimator<T, Const<N>, Const<G>>;

/// The fused estimator of any sensor and triad count, on the heap (feature `std`): what a
/// design makes.
#[cfg(feature = "std")]
pub type DynFusedEstimator<T> = FusedEstimator<T, Dyn, Dyn>;

impl<T: RealField + Copy, N: Count, G: Count> Clone for FusedEstimator<T, N, G> {
    fn clone(&self) -> Self {
        Self {
            projector: self.projector.clone(),
            core: self.core,
            gyros: self.gyros.clone(),
        }
    }
}

impl<T: RealField + Copy, const N: usize, const G: usize> Copy for FixedFusedEstimator<T, N, G> {}

impl<T: RealField + Copy, N: Count, G: Count> PartialEq for FusedEstimator<T, N, G> {
    fn eq(&self, other: &Self) -> bool {
        self.projector == other.projector && self.core == other.core && self.gyros == other.gyros
    }
}

impl<T: RealField + Copy, N: Count, G: Count> core::fmt::Debug for FusedEstimator<T, N, G> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("FusedEstimator")
            .field("projector", &self.projector)
            .field("core", &self.core)
            .field("gyros", &self.gyros)
            .finish()
    }
}

impl<T: RealField + Copy, N: Count, G: Count> FusedEstimator<T, N, G> {
    /// The estimator from its parts (the design builds it): `projector` 12 scalars per
    /// sensor.
    ///
    /// # Errors
    /// A [`ShapeError`] when the projector is empty, not 12 per sensor, or has another count
    /// than `N` (or the gyros than `G`); a
    /// [`ParameterError`](crate::error::ParameterError) naming a non-finite entry.
    #[cfg(feature = "design")]
    pub(crate) fn from_parts(
        projector: &[T],
        core: FusedCore<T>,
        gyros: &[GyroModel<T>],
    ) -> Result<Self, crate::solve::EstimatorError> {
        use crate::error::Requirement;
        use crate::stream::to_f64;
        if projector.is_empty() || !projector.len().is_multiple_of(PROJECTOR_ROWS) {
            return Err(ShapeError::new("projector", PROJECTOR_ROWS, projector.len()).into());
        }
        let finite = |field: &'static str, it: &mut dyn Iterator<Item = &T>| {
            Requirement::Finite.check_all(field, it.map(|v| to_f64(*v)))
        };
        finite("projector", &mut projector.iter())?;
        finite("centripetal", &mut core.centripetal.iter())?;
        finite("reduced", &mut core.reduced.iter())?;
        if let Some(ri) = &core.reduced_inverse {
            finite("reduced_inverse", &mut ri.iter())?;
        }
        for g in gyros {
            finite(
                "gyro information",
                &mut g.information.iter().flat_map(|m| m.iter()),
            )?;
            finite("gyro mix", &mut g.mix.iter())?;
        }
        let n = projector.len() / PROJECTOR_ROWS;
        let column = |i: usize| core::array::from_fn(|r| projector[i * PROJECTOR_ROWS + r]);
        Ok(Self {
            projector: N::list(n, column).ok_or(ShapeError::new("sensors", n, n))?,
            core,
            gyros: G::list(gyros.len(), |k| gyros[k]).ok_or(ShapeError::new(
                "gyros",
                gyros.len(),
                gyros.len(),
            ))?,
        })
    }

    /// Number of accelerometer readings per sample.
    #[inline]
    pub fn sensors(&self) -> usize {
        self.projector.as_ref().len()
    }

    /// Number of gyro triads.
    #[inline]
    pub fn gyros(&self) -> usize {
        self.gyros.as_ref().len()
    }

    /// The gyro triads' run-time models.
    pub fn gyro_models(&self) -> &[GyroModel<T>] {
        self.gyros.as_ref()
    }

    /// The Gauss–Newton iteration cap.
    pub fn max_iterations(&self) -> u32 {
        self.core.max_iterations
    }

    /// The reduced centripetal regressor `R` (6 × 6, rows beyond the reduced rank zero),
    /// in units of σ₀ (`s = R w(ω) + e`, `Cov e = σ₀² I`; module docs).
    pub fn reduced_regressor(&self) -> &SMatrix<T, 6, 6> {
        &self.core.reduced
    }

    /// σ₀, the smallest accelerometer noise std (m/s²), the unit of the scaled cost.
    pub fn sigma0(&self) -> T {
        self.core.sigma0
    }

    /// Whether the array alone gives a starting point (the reduced rank is 6): the
    /// gyro-free linear solution `ŵ = R⁻¹ s`.
    pub fn has_linear_start(&self) -> bool {
        self.core.reduced_inverse.is_some()
    }

    /// The estimate of one sample (see [`FusedSolver::estimate`]): `readings` `&[T; N]` and
    /// `gyro` `&[Vector3<T>; G]` for fixed counts, whose lengths the compiler checks, slices
    /// for `Dyn`.
    ///
    /// # Panics
    /// `Dyn` only: when a slice has the wrong length.
    #[inline]
    pub fn estimate(
        &self,
        readings: &N::Slice<T>,
        gyro: &G::Slice<Vector3<T>>,
        previous: Option<&Vector3<T>>,
    ) -> FusedEstimate<T> {
        self.solve_with(readings.as_ref(), Gyro::PerTriad(gyro.as_ref()), previous)
    }

    /// The kernel on this estimator's matrices.
    #[inline(always)]
    fn solve_with(
        &self,
        readings: &[T],
        gyro: Gyro<'_, T>,
        previous: Option<&Vector3<T>>,
    ) -> FusedEstimate<T> {
        solve(
            &self.core,
            self.projector.as_ref().as_flattened(),
            self.gyros.as_ref(),
            readings,
            gyro,
            previous,
        )
    }

    /// [`FusedSolver::estimate`] with the lengths checked.
    ///
    /// # Errors
    /// A [`ShapeError`] naming `readings` or `gyro`.
    pub fn try_estimate(
        &self,
        readings: &[T],
        gyro: &[Vector3<T>],
        previous: Option<&Vector3<T>>,
    ) -> Result<FusedEstimate<T>, ShapeError> {
        ShapeError::check("readings", self.sensors(), readings.len())?;
        ShapeError::check("gyro (one per triad)", self.gyros(), gyro.len())?;
        Ok(FusedSolver::estimate(self, readings, gyro, previous))
    }

    /// The same estimator in another scalar type (e.g. `f32` for a microcontroller).
    pub fn cast<U: RealField + Copy + SupersetOf<T>>(&self) -> FusedEstimator<U, N, G> {
        FusedEstimator {
            projector: N::map(&self.projector, |c| c.map(nalgebra::convert)),
            core: self.core.cast(),
            gyros: G::map(&self.gyros, |g| g.cast()),
        }
    }

    /// The heap-free form of `K` sensors and `H` triads, for firmware; its outputs are
    /// bit-identical to this estimator's.
    ///
    /// # Errors
    /// A [`ShapeError`] naming `sensors` or `gyros` when the counts differ.
    pub fn to_fixed<const K: usize, const H: usize>(
        &self,
    ) -> Result<FixedFusedEstimator<T, K, H>, ShapeError> {
        self.with_counts()
    }

    /// The same estimator with the counts `M` and `H`.
    fn with_counts<M: Count, H: Count>(&self) -> Result<FusedEstimator<T, M, H>, ShapeError> {
        let (n, g) = (self.sensors(), self.gyros());
        let (p, m) = (self.projector.as_ref(), self.gyros.as_ref());
        let fixed = |c: Option<usize>| c.unwrap_or(n);
        Ok(FusedEstimator {
            projector: M::list(n, |i| p[i]).ok_or(ShapeError::new(
                "sensors",
                fixed(M::FIXED),
                n,
            ))?,
            core: self.core,
            gyros: H::list(g, |k| m[k]).ok_or(ShapeError::new(
                "gyros",
                H::FIXED.unwrap_or(g),
                g,
            ))?,
        })
    }
}

impl<T: RealField + Copy, N: Count, G: Count> FusedSolver for FusedEstimator<T, N, G> {
    type Scalar = T;
    fn sensors(&self) -> usize {
        FusedEstimator::sensors(self)
    }
    fn gyros(&self) -> usize {
        FusedEstimator::gyros(self)
    }
    #[inline]
    fn estimate(
        &self,
        readings: &[T],
        gyro: &[Vector3<T>],
        previous: Option<&Vector3<T>>,
    ) -> FusedEstimate<T> {
        self.solve_with(readings, Gyro::PerTriad(gyro), previous)
    }
}

impl<T: RealField + Copy, N: Count, G: Count> Process for FusedEstimator<T, N, G> {
    type Input<'a> = FusedInput<'a, T>;
    type Output = FusedEstimate<T>;
    type State = FusedState<T>;
    fn init(&self) -> FusedState<T> {
        FusedState::default()
    }
    /// # Panics
    /// When a slice of `input` has the wrong length.
    #[inline]
    fn step(&self, state: &mut FusedState<T>, input: FusedInput<'_, T>) -> FusedEstimate<T> {
        let e = FusedSolver::estimate(self, input.readings, input.gyro, state.previous());
        state.record(&e);
        e
    }
}

/// ω̇ of the fused estimate for the [`AngularAccelSolver`] interface: `omega` is taken as the
/// reading of every gyro triad (ignored gyro-free), no previous estimate. The mode says
/// whether the gyro reading is used: [`Mode::GyroAided`] with a triad, [`Mode::GyroFree`]
/// without.
impl<T: RealField + Copy, N: Count, G: Count> AngularAccelSolver for FusedEstimator<T, N, G> {
    type Scalar = T;
    fn sensors(&self) -> usize {
        FusedEstimator::sensors(self)
    }
    fn mode(&self) -> Mode {
        if self.gyros() == 0 {
            Mode::GyroFree
        } else {
            Mode::GyroAided
        }
    }
    /// # Panics
    /// When `readings.len()` differs from the sensor count.
    fn solve(&self, readings: &[T], omega: &Vector3<T>) -> Vector3<T> {
        self.solve_with(readings, Gyro::Same(omega), None)
            .angular_acceleration
    }
}
