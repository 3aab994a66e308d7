//! Sensor error models (paper section 4) and the constant errors drawn for one trial.
//!
//! Every model is SI and validated at construction; named constructors take degrees or g.
//! Readings, with `z` a standard normal drawn per sample:
//!
//! ```text
//! accelerometer i   A_i = (1 + s_i) A_i,true + b_i + σ_n,i z      s_i ~ N(0, σ_s), b_i ~ N(0, σ_b)
//! gyro (per axis)   ω_g = ω + Δω + b_g + σ_g z                     b_g ~ N(0, σ_gb)
//! triad (per axis)  f_j = (1 + s_j) f_j,true + b_j + σ_n z         at the outer lever arm r
//! ```
//!
//! `A_i,true` is the forward model [`crate::model::readings_into`] (model (*), `docs/model.md`);
//! `f_true = f_ref + ω × (ω × r) + ω̇ × r` (eq. 1). The constants `s`, `b` are drawn once per
//! trial ([`SensorErrors`]); `Δω` is a fixed vector (the paper's 0.2 °/s per axis).

use crate::array::{AccelArray, Layout};
use crate::kinematics::STANDARD_GRAVITY;
use crate::sim::SimError;
use crate::sim::error::{check_non_negative, check_positive, check_vector};
use crate::sim::montecarlo::{Substream, Trial};
use nalgebra::Vector3;
use rand::Rng;
use rand_distr::StandardNormal;

/// Error model of one kind of single-axis accelerometer: constant bias, white noise and an
/// optional scale-factor error, all in SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelErrorModel {
    bias_std: f64,
    noise_std: f64,
    scale_factor_std: f64,
}

impl AccelErrorModel {
    /// The paper's accelerometer constant bias std, 1e-4 g (section 4.2: "加速度计常值漂移服从
    /// Gauss 分布, 均方差为 10⁻⁴ g"), in m/s² with g = [`STANDARD_GRAVITY`].
    pub const PAPER_BIAS_STD: f64 = 1e-4 * STANDARD_GRAVITY;

    /// A perfect accelerometer: no bias, no noise, no scale-factor error.
    pub const fn ideal() -> Self {
        Self {
            bias_std: 0.0,
            noise_std: 0.0,
            scale_factor_std: 0.0,
        }
    }

    /// The paper's accelerometer (section 4.2): constant bias drawn per sensor from
    /// N(0, 1e-4 g) ([`AccelErrorModel::PAPER_BIAS_STD`]), no white noise and no scale-factor
    /// error (the paper states none).
    pub const fn from_paper() -> Self {
        Self {
            bias_std: Self::PAPER_BIAS_STD,
            noise_std: 0.0,
            scale_factor_std: 0.0,
        }
    }

    /// Constant bias std `bias_std` and white-noise std per sample `noise_std`, both m/s².
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `accel.bias_std` or `accel.noise_std` when
    /// negative or not finite.
    pub fn new(bias_std: f64, noise_std: f64) -> Result<Self, SimError> {
        Ok(Self {
            bias_std: check_non_negative("accel.bias_std", bias_std)?,
            noise_std: check_non_negative("accel.noise_std", noise_std)?,
            scale_factor_std: 0.0,
        })
    }

    /// As [`AccelErrorModel::new`] with the stds in g (`STANDARD_GRAVITY` m/s² each).
    ///
    /// # Errors
    /// As [`AccelErrorModel::new`].
    pub fn from_g(bias_std_g: f64, noise_std_g: f64) -> Result<Self, SimError> {
        Self::new(
            check_non_negative("accel.bias_std", bias_std_g)? * STANDARD_GRAVITY,
            check_non_negative("accel.noise_std", noise_std_g)? * STANDARD_GRAVITY,
        )
    }

    /// The same model with a scale-factor error drawn per sensor from N(0, `std`)
    /// (dimensionless; 1e-4 is 100 ppm).
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `accel.scale_factor_std`.
    pub fn with_scale_factor_std(mut self, std: f64) -> Result<Self, SimError> {
        self.scale_factor_std = check_non_negative("accel.scale_factor_std", std)?;
        Ok(self)
    }

    /// Constant bias std σ_b, m/s².
    pub fn bias_std(&self) -> f64 {
        self.bias_std
    }

    /// White-noise std per sample σ_n, m/s² (a sensor's own [`crate::array::Accelerometer::noise_std`]
    /// takes precedence).
    pub fn noise_std(&self) -> f64 {
        self.noise_std
    }

