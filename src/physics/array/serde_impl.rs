//! serde for layouts: deserialise into raw structs, then validate with `TryFrom`, so a file can
//! never bypass [`Layout::new`].

use super::{AccelUncertainty, Accelerometer, GyroTriad, GyroUncertainty, Layout};
use crate::error::{LayoutError, LayoutMember, ParameterError};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// One accelerometer as written in a file: the nominal fields, and those of a calibration
/// (`docs/calibration.md`), all optional but the position and axis.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAccelerometer {
    position: [f64; 3],
    axis: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    noise_std: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scale: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    bias: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    range: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    position_std: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    axis_std: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scale_std: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    bias_std: Option<f64>,
}

/// One gyro triad as written in a file: `axes` (rows: the chip's axes in the body frame),
/// and optionally its calibration (`gain`, rows per channel, reading = `gain · ω + bias`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGyro {
    axes: [[f64; 3]; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gain: Option<[[f64; 3]; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    bias: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    range: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    noise_std: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gain_std: Option<[[f64; 3]; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    bias_std: Option<[f64; 3]>,
}

/// A layout as written in a file (`Layout` deserialises through it with
/// `#[serde(try_from)]`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawLayout {
    accelerometers: Vec<RawAccelerometer>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    gyros: Vec<RawGyro>,
}

fn rows(m: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| m[r][c])
}

fn to_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    core::array::from_fn(|r| core::array::from_fn(|c| m[(r, c)]))
}

