//! The truth of a layout: its criterion, bound and ratio from the library's own designs
//! ([`Design::new`](crate::design::Design::new), [`FusedDesign::new`](crate::design::FusedDesign::new) and the budgets), which every reported figure comes
//! from (the search's fast criterion is only what it optimises).

use super::prepare::Prepared;
use super::{Criterion, Evaluation, FailureReport, PlacementError};
use crate::array::Accelerometer;
use crate::budget::{self, FusedBudget};
use crate::design::{AccelNoise, Design, DesignOptions, FusedDesign, FusedOptions};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// The positive, degree-one form of a criterion (the reported value for all but D, whose
/// reported value is `3 ln` of it): `tr Σ`, `(det Σ)^{1/3}`, `λ_max`, the weighted sum.
fn criterion_value(criterion: &Criterion, cov: &TruthCovariances) -> f64 {
    let wdot = &cov.wdot;
    let weighted = |w: &Vector3<f64>, wf: f64, wo: &Vector3<f64>| {
        (0..3).map(|k| w[k] * wdot[(k, k)]).sum::<f64>()
            + wf * cov.force.map_or(0.0, |f| f.trace())
            + cov
                .omega
                .map_or(0.0, |o| (0..3).map(|k| wo[k] * o[(k, k)]).sum::<f64>())
    };
    match criterion {
        Criterion::A => wdot.trace(),
        Criterion::D => wdot.determinant().max(0.0).cbrt(),
        Criterion::E => SymmetricEigen::new(*wdot).eigenvalues.max(),
        Criterion::Weighted { wdot: w, force: wf } => weighted(w, *wf, &Vector3::zeros()),
        Criterion::WeightedTheta {
            omega,
            wdot: w,
            force: wf,
        } => weighted(w, *wf, omega),
    }
}

/// The covariances of one layout (or failure case) from the library's designs (body frame).
struct TruthCovariances {
    wdot: Matrix3<f64>,
    force: Option<Matrix3<f64>>,
    omega: Option<Matrix3<f64>>,
}

/// The designs of a layout: the linear one and, fused, the fused design and its budget.
type Designs = (Design, Option<(FusedDesign, FusedBudget)>);

/// What [`Prepared::truth`] computes: the evaluation and the designs of the whole layout.
pub(crate) struct Truth {
    pub(super) evaluation: Evaluation,
    pub(super) design: Design,
    pub(super) fused: Option<(FusedDesign, FusedBudget)>,
}

/// `min Σ_k w_k/(g_k + a_k)` over `a ≥ 0`, `Σ a_k ≤ total` (water filling): the least
/// weighted sum of the variances `1/(g_k + a_k)` when the information `total` can be added to
/// the diagonal `g` in any split. Infinite when a weighted `g_k + total` is zero.
pub(super) fn water_filling(w: &Vector3<f64>, g: &Vector3<f64>, total: f64) -> f64 {
    // the active axes take a_k = t √w_k − g_k; add them in order of g_k/√w_k
    let mut order: Vec<usize> = (0..3).filter(|&k| w[k] > 0.0).collect();
    order.sort_by(|&a, &b| (g[a] / w[a].sqrt()).total_cmp(&(g[b] / w[b].sqrt())));
    let (mut sum_g, mut sum_r) = (0.0, 0.0);
    for (m, &k) in order.iter().enumerate() {
        sum_g += g[k];
        sum_r += w[k].sqrt();
        let t = (total + sum_g) / sum_r;
        let next = order.get(m + 1).map(|&j| g[j] / w[j].sqrt());
        if next.is_none_or(|b| t <= b) {
            if t.is_nan() || t <= 0.0 {
                return f64::INFINITY;
            }
            let inactive: f64 = order[m + 1..].iter().map(|&j| w[j] / g[j]).sum();
            return sum_r / t + inactive;
        }
    }
    0.0
}

/// The reported value of the positive form `v`.
pub(super) fn reported(criterion: &Criterion, v: f64) -> f64 {
    match criterion {
        Criterion::D => 3.0 * v.ln(),
        _ => v,
    }
}

