//! A calibration log: time, one reading per accelerometer and three per gyro triad, per
//! sample, checked once.

use super::error::CalibrationError;

/// Raw readings of an array over time, in the order of the nominal array: accelerometers
/// `a1..aN` (m/s², each along its own axis) and gyro triads `g1..gM` (rad/s, three per
/// triad in the chip's own axes).
///
/// Built with [`CalibrationLog::new`], which checks every value once: afterwards each
/// sample is usable as it is (a reading beyond its sensor's range is set aside by the
/// calibration, not here).
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationLog {
    time: Vec<f64>,
    accel: Vec<f64>,
    gyro: Vec<f64>,
    accels: usize,
    gyros: usize,
}

impl CalibrationLog {
    /// A log of `time.len()` samples: `accel` holds `accels` readings per sample and `gyro`
    /// `3 gyros` per sample, sample after sample (row-major).
    ///
    /// # Errors
    /// [`CalibrationError::Shape`] when a buffer does not hold a whole number of samples
    /// or the counts disagree, [`CalibrationError::NonFinite`] naming the sample and column
    /// of a NaN or infinite value, [`CalibrationError::TimeNotIncreasing`] naming the
    /// sample whose time does not follow its predecessor's, and
    /// [`CalibrationError::TooShort`] for fewer than two samples.
    pub fn new(
        time: Vec<f64>,
        accel: Vec<f64>,
        gyro: Vec<f64>,
        accels: usize,
        gyros: usize,
    ) -> Result<Self, CalibrationError> {
        let n = time.len();
        if accels == 0 {
            return Err(CalibrationError::Shape {
                what: "accelerometers per sample",
                expected: 1,
                got: 0,
            });
        }
        if accel.len() != n * accels {
            return Err(CalibrationError::Shape {
                what: "accelerometer readings",
                expected: n * accels,
                got: accel.len(),
            });
        }
        if gyro.len() != n * 3 * gyros {
            return Err(CalibrationError::Shape {
                what: "gyro readings",
                expected: n * 3 * gyros,
                got: gyro.len(),
            });
        }
        if n < 2 {
            return Err(CalibrationError::TooShort { samples: n });
        }
        for (s, t) in time.iter().enumerate() {
            if !t.is_finite() {
                return Err(CalibrationError::NonFinite {
                    sample: s,
                    column: "t".into(),
                    value: *t,
                });
            }
            if s > 0 && *t <= time[s - 1] {
                return Err(CalibrationError::TimeNotIncreasing {
                    sample: s,
                    time: *t,
                    previous: time[s - 1],
                });
            }
        }
        for (x, v) in accel.iter().enumerate() {
            if !v.is_finite() {
                return Err(CalibrationError::NonFinite {
                    sample: x / accels,
                    column: format!("a{}", x % accels + 1),
                    value: *v,
                });
            }
        }
        for (x, v) in gyro.iter().enumerate() {
            if !v.is_finite() {
                let channel = x % (3 * gyros);
                return Err(CalibrationError::NonFinite {
                    sample: x / (3 * gyros),
                    column: gyro_column(channel),
                    value: *v,
                });
            }
        }
        Ok(Self {
            time,
            accel,
            gyro,
            accels,
            gyros,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Always `false`: a log has at least two samples.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Number of accelerometers per sample.
    pub fn accels(&self) -> usize {
        self.accels
    }

    /// Number of gyro triads per sample.
    pub fn gyros(&self) -> usize {
        self.gyros
    }

    /// The sample times (s), strictly increasing.
    pub fn time(&self) -> &[f64] {
        &self.time
    }

    /// The accelerometer readings of sample `s` (m/s²).
    pub fn accel(&self, s: usize) -> &[f64] {
        &self.accel[s * self.accels..(s + 1) * self.accels]
    }

    /// The gyro readings of sample `s` (rad/s), triad after triad, each in its chip's axes.
    pub fn gyro(&self, s: usize) -> &[f64] {
        &self.gyro[s * 3 * self.gyros..(s + 1) * 3 * self.gyros]
    }

    /// The log restricted to samples `range` (for cross-validation and tests).
    pub fn slice(&self, range: core::ops::Range<usize>) -> Result<Self, CalibrationError> {
        Self::new(
            self.time[range.clone()].to_vec(),
            self.accel[range.start * self.accels..range.end * self.accels].to_vec(),
            self.gyro[range.start * 3 * self.gyros..range.end * 3 * self.gyros].to_vec(),
            self.accels,
            self.gyros,
        )
    }
}

/// The column name `g{j}{x|y|z}` of gyro channel `channel` (0-based, three per triad).
pub(crate) fn gyro_column(channel: usize) -> String {
    format!("g{}{}", channel / 3 + 1, ['x', 'y', 'z'][channel % 3])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_bad_value() {
        let e = CalibrationLog::new(
            vec![0.0, 0.1],
            vec![1.0, 2.0, 3.0, f64::NAN],
            vec![0.0; 6],
            2,
            1,
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "sample 2, column a2: reading is NaN");
        let e = CalibrationLog::new(
            vec![0.0, 0.1],
            vec![0.0; 2],
            vec![0.0, 0.0, 0.0, 0.0, f64::INFINITY, 0.0],
            1,
            1,
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "sample 2, column g1y: reading is inf");
        let e = CalibrationLog::new(vec![0.0, 0.0], vec![0.0; 2], vec![], 1, 0).unwrap_err();
        assert!(matches!(
            e,
            CalibrationError::TimeNotIncreasing { sample: 1, .. }
        ));
        let e = CalibrationLog::new(vec![0.0, 1.0], vec![0.0; 3], vec![], 1, 0).unwrap_err();
        assert!(e.to_string().contains("accelerometer readings"));
    }

    #[test]
    fn rows_and_slices() {
        let log = CalibrationLog::new(
            vec![0.0, 0.1, 0.2],
            vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            (0..9).map(f64::from).collect(),
            2,
            1,
        )
        .unwrap();
        assert_eq!(log.accel(1), &[3.0, 4.0]);
        assert_eq!(log.gyro(2), &[6.0, 7.0, 8.0]);
        let s = log.slice(1..3).unwrap();
        assert_eq!(s.time(), &[0.1, 0.2]);
        assert_eq!(s.accel(0), &[3.0, 4.0]);
    }
}
