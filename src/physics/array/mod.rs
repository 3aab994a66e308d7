//! Accelerometers, validated layouts and the [`AccelArray`] trait.
//!
//! A single-axis accelerometer is a position `l` (m, from the body reference point `o_b`) and
//! a unit sensing axis `u`; it reads `A = uᵀ f_P`, the specific force at its position projected
//! on its axis (model (*) of `docs/model.md`). A triad is three such sensors at one point.
//!
//! [`Accelerometer::new`] checks one sensor; [`Layout::new`] checks the collection (not empty,
//! no two sensors with the same position and sensing axis). Everything downstream (regressors,
//! identifiability, estimators, budgets) takes any [`AccelArray`], so a user-defined geometry
//! gets it all by handing out its sensors.
//!
//! [`Accelerometer`] and [`AccelArray`] are in the `no_std` core (a fixed array of sensors is
//! an `AccelArray`); [`Layout`] and the presets need `std`.

#[cfg(feature = "std")]
mod duplicates;
mod gyro;
#[cfg(feature = "std")]
mod presets;
#[cfg(all(feature = "serde", feature = "std"))]
mod serde_impl;

pub use gyro::{GyroTriad, GyroUncertainty, MAX_GAIN_CONDITION, ROTATION_TOL};
#[cfg(feature = "std")]
pub use presets::{Preset, UnknownPreset, config1, config2, tetrahedron, triad};

use crate::error::{LayoutError, ParameterError, Requirement};
use nalgebra::{Rotation3, Unit, Vector3};

/// Sensing axes shorter than this (before normalisation) are rejected as zero. The test is
/// on the axis as given, its true Euclidean norm (computed without underflow): `[1e-200,
/// 1e-200, 0]` is rejected, `[1e200, 0, 0]` is accepted and normalised to `[1, 0, 0]`.
pub const MIN_AXIS_NORM: f64 = 1e-9;

/// Two positions closer than this (m) count as the same point when looking for duplicates.
pub const SAME_POSITION_TOL: f64 = 1e-9;

/// Two unit axes whose difference (up to sign) is shorter than this count as the same axis.
pub const SAME_AXIS_TOL: f64 = 1e-9;

/// One single-axis accelerometer: position, unit sensing axis, optional white-noise std,
/// and its calibration: it reads `scale · uᵀ f_P + bias` (`docs/calibration.md` §1; the
/// nominal sensor has scale 1 and bias 0), clips at `range`, and may carry the Cramér–Rao
/// σ of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Accelerometer {
    position: Vector3<f64>,
    axis: Unit<Vector3<f64>>,
    noise_std: Option<f64>,
    scale: f64,
    bias: f64,
    range: Option<f64>,
    uncertainty: Option<AccelUncertainty>,
}

/// The Cramér–Rao σ of a calibrated accelerometer's parameters (`docs/calibration.md` §5).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct AccelUncertainty {
    /// σ of each coordinate of the position (m).
    pub position_std: Vector3<f64>,
    /// σ of the axis direction (rad, over both directions across the axis).
    pub axis_std: f64,
    /// σ of the scale.
    pub scale_std: f64,
    /// σ of the bias (m/s²).
    pub bias_std: f64,
}

impl AccelUncertainty {
    fn check(&self) -> Result<(), ParameterError> {
        Requirement::NonNegative.check_all("position_std", self.position_std.iter().copied())?;
        Requirement::NonNegative.check("axis_std", self.axis_std)?;
        Requirement::NonNegative.check("scale_std", self.scale_std)?;
        Requirement::NonNegative.check("bias_std", self.bias_std)?;
        Ok(())
    }
}

