//! The four logs of the data directory, read and converted (`mimu4444/README.md`).

use crate::convert::calibration_log;
use crate::error::MimuError;
use crate::reader::{Samples, scan};
use leverarm::calibration::CalibrationLog;
use serde::Serialize;
use std::path::Path;

/// The logs this program runs on, `DIR/{name}.bin`.
pub const LOGS: [&str; 4] = ["exp_1", "exp_2", "exp_3", "exp_4"];

/// The nominal positions of the chips, `DIR/IMU_positions.csv`.
pub const POSITIONS_FILE: &str = "IMU_positions.csv";

/// What reading a log found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReadStats {
    /// The log's name.
    pub name: String,
    /// Bytes in the file.
    pub bytes: usize,
    /// Packets read (one sample each).
    pub packets: usize,
    /// Bytes skipped before and between packets.
    pub skipped: usize,
    /// Bytes after the last packet (a truncated packet).
    pub trailing: usize,
    /// Jumps of the packet counter.
    pub counter_gaps: usize,
    /// Packets missing in them.
    pub missing_packets: u64,
    /// Time from the first to the last sample (s).
    pub duration: f64,
    /// Median sample interval (s).
    pub median_interval: f64,
}

/// One log, read: its statistics, samples in SI units and the library's log.
#[derive(Debug, Clone)]
pub struct Log {
    /// What reading it found.
    pub stats: ReadStats,
    /// The samples.
    pub samples: Samples,
    /// The same as the library's calibration log.
    pub log: CalibrationLog,
}

/// Read `DIR/{name}.bin`.
///
/// # Errors
/// [`MimuError::Read`] when the file cannot be read; [`MimuError::Log`] when it holds no
/// packet or its time does not increase.
pub fn read_log(dir: &Path, name: &str) -> Result<Log, MimuError> {
    let path = dir.join(format!("{name}.bin"));
    let bytes = std::fs::read(&path).map_err(|source| MimuError::Read {
        path: path.clone(),
        source,
    })?;
    let s = scan(&bytes);
    let bad = |message: String| MimuError::Log {
        path: path.clone(),
        message,
    };
    if s.packets.len() < 2 {
        return Err(bad(format!(
            "{} packets in {} bytes: not a MIMU4444 log",
            s.packets.len(),
            bytes.len()
        )));
    }
    let samples = Samples::of(&s.packets);
    let log = calibration_log(&samples).map_err(|e| bad(e.to_string()))?;
    let mut d: Vec<f64> = samples.time.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    let stats = ReadStats {
        name: name.to_owned(),
        bytes: bytes.len(),
        packets: s.packets.len(),
        skipped: s.skipped,
        trailing: s.trailing,
        counter_gaps: s.gaps.len(),
        missing_packets: s.gaps.iter().map(|g| u64::from(g.missing())).sum(),
        duration: samples.time[samples.len() - 1],
        median_interval: d[d.len() / 2],
    };
    Ok(Log {
        stats,
        samples,
        log,
    })
}
