//! The reproduction's stages in two halves ([`Stages`]): the Monte Carlo points, which a
//! shard runs its share of ([`crate::points::Points`]), and everything else — the single
//! runs, the analytic predictions, fig. 2 and fig. 6, the figures and the summary — which a
//! whole run and a merge compute from the points' results.

use crate::common::{Progress, Squares};
use crate::points::Points;
use crate::{PaperError, Settings, Staging};
use crate::{attitude, centripetal, ramps, ratio, summary, vibration};
use leverarm::sim::MeanSquare;

/// The simulations of the Monte Carlo stages, built once for both halves.
#[derive(Debug)]
pub struct Stages {
    ramps: ramps::Setup,
    fig8: vibration::Setup,
    ratio: ratio::Setup,
}

/// The results of every Monte Carlo point.
#[derive(Debug, Clone)]
pub struct Results {
    ramps: ramps::Trials,
    fig8: Vec<Squares>,
    ratio: Vec<[MeanSquare; 2]>,
}

impl Stages {
    /// The simulations `settings` ask for.
    ///
    /// # Errors
    /// Library errors (none for the fixed settings).
    pub fn new(settings: &Settings) -> Result<Self, PaperError> {
        Ok(Self {
            ramps: ramps::Setup::new(settings)?,
            fig8: vibration::Setup::new(settings)?,
            ratio: ratio::Setup::new(settings)?,
        })
    }

    /// Every Monte Carlo point, in a fixed order: the ramps', fig. 8's, the ratio's. `None`
    /// in a shard (its points record their blocks).
    ///
    /// # Errors
    /// A merge's malformed parts, or parts whose points are not this version's.
    pub fn monte_carlo(
        &self,
        points: &Points,
        progress: &Progress,
    ) -> Result<Option<Results>, PaperError> {
        let ramps = self.ramps.monte_carlo(points, progress)?;
        let fig8 = self.fig8.monte_carlo(points, progress)?;
        let ratio = self.ratio.monte_carlo(points, progress)?;
        points.finish()?;
        Ok(match (ramps, fig8, ratio) {
            (Some(ramps), Some(fig8), Some(ratio)) => Some(Results { ramps, fig8, ratio }),
            _ => None,
        })
    }

    /// Everything but the Monte Carlo points, from their `results`: every file into
    /// `staging`.
    ///
    /// # Errors
    /// Write or drawing errors.
    pub fn finish(
        &self,
        settings: &Settings,
        results: Results,
        staging: &mut Staging,
        progress: &Progress,
    ) -> Result<(), PaperError> {
        progress.stage("fig. 2: attitude error");
        attitude::run(settings, staging)?;
        progress.stage("fig. 6: centripetal residuals");
        let fig6 = centripetal::run(settings, staging)?;
        let ramps = self
            .ramps
            .finish(settings, results.ramps, staging, progress)?;
        progress.stage("fig. 8: vibration figure");
        let fig8 = self.fig8.finish(settings, &results.fig8, staging)?;
        progress.stage("ratio: figure");
        let ratio = self.ratio.finish(settings, &results.ratio, staging)?;
        progress.stage("summary");
        summary::write(settings, &fig6, &ramps, &fig8, &ratio, staging)
    }
}