impl Accelerometer {
    /// A sensor at `position` (m, body frame, from the reference point) sensing along `axis`
    /// (any length of at least [`MIN_AXIS_NORM`]; it is normalised). The axis is divided by
    /// its largest absolute component before its norm is taken, so that axes of any finite
    /// length normalise to full accuracy (`[1e200, 0, 0]` gives `[1, 0, 0]`).
    ///
    /// # Errors
    /// A [`ParameterError`] naming `position` or `axis` (a non-finite component), or `axis`
    /// with [`Requirement::LengthAtLeast`] (norm below [`MIN_AXIS_NORM`]).
    pub fn new(position: Vector3<f64>, axis: Vector3<f64>) -> Result<Self, ParameterError> {
        Requirement::Finite.check_all("position", position.iter().copied())?;
        Requirement::Finite.check_all("axis", axis.iter().copied())?;
        let norm = crate::numeric::norm3(&axis);
        Requirement::LengthAtLeast(MIN_AXIS_NORM).check("axis", norm)?;
        // an axis that is already unit (to rounding) is kept bit for bit, so that layouts
        // round-trip through files exactly; any other is scaled to a largest component of
        // one first, whose norm neither overflows nor underflows
        let axis = if (norm - 1.0).abs() <= 4.0 * f64::EPSILON {
            axis
        } else {
            let scaled = axis / axis.amax();
            scaled / scaled.norm()
        };
        Ok(Self {
            position,
            axis: Unit::new_unchecked(axis),
            noise_std: None,
            scale: 1.0,
            bias: 0.0,
            range: None,
            uncertainty: None,
        })
    }

    /// The same sensor with a calibrated `scale` (finite, positive) and `bias` (m/s²): it
    /// reads `scale · uᵀ f_P + bias`.
    ///
    /// # Errors
    /// A [`ParameterError`] naming `scale` or `bias`.
    pub fn with_calibration(mut self, scale: f64, bias: f64) -> Result<Self, ParameterError> {
        Requirement::Positive.check("scale", scale)?;
        Requirement::Finite.check("bias", bias)?;
        self.scale = scale;
        self.bias = bias;
        Ok(self)
    }

    /// The same sensor clipping at `±range` (m/s², finite and positive).
    ///
    /// # Errors
    /// A [`ParameterError`] naming `range`.
    pub fn with_range(mut self, range: f64) -> Result<Self, ParameterError> {
        Requirement::Positive.check("range", range)?;
        self.range = Some(range);
        Ok(self)
    }

    /// The same sensor with the σ of a calibration.
    ///
    /// # Errors
    /// A [`ParameterError`] naming the negative or non-finite field.
    pub fn with_uncertainty(
        mut self,
        uncertainty: AccelUncertainty,
    ) -> Result<Self, ParameterError> {
        uncertainty.check()?;
        self.uncertainty = Some(uncertainty);
        Ok(self)
    }

    /// Scale (1 for a nominal sensor).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Bias (m/s², 0 for a nominal sensor).
    pub fn bias(&self) -> f64 {
        self.bias
    }

    /// The magnitude its readings clip at (m/s²), if known.
    pub fn range(&self) -> Option<f64> {
        self.range
    }

    /// The σ of its calibration, if it has one.
    pub fn uncertainty(&self) -> Option<&AccelUncertainty> {
        self.uncertainty.as_ref()
    }

    /// Whether it has the nominal scale 1 and bias 0.
    pub fn is_nominal(&self) -> bool {
        self.scale == 1.0 && self.bias == 0.0
    }

    /// The reading of a unit-scale, zero-bias sensor that a raw `reading` of this one
    /// stands for, `(reading − bias) / scale` (m/s²).
    pub fn corrected(&self, reading: f64) -> f64 {
        (reading - self.bias) / self.scale
    }

    /// The same sensor with its own white-noise standard deviation `std` (m/s²); it takes
    /// precedence over the default of a noise model.
    ///
    /// # Errors
    /// A [`ParameterError`] (`noise_std`) when `std` is negative, NaN or infinite.
    pub fn with_noise_std(mut self, std: f64) -> Result<Self, ParameterError> {
        Requirement::NonNegative.check("noise_std", std)?;
        self.noise_std = Some(std);
        Ok(self)
    }

    /// Position `l` (m) in the body frame, from the reference point.
    pub fn position(&self) -> &Vector3<f64> {
        &self.position
    }

    /// Unit sensing axis `u`. Body frame.
    pub fn axis(&self) -> &Unit<Vector3<f64>> {
        &self.axis
    }

