//! Error types: one `#[non_exhaustive]` enum per concern.
//!
//! Sensors are named in messages by their reading's column name, `a1` … `aN` (1-based, the
//! paper's numbering and the CLI's CSV columns); the `index` fields are 0-based.

use core::fmt;

/// Display helper: the 1-based column name `a{index+1}` of a 0-based sensor index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SensorName(pub usize);

impl fmt::Display for SensorName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a{}", self.0 + 1)
    }
}

/// What is wrong with one accelerometer's description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SensorError {
    /// A position component is NaN or infinite.
    #[error("position has a non-finite component")]
    NonFinitePosition,
    /// A sensing-axis component is NaN or infinite.
    #[error("sensing axis has a non-finite component")]
    NonFiniteAxis,
    /// The sensing axis is too short to normalise.
    #[error("sensing axis has zero length (norm {norm:e})")]
    ZeroAxis {
        /// The norm that was found.
        norm: f64,
    },
    /// The noise standard deviation is negative, NaN or infinite.
    #[error("noise_std must be finite and non-negative, got {value}")]
    InvalidNoise {
        /// The value that was given, m/s².
        value: f64,
    },
}

/// A layout of accelerometers could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LayoutError {
    /// The layout has no accelerometers.
    #[error("layout has no accelerometers")]
    Empty,
    /// One accelerometer is invalid.
    #[error("sensor {}: {error}", SensorName(*index))]
    Sensor {
        /// 0-based index of the sensor at fault.
        index: usize,
        /// What is wrong with it.
        #[source]
        error: SensorError,
    },
    /// Two accelerometers share a position and a sensing axis, so they measure the same thing.
    #[error(
        "sensors {} and {} have the same position and sensing axis",
        SensorName(*first),
        SensorName(*second)
    )]
    Duplicate {
        /// 0-based index of the first of the pair.
        first: usize,
        /// 0-based index of the second of the pair.
        second: usize,
    },
    /// A preset's size parameter (the inner lever arm `l`, m) is not finite and positive.
    #[error("{name} must be finite and positive, got {value}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// The value that was given.
        value: f64,
    },
}

/// Which solution an estimator computes (DESIGN.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Mode {
    /// Accelerometers only: the specific force and the centripetal terms are nuisance
    /// parameters projected out; only ω̇ is estimated.
    GyroFree,
    /// The gyro's ω removes the centripetal terms; `[f; ω̇]` is estimated by weighted least
    /// squares.
    GyroAided,
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(match self {
            Mode::GyroFree => "gyro-free",
            Mode::GyroAided => "gyro-aided",
        })
    }
}

/// An angular-acceleration estimator could not be designed, or a sample does not fit it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError {
    /// The layout itself is invalid.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// A sensor's noise standard deviation (m/s²) cannot be used as a weight.
    #[error("sensor {}: noise std must be finite and positive for weighting, got {value}", SensorName(*index))]
    InvalidNoise {
        /// 0-based index of the sensor at fault.
        index: usize,
        /// The value found.
        value: f64,
    },
    /// The noise model has a different number of entries than the layout has sensors.
    #[error("noise model has {got} entries but the layout has {expected} sensors")]
    NoiseCount {
        /// Sensors in the layout.
        expected: usize,
        /// Entries in the noise model.
        got: usize,
    },
    /// The rank tolerance is not a finite number in (0, 1).
    #[error("rank tolerance must be finite and in (0, 1), got {value}")]
    InvalidTolerance {
        /// The value given.
        value: f64,
    },
    /// The layout cannot give the estimate of this mode: some direction of ω̇ is not
    /// observable, or (gyro-aided) of f, or `[F T]` is short of rank 6 jointly. Carries the
    /// [`Observability`](crate::solve::Observability) that [`Design::analyse`] reports for
    /// the same inputs (boxed to keep the error small).
    ///
    /// [`Design::analyse`]: crate::solve::Design::analyse
    #[error("{}", not_identifiable_message(observability))]
    NotIdentifiable {
        /// Every rank decided, the observable directions and the mode.
        observability: Box<crate::solve::Observability>,
    },
    /// A numerical factorisation failed (did not converge, or gave a singular or non-finite
    /// factor), naming which.
    #[error("numerical factorisation failed: {stage}")]
    Factorization {
        /// The matrix and factorisation at fault, e.g. `"QR of the whitened regressor"`.
        stage: &'static str,
    },
    /// A parameter is out of its domain (e.g. a sample interval that is not positive).
    #[error("{name} is invalid: {value}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A batch slice has the wrong length.
    #[error("batch {field}: expected length {expected}, got {got}")]
    BatchShape {
        /// The slice at fault.
        field: &'static str,
        /// The length that would fit.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A sample has the wrong number of accelerometer readings.
    #[error("sample has {got} accelerometer readings but the estimator expects {expected}")]
    ReadingCount {
        /// Readings the estimator expects (sensors in its layout).
        expected: usize,
        /// Readings given.
        got: usize,
    },
}

/// The message of [`SolveError::NotIdentifiable`]: which part is not identifiable (ω̇, f, or
/// the joint `[F T]`), with the observable ranks.
fn not_identifiable_message(o: &crate::solve::Observability) -> String {
    let mode = o.mode;
    if o.observable_rank < 3 {
        let hint = if mode == Mode::GyroFree {
            " (try gyro-aided mode)"
        } else {
            ""
        };
        format!(
            "angular acceleration is not identifiable {mode}: only {} of 3 directions are \
             observable{hint}",
            o.observable_rank
        )
    } else if mode == Mode::GyroAided && o.force_rank < 3 {
        format!(
            "specific force is not identifiable gyro-aided: the sensing axes span only {} of 3 \
             directions once ω̇ is accounted for (all 3 directions of ω̇ are observable)",
            o.force_rank
        )
    } else {
        format!(
            "angular acceleration and specific force are not jointly identifiable {mode}: [F T] \
             has rank {} of 6 to the tolerance {:e}, although all 3 directions of ω̇ and of f \
             are observable one at a time",
            o.design_rank, o.rank_tolerance
        )
    }
}
