//! Error types.
//!
//! Two small structs carry every run-time error, and one `#[non_exhaustive]` enum per
//! design-time concern wraps them:
//!
//! * [`ParameterError`]: a value outside its domain, as `(field, requirement, value)`
//!   ("`time_constant` must be finite and positive, got -2"), the one shape for a bad
//!   parameter everywhere in the crate (filters, strategies, sources, the compensator, presets,
//!   closed forms, the simulator);
//! * [`ShapeError`]: a slice or count that does not fit ("`readings`: expected 6, got 5");
//! * [`LayoutError`]: an accelerometer layout is invalid (a sensor is named `a1` … `aN`);
//! * `SolveError` (feature `design`, in [`crate::solve`]): an estimator cannot be designed.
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

/// A member of a layout, named as in its files and columns: accelerometer `a1` … or gyro
/// triad `g1` ….
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LayoutMember {
    /// Accelerometer, 0-based.
    Accelerometer(usize),
    /// Gyro triad, 0-based.
    Gyro(usize),
}

impl fmt::Display for LayoutMember {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LayoutMember::Accelerometer(i) => write!(f, "sensor {}", SensorName(*i)),
            LayoutMember::Gyro(j) => write!(f, "gyro g{}", j + 1),
        }
    }
}

/// What a parameter must satisfy (the middle of a [`ParameterError`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Requirement {
    /// Not NaN, not infinite.
    Finite,
    /// Finite and `> 0`.
    Positive,
    /// Finite and `≥ 0`.
    NonNegative,
    /// Finite and `|x| ≤ bound` (a physical range, e.g. a lever arm of at most 1 km).
    MagnitudeAtMost(f64),
    /// Finite and `≥ min`.
    AtLeast(f64),
    /// Finite and in the half-open interval `[min, max)`.
    InRange {
        /// Smallest allowed value.
        min: f64,
        /// Allowed values are below this.
        max: f64,
    },
    /// Finite and in the open interval `(min, max)`.
    Between {
        /// Allowed values are above this.
        min: f64,
        /// Allowed values are below this.
        max: f64,
    },
    /// Finite and in the closed interval `[min, max]`.
    Within {
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// An integer in `min..=max`.
    IntegerIn {
        /// Smallest allowed value.
        min: u64,
        /// Largest allowed value.
        max: u64,
    },
    /// A vector whose length (before normalisation) is at least this.
    LengthAtLeast(f64),
    /// Exactly zero (e.g. the centripetal gains of a gyro-free estimator).
    Zero,
}

impl fmt::Display for Requirement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = Readable;
        match *self {
            Requirement::Finite => f.write_str("must be finite"),
            Requirement::Positive => f.write_str("must be finite and positive"),
            Requirement::NonNegative => f.write_str("must be finite and non-negative"),
            Requirement::MagnitudeAtMost(b) => {
                write!(f, "must be finite with magnitude at most {}", r(b))
            }
            Requirement::AtLeast(min) => write!(f, "must be finite and at least {}", r(min)),
            Requirement::InRange { min, max } => write!(f, "must be in [{}, {})", r(min), r(max)),
            Requirement::Between { min, max } => write!(f, "must be in ({}, {})", r(min), r(max)),
            Requirement::Within { min, max } => write!(f, "must be in [{}, {}]", r(min), r(max)),
            Requirement::IntegerIn { min, max } => write!(f, "must be an integer in {min}..={max}"),
            Requirement::LengthAtLeast(l) => {
                write!(f, "must have a length of at least {}", r(l))
            }
            Requirement::Zero => f.write_str("must be zero"),
        }
    }
}

impl Requirement {
    /// Whether `value` satisfies the requirement.
    pub fn admits(&self, value: f64) -> bool {
        match *self {
            Requirement::Finite => value.is_finite(),
            Requirement::Positive => value.is_finite() && value > 0.0,
            Requirement::NonNegative => value.is_finite() && value >= 0.0,
            Requirement::MagnitudeAtMost(b) => value.is_finite() && value.abs() <= b,
            Requirement::AtLeast(min) => value.is_finite() && value >= min,
            Requirement::InRange { min, max } => value.is_finite() && value >= min && value < max,
            Requirement::Between { min, max } => value.is_finite() && value > min && value < max,
            Requirement::Within { min, max } => value.is_finite() && value >= min && value <= max,
            Requirement::IntegerIn { min, max } => {
                value.is_finite()
                    && value == crate::math::floor(value)
                    && value >= min as f64
                    && value <= max as f64
            }
            Requirement::LengthAtLeast(l) => value.is_finite() && value >= l,
            Requirement::Zero => value == 0.0,
        }
    }