    /// The sensor's own white-noise standard deviation (m/s²), if it has one.
    pub fn noise_std(&self) -> Option<f64> {
        self.noise_std
    }

    /// The moment arm `l × u` (m): the sensor's tangential regressor row, since
    /// `uᵀ (ω̇ × l) = (l × u)ᵀ ω̇` (row `T_i` of the model, `docs/model.md`). Body frame.
    pub fn moment_arm(&self) -> Vector3<f64> {
        self.position.cross(&self.axis)
    }

    /// This sensor after rotating the body by `rotation` (position and axis both rotated).
    /// Body frame.
    pub fn rotated(&self, rotation: &Rotation3<f64>) -> Self {
        Self {
            position: rotation * self.position,
            axis: Unit::new_normalize(rotation * self.axis.into_inner()),
            // the position σ are per coordinate and do not turn with it
            uncertainty: None,
            ..self.clone()
        }
    }

    /// This sensor moved by `offset` (m), e.g. to express a layout about another reference
    /// point. Body frame.
    pub fn translated(&self, offset: &Vector3<f64>) -> Self {
        Self {
            position: self.position + offset,
            ..self.clone()
        }
    }

    fn same_line_as(&self, other: &Self) -> bool {
        // the naive norm is right here whatever the coordinates: squares that overflow mean
        // a distance far above the tolerance, squares that underflow one far below it; the
        // component test first is cheap, and it is what the grid of `duplicates` relies on
        let d = self.position - other.position;
        d.amax() <= SAME_POSITION_TOL
            && d.norm() <= SAME_POSITION_TOL
            && ((self.axis.as_ref() - other.axis.as_ref()).norm() <= SAME_AXIS_TOL
                || (self.axis.as_ref() + other.axis.as_ref()).norm() <= SAME_AXIS_TOL)
    }
}

/// A geometry of single-axis accelerometers.
///
/// The only required method hands out the sensors, in reading order (sensor `i` produces
/// reading `A_{i+1}`, column `a{i+1}`). Regressors ([`crate::model`]), estimators
/// ([`crate::solve`]) and budgets ([`crate::budget`]) are built on top, and call
/// [`AccelArray::validate`] first, so a user geometry that skips [`Layout`] is still checked.
///
/// ```
/// use leverarm::array::{AccelArray, Accelerometer};
/// use nalgebra::Vector3;
///
/// /// Two triads on a bar of half-length `h` along x.
/// struct Bar { sensors: Vec<Accelerometer> }
///
/// impl AccelArray for Bar {
///     fn accelerometers(&self) -> &[Accelerometer] { &self.sensors }
/// }
///
/// let mut sensors = Vec::new();
/// for x in [-0.1, 0.1] {
///     for axis in [Vector3::x(), Vector3::y(), Vector3::z()] {
///         sensors.push(Accelerometer::new(Vector3::new(x, 0.0, 0.0), axis).unwrap());
///     }
/// }
/// let bar = Bar { sensors };
/// assert_eq!(bar.len(), 6);
/// assert!(bar.validate().is_ok());
/// ```
pub trait AccelArray {
    /// The sensors, in reading order.
    fn accelerometers(&self) -> &[Accelerometer];

    /// Number of sensors `N`.
    fn len(&self) -> usize {
        self.accelerometers().len()
    }

    /// `true` when there are no sensors (never for a [`Layout`]).
    fn is_empty(&self) -> bool {
        self.accelerometers().is_empty()
    }

    /// Check the collection-level rules of [`Layout::new`]: at least one sensor, no two with
    /// the same position and sensing axis (up to sign).
    ///
    /// # Errors
    /// [`LayoutError::Empty`] or [`LayoutError::Duplicate`].
    fn validate(&self) -> Result<(), LayoutError> {
        check_collection(self.accelerometers())
    }
}

/// Up to this many sensors the duplicate check scans all pairs; above, with `std`, it sorts
/// the positions into a grid ([`duplicates`], `O(N log N)`, the same answer).
#[cfg(feature = "std")]
const ALL_PAIRS_MAX: usize = 32;