    /// Scale-factor error std σ_s (dimensionless).
    pub fn scale_factor_std(&self) -> f64 {
        self.scale_factor_std
    }
}

impl Default for AccelErrorModel {
    /// [`AccelErrorModel::ideal`].
    fn default() -> Self {
        Self::ideal()
    }
}

/// Error model of a three-axis gyro: a fixed constant error Δω, an optional random constant
/// bias per axis and white noise, all in rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroErrorModel {
    constant_error: Vector3<f64>,
    bias_std: f64,
    noise_std: f64,
}

impl GyroErrorModel {
    /// The paper's gyro error, 0.2 °/s on every axis (section 4.1: "设 Δω_x = Δω_y = Δω_z =
    /// 0.2 °/s 为 MEMS 陀螺仪测量误差"), rad/s.
    pub const PAPER_CONSTANT_ERROR: f64 = 0.2 * core::f64::consts::PI / 180.0;

    /// A perfect gyro.
    pub const fn ideal() -> Self {
        Self {
            constant_error: Vector3::new(0.0, 0.0, 0.0),
            bias_std: 0.0,
            noise_std: 0.0,
        }
    }

    /// The paper's gyro (section 4.1): Δω = 0.2 °/s on each axis
    /// ([`GyroErrorModel::PAPER_CONSTANT_ERROR`]), no random bias, no white noise (the paper
    /// states none; add it with [`GyroErrorModel::with_noise_std`]).
    pub const fn from_paper() -> Self {
        let e = Self::PAPER_CONSTANT_ERROR;
        Self {
            constant_error: Vector3::new(e, e, e),
            bias_std: 0.0,
            noise_std: 0.0,
        }
    }

    /// Constant error `constant_error` (rad/s, body axes) and white-noise std per sample and
    /// axis `noise_std` (rad/s). Body frame.
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `gyro.constant_error`,
    /// [`SimError::Parameter`] naming `gyro.noise_std`.
    pub fn new(constant_error: Vector3<f64>, noise_std: f64) -> Result<Self, SimError> {
        Ok(Self {
            constant_error: check_vector("gyro.constant_error", &constant_error)?,
            bias_std: 0.0,
            noise_std: check_non_negative("gyro.noise_std", noise_std)?,
        })
    }

    /// As [`GyroErrorModel::new`] in °/s. Body frame.
    ///
    /// # Errors
    /// As [`GyroErrorModel::new`].
    pub fn from_degrees(
        constant_error_deg_s: Vector3<f64>,
        noise_std_deg_s: f64,
    ) -> Result<Self, SimError> {
        let c = check_vector("gyro.constant_error", &constant_error_deg_s)?;
        let n = check_non_negative("gyro.noise_std", noise_std_deg_s)?;
        Self::new(c.map(f64::to_radians), n.to_radians())
    }

    /// The same model with white noise of std `std` per sample and axis, rad/s.
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `gyro.noise_std`.
    pub fn with_noise_std(mut self, std: f64) -> Result<Self, SimError> {
        self.noise_std = check_non_negative("gyro.noise_std", std)?;
        Ok(self)
    }

    /// The white-noise std per sample (rad/s) of a gyro of noise density `density`
    /// (rad/s/√Hz) sampled at `rate_hz` (Hz) with the anti-alias bandwidth `rate_hz / 2`:
    /// `σ = N √(f_s / 2)`. Give it to [`GyroErrorModel::with_noise_std`].
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `gyro.noise_density` (negative or not finite)
    /// or `rate_hz` (not positive or not finite).
    pub fn noise_std_from_density(density: f64, rate_hz: f64) -> Result<f64, SimError> {
        let n = check_non_negative("gyro.noise_density", density)?;
        let fs = check_positive("rate_hz", rate_hz)?;
        Ok(n * (fs / 2.0).sqrt())
    }

    /// The same model with a random constant bias drawn per trial and axis from N(0, `std`),
    /// rad/s, on top of the fixed constant error.
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `gyro.bias_std`.
    pub fn with_bias_std(mut self, std: f64) -> Result<Self, SimError> {
        self.bias_std = check_non_negative("gyro.bias_std", std)?;
        Ok(self)
    }

    /// The fixed constant error Δω, rad/s. Body frame.
    pub fn constant_error(&self) -> Vector3<f64> {
        self.constant_error
    }

    /// Random constant bias std σ_gb per axis, rad/s.
    pub fn bias_std(&self) -> f64 {
        self.bias_std
    }