    /// `Ok(value)` when [`Self::admits`] it, else the [`ParameterError`] naming `field`.
    ///
    /// # Errors
    /// The [`ParameterError`] `(field, self, value)`.
    pub fn check(self, field: &'static str, value: f64) -> Result<f64, ParameterError> {
        if self.admits(value) {
            Ok(value)
        } else {
            Err(ParameterError::new(field, self, value))
        }
    }

    /// Check every component of a vector; the error carries the first offending component
    /// and its index.
    ///
    /// # Errors
    /// The [`ParameterError`] of the first component that fails.
    pub fn check_all<I>(self, field: &'static str, values: I) -> Result<(), ParameterError>
    where
        I: IntoIterator<Item = f64>,
    {
        values.into_iter().enumerate().try_for_each(|(i, v)| {
            self.check(field, v)
                .map(|_| ())
                .map_err(|e| e.with_component(i))
        })
    }
}

/// A parameter outside its domain: which one (`field`, and for a vector the `component`
/// index), what it must satisfy (`requirement`), and the value that was given (for a vector,
/// its first offending component). The one shape of a bad-parameter error everywhere in the
/// crate.
///
/// ```
/// use leverarm::error::{ParameterError, Requirement};
/// let e = Requirement::Positive.check("time_constant", -2.0).unwrap_err();
/// assert_eq!(e, ParameterError::new("time_constant", Requirement::Positive, -2.0));
/// assert_eq!(e.to_string(), "time_constant must be finite and positive, got -2");
/// let e = Requirement::Finite.check_all("lever_arm", [0.0, f64::NAN, 1.0]).unwrap_err();
/// assert_eq!(e.to_string(), "lever_arm[1] must be finite, got NaN");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{field}{} {requirement}, got {}", ComponentIndex(*component), Readable(*value))]
pub struct ParameterError {
    /// The field at fault, as named in the API (e.g. `lever_arm`, `cutoff`).
    pub field: &'static str,
    /// For a vector, the 0-based index of the offending component (x = 0, y = 1, z = 2).
    pub component: Option<usize>,
    /// What it must satisfy.
    pub requirement: Requirement,
    /// The value given.
    pub value: f64,
}

/// A number in a message, readable at any magnitude: plain decimals for 1e-5 ≤ |x| < 1e16
/// (and 0), exponent form outside (`1e-300`, not three hundred zeros), `NaN` and `inf` as
/// such. Each form is the shortest that reads back to the same `f64`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readable(pub f64);

impl fmt::Display for Readable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if !self.0.is_finite() || a == 0.0 || (1e-5..1e16).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// Display helper: `[i]` for a component index, nothing without one.
struct ComponentIndex(Option<usize>);

impl fmt::Display for ComponentIndex {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(i) => write!(f, "[{i}]"),
            None => Ok(()),
        }
    }
}

impl ParameterError {
    /// The error `(field, requirement, value)` of a scalar field.
    pub const fn new(field: &'static str, requirement: Requirement, value: f64) -> Self {
        Self {
            field,
            component: None,
            requirement,
            value,
        }
    }

    /// The same error, about component `index` of a vector field.
    pub const fn with_component(mut self, index: usize) -> Self {
        self.component = Some(index);
        self
    }
}

/// A slice or a count does not fit: `field` should have `expected` entries and has `got`.
///
/// ```
/// use leverarm::error::ShapeError;
/// let e = ShapeError::new("readings", 6, 5);
/// assert_eq!(e.to_string(), "readings: expected 6 entries, got 5");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{field}: expected {expected} entries, got {got}")]
pub struct ShapeError {
    /// The slice or count at fault.
    pub field: &'static str,
    /// The length that would fit.
    pub expected: usize,
    /// The length given.
    pub got: usize,
}

impl ShapeError {
    /// The error `(field, expected, got)`.
    pub const fn new(field: &'static str, expected: usize, got: usize) -> Self {
        Self {
            field,
            expected,
            got,
        }
    }

    /// `Ok(())` when `got == expected`.
    ///
    /// # Errors
    /// The [`ShapeError`] otherwise.
    pub fn check(field: &'static str, expected: usize, got: usize) -> Result<(), Self> {
        if expected == got {
            Ok(())
        } else {
            Err(Self::new(field, expected, got))
        }
    }
}

