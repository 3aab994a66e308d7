//! The accelerometer noise model that weights the least-squares design.

use crate::array::AccelArray;
use crate::error::{ParameterError, Requirement, ShapeError, SolveError};
use crate::kinematics::STANDARD_GRAVITY;

/// White-noise standard deviations of the accelerometers (m/s²), the weights of the least
/// squares (`R = diag(σ_i²)`): where each sensor's σ comes from.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum AccelNoise {
    /// One std for every sensor; a sensor's own `noise_std` is not used.
    Uniform(f64),
    /// One std per sensor, in reading order; the sensors' own `noise_std` are not used.
    PerSensor(Vec<f64>),
    /// Each sensor's own `noise_std` ([`crate::array::Accelerometer::noise_std`]); a sensor without one is an
    /// error naming it ([`SolveError::MissingNoise`]).
    FromLayout,
    /// Each sensor's own `noise_std`, and this std for a sensor without one (what the command
    /// line and the placement do with a layout file of some σ given).
    FromLayoutOr(f64),
}

impl AccelNoise {
    /// The CLI's default, 1e-4 g = 9.806 65e-4 m/s² (the paper's accelerometer class, 4.2).
    pub const PAPER_DEFAULT_STD: f64 = 1e-4 * STANDARD_GRAVITY;

    /// [`AccelNoise::Uniform`] from a std in g (1 g = [`STANDARD_GRAVITY`]).
    pub fn uniform_from_g(std_g: f64) -> Self {
        AccelNoise::Uniform(std_g * STANDARD_GRAVITY)
    }

    /// The std of every sensor of `array` (m/s²), each checked to be finite and positive.
    ///
    /// # Errors
    /// [`SolveError::Shape`] for a per-sensor list of the wrong length,
    /// [`SolveError::MissingNoise`] naming the first sensor without a std of its own
    /// ([`AccelNoise::FromLayout`]), [`SolveError::InvalidNoise`] naming the first sensor
    /// whose std is zero, negative or not finite (a zero std cannot be a least-squares
    /// weight).
    pub fn stds<A: AccelArray + ?Sized>(&self, array: &A) -> Result<Vec<f64>, SolveError> {
        let sensors = array.accelerometers();
        let stds: Vec<f64> = match self {
            AccelNoise::Uniform(s) => vec![*s; sensors.len()],
            AccelNoise::PerSensor(v) => {
                ShapeError::check("noise std (one per sensor)", sensors.len(), v.len())?;
                v.clone()
            }
            AccelNoise::FromLayout => sensors
                .iter()
                .enumerate()
                .map(|(index, s)| s.noise_std().ok_or(SolveError::MissingNoise { index }))
                .collect::<Result<_, _>>()?,
            AccelNoise::FromLayoutOr(d) => sensors
                .iter()
                .map(|s| s.noise_std().unwrap_or(*d))
                .collect(),
        };
        for (index, &value) in stds.iter().enumerate() {
            if !Requirement::Positive.admits(value) {
                return Err(SolveError::InvalidNoise {
                    index,
                    error: ParameterError::new("noise_std", Requirement::Positive, value),
                });
            }
        }
        Ok(stds)
    }
}

/// The default is [`AccelNoise::Uniform`] of [`AccelNoise::PAPER_DEFAULT_STD`]
/// (1e-4 g = 9.806 65e-4 m/s² for every sensor).
impl Default for AccelNoise {
    fn default() -> Self {
        AccelNoise::Uniform(Self::PAPER_DEFAULT_STD)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::array::{Layout, config1};

    #[test]
    fn each_variant_takes_the_sigma_it_names() {
        let l = config1(0.05).unwrap();
        let mut sensors = l.sensors().to_vec();
        sensors[2] = sensors[2].clone().with_noise_std(5e-3).unwrap();
        let l = Layout::new(sensors).unwrap();
        // own values win only where the variant says so
        let s = AccelNoise::FromLayoutOr(1e-3).stds(&l).unwrap();
        assert_eq!((s[2], s[0]), (5e-3, 1e-3));
        assert_eq!(AccelNoise::Uniform(1e-3).stds(&l).unwrap(), vec![1e-3; 6]);
        let e = AccelNoise::FromLayout.stds(&l).unwrap_err();
        assert_eq!(e, SolveError::MissingNoise { index: 0 });
        assert!(
            e.to_string().starts_with("sensor a1 has no noise_std"),
            "{e}"
        );
        let all = l.with_noise_std(2e-3).unwrap();
        assert_eq!(AccelNoise::FromLayout.stds(&all).unwrap(), vec![2e-3; 6]);
        assert_eq!(
            AccelNoise::default(),
            AccelNoise::Uniform(AccelNoise::PAPER_DEFAULT_STD)
        );
    }

    #[test]
    fn rejects_unusable_weights() {
        let l = config1(0.05).unwrap();
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                AccelNoise::Uniform(bad).stds(&l),
                Err(SolveError::InvalidNoise { index: 0, .. })
            ));
        }
        let zero_own = l.with_noise_std(0.0).unwrap();
        let e = AccelNoise::FromLayout.stds(&zero_own).unwrap_err();
        assert_eq!(
            e.to_string(),
            "sensor a1: noise_std must be finite and positive, got 0 (a least-squares weight)"
        );
        assert!(matches!(
            AccelNoise::PerSensor(vec![1e-3; 5]).stds(&l),
            Err(SolveError::Shape(ShapeError {
                expected: 6,
                got: 5,
                ..
            }))
        ));
        let mut v = vec![1e-3; 6];
        v[4] = f64::NAN;
        assert!(matches!(
            AccelNoise::PerSensor(v).stds(&l),
            Err(SolveError::InvalidNoise { index: 4, .. })
        ));
    }
}
