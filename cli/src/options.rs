//! Option values: clap value parsers that refuse what is not a number, not finite, or outside
//! the physical range of the quantity ([`Bounds`]), so that an absurd value (`--arm 1e200`)
//! is an error naming its option and range instead of a failed factorisation or a NaN later.
//!
//! Vector options take `x,y,z` ([`Bounds::parse_vec3`]); a value that starts with `-` works
//! as `--omega=-1,2,3` and, with `allow_hyphen_values = true` (every number option of this
//! CLI has it), as `--omega -1,2,3`.

use crate::text::quote;
use leverarm::array::Preset;
use leverarm_tools::Num;
use nalgebra::Vector3;

/// The closed range `[min, max]` of a physical quantity, with its unit for messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Smallest value allowed.
    pub min: f64,
    /// Largest value allowed.
    pub max: f64,
    /// Unit, for messages (`m`, `Hz`, ...).
    pub unit: &'static str,
}

/// A lever arm of a preset, m: 1 µm to 1 km.
pub const ARM: Bounds = Bounds::new(1e-6, 1e3, "m");
/// A position or lever-arm component, m: within 1 km of the reference point.
pub const POSITION: Bounds = Bounds::new(-1e3, 1e3, "m");
/// An accelerometer noise std, m/s² (1e-12 m/s² to about 1000 g).
pub const ACCEL_STD: Bounds = Bounds::new(1e-12, 1e4, "m/s²");
/// An accelerometer bias or noise std that may be zero (simulation), m/s².
pub const ACCEL_STD_OR_ZERO: Bounds = Bounds::new(0.0, 1e4, "m/s²");
/// A body-rate component, rad/s (about 1600 revolutions per second).
pub const RATE: Bounds = Bounds::new(-1e4, 1e4, "rad/s");
/// A gyro-error component, rad/s.
pub const GYRO_ERROR: Bounds = Bounds::new(-1e2, 1e2, "rad/s");
/// A gyro noise std or error bound that may be zero (a simulated gyro without noise, a
/// perfect gyro's error bound), rad/s.
pub const GYRO_STD: Bounds = Bounds::new(0.0, 1e2, "rad/s");
/// The white-noise std of a gyro that an estimate or a bound is weighted by, rad/s: positive,
/// from 1e-9 rad/s (far below any gyro made) so that its information, against the array's at
/// the smallest accelerometer noise, stays within what the fused design can factorise.
pub const GYRO_NOISE: Bounds = Bounds::new(1e-9, 1e2, "rad/s");
/// A gyro range per channel, rad/s.
pub const GYRO_RANGE: Bounds = Bounds::new(1e-3, 1e4, "rad/s");
/// A sample interval, s.
pub const DT: Bounds = Bounds::new(1e-9, 1e6, "s");
/// A sample rate, Hz.
pub const SAMPLE_RATE: Bounds = Bounds::new(1e-3, 1e7, "Hz");
/// A filter cutoff, Hz (also below half the sample rate).
pub const CUTOFF: Bounds = Bounds::new(1e-6, 1e7, "Hz");
/// A time constant, s (also at least four sample intervals).
pub const TIME_CONSTANT: Bounds = Bounds::new(1e-6, 1e9, "s");
/// A simulated duration, s.
pub const DURATION: Bounds = Bounds::new(1e-6, 1e10, "s");
/// A vibration frequency, Hz.
pub const VIBRATION_FREQ: Bounds = Bounds::new(1e-6, 1e4, "Hz");
/// A vibration amplitude θ_m = γ_m, degrees.
pub const AMPLITUDE_DEG: Bounds = Bounds::new(0.0, 90.0, "°");

impl Bounds {
    /// The range `[min, max]` in `unit`.
    pub const fn new(min: f64, max: f64, unit: &'static str) -> Self {
        Self { min, max, unit }
    }

    /// `[min, max] unit`, for messages.
    pub fn describe(&self) -> String {
        format!("[{}, {}] {}", Num(self.min), Num(self.max), self.unit)
    }

    /// `v` if it is in the range.
    ///
    /// # Errors
    /// A message giving the range and `v`.
    pub fn check(&self, v: f64) -> Result<f64, String> {
        if v >= self.min && v <= self.max {
            Ok(v)
        } else {
            Err(format!("must be in {}, got {}", self.describe(), Num(v)))
        }
    }