    /// White-noise std per sample and axis σ_g, rad/s.
    pub fn noise_std(&self) -> f64 {
        self.noise_std
    }
}

impl Default for GyroErrorModel {
    /// [`GyroErrorModel::ideal`].
    fn default() -> Self {
        Self::ideal()
    }
}

/// A triad of body-aligned single-axis accelerometers at the outer lever arm `r` (m, from the
/// reference point), the sensor whose lever-arm effect the compensation removes (paper
/// section 4.1, r = 1 m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriadModel {
    lever_arm: Vector3<f64>,
    errors: AccelErrorModel,
}

impl TriadModel {
    /// The paper's outer lever arm, 1 m (section 4.1: "杆臂半径为 r = 1 m"), placed along
    /// body `x` as in the example of section 1 (`r_x = r`, `r_y = r_z = 0`).
    pub const PAPER_LEVER_ARM: Vector3<f64> = Vector3::new(1.0, 0.0, 0.0);

    /// A triad at `lever_arm` (m) with error model `errors` on each of its three axes. Body frame.
    ///
    /// # Errors
    /// [`SimError::Parameter`] naming `triad.lever_arm`.
    pub fn new(lever_arm: Vector3<f64>, errors: AccelErrorModel) -> Result<Self, SimError> {
        Ok(Self {
            lever_arm: check_vector("triad.lever_arm", &lever_arm)?,
            errors,
        })
    }

    /// A triad at the paper's lever arm [`TriadModel::PAPER_LEVER_ARM`] with `errors`.
    pub const fn from_paper(errors: AccelErrorModel) -> Self {
        Self {
            lever_arm: Self::PAPER_LEVER_ARM,
            errors,
        }
    }

    /// The lever arm `r`, m. Body frame.
    pub fn lever_arm(&self) -> Vector3<f64> {
        self.lever_arm
    }

    /// The error model of each axis.
    pub fn errors(&self) -> &AccelErrorModel {
        &self.errors
    }
}

/// All the sensors of a simulation: an accelerometer array with its error model, the gyro,
/// and optionally a triad at an outer lever arm.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorModel {
    array: Layout,
    accel: AccelErrorModel,
    gyro: GyroErrorModel,
    triad: Option<TriadModel>,
    /// White-noise std of each array sensor: its own, else `accel.noise_std`.
    array_noise_std: Vec<f64>,
}

impl SensorModel {
    /// The sensors of `array` (any geometry, validated and copied), each with the error model
    /// `accel` (a sensor's own noise std wins over `accel`'s), and the gyro `gyro`.
    ///
    /// # Errors
    /// [`SimError::Layout`] when `array` fails [`AccelArray::validate`].
    pub fn new<A: AccelArray + ?Sized>(
        array: &A,
        accel: AccelErrorModel,
        gyro: GyroErrorModel,
    ) -> Result<Self, SimError> {
        let array = Layout::new(array.accelerometers().to_vec())?;
        let array_noise_std = array
            .sensors()
            .iter()
            .map(|s| s.noise_std().unwrap_or(accel.noise_std))
            .collect();
        Ok(Self {
            array,
            accel,
            gyro,
            triad: None,
            array_noise_std,
        })
    }

    /// Perfect sensors on `array` (no errors anywhere except a sensor's own noise std).
    ///
    /// # Errors
    /// As [`SensorModel::new`].
    pub fn ideal<A: AccelArray + ?Sized>(array: &A) -> Result<Self, SimError> {
        Self::new(array, AccelErrorModel::ideal(), GyroErrorModel::ideal())
    }

    /// The paper's sensors on `array` (section 4): [`AccelErrorModel::from_paper`] on the
    /// array and on a triad at [`TriadModel::PAPER_LEVER_ARM`], and
    /// [`GyroErrorModel::from_paper`].
    ///
    /// # Errors
    /// As [`SensorModel::new`].
    pub fn from_paper<A: AccelArray + ?Sized>(array: &A) -> Result<Self, SimError> {
        Ok(Self::new(
            array,
            AccelErrorModel::from_paper(),
            GyroErrorModel::from_paper(),
        )?
        .with_triad(TriadModel::from_paper(AccelErrorModel::from_paper())))
    }

    /// The same sensors plus a triad at an outer lever arm.
    pub fn with_triad(mut self, triad: TriadModel) -> Self {
        self.triad = Some(triad);
        self
    }

