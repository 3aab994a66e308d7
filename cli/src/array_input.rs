//! The array's columns of an input CSV, with the layout's calibration applied: the readings
//! `a1..aN` corrected for each sensor's scale and bias
//! ([`AccelCorrection`](leverarm::correction::AccelCorrection)), and the body rate either
//! from `wx,wy,wz` or, for a layout with gyro triads and an input that has their columns
//! `g1x,g1y,g1z, …`, from the calibrated triads combined
//! ([`GyroCombination`](leverarm::correction::GyroCombination), clipped channels left out).
//!
//! A nominal layout's correction is the identity, bit for bit: its outputs are those of the
//! uncorrected readings.

use crate::CliError;
use crate::csv_in::{Columns, CsvReader};
use crate::design::reading_columns;
use leverarm::array::Layout;
use leverarm::correction::{DynAccelCorrection, DynGyroCombination};
use nalgebra::Vector3;
use std::path::Path;

/// The column names of gyro triad `j` (0-based): `g{j+1}x`, `g{j+1}y`, `g{j+1}z`.
pub fn triad_columns(j: usize) -> [String; 3] {
    ["x", "y", "z"].map(|a| format!("g{}{a}", j + 1))
}

/// The columns of every gyro triad of a layout with `gyros` triads.
pub fn gyro_columns(gyros: usize) -> Vec<String> {
    (0..gyros).flat_map(triad_columns).collect()
}

/// Where a row's body rate comes from.
#[derive(Debug)]
enum RateSource {
    /// `wx,wy,wz`, rad/s, in the body frame.
    Body(Columns),
    /// The layout's calibrated triads, each in its chip's axes.
    Triads {
        columns: Columns,
        combination: DynGyroCombination<f64>,
    },
}

/// The body rate of each row (`wx,wy,wz`, or the layout's gyro triads).
#[derive(Debug)]
pub struct RateInput {
    source: RateSource,
    buffer: Vec<f64>,
    triads: Vec<[f64; 3]>,
}

impl RateInput {
    /// The rate columns of `csv` for `layout`: its triads' columns when the layout has gyro
    /// triads and the header has `g1x`, else `wx,wy,wz`.
    ///
    /// # Errors
    /// [`CliError::Csv`] naming the missing columns; [`CliError::LayoutFile`] (the layout
    /// file `layout_path`) when the layout's triads cannot be combined.
    pub fn open<R: std::io::Read>(
        csv: &CsvReader<R>,
        layout: &Layout,
        layout_path: Option<&Path>,
    ) -> Result<Self, CliError> {
        let gyros = layout.gyros().len();
        let source = if gyros > 0 && csv.has("g1x") {
            let combination =
                DynGyroCombination::from_layout(layout).map_err(|e| CliError::LayoutFile {
                    path: layout_path.unwrap_or(Path::new("layout")).to_owned(),
                    read_as: None,
                    line: None,
                    column: None,
                    message: e.to_string(),
                })?;
            RateSource::Triads {
                columns: csv.columns(&gyro_columns(gyros))?,
                combination,
            }
        } else {
            RateSource::Body(csv.columns(&["wx", "wy", "wz"])?)
        };
        let width = match &source {
            RateSource::Body(_) => 3,
            RateSource::Triads { columns, .. } => columns.len(),
        };
        Ok(Self {
            source,
            buffer: vec![0.0; width],
            triads: vec![[0.0; 3]; width / 3],
        })
    }

    /// Whether the rate is read from the body-frame columns `wx,wy,wz` (not the layout's
    /// triads).
    pub fn is_body(&self) -> bool {
        matches!(self.source, RateSource::Body(_))
    }

    /// The body rate of the current record (rad/s).
    ///
    /// # Errors
    /// [`CliError::Csv`] naming the line and column of a bad cell, or the line where too many
    /// gyro channels clip to determine the rate.
    pub fn read<R: std::io::Read>(
        &mut self,
        csv: &CsvReader<R>,
        path: &Path,
    ) -> Result<Vector3<f64>, CliError> {
        match &self.source {
            RateSource::Body(columns) => {
                csv.parse(columns, &mut self.buffer)?;
                Ok(Vector3::from_column_slice(&self.buffer))
            }
            RateSource::Triads {
                columns,
                combination,
            } => {
                csv.parse(columns, &mut self.buffer)?;
                for (t, g) in self.triads.iter_mut().zip(self.buffer.chunks_exact(3)) {
                    *t = [g[0], g[1], g[2]];
                }
                combination.rate(&self.triads).ok_or_else(|| CliError::Csv {
                    path: path.to_owned(),
                    line: Some(csv.line()),
                    column: None,
                    message: "the gyro channels in range do not determine the body rate \
                                  (too many are at their range)"
                        .to_owned(),
                })
            }
        }
    }
}

/// The accelerometer columns `a1..aN` of each row, corrected for the layout's scales and
/// biases.
#[derive(Debug)]
pub struct AccelInput {
    columns: Columns,
    correction: Option<DynAccelCorrection<f64>>,
}

impl AccelInput {
    /// The columns `a1..aN` of `csv` for `layout`.
    ///
    /// # Errors
    /// [`CliError::Csv`] naming the missing columns.
    pub fn open<R: std::io::Read>(csv: &CsvReader<R>, layout: &Layout) -> Result<Self, CliError> {
        Ok(Self {
            columns: csv.columns(&reading_columns(layout.sensors().len()))?,
            correction: corrections(layout),
        })
    }

    /// Number of accelerometers.
    pub fn len(&self) -> usize {
        self.columns.len()
    }

    /// The corrected readings of the current record into `out` (one per accelerometer).
    ///
    /// # Errors
    /// [`CliError::Csv`] naming the line and column of a bad cell.
    pub fn read<R: std::io::Read>(
        &self,
        csv: &CsvReader<R>,
        out: &mut [f64],
    ) -> Result<(), CliError> {
        csv.parse(&self.columns, out)?;
        correct(&self.correction, out);
        Ok(())
    }
}

/// The correction of a layout's accelerometers, `None` when every one is nominal.
pub fn corrections(layout: &Layout) -> Option<DynAccelCorrection<f64>> {
    let c = DynAccelCorrection::from_layout(layout);
    (!c.is_identity()).then_some(c)
}

/// Correct `readings` in place when there is a correction.
pub fn correct(correction: &Option<DynAccelCorrection<f64>>, readings: &mut [f64]) {
    if let Some(c) = correction {
        c.correct(readings);
    }
}
