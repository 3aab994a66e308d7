//! Why a calibration could not be made.

use crate::error::ParameterError;

/// A calibration could not be made from this nominal array, log and options.
///
/// Samples are named 1-based in messages (the first data row of a log is sample 1); the
/// `sample` fields are 0-based.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// A buffer or count does not fit the nominal array.
    #[error("{what}: expected {expected}, got {got}")]
    Shape {
        /// What is miscounted.
        what: &'static str,
        /// The count the nominal array asks for.
        expected: usize,
        /// The count given.
        got: usize,
    },
    /// A time or reading is NaN or infinite.
    #[error("sample {}, column {column}: reading is {value}", sample + 1)]
    NonFinite {
        /// 0-based sample index.
        sample: usize,
        /// Column name: `t`, `a{i}` or `g{j}{x|y|z}`.
        column: String,
        /// The value found.
        value: f64,
    },
    /// The sample times do not increase strictly.
    #[error("sample {}: time {time} s does not follow {previous} s", sample + 1)]
    TimeNotIncreasing {
        /// 0-based sample index.
        sample: usize,
        /// Its time (s).
        time: f64,
        /// The time of the sample before (s).
        previous: f64,
    },
    /// The log holds too few samples to calibrate anything.
    #[error("the log has {samples} samples; a calibration needs at least 2")]
    TooShort {
        /// Samples in the log.
        samples: usize,
    },
    /// No interval of the log is at rest long enough: the static poses that fix the
    /// biases, gains and axes are missing.
    #[error(
        "no interval at rest of at least {min_duration} s found ({found} shorter ones); hold \
         the array still in several orientations, or give the intervals at rest explicitly"
    )]
    NoRest {
        /// The shortest interval counted (s).
        min_duration: f64,
        /// Shorter intervals at rest that were found.
        found: usize,
    },
    /// The intervals at rest hold too few distinct orientations to gravity to fix the gains
    /// and axes of every accelerometer.
    #[error(
        "the intervals at rest show gravity in only {orientations} distinct orientations \
         (spanning {rank} of 3 directions); the gains and biases need at least {needed}, \
         in all three directions"
    )]
    TooFewOrientations {
        /// Distinct orientations found (gravity directions more than 10° apart).
        orientations: usize,
        /// Rank of the gravity directions (of 3).
        rank: usize,
        /// Orientations needed.
        needed: usize,
    },
    /// The log moves too little to excite the positions: too few samples turn fast enough
    /// for the centripetal and tangential terms to be seen.
    #[error(
        "the log has {moving} samples turning faster than {rate} rad/s, {needed} needed to \
         excite the positions; rotate the array briskly about each axis for a few seconds"
    )]
    TooLittleMotion {
        /// Samples with |ω| above `rate`.
        moving: usize,
        /// The rate threshold (rad/s).
        rate: f64,
        /// Samples needed.
        needed: usize,
    },
    /// A given interval at rest lies outside the log or is empty.
    #[error("interval at rest {index} ({start} s to {end} s): {why}", index = index + 1)]
    BadInterval {
        /// 0-based index of the interval in the list given.
        index: usize,
        /// Its start (s).
        start: f64,
        /// Its end (s).
        end: f64,
        /// What is wrong with it.
        why: &'static str,
    },
    /// The array has no gyro triad. Without one, each moving sample's rate must come from
    /// the accelerometers alone, where it is weakly determined and enters quadratically: the
    /// per-sample nuisances then bias the maximum-likelihood estimate (the
    /// incidental-parameter problem; `docs/calibration.md` §8).
    #[error(
        "the array has no gyro triad: calibration needs at least one (the rate of each moving \
         sample cannot be told from the accelerometers alone without biasing the estimate)"
    )]
    NoGyro,
    /// The log does not determine a direction of the parameters that some motion would:
    /// too little or too narrow excitation.
    #[error("the log does not determine {what}; {remedy}")]
    NotExcited {
        /// The direction, in words.
        what: String,
        /// The motion that would determine it, in words.
        remedy: String,
    },
    /// The nominal array cannot be calibrated as given (e.g. a gyro's axes are not a
    /// rotation, or no gyro and an array that cannot see ω).
    #[error("nominal array: {0}")]
    Nominal(String),
    /// A calibration option is out of its domain.
    #[error(transparent)]
    Parameter(#[from] ParameterError),
    /// The iteration stopped on a non-finite value or a singular system, naming where.
    #[error("the calibration diverged: {0}")]
    Diverged(&'static str),
    /// The fit ended on parameters that do not make a valid layout (a sensor's, named).
    #[error("the calibration ended on an invalid layout: {0}")]
    Invalid(String),
    /// The calibration was stopped by its caller (e.g. Ctrl-C).
    #[error("the calibration was stopped")]
    Stopped,
}
