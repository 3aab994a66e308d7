//! The MIMU4444 board's nominal geometry: where each chip sits (its positions file), how it
//! is mounted, the ranges of its sensors, and the nominal [`Layout`] of 24 accelerometers and
//! 8 gyro triads built from them (`mimu4444/README.md`).
//!
//! The board frame is chip 1's frame. The top chips (1, 3, 5, 7) are mounted with their axes
//! along the board's; the bottom chips (2, 4, 6, 8) are turned 180° about `(1, −1, 0)/√2`,
//! so their x, y, z axes are the board's −y, −x, −z. Accelerometer `a{3(c−1)+k+1}` is axis
//! `k` of chip `c`, and gyro triad `g{c}` is chip `c`, both in the chip's own axes.

use crate::error::MimuError;
use crate::reader::{
    ACCEL_LSB_PER_G, CHIPS, FULL_SCALE_LSB, GYRO_LSB_PER_DEG_S, accel_per_lsb, gyro_per_lsb,
};
use leverarm::array::{Accelerometer, GyroTriad, Layout};
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

/// The rows of chip `chip`'s axes (0-based) in the board frame.
pub fn chip_axes(chip: usize) -> Matrix3<f64> {
    if chip.is_multiple_of(2) {
        Matrix3::identity()
    } else {
        Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
    }
}

/// An accelerometer's range (m/s²): full scale, ±16 g.
pub fn accel_range() -> f64 {
    FULL_SCALE_LSB * accel_per_lsb()
}

/// A gyro channel's range (rad/s): full scale, ±2000 °/s (≈ 34.9 rad/s).
pub fn gyro_range() -> f64 {
    FULL_SCALE_LSB * gyro_per_lsb()
}

/// The chips' centres (m, board frame) from the positions file: a header row, then the rows
/// `x`, `y`, `z`, each with one column per chip.
///
/// # Errors
/// [`MimuError::Read`] when the file cannot be read; [`MimuError::Geometry`] naming the line
/// of a missing row, a wrong number of columns or a value that is not a finite number.
pub fn read_positions(path: &Path) -> Result<[Vector3<f64>; CHIPS], MimuError> {
    let text = std::fs::read_to_string(path).map_err(|source| MimuError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |message: String| MimuError::Geometry {
        path: path.to_path_buf(),
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut rows: [Option<[f64; CHIPS]>; 3] = [None; 3];
    for (k, record) in reader.records().enumerate() {
        let line = k + 2;
        let record = record.map_err(|e| bad(format!("line {line}: {e}")))?;
        let axis = match record.get(0) {
            Some("x") => 0,
            Some("y") => 1,
            Some("z") => 2,
            other => {
                return Err(bad(format!(
                    "line {line}: the first column is `{}`, expected x, y or z",
                    other.unwrap_or("")
                )));
            }
        };
        if record.len() != CHIPS + 1 {
            return Err(bad(format!(
                "line {line}: {} values, expected one per chip ({CHIPS})",
                record.len() - 1
            )));
        }
        let mut row = [0.0; CHIPS];
        for (c, v) in row.iter_mut().enumerate() {
            let cell = &record[c + 1];
            *v = cell
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    bad(format!(
                        "line {line}, chip {}: `{cell}` is not a number",
                        c + 1
                    ))
                })?;
        }
        rows[axis] = Some(row);
    }
    let mut out = [Vector3::zeros(); CHIPS];
    for (axis, row) in rows.iter().enumerate() {
        let row = row.ok_or_else(|| bad(format!("no row `{}`", ["x", "y", "z"][axis])))?;
        for (c, v) in row.iter().enumerate() {
            out[c][axis] = *v;
        }
    }
    Ok(out)
}

/// The nominal layout: for each chip its three accelerometers at its centre along its axes
/// (range ±16 g) and its gyro triad (range ±2000 °/s).
///
/// # Errors
/// A [`MimuError`] if the library refuses a sensor (a position that is not finite).
pub fn nominal_layout(positions: &[Vector3<f64>; CHIPS]) -> Result<Layout, MimuError> {
    let mut sensors = Vec::with_capacity(3 * CHIPS);
    let mut gyros = Vec::with_capacity(CHIPS);
    for (c, p) in positions.iter().enumerate() {
        let axes = chip_axes(c);
        for k in 0..3 {
            let axis = axes.row(k).transpose();
            sensors.push(Accelerometer::new(*p, axis)?.with_range(accel_range())?);
        }
        gyros.push(GyroTriad::new(axes)?.with_range(gyro_range())?);
    }
    Ok(Layout::new(sensors)?.with_gyros(gyros))
}

/// The counts per unit of the two kinds of sensor, for the report.
pub fn scale_factors() -> (f64, f64) {
    (ACCEL_LSB_PER_G, GYRO_LSB_PER_DEG_S)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bottom_chips_are_turned_about_the_diagonal() {
        // the rotation by π about (1, −1, 0)/√2: 2 n nᵀ − I
        let n = Vector3::new(1.0, -1.0, 0.0).normalize();
        let r: Matrix3<f64> = 2.0 * n * n.transpose() - Matrix3::identity();
        // rows of chip_axes are the chip axes in the board frame: the rotation's columns
        assert!((chip_axes(1) - r.transpose()).amax() < 1e-15);
        assert_eq!(chip_axes(2), Matrix3::identity());
        assert!((chip_axes(3).determinant() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn ranges_are_full_scale() {
        assert!((accel_range() - 16.0 * 9.806_65).abs() < 1e-12);
        // 32768 / 16.4 = 1998.05 °/s
        assert!((gyro_range() - 1_998.048_78_f64.to_radians()).abs() < 1e-6);
    }

    #[test]
    fn positions_file_is_read_and_checked() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.csv");
        let good = "axes, IMU 1, IMU 2, IMU 3, IMU 4, IMU 5, IMU 6, IMU 7, IMU 8\n\
            x, -0.00945,  -0.00945,  -0.00945,  -0.00945,  0.00945,   0.00945,   0.00945,   0.00945\n\
            y,  0.00945,   0.00945,  -0.00945,  -0.00945,  0.00945,   0.00945,  -0.00945,  -0.00945\n\
            z,  0.001,    -0.001,     0.001,    -0.001,    0.001,    -0.001,     0.001,    -0.001\n";
        std::fs::write(&path, good).unwrap();
        let p = read_positions(&path).unwrap();
        assert_eq!(p[1], Vector3::new(-0.00945, 0.00945, -0.001));
        let layout = nominal_layout(&p).unwrap();
        assert_eq!((layout.sensors().len(), layout.gyros().len()), (24, 8));
        // a4 is chip 2's x axis: the board's −y
        assert_eq!(
            layout.sensors()[3].axis().into_inner(),
            Vector3::new(0.0, -1.0, 0.0)
        );
        assert_eq!(layout.sensors()[3].position(), &p[1]);
        let e = |text: &str| {
            std::fs::write(&path, text).unwrap();
            read_positions(&path).unwrap_err().to_string()
        };
        let m = e(&good.replace("0.001,    -0.001,     0.001", "0.001,    nan,     0.001"));
        assert!(m.contains("line 4, chip 2"), "{m}");
        let m = e(&good.replace("\nz,", "\nw,"));
        assert!(m.contains("line 4") && m.contains("`w`"), "{m}");
        let m = e(good.lines().take(3).collect::<Vec<_>>().join("\n").as_str());
        assert!(m.contains("no row `z`"), "{m}");
        let m = e(&good.replace(",   0.00945\n", "\n"));
        assert!(m.contains("line 2: 7 values"), "{m}");
    }
}