fn check_collection(sensors: &[Accelerometer]) -> Result<(), LayoutError> {
    if sensors.is_empty() {
        return Err(LayoutError::Empty);
    }
    #[cfg(feature = "std")]
    let duplicate = if sensors.len() > ALL_PAIRS_MAX {
        duplicates::first_duplicate(sensors)
    } else {
        first_duplicate_all_pairs(sensors)
    };
    #[cfg(not(feature = "std"))]
    let duplicate = first_duplicate_all_pairs(sensors);
    match duplicate {
        Some((first, second)) => Err(LayoutError::Duplicate { first, second }),
        None => Ok(()),
    }
}

/// The first duplicate pair `(first, second)` by scanning all pairs: the smallest `second`
/// that repeats an earlier sensor, and the smallest `first` it repeats.
fn first_duplicate_all_pairs(sensors: &[Accelerometer]) -> Option<(usize, usize)> {
    for (j, b) in sensors.iter().enumerate() {
        for (i, a) in sensors[..j].iter().enumerate() {
            if a.same_line_as(b) {
                return Some((i, j));
            }
        }
    }
    None
}

/// A validated layout of single-axis accelerometers (feature `std`).
///
/// Built with [`Layout::new`], from position/axis arrays with [`Layout::from_arrays`], from a
/// preset ([`config1`], [`config2`], [`tetrahedron`]) or, with the `serde` feature, from JSON
/// or TOML (validated on deserialisation; axes are normalised):
///
/// ```json
/// {"accelerometers":[{"position":[0,0,-0.05],"axis":[1,1,0],"noise_std":0.001}, ...]}
/// ```
#[cfg(feature = "std")]
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "serde_impl::RawLayout", into = "serde_impl::RawLayout")
)]
pub struct Layout {
    sensors: Vec<Accelerometer>,
    gyros: Vec<GyroTriad>,
}

#[cfg(feature = "std")]
impl Layout {
    /// A layout of the given sensors, in reading order.
    ///
    /// # Errors
    /// [`LayoutError::Empty`] for no sensors, [`LayoutError::Duplicate`] for two sensors at
    /// the same position with the same sensing axis (up to sign).
    pub fn new(sensors: Vec<Accelerometer>) -> Result<Self, LayoutError> {
        check_collection(&sensors)?;
        Ok(Self {
            sensors,
            gyros: Vec::new(),
        })
    }

    /// This layout with the gyro triads `gyros` (`g1`, `g2`, … in order), replacing any it
    /// had.
    pub fn with_gyros(mut self, gyros: Vec<GyroTriad>) -> Self {
        self.gyros = gyros;
        self
    }

    /// The gyro triads (empty for a layout of accelerometers only).
    pub fn gyros(&self) -> &[GyroTriad] {
        &self.gyros
    }

    /// Whether every accelerometer has the nominal scale and bias (its readings need no
    /// correction).
    pub fn is_nominal(&self) -> bool {
        self.sensors.iter().all(Accelerometer::is_nominal)
    }

