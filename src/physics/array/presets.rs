//! Preset layouts: the paper's two six-accelerometer configurations, triads, and a
//! tetrahedron of four triads.

use super::{Accelerometer, Layout};
use crate::error::{LayoutError, Requirement};
use core::fmt;
use core::str::FromStr;
use nalgebra::{Rotation3, Vector3};

fn check_arm(l: f64) -> Result<(), LayoutError> {
    Requirement::Positive.check("l", l)?;
    Ok(())
}

fn build(l: f64, positions: [[f64; 3]; 6], axes: [[f64; 3]; 6]) -> Result<Layout, LayoutError> {
    check_arm(l)?;
    let positions = positions.map(|p| p.map(|c| c * l));
    Layout::from_arrays(&positions, &axes)
}

/// The paper's six-accelerometer configuration 1 (section 3.2.1, the matrices before eq. 24)
/// with inner lever arm `l` (m).
///
/// Sensor `i` is column `i` of the paper's matrices: positions `l^b = l·[l_1 … l_6]` on the
/// six face centres of a cube, and skewed sensing axes `θ^b = [θ_1 … θ_6]/√2`, each
/// perpendicular to its position:
///
/// | i | position / l | axis · √2 |
/// |---|---|---|
/// | 1 | (0, 0, −1) | (1, 1, 0) |
/// | 2 | (0, −1, 0) | (1, 0, 1) |
/// | 3 | (−1, 0, 0) | (0, 1, 1) |
/// | 4 | (1, 0, 0) | (0, −1, 1) |
/// | 5 | (0, 1, 0) | (−1, 0, 1) |
/// | 6 | (0, 0, 1) | (−1, 1, 0) |
///
/// It is gyro-free: ω̇ has the closed form of eq. 24 ([`crate::solve::Config1ClosedForm`]).
///
/// # Errors
/// [`LayoutError::Parameter`] (`l`) when `l` is not finite and positive.
pub fn config1(l: f64) -> Result<Layout, LayoutError> {
    build(
        l,
        [
            [0.0, 0.0, -1.0],
            [0.0, -1.0, 0.0],
            [-1.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        [
            [1.0, 1.0, 0.0],
            [1.0, 0.0, 1.0],
            [0.0, 1.0, 1.0],
            [0.0, -1.0, 1.0],
            [-1.0, 0.0, 1.0],
            [-1.0, 1.0, 0.0],
        ],
    )
}

/// The paper's six-accelerometer configuration 2 (section 3.2.2, the matrices before eq. 26)
/// with inner lever arm `l` (m): orthogonal sensing axes on the six face centres.
///
/// | i | position / l | axis |
/// |---|---|---|
/// | 1 | (0, −1, 0) | z |
/// | 2 | (0, 1, 0) | z |
/// | 3 | (1, 0, 0) | y |
/// | 4 | (−1, 0, 0) | y |
/// | 5 | (0, 0, 1) | x |
/// | 6 | (0, 0, −1) | x |
///
/// It is **not** gyro-free: its six readings mix f, ω̇ and three centripetal products, and
/// rank `[F C]` = 6 = N leaves nothing for ω̇. With the gyro it has the closed form of
/// eq. 26 (corrected, see [`crate::solve::Config2ClosedForm`]).
///
/// # Errors
/// [`LayoutError::Parameter`] (`l`) when `l` is not finite and positive.
pub fn config2(l: f64) -> Result<Layout, LayoutError> {
    build(
        l,
        [
            [0.0, -1.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ],
        [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
        ],
    )
}

/// A triad: three orthogonal single-axis sensors at `position` (m), sensing along the columns
/// of `orientation` (the body axes x, y, z for the identity), in that order. Body frame.
///
/// # Errors
/// [`LayoutError::Sensor`] for a non-finite position.
pub fn triad(position: Vector3<f64>, orientation: &Rotation3<f64>) -> Result<Layout, LayoutError> {
    let m = orientation.matrix();
    let sensors = (0..3)
        .map(|k| {
            Accelerometer::new(position, m.column(k).into_owned())
                .map_err(|error| LayoutError::Sensor { index: k, error })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Layout::new(sensors)
}

/// Four body-aligned triads on the vertices of a regular tetrahedron of circumradius `l` (m):
/// `l/√3 · (1, 1, 1), (1, −1, −1), (−1, 1, −1), (−1, −1, 1)`; sensors 1–3 are the first
/// triad's x, y, z, and so on (N = 12).
///
/// Four non-coplanar triads are the smallest symmetric gyro-free layout of triads.
///
/// # Errors
/// [`LayoutError::Parameter`] (`l`) when `l` is not finite and positive.
pub fn tetrahedron(l: f64) -> Result<Layout, LayoutError> {
    check_arm(l)?;
    let s = l / 3f64.sqrt();
    let vertices = [
        Vector3::new(s, s, s),
        Vector3::new(s, -s, -s),
        Vector3::new(-s, s, -s),
        Vector3::new(-s, -s, s),
    ];
    let mut sensors = Vec::with_capacity(12);
    for v in vertices {
        sensors.extend(triad(v, &Rotation3::identity())?.sensors().iter().cloned());
    }
    Layout::new(sensors)
}

/// The preset layouts by name, for command lines and configuration files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
#[non_exhaustive]
pub enum Preset {
    /// [`config1`], the paper's skewed gyro-free configuration (eq. 24).
    Config1,
    /// [`config2`], the paper's orthogonal gyro-aided configuration (eq. 26).
    Config2,
    /// [`tetrahedron`], four triads.
    Tetrahedron,
}

impl Preset {
    /// Every preset, in a stable order.
    pub const ALL: [Preset; 3] = [Preset::Config1, Preset::Config2, Preset::Tetrahedron];

    /// The layout of this preset with size `l` (m).
    ///
    /// # Errors
    /// [`LayoutError::Parameter`] (`l`) when `l` is not finite and positive.
    pub fn layout(self, l: f64) -> Result<Layout, LayoutError> {
        match self {
            Preset::Config1 => config1(l),
            Preset::Config2 => config2(l),
            Preset::Tetrahedron => tetrahedron(l),
        }
    }

    /// The preset's name as accepted by [`FromStr`].
    pub fn name(self) -> &'static str {
        match self {
            Preset::Config1 => "config1",
            Preset::Config2 => "config2",
            Preset::Tetrahedron => "tetrahedron",
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The name was not one of `config1`, `config2`, `tetrahedron`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown preset {0:?}: expected config1, config2 or tetrahedron")]
pub struct UnknownPreset(pub String);

impl FromStr for Preset {
    type Err = UnknownPreset;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| UnknownPreset(s.to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::array::AccelArray;

    #[test]
    fn config1_matches_the_paper_matrices() {
        let l = 0.05;
        let layout = config1(l).unwrap();
        let r2 = 1.0 / 2f64.sqrt();
        // paper: l^b = l [0 0 -1 1 0 0; 0 -1 0 0 1 0; -1 0 0 0 0 1]
        let pos = [
            [0.0, 0.0, -1.0, 1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0, 0.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        ];
        // paper: θ^b = 1/√2 [1 1 0 0 -1 -1; 1 0 1 -1 0 1; 0 1 1 1 1 0]
        let ax = [
            [1.0, 1.0, 0.0, 0.0, -1.0, -1.0],
            [1.0, 0.0, 1.0, -1.0, 0.0, 1.0],
            [0.0, 1.0, 1.0, 1.0, 1.0, 0.0],
        ];
        for (i, s) in layout.sensors().iter().enumerate() {
            for k in 0..3 {
                assert_eq!(s.position()[k], l * pos[k][i], "position {i} {k}");
                assert!((s.axis()[k] - r2 * ax[k][i]).abs() < 1e-15, "axis {i} {k}");
            }
            // every axis is perpendicular to its position
            assert!(s.position().dot(s.axis()).abs() < 1e-15);
        }
    }

    #[test]
    fn config2_matches_the_paper_matrices() {
        let l = 0.05;
        let layout = config2(l).unwrap();
        let pos = [
            [0.0, 0.0, 1.0, -1.0, 0.0, 0.0],
            [-1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 1.0, -1.0],
        ];
        let ax = [
            [0.0, 0.0, 0.0, 0.0, 1.0, 1.0],
            [0.0, 0.0, 1.0, 1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        ];
        for (i, s) in layout.sensors().iter().enumerate() {
            for k in 0..3 {
                assert_eq!(s.position()[k], l * pos[k][i]);
                assert_eq!(s.axis()[k], ax[k][i]);
            }
            assert!((s.position().norm() - l).abs() < 1e-15);
        }
    }

    #[test]
    fn presets_reject_bad_arm() {
        for bad in [0.0, -0.05, f64::NAN, f64::INFINITY] {
            for p in Preset::ALL {
                assert!(matches!(p.layout(bad), Err(LayoutError::Parameter(_))));
            }
        }
    }

    #[test]
    fn tetrahedron_has_twelve_sensors_on_a_sphere() {
        let t = tetrahedron(0.1).unwrap();
        assert_eq!(t.len(), 12);
        for s in t.sensors() {
            assert!((s.position().norm() - 0.1).abs() < 1e-15);
        }
        assert!((t.radius() - 0.1).abs() < 1e-15);
    }

    #[test]
    fn triad_follows_orientation() {
        let r = Rotation3::from_euler_angles(0.1, 0.2, 0.3);
        let t = triad(Vector3::new(1.0, 2.0, 3.0), &r).unwrap();
        for k in 0..3 {
            assert!((t.sensors()[k].axis().as_ref() - r.matrix().column(k)).norm() < 1e-15);
        }
        assert!(triad(Vector3::new(f64::NAN, 0.0, 0.0), &r).is_err());
    }

    #[test]
    fn preset_names_round_trip() {
        for p in Preset::ALL {
            assert_eq!(p.name().parse::<Preset>().unwrap(), p);
        }
        assert!("config3".parse::<Preset>().is_err());
    }
}
