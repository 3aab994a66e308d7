//! serde for layouts: deserialise into raw structs, then validate with `TryFrom`, so a file can
//! never bypass [`Layout::new`].

use super::{Accelerometer, Layout};
use crate::error::LayoutError;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// One accelerometer as written in a file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAccelerometer {
    position: [f64; 3],
    axis: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    noise_std: Option<f64>,
}

/// A layout as written in a file (`Layout` deserialises through it with
/// `#[serde(try_from)]`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawLayout {
    accelerometers: Vec<RawAccelerometer>,
}

impl TryFrom<RawLayout> for Layout {
    type Error = LayoutError;

    fn try_from(raw: RawLayout) -> Result<Self, Self::Error> {
        let sensors = raw
            .accelerometers
            .into_iter()
            .enumerate()
            .map(|(index, r)| {
                let s = Accelerometer::new(Vector3::from(r.position), Vector3::from(r.axis));
                let s = match r.noise_std {
                    Some(std) => s.and_then(|s| s.with_noise_std(std)),
                    None => s,
                };
                s.map_err(|error| LayoutError::Sensor { index, error })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Layout::new(sensors)
    }
}

impl From<Layout> for RawLayout {
    fn from(layout: Layout) -> Self {
        RawLayout {
            accelerometers: layout
                .sensors
                .iter()
                .map(|s| RawAccelerometer {
                    position: (*s.position()).into(),
                    axis: s.axis().into_inner().into(),
                    noise_std: s.noise_std(),
                })
                .collect(),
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