    /// clap value parser: a finite number in the range.
    ///
    /// # Errors
    /// A message saying why `s` is not one; clap prefixes it with the option's name.
    pub fn parse(&self, s: &str) -> Result<f64, String> {
        self.check(parse_finite(s)?)
    }

    /// clap value parser: `x,y,z`, each component finite and in the range.
    ///
    /// # Errors
    /// A message naming the component (`x`, `y` or `z`) at fault, or the component count.
    pub fn parse_vec3(&self, s: &str) -> Result<Vector3<f64>, String> {
        let parts: Vec<&str> = s.split(',').collect();
        if parts.len() != 3 {
            return Err(format!(
                "expected 3 comma-separated components x,y,z, found {}",
                parts.len()
            ));
        }
        let mut v = Vector3::zeros();
        for (k, (name, part)) in ["x", "y", "z"].iter().zip(&parts).enumerate() {
            v[k] = self
                .parse(part)
                .map_err(|e| format!("component {name}: {e}"))?;
        }
        Ok(v)
    }
}

/// Parse a finite number; the message says what is wrong with `s` (quoted, bounded).
///
/// # Errors
/// An empty value, text, NaN or an infinity.
pub fn parse_finite(s: &str) -> Result<f64, String> {
    let t = s.trim();
    if t.is_empty() {
        return Err("empty value, expected a number".to_owned());
    }
    let v: f64 = t
        .parse()
        .map_err(|_| format!("cannot parse `{}` as a number", quote(t)))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!(
            "`{}` is not finite (NaN and infinities are not allowed)",
            quote(t)
        ))
    }
}

/// clap value parser for a preset name (`config1`, `config2`, `tetrahedron`).
///
/// # Errors
/// The library's message listing the valid names.
pub fn parse_preset(s: &str) -> Result<Preset, String> {
    let t = s.trim();
    t.parse::<Preset>().map_err(|_| {
        format!(
            "unknown preset `{}`: expected config1, config2 or tetrahedron",
            quote(t)
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vectors_parse_and_name_the_component() {
        assert_eq!(
            RATE.parse_vec3("-1,2,3").unwrap(),
            Vector3::new(-1.0, 2.0, 3.0)
        );
        assert_eq!(
            RATE.parse_vec3(" 1e-3 , -2 ,0").unwrap(),
            Vector3::new(1e-3, -2.0, 0.0)
        );
        let e = RATE.parse_vec3("1,2").unwrap_err();
        assert!(e.contains("found 2"), "{e}");
        let e = RATE.parse_vec3("1,x,3").unwrap_err();
        assert!(e.starts_with("component y: cannot parse `x`"), "{e}");
        let e = RATE.parse_vec3("1,2,nan").unwrap_err();
        assert!(
            e.starts_with("component z:") && e.contains("not finite"),
            "{e}"
        );
        assert!(RATE.parse_vec3("1,2,3,4").is_err());
        assert!(
            RATE.parse_vec3("1,,3")
                .unwrap_err()
                .contains("component y: empty")
        );
        let e = POSITION.parse_vec3("1e200,0,0").unwrap_err();
        assert_eq!(e, "component x: must be in [-1000, 1000] m, got 1e200");
    }

    #[test]
    fn scalars_are_finite_and_in_range() {
        assert_eq!(ARM.parse("0.05").unwrap(), 0.05);
        for bad in ["0", "-1", "nan", "inf", "", "x", "-0", "1e200", "1e-300"] {
            assert!(ARM.parse(bad).is_err(), "{bad}");
        }
        assert_eq!(GYRO_STD.parse("0").unwrap(), 0.0);
        assert!(GYRO_STD.parse("-1e-9").is_err());
        let e = SAMPLE_RATE.parse("1e-308").unwrap_err();
        assert_eq!(e, "must be in [0.001, 10000000] Hz, got 1e-308");
        assert_eq!(parse_preset("config2").unwrap(), Preset::Config2);
        assert!(parse_preset("config3").unwrap_err().contains("config3"));
        let e = parse_finite(&"7x".repeat(100_000)).unwrap_err();
        assert!(e.len() < 100, "{e}");
    }
}