/// A run-time correction ([`crate::correction`]) could not be built from the numbers given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CorrectionError {
    /// The lists are empty, differ in length, or do not have the fixed count.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// One accelerometer's scale or bias is not usable.
    #[error("sensor {}: {error}", SensorName(*index))]
    Sensor {
        /// 0-based index of the sensor at fault.
        index: usize,
        /// What is wrong with it.
        #[source]
        error: ParameterError,
    },
    /// One gyro triad's gain, bias, weight or range is not usable.
    #[error("gyro g{}: {error}", index + 1)]
    Gyro {
        /// 0-based index of the triad at fault.
        index: usize,
        /// What is wrong with it.
        #[source]
        error: ParameterError,
    },
    /// Some gyro triads give their `noise_std` and this one does not, so the triads cannot be
    /// weighted against each other.
    #[error("gyro g{}: no noise_std, while other gyros give theirs (give all or none)", index + 1)]
    GyroNoiseMissing {
        /// 0-based index of the triad at fault.
        index: usize,
    },
    /// The gyro gains together do not determine the body rate (their information is
    /// singular).
    #[error("the gyro gains together do not determine the body rate (singular information)")]
    Unobservable,
}

/// A layout of accelerometers could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LayoutError {
    /// The layout has no accelerometers.
    #[error("layout has no accelerometers")]
    Empty,
    /// One accelerometer is invalid (its position, axis or noise std).
    #[error("sensor {}: {error}", SensorName(*index))]
    Sensor {
        /// 0-based index of the sensor at fault.
        index: usize,
        /// What is wrong with it.
        #[source]
        error: ParameterError,
    },
    /// One gyro triad is invalid (its axes, gain, bias, range, noise or σ).
    #[error("gyro g{}: {error}", index + 1)]
    Gyro {
        /// 0-based index of the triad at fault.
        index: usize,
        /// What is wrong with it.
        #[source]
        error: ParameterError,
    },
    /// A sensor (`a1` …) or gyro triad (`g1` …) gives some of the σ of a calibration but not
    /// all: they come together.
    #[error("{sensor}: {given} is given without {missing} (the σ of a calibration come together)")]
    Incomplete {
        /// The sensor or triad.
        sensor: LayoutMember,
        /// A field that is given.
        given: &'static str,
        /// The field that is missing.
        missing: &'static str,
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
    /// A preset's size parameter or another layout-wide parameter is out of its domain.
    #[error(transparent)]
    Parameter(#[from] ParameterError),
    /// Two lists that must match in length do not (e.g. positions and axes).
    #[error(transparent)]
    Shape(#[from] ShapeError),
}

/// An angular-acceleration estimator could not be designed (feature `design`).
#[cfg(feature = "design")]
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError {
    /// The layout itself is invalid.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// A sensor's noise standard deviation (m/s²) cannot be used as a weight (field
    /// `noise_std`, finite and positive).
    #[error("sensor {}: {error} (a least-squares weight)", SensorName(*index))]
    InvalidNoise {
        /// 0-based index of the sensor at fault.
        index: usize,
        /// What is wrong with its std.
        #[source]
        error: ParameterError,
    },
    /// The noise model takes each sensor's own std ([`AccelNoise::FromLayout`]) and this
    /// sensor has none.
    ///
    /// [`AccelNoise::FromLayout`]: crate::design::AccelNoise::FromLayout
    #[error(
        "sensor {} has no noise_std (the noise model takes each sensor's own)",
        SensorName(*index)
    )]
    MissingNoise {
        /// 0-based index of the sensor at fault.
        index: usize,
    },
    /// The layout cannot give the estimate of this mode: some direction of ω̇ is not
    /// observable, or (gyro-aided) of f, or `[F T]` is short of rank 6 jointly. Carries the
    /// [`Observability`](crate::design::Observability) that [`Design::analyse`] reports for
    /// the same inputs (boxed to keep the error small).
    ///
    /// [`Design::analyse`]: crate::design::Design::analyse
    #[error("{}", not_identifiable_message(observability))]
    NotIdentifiable {
        /// Every rank decided, the observable directions and the mode.
        observability: Box<crate::design::Observability>,
    },
    /// The body rate ω is not identifiable where fused estimation needs it from the
    /// accelerometer array alone: a fused design without a gyro whose array cannot determine
    /// ω at a generic rate, or a Cramér–Rao bound at a rate where no gyro channel covers a
    /// direction the array does not see. `rate_rank` is the rank (of 3) of the array's
    /// information about ω (`docs/fused.md`).
    #[error(
        "the body rate is not identifiable from the accelerometer array: its information about \
         ω has rank {rate_rank} of 3 (a gyro triad in range would supply the rest)"
    )]
    RateNotIdentifiable {
        /// Rank of the array's information about ω (0 to 2).
        rate_rank: usize,
    },
    /// A numerical factorisation failed (did not converge, or gave a singular or non-finite
    /// factor), naming which.
    #[error("numerical factorisation failed: {stage}")]
    Factorization {
        /// The matrix and factorisation at fault, e.g. `"QR of the whitened regressor"`.
        stage: &'static str,
    },
    /// A parameter is out of its domain (e.g. the rank tolerance, a budget input).
    #[error(transparent)]
    Parameter(#[from] ParameterError),
    /// A list has the wrong length (e.g. a per-sensor noise model, biases).
    #[error(transparent)]
    Shape(#[from] ShapeError),
}

/// The message of [`SolveError::NotIdentifiable`]: which part is not identifiable (ω̇, f, or
/// the joint `[F T]`), with the observable ranks.
#[cfg(feature = "design")]
fn not_identifiable_message(o: &crate::design::Observability) -> std::string::String {
    use crate::solve::Mode;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requirements_admit_what_they_say() {
        assert!(Requirement::Positive.admits(1e-300));
        assert!(!Requirement::Positive.admits(0.0));
        assert!(!Requirement::Positive.admits(f64::INFINITY));
        assert!(Requirement::NonNegative.admits(0.0));
        assert!(!Requirement::Finite.admits(f64::NAN));
        let r = Requirement::InRange { min: 0.0, max: 0.5 };
        assert!(r.admits(0.0) && r.admits(0.49) && !r.admits(0.5));
        let r = Requirement::Between { min: 0.0, max: 5.0 };
        assert!(!r.admits(0.0) && r.admits(2.0) && !r.admits(5.0));
        let r = Requirement::IntegerIn { min: 1, max: 8 };
        assert!(r.admits(1.0) && r.admits(8.0) && !r.admits(0.0) && !r.admits(2.5));
        assert!(Requirement::MagnitudeAtMost(1e3).admits(-1e3));
        assert!(!Requirement::MagnitudeAtMost(1e3).admits(1e200));
        assert!(Requirement::Zero.admits(0.0) && !Requirement::Zero.admits(1e-300));
    }

    #[test]
    fn messages_name_field_requirement_and_value() {
        let e = Requirement::InRange { min: 0.0, max: 0.5 }
            .check("hysteresis", 0.7)
            .unwrap_err();
        assert_eq!(e.to_string(), "hysteresis must be in [0, 0.5), got 0.7");
        let e = Requirement::Finite
            .check_all("lever_arm", [1.0, f64::NAN, 0.0])
            .unwrap_err();
        assert_eq!(e.field, "lever_arm");
        assert!(e.value.is_nan());
        let e = LayoutError::Sensor {
            index: 3,
            error: ParameterError::new("axis", Requirement::LengthAtLeast(1e-9), 0.0),
        };
        assert_eq!(
            e.to_string(),
            "sensor a4: axis must have a length of at least 1e-9, got 0"
        );
        assert!(ShapeError::check("out", 3, 3).is_ok());
    }

    /// Values and limits at any magnitude are printed readably and exactly: a tiny length is
    /// `1e-300`, not three hundred zeros; a huge bound `1e200`, not two hundred digits.
    #[test]
    fn tiny_and_huge_values_are_printed_readably() {
        let e = Requirement::LengthAtLeast(1e-12)
            .check("axis", 1e-300)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "axis must have a length of at least 1e-12, got 1e-300"
        );
        let e = Requirement::MagnitudeAtMost(1e200)
            .check("x", -3e250)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "x must be finite with magnitude at most 1e200, got -3e250"
        );
        for v in [
            0.0,
            1e-5,
            0.25,
            123456.5,
            9.99e15,
            2.5e-7,
            1e16,
            f64::MIN_POSITIVE,
        ] {
            let text = Readable(v).to_string();
            assert!(text.len() < 26, "{text}");
            assert_eq!(text.parse::<f64>().unwrap(), v, "{text}");
        }
        assert_eq!(Readable(f64::NAN).to_string(), "NaN");
    }
}