    /// A layout from positions (m) and sensing axes (any non-zero length), sensor `i` being
    /// `positions[i]`, `axes[i]`.
    ///
    /// # Errors
    /// Any per-sensor error of [`Accelerometer::new`] (as [`LayoutError::Sensor`] naming the
    /// sensor), a length mismatch ([`LayoutError::Shape`], `axes`), or the collection
    /// errors of [`Layout::new`].
    pub fn from_arrays(positions: &[[f64; 3]], axes: &[[f64; 3]]) -> Result<Self, LayoutError> {
        crate::error::ShapeError::check("axes (one per position)", positions.len(), axes.len())?;
        let sensors = positions
            .iter()
            .zip(axes)
            .enumerate()
            .map(|(index, (p, u))| {
                Accelerometer::new(Vector3::from(*p), Vector3::from(*u))
                    .map_err(|error| LayoutError::Sensor { index, error })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::new(sensors)
    }

    /// The sensors, in reading order.
    pub fn sensors(&self) -> &[Accelerometer] {
        &self.sensors
    }

    /// Sensor `index` (0-based), if there is one.
    pub fn get(&self, index: usize) -> Option<&Accelerometer> {
        self.sensors.get(index)
    }

    /// This layout with every sensor rotated by `rotation` (a body rotation: positions and
    /// axes both turn). Body frame.
    pub fn rotated(&self, rotation: &Rotation3<f64>) -> Self {
        Self {
            sensors: self.sensors.iter().map(|s| s.rotated(rotation)).collect(),
            gyros: self.gyros.iter().map(|g| g.rotated(rotation)).collect(),
        }
    }

    /// This layout with every sensor given the same noise std (m/s²), replacing their own.
    ///
    /// # Errors
    /// [`LayoutError::Sensor`] (`noise_std`) for a negative or non-finite `std` (named after
    /// sensor `a1`).
    pub fn with_noise_std(&self, std: f64) -> Result<Self, LayoutError> {
        let sensors = self
            .sensors
            .iter()
            .enumerate()
            .map(|(index, s)| {
                s.clone()
                    .with_noise_std(std)
                    .map_err(|error| LayoutError::Sensor { index, error })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            sensors,
            gyros: self.gyros.clone(),
        })
    }

    /// Append the sensors of `other` after this layout's (e.g. to combine triads).
    ///
    /// # Errors
    /// [`LayoutError::Duplicate`] when a sensor of `other` repeats one of this layout.
    pub fn concat(&self, other: &Layout) -> Result<Self, LayoutError> {
        let mut sensors = self.sensors.clone();
        sensors.extend(other.sensors.iter().cloned());
        let mut gyros = self.gyros.clone();
        gyros.extend(other.gyros.iter().cloned());
        Ok(Self::new(sensors)?.with_gyros(gyros))
    }

    /// The largest distance of a sensor from the reference point (m), the layout's size
    /// (computed without overflow or underflow, for positions of any finite size).
    pub fn radius(&self) -> f64 {
        self.sensors
            .iter()
            .map(|s| crate::numeric::norm3(s.position()))
            .fold(0.0, f64::max)
    }
}

#[cfg(feature = "std")]
impl AccelArray for Layout {
    fn accelerometers(&self) -> &[Accelerometer] {
        &self.sensors
    }
}

impl AccelArray for [Accelerometer] {
    fn accelerometers(&self) -> &[Accelerometer] {
        self
    }
}

impl<const N: usize> AccelArray for [Accelerometer; N] {
    fn accelerometers(&self) -> &[Accelerometer] {
        self
    }
}

#[cfg(feature = "std")]
impl AccelArray for Vec<Accelerometer> {
    fn accelerometers(&self) -> &[Accelerometer] {
        self
    }
}

impl<A: AccelArray + ?Sized> AccelArray for &A {
    fn accelerometers(&self) -> &[Accelerometer] {
        (**self).accelerometers()
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    #[test]
    fn axis_is_normalised() {
        let a = Accelerometer::new(v(0.0, 0.0, 0.0), v(0.0, 3.0, 4.0)).unwrap();
        assert!((a.axis().norm() - 1.0).abs() < 1e-15);
        assert_eq!(a.axis().y, 0.6);
    }

    #[test]
    fn radius_of_huge_and_tiny_layouts() {
        for s in [1e-200, 1.0, 1e200] {
            let a = Accelerometer::new(v(3.0 * s, 0.0, 4.0 * s), v(1.0, 0.0, 0.0)).unwrap();
            let b = Accelerometer::new(v(0.0, s, 0.0), v(0.0, 1.0, 0.0)).unwrap();
            let l = Layout::new(vec![a, b]).unwrap();
            assert!((l.radius() / (5.0 * s) - 1.0).abs() <= 4.0 * f64::EPSILON);
        }
    }

    #[test]
    fn rejects_non_finite_position() {
        let e = Accelerometer::new(v(f64::NAN, 0.0, 0.0), v(1.0, 0.0, 0.0)).unwrap_err();
        assert_eq!((e.field, e.requirement), ("position", Requirement::Finite));
        let e = Accelerometer::new(v(0.0, f64::INFINITY, 0.0), v(1.0, 0.0, 0.0)).unwrap_err();
        assert_eq!(
            e,
            ParameterError::new("position", Requirement::Finite, f64::INFINITY).with_component(1)
        );
    }

    #[test]
    fn rejects_non_finite_axis() {
        let e = Accelerometer::new(v(0.0, 0.0, 0.0), v(1.0, f64::NAN, 0.0)).unwrap_err();
        assert_eq!((e.field, e.requirement), ("axis", Requirement::Finite));
    }

    #[test]
    fn rejects_zero_and_near_zero_axis() {
        let e = Accelerometer::new(v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.0)).unwrap_err();
        assert_eq!(e.requirement, Requirement::LengthAtLeast(MIN_AXIS_NORM));
        let e = Accelerometer::new(v(0.0, 0.0, 0.0), v(1e-12, 0.0, 0.0)).unwrap_err();
        assert_eq!((e.field, e.value), ("axis", 1e-12));
    }

    #[test]
    fn rejects_bad_noise() {
        let a = Accelerometer::new(v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0)).unwrap();
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let e = a.clone().with_noise_std(bad).unwrap_err();
            assert_eq!(e.field, "noise_std", "{bad}");
        }
        assert_eq!(a.with_noise_std(0.0).unwrap().noise_std(), Some(0.0));
    }

