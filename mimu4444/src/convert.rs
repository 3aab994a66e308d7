//! A log's samples as the `leverarm calibrate` command reads them — the CSV with the columns
//! `t`, `a1..a24`, `g1x,g1y,g1z, …, g8z` (s, m/s², rad/s; each in its chip's own axes) — and
//! as the library's [`CalibrationLog`]; the nominal layout as its JSON file.

use crate::error::MimuError;
use crate::reader::{CHIPS, Samples};
use leverarm::array::Layout;
use leverarm::calibration::{CalibrationError, CalibrationLog};
use leverarm_tools::Num;
use std::io::Write;

/// The CSV header: `t`, one column per accelerometer, three per gyro triad.
pub fn header() -> Vec<String> {
    let mut h = vec!["t".to_owned()];
    h.extend((1..=3 * CHIPS).map(|i| format!("a{i}")));
    for j in 1..=CHIPS {
        h.extend(["x", "y", "z"].iter().map(|c| format!("g{j}{c}")));
    }
    h
}

/// Write `samples` as CSV to `out`, every number in its shortest round-trip form.
///
/// # Errors
/// The writer's error.
pub fn write_csv<W: Write>(samples: &Samples, out: W) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(header())?;
    let mut row: Vec<String> = Vec::with_capacity(1 + 6 * CHIPS);
    for (s, t) in samples.time.iter().enumerate() {
        row.clear();
        row.push(Num(*t).to_string());
        let a = &samples.accel[3 * CHIPS * s..3 * CHIPS * (s + 1)];
        let g = &samples.gyro[3 * CHIPS * s..3 * CHIPS * (s + 1)];
        row.extend(a.iter().chain(g).map(|v| Num(*v).to_string()));
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}

/// The samples as the library's calibration log (24 accelerometers, 8 triads).
///
/// # Errors
/// The library's [`CalibrationError`] (fewer than two samples, a time that does not
/// increase).
pub fn calibration_log(samples: &Samples) -> Result<CalibrationLog, CalibrationError> {
    CalibrationLog::new(
        samples.time.clone(),
        samples.accel.clone(),
        samples.gyro.clone(),
        3 * CHIPS,
        CHIPS,
    )
}

/// The layout as the workspace's JSON (the layout schema, [`leverarm_tools::json::pretty`]).
///
/// # Errors
/// [`MimuError::Common`] if it cannot be serialised.
pub fn layout_json(layout: &Layout) -> Result<String, MimuError> {
    let mut s = leverarm_tools::json::pretty(layout)?;
    s.push('\n');
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples() -> Samples {
        Samples {
            time: vec![0.0, 0.016],
            accel: (0..48).map(|v| f64::from(v) * 0.5).collect(),
            gyro: (0..48).map(|v| -f64::from(v) * 1e-3).collect(),
        }
    }

    #[test]
    fn the_csv_has_the_commands_columns_in_order() {
        let mut buf = Vec::new();
        write_csv(&samples(), &mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let mut lines = text.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(head.len(), 49);
        assert_eq!(
            (head[0], head[1], head[24], head[25]),
            ("t", "a1", "a24", "g1x")
        );
        assert_eq!((head[27], head[48]), ("g1z", "g8z"));
        let second: Vec<f64> = lines
            .nth(1)
            .unwrap()
            .split(',')
            .map(|c| c.parse().unwrap())
            .collect();
        assert_eq!(second[0], 0.016);
        assert_eq!(second[1], 12.0);
        assert_eq!(second[25], -0.024);
        assert_eq!(second[48], -0.047);
    }

    #[test]
    fn the_log_and_layout_are_the_librarys() {
        let log = calibration_log(&samples()).unwrap();
        assert_eq!((log.len(), log.accels(), log.gyros()), (2, 24, 8));
        assert_eq!(log.gyro(1)[0], -0.024);
        let p: [nalgebra::Vector3<f64>; CHIPS] =
            core::array::from_fn(|c| nalgebra::Vector3::new(0.01 * c as f64, -0.02, 0.001));
        let layout = crate::board::nominal_layout(&p).unwrap();
        let json = layout_json(&layout).unwrap();
        let back: Layout = serde_json::from_str(&json).unwrap();
        assert_eq!(back, layout);
        assert!(json.contains("\"gyros\""), "{json}");
    }
}