    /// The accelerometer array.
    pub fn array(&self) -> &Layout {
        &self.array
    }

    /// The array's error model.
    pub fn accel(&self) -> &AccelErrorModel {
        &self.accel
    }

    /// The gyro's error model.
    pub fn gyro(&self) -> &GyroErrorModel {
        &self.gyro
    }

    /// The triad, if any.
    pub fn triad(&self) -> Option<&TriadModel> {
        self.triad.as_ref()
    }

    /// The white-noise std of each array sensor, m/s² (its own, else the model's).
    pub fn array_noise_std(&self) -> &[f64] {
        &self.array_noise_std
    }

    /// The constant errors of `trial`: biases and scale factors of every sensor and the
    /// gyro's total constant error. Each group comes from its own random sub-stream (see
    /// [`crate::sim::MonteCarlo`]) and always draws the same count of standard normals
    /// whatever the stds, so e.g. array sensor `i` gets the same standard-normal draw for its
    /// bias under any layout of at least `i + 1` sensors (common random numbers).
    pub fn draw_errors(&self, trial: &Trial) -> SensorErrors {
        let mut rng = trial.rng(Substream::GyroConstants);
        let gyro_bias = self.gyro.constant_error + normal3(&mut rng) * self.gyro.bias_std;
        let mut rng = trial.rng(Substream::TriadConstants);
        let (tb, ts) = (normal3(&mut rng), normal3(&mut rng));
        let (triad_bias, triad_scale_factor) = match &self.triad {
            Some(t) => (tb * t.errors.bias_std, ts * t.errors.scale_factor_std),
            None => (Vector3::zeros(), Vector3::zeros()),
        };
        let n = self.array.len();
        let mut rng = trial.rng(Substream::ArrayBias);
        let array_bias = (0..n)
            .map(|_| normal(&mut rng) * self.accel.bias_std)
            .collect();
        let mut rng = trial.rng(Substream::ArrayScaleFactor);
        let array_scale_factor = (0..n)
            .map(|_| normal(&mut rng) * self.accel.scale_factor_std)
            .collect();
        SensorErrors {
            array_bias,
            array_scale_factor,
            gyro_constant_error: gyro_bias,
            triad_bias,
            triad_scale_factor,
        }
    }
}

#[inline]
pub(crate) fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    rng.sample(StandardNormal)
}

#[inline]
pub(crate) fn normal3<R: Rng + ?Sized>(rng: &mut R) -> Vector3<f64> {
    let x = normal(rng);
    let y = normal(rng);
    let z = normal(rng);
    Vector3::new(x, y, z)
}