impl Prepared {
    /// The covariances of `sensors` from the library's designs: [`Design::new`](crate::design::Design::new) and
    /// [`budget`]; fused, [`FusedDesign::new`](crate::design::FusedDesign::new) and [`budget::fused_cramer_rao_bound`](crate::budget::fused_cramer_rao_bound) with the
    /// mode's channels in range (with `whole`, also [`FusedBudget::new`] and the designs).
    fn covariances(
        &self,
        sensors: &[Accelerometer],
        whole: bool,
    ) -> Result<(TruthCovariances, Option<Designs>), PlacementError> {
        let noise = AccelNoise::FromLayoutOr(self.noise);
        match &self.fused {
            None => {
                let design = Design::new(sensors, &noise, self.mode, &DesignOptions::default())?;
                let cov = TruthCovariances {
                    wdot: budget::wdot_covariance(&design),
                    force: budget::force_covariance(&design),
                    omega: None,
                };
                Ok((cov, whole.then_some((design, None))))
            }
            Some(f) => {
                let fd = FusedDesign::new(sensors, &noise, &[f.gyro], &FusedOptions::default())?;
                let in_range = [f.channels_in_range()];
                if whole {
                    let fb = FusedBudget::with_channels(&fd, &f.rate, &in_range)?;
                    let cov = TruthCovariances {
                        wdot: fb.wdot_covariance(),
                        force: Some(fb.force_covariance()),
                        omega: Some(fb.omega_covariance()),
                    };
                    let design = fd.linear().clone();
                    Ok((cov, Some((design, Some((fd, fb))))))
                } else {
                    let crb = budget::fused_cramer_rao_bound(&fd, &f.rate, &in_range)?;
                    let cov = TruthCovariances {
                        wdot: budget::theta_block(&crb, 1),
                        force: Some(budget::theta_block(&crb, 2)),
                        omega: Some(budget::theta_block(&crb, 0)),
                    };
                    Ok((cov, None))
                }
            }
        }
    }

    /// The truth: criterion, bound and ratio of a whole layout from the library's designs
    /// ([`Prepared::covariances`]), with the nominal designs.
    pub(super) fn truth(&self, sensors: &[Accelerometer]) -> Result<Truth, PlacementError> {
        let (cov, designs) = self.covariances(sensors, true)?;
        let (design, fused) = designs.expect("the whole layout's designs");
        let nominal = criterion_value(&self.criterion, &cov);
        let scale = self.scale();
        let bound = self.bounds.criterion * scale;
        let (worst, failures) = if self.tolerate == 0 {
            (nominal, None)
        } else {
            let mut worst = (f64::NEG_INFINITY, Vec::new());
            for case in &self.spec.cases {
                let sub: Vec<Accelerometer> = case.iter().map(|&i| sensors[i].clone()).collect();
                let v = criterion_value(&self.criterion, &self.covariances(&sub, false)?.0);
                if v > worst.0 {
                    let removed = (0..sensors.len()).filter(|i| !case.contains(i)).collect();
                    worst = (v, removed);
                }
            }
            let report = FailureReport {
                tolerated: self.tolerate,
                cases: self.spec.cases.len(),
                worst_removed: worst.1,
                nominal_criterion: reported(&self.criterion, nominal),
                worst_criterion: reported(&self.criterion, worst.0),
                price: worst.0 / nominal,
            };
            (worst.0, Some(report))
        };
        let trace_bound = self.bounds.trace * (self.sigma_ref / self.radius).powi(2);
        Ok(Truth {
            evaluation: Evaluation {
                criterion: reported(&self.criterion, worst),
                bound: reported(&self.criterion, bound),
                ratio: worst / bound,
                trace: cov.wdot.trace(),
                trace_bound,
                wdot_covariance: cov.wdot,
                omega_covariance: cov.omega,
                failures,
            },
            design,
            fused,
        })
    }
}