    #[test]
    fn rejects_empty_layout() {
        assert_eq!(Layout::new(vec![]).unwrap_err(), LayoutError::Empty);
    }

    #[test]
    fn rejects_duplicates_up_to_sign() {
        let a = Accelerometer::new(v(0.1, 0.0, 0.0), v(0.0, 1.0, 0.0)).unwrap();
        let b = Accelerometer::new(v(0.0, 0.1, 0.0), v(0.0, 1.0, 0.0)).unwrap();
        let c = Accelerometer::new(v(0.1, 0.0, 0.0), v(0.0, -2.0, 0.0)).unwrap();
        let e = Layout::new(vec![a.clone(), b.clone(), c]).unwrap_err();
        assert_eq!(
            e,
            LayoutError::Duplicate {
                first: 0,
                second: 2
            }
        );
        assert_eq!(
            e.to_string(),
            "sensors a1 and a3 have the same position and sensing axis"
        );
        // same position, different axis is fine; so is same axis elsewhere
        let d = Accelerometer::new(v(0.1, 0.0, 0.0), v(1.0, 0.0, 0.0)).unwrap();
        assert!(Layout::new(vec![a, b, d]).is_ok());
    }

    #[test]
    fn from_arrays_names_the_sensor() {
        let e = Layout::from_arrays(
            &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            &[
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [0.0, 0.0, 0.0],
            ],
        )
        .unwrap_err();
        assert!(matches!(
            e,
            LayoutError::Sensor {
                index: 3,
                error: ParameterError { field: "axis", .. }
            }
        ));
        assert_eq!(
            e.to_string(),
            "sensor a4: axis must have a length of at least 1e-9, got 0"
        );
        assert!(Layout::from_arrays(&[[0.0; 3]], &[]).is_err());
    }

    #[test]
    fn user_arrays_are_validated_by_the_trait() {
        let a = Accelerometer::new(v(0.1, 0.0, 0.0), v(0.0, 1.0, 0.0)).unwrap();
        let sensors = vec![a.clone(), a];
        assert!(matches!(
            sensors.validate(),
            Err(LayoutError::Duplicate { .. })
        ));
        let none: Vec<Accelerometer> = vec![];
        assert_eq!(none.validate(), Err(LayoutError::Empty));
    }

    #[test]
    fn rotation_keeps_moment_arm_consistent() {
        let a = Accelerometer::new(v(0.1, -0.2, 0.3), v(1.0, 2.0, -0.5)).unwrap();
        let r = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
        let b = a.rotated(&r);
        assert!((b.moment_arm() - r * a.moment_arm()).norm() < 1e-14);
    }
}