/// The constant errors drawn for one trial ([`SensorModel::draw_errors`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorErrors {
    /// Bias `b_i` of each array sensor, m/s².
    pub array_bias: Vec<f64>,
    /// Scale-factor error `s_i` of each array sensor (dimensionless).
    pub array_scale_factor: Vec<f64>,
    /// The gyro's total constant error `Δω + b_g`, rad/s. Body frame.
    pub gyro_constant_error: Vector3<f64>,
    /// Bias of each triad axis, m/s² (zero without a triad). Body frame.
    pub triad_bias: Vector3<f64>,
    /// Scale-factor error of each triad axis (zero without a triad). Body frame.
    pub triad_scale_factor: Vector3<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::array::{config1, config2, tetrahedron};
    use crate::error::{ParameterError, Requirement};

    #[test]
    fn paper_constants() {
        assert_eq!(AccelErrorModel::PAPER_BIAS_STD, 9.80665e-4);
        assert!((GyroErrorModel::PAPER_CONSTANT_ERROR - 0.2f64.to_radians()).abs() < 1e-18);
        let g = GyroErrorModel::from_paper();
        assert_eq!(g.constant_error(), Vector3::repeat(0.2f64.to_radians()));
        let s = SensorModel::from_paper(&config1(0.05).unwrap()).unwrap();
        assert_eq!(s.triad().unwrap().lever_arm().norm(), 1.0);
    }

    #[test]
    fn rejections_name_the_field() {
        let cases: Vec<(SimError, &str)> = vec![
            (
                AccelErrorModel::new(-1.0, 0.0).unwrap_err(),
                "accel.bias_std",
            ),
            (
                AccelErrorModel::new(0.0, f64::NAN).unwrap_err(),
                "accel.noise_std",
            ),
            (
                AccelErrorModel::from_g(f64::INFINITY, 0.0).unwrap_err(),
                "accel.bias_std",
            ),
            (
                AccelErrorModel::ideal()
                    .with_scale_factor_std(-1e-4)
                    .unwrap_err(),
                "accel.scale_factor_std",
            ),
            (
                GyroErrorModel::ideal().with_noise_std(-1.0).unwrap_err(),
                "gyro.noise_std",
            ),
            (
                GyroErrorModel::ideal().with_bias_std(f64::NAN).unwrap_err(),
                "gyro.bias_std",
            ),
        ];
        for (e, name) in cases {
            match &e {
                SimError::Parameter(ParameterError {
                    field: n,
                    requirement,
                    ..
                }) => {
                    assert_eq!(*n, name);
                    assert_eq!(*requirement, Requirement::NonNegative);
                }
                other => panic!("{other:?}"),
            }
            assert!(e.to_string().starts_with(name), "{e}");
        }
        let e = GyroErrorModel::new(Vector3::new(0.0, f64::NAN, 0.0), 0.0).unwrap_err();
        assert!(matches!(
            e,
            SimError::Parameter(ParameterError {
                field: "gyro.constant_error",
                ..
            })
        ));
        assert_eq!(
            e.to_string(),
            "gyro.constant_error[1] must be finite, got NaN"
        );
        let e = TriadModel::new(
            Vector3::new(f64::INFINITY, 0.0, 0.0),
            AccelErrorModel::ideal(),
        )
        .unwrap_err();
        assert!(matches!(
            e,
            SimError::Parameter(ParameterError {
                field: "triad.lever_arm",
                ..
            })
        ));
        let dup = vec![config1(0.05).unwrap().sensors()[0].clone(); 2];
        assert!(matches!(
            SensorModel::ideal(&dup).unwrap_err(),
            SimError::Layout(_)
        ));
    }

    #[test]
    fn own_noise_std_wins() {
        let mut sensors = config2(0.05).unwrap().sensors().to_vec();
        sensors[2] = sensors[2].clone().with_noise_std(0.5).unwrap();
        let m = SensorModel::new(
            &sensors,
            AccelErrorModel::new(0.0, 0.1).unwrap(),
            GyroErrorModel::ideal(),
        )
        .unwrap();
        assert_eq!(m.array_noise_std(), &[0.1, 0.1, 0.5, 0.1, 0.1, 0.1]);
    }

    #[test]
    fn draws_are_common_across_layouts_and_switches() {
        let trial = Trial::new(11, 4);
        let a = SensorModel::from_paper(&config1(0.05).unwrap()).unwrap();
        let b = SensorModel::from_paper(&tetrahedron(0.05).unwrap()).unwrap();
        let (ea, eb) = (a.draw_errors(&trial), b.draw_errors(&trial));
        assert_eq!(ea.array_bias[..], eb.array_bias[..6]);
        assert_eq!(ea.triad_bias, eb.triad_bias);
        // no triad: the array and gyro draws are unchanged
        let c = SensorModel::new(
            &config1(0.05).unwrap(),
            AccelErrorModel::from_paper(),
            GyroErrorModel::from_paper(),
        )
        .unwrap();
        let ec = c.draw_errors(&trial);
        assert_eq!(ec.array_bias, ea.array_bias);
        assert_eq!(ec.gyro_constant_error, ea.gyro_constant_error);
        assert_eq!(ec.triad_bias, Vector3::zeros());
        // the paper's gyro error is fixed, not drawn
        assert_eq!(
            ea.gyro_constant_error,
            GyroErrorModel::from_paper().constant_error()
        );
        // different trials draw different biases
        assert_ne!(a.draw_errors(&Trial::new(11, 5)).array_bias, ea.array_bias);
    }

    #[test]
    fn noise_density_gives_the_per_sample_std() {
        // σ = N √(f_s/2): 0.01 °/s/√Hz at 100 Hz is 0.0707 °/s per sample
        let n = 0.01f64.to_radians();
        let s = GyroErrorModel::noise_std_from_density(n, 100.0).unwrap();
        assert!((s - n * 50f64.sqrt()).abs() < 1e-18);
        assert_eq!(GyroErrorModel::noise_std_from_density(0.0, 10.0), Ok(0.0));
        assert!(GyroErrorModel::noise_std_from_density(-1.0, 10.0).is_err());
        assert!(GyroErrorModel::noise_std_from_density(1.0, 0.0).is_err());
        assert!(GyroErrorModel::noise_std_from_density(f64::NAN, 1.0).is_err());
    }
}
