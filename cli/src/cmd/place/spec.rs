//! The problem a `leverarm place` command line describes, its input files read ([`Spec`]):
//! the options of a sharded search's partial results, from which `leverarm merge` rebuilds
//! the same problem without the files (`docs/scale-out.md`).

use super::{AxesArg, CriterionArg, placement_error};
use crate::CliError;
use crate::design::{GyroArgs, ModeArg};
use leverarm::array::Layout;
use leverarm::placement::{Axes, Criterion, Envelope, PlacementMode, PlacementProblem, SensorSpec};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Where the sensors may go, the candidates by content.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum EnvelopeSpec {
    /// Half-extents, m.
    Box([f64; 3]),
    /// Radius, m.
    Ball(f64),
    /// Half-extents of a board at z = 0, m.
    Board([f64; 2]),
    /// Half-extents and separation of two boards, m.
    Boards([f64; 3]),
    /// The candidate footprints.
    Candidates(Layout),
}

/// Every option of `leverarm place` that changes the layout found, the files by content,
/// and the program's version (field order is the key order of a partial result's options).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// The program's version.
    pub version: String,
    /// `--sensors`.
    pub sensors: usize,
    /// The layout of `--fixed`.
    pub fixed: Option<Layout>,
    /// `--envelope`.
    pub envelope: EnvelopeSpec,
    /// `--axes`.
    pub axes: AxesArg,
    /// `--mode`.
    pub mode: ModeArg,
    /// `--omega` (fused).
    pub omega: Option<[f64; 3]>,
    /// `--gyro-noise` (fused).
    pub gyro_noise: Option<f64>,
    /// `--gyro-range` (fused).
    pub gyro_range: Option<f64>,
    /// `--criterion`.
    pub criterion: CriterionArg,
    /// `--tolerate-failures`.
    pub tolerate_failures: usize,
    /// `--seed`.
    pub seed: u64,
    /// `--starts`.
    pub starts: usize,
    /// `--accel-noise`.
    pub accel_noise: Option<f64>,
}

impl Spec {
    /// The placement's mode.
    fn placement_mode(&self) -> Result<PlacementMode, CliError> {
        match self.mode {
            ModeArg::GyroFree => Ok(PlacementMode::GyroFree),
            ModeArg::GyroAided => Ok(PlacementMode::GyroAided),
            ModeArg::Fused => {
                let Some(rate) = self.omega else {
                    return Err(CliError::option(
                        "--omega",
                        "--mode fused designs for a rate: give --omega WX,WY,WZ (rad/s)",
                    ));
                };
                if self.gyro_noise.is_none() {
                    return Err(CliError::option(
                        "--gyro-noise",
                        "--mode fused designs for a gyro: give its white-noise std per sample, \
                         rad/s",
                    ));
                }
                let gyro = GyroArgs {
                    gyro_noise: self.gyro_noise,
                    gyro_range: self.gyro_range,
                    without_gyro: false,
                };
                let gyro = gyro.triads()?.remove(0);
                Ok(PlacementMode::fused(Vector3::from(rate), gyro))
            }
        }
    }

    /// The envelope.
    fn envelope(&self) -> Result<Envelope, CliError> {
        let e = match &self.envelope {
            EnvelopeSpec::Box(h) => Envelope::cuboid(Vector3::from(*h)),
            EnvelopeSpec::Ball(r) => Envelope::ball(*r),
            EnvelopeSpec::Board([hx, hy]) => Envelope::board(*hx, *hy),
            EnvelopeSpec::Boards([hx, hy, sep]) => Envelope::two_boards(*hx, *hy, *sep),
            EnvelopeSpec::Candidates(layout) => return Ok(Envelope::candidates_from(layout)),
        };
        e.map_err(|e| placement_error(e, None))
    }

    /// The problem, validated, and the number of fixed sensors; `fixed_file` names the
    /// `--fixed` file in a layout error.
    ///
    /// # Errors
    /// Option errors naming the option; layout errors of the fixed sensors.
    pub fn problem(
        &self,
        fixed_file: Option<&Path>,
    ) -> Result<(PlacementProblem, usize), CliError> {
        let (sensors, fixed) = match &self.fixed {
            Some(layout) => (
                SensorSpec::Add {
                    fixed: layout.sensors().to_vec(),
                    count: self.sensors,
                },
                layout.sensors().len(),
            ),
            None => (SensorSpec::Count(self.sensors), 0),
        };
        let axes = match self.axes {
            AxesArg::Any => Axes::Any,
            AxesArg::Board => Axes::board(),
            AxesArg::Triads => Axes::Triads,
        };
        let criterion = match self.criterion {
            CriterionArg::A => Criterion::A,
            CriterionArg::D => Criterion::D,
            CriterionArg::E => Criterion::E,
        };
        let mut problem = PlacementProblem::new(sensors, self.envelope()?)
            .with_axes(axes)
            .with_mode(self.placement_mode()?)
            .with_criterion(criterion)
            .with_tolerate_failures(self.tolerate_failures)
            .with_seed(self.seed)
            .with_starts(self.starts);
        if let Some(s) = self.accel_noise {
            problem = problem.with_noise_std(s);
        }
        problem
            .validate()
            .map_err(|e| placement_error(e, fixed_file))?;
        Ok((problem, fixed))
    }
}