/// The σ fields of one sensor: all given, or none.
fn complete<T: Copy>(
    sensor: LayoutMember,
    fields: &[(&'static str, Option<T>)],
) -> Result<Option<Vec<T>>, LayoutError> {
    let given = fields.iter().find(|f| f.1.is_some());
    let missing = fields.iter().find(|f| f.1.is_none());
    match (given, missing) {
        (None, _) => Ok(None),
        (Some(_), None) => Ok(Some(fields.iter().filter_map(|f| f.1).collect())),
        (Some(g), Some(m)) => Err(LayoutError::Incomplete {
            sensor,
            given: g.0,
            missing: m.0,
        }),
    }
}

impl RawAccelerometer {
    fn sensor(self, index: usize) -> Result<Accelerometer, LayoutError> {
        let sigmas = complete(
            LayoutMember::Accelerometer(index),
            &[
                ("position_std", self.position_std.map(|_| 0.0)),
                ("axis_std", self.axis_std),
                ("scale_std", self.scale_std),
                ("bias_std", self.bias_std),
            ],
        )?;
        self.checked(sigmas.is_some())
            .map_err(|error| LayoutError::Sensor { index, error })
    }

    fn checked(self, with_sigmas: bool) -> Result<Accelerometer, ParameterError> {
        let mut s = Accelerometer::new(Vector3::from(self.position), Vector3::from(self.axis))?;
        if let Some(std) = self.noise_std {
            s = s.with_noise_std(std)?;
        }
        if self.scale.is_some() || self.bias.is_some() {
            s = s.with_calibration(self.scale.unwrap_or(1.0), self.bias.unwrap_or(0.0))?;
        }
        if let Some(r) = self.range {
            s = s.with_range(r)?;
        }
        if let (true, Some(p), Some(a), Some(sc), Some(b)) = (
            with_sigmas,
            self.position_std,
            self.axis_std,
            self.scale_std,
            self.bias_std,
        ) {
            s = s.with_uncertainty(AccelUncertainty {
                position_std: Vector3::from(p),
                axis_std: a,
                scale_std: sc,
                bias_std: b,
            })?;
        }
        Ok(s)
    }

    fn of(s: &Accelerometer) -> Self {
        let u = s.uncertainty();
        Self {
            position: (*s.position()).into(),
            axis: s.axis().into_inner().into(),
            noise_std: s.noise_std(),
            scale: (s.scale() != 1.0).then_some(s.scale()),
            bias: (s.bias() != 0.0).then_some(s.bias()),
            range: s.range(),
            position_std: u.map(|u| u.position_std.into()),
            axis_std: u.map(|u| u.axis_std),
            scale_std: u.map(|u| u.scale_std),
            bias_std: u.map(|u| u.bias_std),
        }
    }
}

impl RawGyro {
    fn triad(self, index: usize) -> Result<GyroTriad, LayoutError> {
        complete(
            LayoutMember::Gyro(index),
            &[
                ("gain_std", self.gain_std.map(|_| 0.0)),
                ("bias_std", self.bias_std.map(|_| 0.0)),
            ],
        )?;
        self.checked()
            .map_err(|error| LayoutError::Gyro { index, error })
    }

    fn checked(self) -> Result<GyroTriad, ParameterError> {
        let mut g = GyroTriad::new(rows(&self.axes))?;
        if self.gain.is_some() || self.bias.is_some() {
            let gain = self.gain.map_or(*g.gain(), |m| rows(&m));
            g = g.with_calibration(gain, self.bias.map_or_else(Vector3::zeros, Vector3::from))?;
        }
        if let Some(r) = self.range {
            g = g.with_range(r)?;
        }
        if let Some(s) = self.noise_std {
            g = g.with_noise_std(s)?;
        }
        if let (Some(gs), Some(bs)) = (self.gain_std, self.bias_std) {
            g = g.with_uncertainty(GyroUncertainty {
                gain_std: rows(&gs),
                bias_std: Vector3::from(bs),
            })?;
        }
        Ok(g)
    }

    fn of(g: &GyroTriad) -> Self {
        let calibrated = g.gain() != g.axes().matrix() || *g.bias() != Vector3::zeros();
        let u = g.uncertainty();
        Self {
            axes: to_rows(g.axes().matrix()),
            gain: calibrated.then(|| to_rows(g.gain())),
            bias: calibrated.then(|| (*g.bias()).into()),
            range: g.range(),
            noise_std: g.noise_std(),
            gain_std: u.map(|u| to_rows(&u.gain_std)),
            bias_std: u.map(|u| u.bias_std.into()),
        }
    }
}

impl TryFrom<RawLayout> for Layout {
    type Error = LayoutError;

    fn try_from(raw: RawLayout) -> Result<Self, Self::Error> {
        let sensors = raw
            .accelerometers
            .into_iter()
            .enumerate()
            .map(|(index, r)| r.sensor(index))
            .collect::<Result<Vec<_>, _>>()?;
        let gyros = raw
            .gyros
            .into_iter()
            .enumerate()
            .map(|(index, r)| r.triad(index))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Layout::new(sensors)?.with_gyros(gyros))
    }
}

impl From<Layout> for RawLayout {
    fn from(layout: Layout) -> Self {
        RawLayout {
            accelerometers: layout.sensors().iter().map(RawAccelerometer::of).collect(),
            gyros: layout.gyros().iter().map(RawGyro::of).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::array::{Layout, config1, tetrahedron};

    #[test]
    fn json_round_trip() {
        let l = config1(0.05).unwrap();
        let s = serde_json::to_string(&l).unwrap();
        assert!(s.starts_with("{\"accelerometers\":[{\"position\":[0.0,0.0,-0.05],"));
        let back: Layout = serde_json::from_str(&s).unwrap();
        assert_eq!(back, l);
    }

    #[test]
    fn toml_round_trip() {
        let l = tetrahedron(0.1).unwrap().with_noise_std(1e-3).unwrap();
        let s = toml::to_string(&l).unwrap();
        let back: Layout = toml::from_str(&s).unwrap();
        assert_eq!(back, l);
    }

    #[test]
    fn a_calibrated_layout_round_trips() {
        let s = r#"{"accelerometers":[{"position":[0.01,0,0],"axis":[1,0,0],"noise_std":0.04,"scale":1.002,"bias":-0.3,"range":156.9,"position_std":[1e-5,2e-5,3e-5],"axis_std":5e-5,"scale_std":4e-5,"bias_std":2e-4},{"position":[0,0.01,0],"axis":[0,1,0]}],"gyros":[{"axes":[[0,-1,0],[-1,0,0],[0,0,-1]],"gain":[[0.01,-1.01,0],[-0.99,0,0.02],[0,0,-1]],"bias":[0.01,0,-0.02],"range":34.9,"noise_std":0.004,"gain_std":[[1e-3,1e-3,1e-3],[1e-3,1e-3,1e-3],[1e-3,1e-3,1e-3]],"bias_std":[1e-4,1e-4,1e-4]}]}"#;
        let l: Layout = serde_json::from_str(s).unwrap();
        assert_eq!(l.sensors()[0].scale(), 1.002);
        assert_eq!(l.sensors()[0].uncertainty().unwrap().position_std.y, 2e-5);
        assert!(l.sensors()[1].is_nominal());
        assert_eq!(l.gyros().len(), 1);
        assert_eq!(l.gyros()[0].gain()[(0, 1)], -1.01);
        let back: Layout = serde_json::from_str(&serde_json::to_string(&l).unwrap()).unwrap();
        assert_eq!(back, l);
        let partial = r#"{"accelerometers":[{"position":[0,0,0],"axis":[1,0,0],"position_std":[1e-5,1e-5,1e-5]}]}"#;
        let e = serde_json::from_str::<Layout>(partial)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sensor a1: position_std is given without axis_std"),
            "{e}"
        );
        let skew = r#"{"accelerometers":[{"position":[0,0,0],"axis":[1,0,0]}],"gyros":[{"axes":[[1,0,0],[0,1,0],[0,0,2]]}]}"#;
        let e = serde_json::from_str::<Layout>(skew)
            .unwrap_err()
            .to_string();
        assert!(e.contains("gyro g1: axes (orthonormality)"), "{e}");
    }

    #[test]
    fn axes_are_normalised_on_load() {
        let s = r#"{"accelerometers":[{"position":[0,0,0],"axis":[0,0,5],"noise_std":0.001}]}"#;
        let l: Layout = serde_json::from_str(s).unwrap();
        assert_eq!(l.sensors()[0].axis().z, 1.0);
        assert_eq!(l.sensors()[0].noise_std(), Some(0.001));
    }

    #[test]
    fn deserialisation_validates() {
        let zero = r#"{"accelerometers":[{"position":[0,0,0],"axis":[1,0,0]},{"position":[1,0,0],"axis":[0,0,0]}]}"#;
        let e = serde_json::from_str::<Layout>(zero)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sensor a2: axis must have a length of at least"),
            "{e}"
        );
        let dup = r#"{"accelerometers":[{"position":[0,0,0],"axis":[1,0,0]},{"position":[0,0,0],"axis":[1,0,0]}]}"#;
        let e = serde_json::from_str::<Layout>(dup).unwrap_err().to_string();
        assert!(e.contains("sensors a1 and a2"), "{e}");
        let empty = r#"{"accelerometers":[]}"#;
        assert!(serde_json::from_str::<Layout>(empty).is_err());
        let noise = r#"{"accelerometers":[{"position":[0,0,0],"axis":[1,0,0],"noise_std":-1}]}"#;
        let e = serde_json::from_str::<Layout>(noise)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sensor a1: noise_std"), "{e}");
        let unknown = r#"{"accelerometers":[{"position":[0,0,0],"axis":[1,0,0],"gain":2}]}"#;
        assert!(serde_json::from_str::<Layout>(unknown).is_err());
        let short = r#"{"accelerometers":[{"position":[0,0],"axis":[1,0,0]}]}"#;
        assert!(serde_json::from_str::<Layout>(short).is_err());
    }
}
