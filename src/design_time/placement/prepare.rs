//! A validated problem in the placement's own terms ([`Prepared`]): scaled, in the envelope's
//! frame, with the search space, the failure cases and the information bound. Everything a
//! problem can be refused for is found here, before any search.

use super::envelope::{self, Shape};
use super::objective::{FusedSpec, Kind, Row, Spec};
use super::space::{AxisFreedom, Space};
use super::truth::water_filling;
use super::{
    Axes, Criterion, Envelope, FusedMode, MAX_FAILURE_CASES, PlacementError, PlacementProblem,
    SensorSpec, search,
};
use crate::array::{AccelArray, Accelerometer, MIN_AXIS_NORM};
use crate::budget::BudgetInputs;
use crate::design::{AccelNoise, subset_information};
use crate::error::{ParameterError, Requirement};
use crate::solve::Mode;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// The bounds of a problem, scaled (units of `σ_ref²/R²`, weighted: `σ_ref²`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Bounds {
    /// `9 / Λ` with every sensor.
    pub(super) trace: f64,
    /// The positive form's bound for the reported criterion (robust-aware).
    pub(super) criterion: f64,
}

/// A validated problem in the placement's scaled envelope-frame terms.
pub(crate) struct Prepared {
    pub(super) mode: Mode,
    /// The fused operating point (body frame), with `mode` gyro-aided.
    pub(super) fused: Option<FusedMode>,
    pub(super) criterion: Criterion,
    pub(super) tolerate: usize,
    pub(super) noise: f64,
    pub(super) sigma_ref: f64,
    pub(super) radius: f64,
    /// The bound centre in the envelope frame.
    pub(super) centre: Vector3<f64>,
    pub(super) envelope: Envelope,
    pub(super) fixed: Vec<Accelerometer>,
    pub(super) spec: Spec,
    pub(super) search: Search,
    pub(super) n_total: usize,
    pub(super) bounds: Bounds,
    pub(super) budget: BudgetInputs,
}

/// The search space.
pub(crate) enum Search {
    Continuous(Space),
    Discrete(search::Pool),
}

impl Prepared {
    /// The scale from the placement's units to the criterion's (rad²/s⁴ and the weights').
    pub(super) fn scale(&self) -> f64 {
        match self.criterion {
            Criterion::Weighted { .. } | Criterion::WeightedTheta { .. } => {
                self.sigma_ref * self.sigma_ref
            }
            _ => (self.sigma_ref / self.radius).powi(2),
        }
    }

    /// The row of a body-frame sensor with std `std`.
    pub(super) fn row_of(&self, s: &Accelerometer, std: f64) -> Row {
        let q = self.envelope.to_local(s.position()) - self.centre;
        Row {
            u: self.envelope.rotation().inverse() * s.axis().into_inner(),
            p: q / self.radius,
            w: self.sigma_ref / std,
        }
    }

    /// The body-frame position of a scaled envelope-frame position.
    pub(super) fn body_position(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.envelope.to_body(&(self.centre + p * self.radius))
    }

    /// The body-frame axis of an envelope-frame axis.
    pub(super) fn body_axis(&self, u: &Vector3<f64>) -> Vector3<f64> {
        self.envelope.rotation() * u
    }
}

/// Every way of keeping `n − k` of `n` indices, in lexicographic order of the removed ones.
fn cases(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut removed: Vec<usize> = (0..k).collect();
    loop {
        out.push((0..n).filter(|i| !removed.contains(i)).collect());
        // next k-combination
        let mut i = k;
        loop {
            if i == 0 {
                return out;
            }
            i -= 1;
            if removed[i] < n - k + i {
                removed[i] += 1;
                for j in i + 1..k {
                    removed[j] = removed[j - 1] + 1;
                }
                break;
            }
        }
    }
}

/// The channel mask (bit j = channel j) of the channels in range.
fn channel_mask(in_range: &[bool; 3]) -> usize {
    (0..3).filter(|&j| in_range[j]).fold(0, |m, j| m | (1 << j))
}

/// The checks of a weighted criterion's weights: non-negative, `force` zero gyro-free,
/// `omega` zero unless fused, not all zero.
fn check_weights(
    mode: Mode,
    fused: bool,
    wdot: &Vector3<f64>,
    force: f64,
    omega: &Vector3<f64>,
) -> Result<(), PlacementError> {
    Requirement::NonNegative.check_all("wdot", wdot.iter().copied())?;
    Requirement::NonNegative.check("force", force)?;
    Requirement::NonNegative.check_all("omega", omega.iter().copied())?;
    if mode == Mode::GyroFree && force != 0.0 {
        return Err(ParameterError::new("force", Requirement::Zero, force).into());
    }
    if !fused && let Some(k) = omega.iter().position(|&w| w != 0.0) {
        return Err(ParameterError::new("omega", Requirement::Zero, omega[k])
            .with_component(k)
            .into());
    }
    if wdot.iter().chain(omega.iter()).all(|&w| w == 0.0) && force == 0.0 {
        return Err(PlacementError::Unsatisfiable {
            field: "criterion",
            reason: "every weight is zero",
        });
    }
    Ok(())
}

/// `C(n, k)`, saturating.
pub(crate) fn binomial(n: usize, k: usize) -> usize {
    let k = k.min(n - k.min(n));
    (0..k).fold(1usize, |acc, i| acc.saturating_mul(n - i) / (i + 1))
}

/// The number of independent directions among `vectors` (rank to `1e-9` relative).
fn span(vectors: &[Vector3<f64>]) -> usize {
    let mut g = Matrix3::zeros();
    for v in vectors {
        g += v * v.transpose();
    }
    let e = SymmetricEigen::new(g).eigenvalues;
    let max = e.max();
    e.iter().filter(|&&x| x > 1e-18 * max && x > 0.0).count()
}

/// The affine dimension of `points` (0 for one point, 1 on a line, 2 in a plane, else 3).
fn affine_dimension(points: &[Vector3<f64>]) -> usize {
    if points.is_empty() {
        return 0;
    }
    let mean = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let scale = points.iter().map(|p| (p - mean).norm()).fold(0.0, f64::max);
    if scale == 0.0 {
        return 0;
    }
    let centred: Vec<Vector3<f64>> = points.iter().map(|p| (p - mean) / scale).collect();
    span(&centred)
}

/// The sensor counts of a problem, checked.
struct Counts {
    /// The std of every added sensor, m/s².
    noise: f64,
    fixed: Vec<Accelerometer>,
    fixed_stds: Vec<f64>,
    /// Sensors to add.
    added: usize,
    mode: Mode,
    fused: Option<FusedMode>,
    /// N: fixed plus added.
    n_total: usize,
    /// Failures tolerated.
    k: usize,
}

/// The criterion in the placement's terms: its kind and its weights (body frame).
struct Weights {
    kind: Kind,
    wdot: Vector3<f64>,
    force: f64,
    omega: Vector3<f64>,
}

/// The axes a problem allows: a set (normalised, duplicates up to sign removed) or any, and
/// whether the sensors come in triads.
type AxisChoice = (Option<Vec<Vector3<f64>>>, bool);

/// What the information bound is made of: each sensor's `w² ρ²` (fixed ones at their
/// distance, added ones at R) and the information about f, `Σ w²`.
struct Contributions {
    rho: Vec<f64>,
    force: f64,
}

impl PlacementProblem {
    /// The validated problem in the placement's terms (what [`PlacementProblem::validate`]
    /// checks, with the errors it documents).
    pub(crate) fn prepare(&self) -> Result<Prepared, PlacementError> {
        let counts = self.counts()?;
        let weights = self.weights(&counts)?;
        let (set, triads) = self.axis_set(counts.added)?;
        let envelope = self.envelope.clone();
        check_geometry(&envelope, &counts, set.as_deref(), triads)?;
        let mut prep = Prepared::new(self, &counts, &weights, envelope);
        let fixed_rows: Vec<Row> = counts
            .fixed
            .iter()
            .zip(&counts.fixed_stds)
            .map(|(s, &std)| prep.row_of(s, std))
            .collect();
        let (search, contributions) =
            prep.search_space(&counts, set.as_deref(), triads, &fixed_rows)?;
        prep.search = search;
        prep.bounds = prep.bounds(&counts, &weights, contributions);
        Ok(prep)
    }

    /// The counts: noise, fixed sensors, N and the failures tolerated.
    fn counts(&self) -> Result<Counts, PlacementError> {
        let noise = Requirement::Positive.check("noise_std", self.noise_std)?;
        Requirement::AtLeast(1.0).check("starts", self.starts as f64)?;
        let fixed = self.sensors.fixed().to_vec();
        if !fixed.is_empty() {
            fixed.validate()?;
        }
        let fixed_stds = AccelNoise::FromLayoutOr(noise).stds(&fixed[..])?;
        let added = self.sensors.added();
        if let SensorSpec::Add { count, .. } = &self.sensors {
            Requirement::AtLeast(1.0).check("count", *count as f64)?;
        }
        let mode = self.mode.estimator_mode();
        let fused = self.mode.fused_mode().copied();
        if let Some(f) = &fused {
            f.validate()?;
        }
        // fused: a saturated gyro channel leaves its direction of ω to the array, one more
        // unknown for the sensors
        let saturated = fused.map_or(0, |f| f.channels_in_range().iter().filter(|&&b| !b).count());
        let min_sensors = 6 + saturated;
        let n_total = self.sensors.total();
        let k = self.tolerate_failures;
        Requirement::AtLeast(min_sensors as f64).check("sensors", n_total as f64)?;
        Requirement::IntegerIn {
            min: 0,
            max: (n_total - min_sensors) as u64,
        }
        .check("tolerate_failures", k as f64)?;
        if binomial(n_total, k) > MAX_FAILURE_CASES {
            return Err(PlacementError::Unsatisfiable {
                field: "tolerate_failures",
                reason: "too many failure cases to evaluate (more than 5000)",
            });
        }
        Ok(Counts {
            noise,
            fixed,
            fixed_stds,
            added,
            mode,
            fused,
            n_total,
            k,
        })
    }

    /// The criterion's kind and weights, checked.
    fn weights(&self, c: &Counts) -> Result<Weights, PlacementError> {
        let (kind, wdot, force, omega) = match self.criterion {
            Criterion::A => (Kind::A, Vector3::zeros(), 0.0, Vector3::zeros()),
            Criterion::D => (Kind::D, Vector3::zeros(), 0.0, Vector3::zeros()),
            Criterion::E => (Kind::E, Vector3::zeros(), 0.0, Vector3::zeros()),
            Criterion::Weighted { wdot, force } => {
                check_weights(c.mode, c.fused.is_some(), &wdot, force, &Vector3::zeros())?;
                (Kind::Weighted, wdot, force, Vector3::zeros())
            }
            Criterion::WeightedTheta { omega, wdot, force } => {
                check_weights(c.mode, c.fused.is_some(), &wdot, force, &omega)?;
                (Kind::Weighted, wdot, force, omega)
            }
        };
        Ok(Weights {
            kind,
            wdot,
            force,
            omega,
        })
    }

    /// The set of axes (normalised, duplicates up to sign removed) when the axes are a set,
    /// and whether the sensors come in triads.
    fn axis_set(&self, added: usize) -> Result<AxisChoice, PlacementError> {
        let set: Option<Vec<Vector3<f64>>> = match &self.axes {
            Axes::Set(axes) => {
                if axes.is_empty() {
                    return Err(PlacementError::Unsatisfiable {
                        field: "axes",
                        reason: "the set of axes is empty",
                    });
                }
                let mut unit: Vec<Vector3<f64>> = Vec::new();
                for (i, a) in axes.iter().enumerate() {
                    Requirement::Finite
                        .check_all("axes", a.iter().copied())
                        .map_err(|e| e.with_component(i))?;
                    let n = crate::numeric::norm3(a);
                    Requirement::LengthAtLeast(MIN_AXIS_NORM)
                        .check("axes", n)
                        .map_err(|e| e.with_component(i))?;
                    let u = (a / a.amax()).normalize();
                    if !unit
                        .iter()
                        .any(|v| (v - u).amax() <= 1e-12 || (v + u).amax() <= 1e-12)
                    {
                        unit.push(u);
                    }
                }
                Some(unit)
            }
            _ => None,
        };
        let triads = self.axes == Axes::Triads;
        if triads && !added.is_multiple_of(3) {
            return Err(PlacementError::Unsatisfiable {
                field: "sensors",
                reason: "triads need a multiple of 3 sensors to add",
            });
        }
        Ok((set, triads))
    }
}

/// Identifiability that no search can give: the axes allowed must span three directions, and
/// the positions a plane (gyro-aided) or the space (gyro-free).
fn check_geometry(
    envelope: &Envelope,
    c: &Counts,
    set: Option<&[Vector3<f64>]>,
    triads: bool,
) -> Result<(), PlacementError> {
    let rot_inv = envelope.rotation().inverse();
    let fixed_axes: Vec<Vector3<f64>> = c
        .fixed
        .iter()
        .map(|s| rot_inv * s.axis().into_inner())
        .collect();
    let fixed_pos: Vec<Vector3<f64>> = c
        .fixed
        .iter()
        .map(|s| envelope.to_local(s.position()))
        .collect();
    let mut axes_avail = fixed_axes.clone();
    match (set, envelope.shape()) {
        (Some(s), _) => axes_avail.extend(s.iter().copied()),
        (None, Shape::Candidates(cands)) if !triads => {
            axes_avail.extend(cands.iter().map(|s| s.axis().into_inner()))
        }
        _ => axes_avail.extend([Vector3::x(), Vector3::y(), Vector3::z()]),
    }
    if span(&axes_avail) < 3 {
        // the candidates' own axes are the envelope's, not an axis option's
        return Err(match (set, envelope.shape()) {
            (None, Shape::Candidates(_)) => PlacementError::Unsatisfiable {
                field: "envelope",
                reason: "the candidates' axes (with the fixed sensors') span fewer than three \
                         directions: f and ω̇ cannot be told apart",
            },
            _ => PlacementError::Unsatisfiable {
                field: "axes",
                reason: "the axes allowed (with the fixed sensors') span fewer than three \
                         directions: f and ω̇ cannot be told apart",
            },
        });
    }
    // triads alone: p triads stand at p points, which lie on a line for p ≤ 2 and in a plane
    // for p = 3, wherever the search puts them
    if triads && c.fixed.is_empty() {
        let points = c.added / 3;
        if points <= 2 {
            return Err(PlacementError::Unsatisfiable {
                field: "axes",
                reason: "two triads always lie on one line: ω̇ about it is not observable; \
                         place at least three triads (9 sensors), four gyro-free",
            });
        }
        if points == 3 && c.mode == Mode::GyroFree {
            return Err(PlacementError::Unsatisfiable {
                field: "axes",
                reason: "three triads always lie in one plane: gyro-free, only ω̇ about its \
                         normal is observable; place four triads (12 sensors), or use the \
                         gyro-aided mode",
            });
        }
    }
    let mut points = fixed_pos.clone();
    match envelope.shape() {
        Shape::Candidates(cands) => points.extend(cands.iter().map(|s| *s.position())),
        Shape::Board { half_x, half_y } => points.extend([
            Vector3::new(*half_x, 0.0, 0.0),
            Vector3::new(0.0, *half_y, 0.0),
            Vector3::new(-half_x, -half_y, 0.0),
        ]),
        _ => points.extend([Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()]),
    }
    let dim = affine_dimension(&points);
    if dim < 2 {
        return Err(PlacementError::Unsatisfiable {
            field: "envelope",
            reason: "every position lies on one line: ω̇ about it is not observable",
        });
    }
    if dim < 3 && c.mode == Mode::GyroFree {
        return Err(PlacementError::Unsatisfiable {
            field: "envelope",
            reason: "every position lies in one plane (a single board): gyro-free, only ω̇ \
                     about its normal is observable; use two boards, a box, or the \
                     gyro-aided mode",
        });
    }
    Ok(())
}

impl Prepared {
    /// The problem in the envelope's frame and scaled units, its search space and bounds yet
    /// to be set ([`Prepared::search_space`], [`Prepared::bounds`]).
    fn new(p: &PlacementProblem, c: &Counts, w: &Weights, envelope: Envelope) -> Self {
        let radius = envelope.radius();
        let centre = envelope.bound_centre();
        let sigma_ref = c.fixed_stds.iter().copied().fold(c.noise, f64::min);
        let rot: Matrix3<f64> = *envelope.rotation().matrix();
        let fused_spec = c.fused.map(|f| {
            let info =
                subset_information(f.gyro.covariance(), channel_mask(&f.channels_in_range()));
            FusedSpec {
                rate: rot.transpose() * f.rate,
                prior: rot.transpose() * info * rot * (sigma_ref * sigma_ref / (radius * radius)),
            }
        });
        Prepared {
            mode: c.mode,
            fused: c.fused,
            criterion: p.criterion,
            tolerate: c.k,
            noise: c.noise,
            sigma_ref,
            radius,
            centre,
            envelope,
            fixed: c.fixed.clone(),
            spec: Spec {
                mode: c.mode,
                kind: w.kind,
                wdot_weight: rot.transpose() * Matrix3::from_diagonal(&w.wdot) * rot
                    / (radius * radius),
                force_weight: w.force,
                omega_weight: rot.transpose() * Matrix3::from_diagonal(&w.omega) * rot
                    / (radius * radius),
                fused: fused_spec,
                cases: cases(c.n_total, c.k),
            },
            // the search space and the bounds need the frame (`row_of`): set by `prepare`
            search: Search::Continuous(Space {
                map: envelope::PositionMap::Ball { radius: 1.0 },
                axes: AxisFreedom::Any,
                units: 0,
                fixed: Vec::new(),
                weight: 1.0,
            }),
            n_total: c.n_total,
            bounds: Bounds {
                trace: 0.0,
                criterion: 0.0,
            },
            budget: p.budget,
        }
    }

    /// The search space (candidates: a pool to pick from; else a continuous space) and what
    /// the information bound is made of.
    fn search_space(
        &self,
        c: &Counts,
        set: Option<&[Vector3<f64>]>,
        triads: bool,
        fixed_rows: &[Row],
    ) -> Result<(Search, Contributions), PlacementError> {
        let added = c.added;
        let free_weight = self.sigma_ref / c.noise;
        // the information bound's contributions w²ρ² (fixed at their distance, added at R)
        let mut contributions: Vec<f64> = fixed_rows
            .iter()
            .map(|r| r.w * r.w * r.p.norm_squared())
            .collect();
        let mut force_info: f64 = fixed_rows.iter().map(|r| r.w * r.w).sum();
        let search = match self.envelope.shape().clone() {
            Shape::Candidates(cands) => {
                let pool = search::Pool::new(self, &cands, set, triads, fixed_rows)?;
                let units = if triads { added / 3 } else { added };
                Requirement::IntegerIn {
                    min: 1,
                    max: pool.units.len() as u64,
                }
                .check("sensors", units as f64)?;
                let mut best: Vec<(f64, f64)> = pool
                    .units
                    .iter()
                    .map(|u| {
                        (
                            u.iter().map(|r| r.w * r.w * r.p.norm_squared()).sum(),
                            u.iter().map(|r| r.w * r.w).sum(),
                        )
                    })
                    .collect();
                best.sort_by(|a, b| b.0.total_cmp(&a.0));
                let rows_per = if triads { 3 } else { 1 };
                for (c, _) in best.iter().take(units) {
                    contributions.extend(std::iter::repeat_n(c / rows_per as f64, rows_per));
                }
                best.sort_by(|a, b| b.1.total_cmp(&a.1));
                force_info += best.iter().take(units).map(|b| b.1).sum::<f64>();
                Search::Discrete(search::Pool {
                    count: units,
                    ..pool
                })
            }
            _ => {
                let map = self.envelope.position_map().expect("continuous envelope");
                let axes = match (set, triads) {
                    (Some(s), _) => AxisFreedom::Set(s.to_vec()),
                    (None, true) => AxisFreedom::Triad,
                    (None, false) => AxisFreedom::Any,
                };
                let units = if triads { added / 3 } else { added };
                contributions.extend(std::iter::repeat_n(free_weight * free_weight, added));
                force_info += free_weight * free_weight * added as f64;
                Search::Continuous(Space {
                    map,
                    axes,
                    units,
                    fixed: fixed_rows.to_vec(),
                    weight: free_weight,
                })
            }
        };
        Ok((
            search,
            Contributions {
                rho: contributions,
                force: force_info,
            },
        ))
    }

    /// The information bound of the trace and of the criterion (robust to `k` failures:
    /// the largest `k` contributions removed).
    fn bounds(&self, c: &Counts, w: &Weights, contributions: Contributions) -> Bounds {
        let Contributions {
            rho: mut contributions,
            force: force_info,
        } = contributions;
        let (k, n_total, radius, sigma_ref) = (c.k, c.n_total, self.radius, self.sigma_ref);
        let (omega_body, force_weight) = (w.omega, w.force);
        let lambda: f64 = contributions.iter().sum();
        contributions.sort_by(|a, b| b.total_cmp(a));
        let lambda_robust = lambda - contributions.iter().take(k).sum::<f64>();
        let criterion_bound = match w.kind {
            Kind::A => 9.0 / lambda_robust,
            Kind::D | Kind::E => 3.0 / lambda_robust,
            Kind::Weighted => {
                let root: f64 = w.wdot.iter().map(|w| w.sqrt()).sum::<f64>() / radius;
                let omega_part = match &self.fused {
                    // six sensors left: nothing of the readings is left for ω once (f, ω̇)
                    // are solved, Cov(ω) = Q for every layout (no channel is saturated then)
                    Some(f) if n_total - k == 6 => {
                        (Matrix3::from_diagonal(&omega_body) * f.gyro.covariance()).trace()
                            / (sigma_ref * sigma_ref)
                    }
                    Some(f) if omega_body.iter().any(|&w| w > 0.0) => {
                        // the diagonal of ω's information is at most the gyro's plus, in all,
                        // 4 |ω₀|² Σ_i |l_i − c|²/σ_i² (placement's units: over σ_ref²)
                        let gyro = subset_information(
                            f.gyro.covariance(),
                            channel_mask(&f.channels_in_range()),
                        );
                        let total = 4.0 * f.rate.norm_squared() * lambda_robust * radius * radius
                            / (sigma_ref * sigma_ref);
                        let filled = water_filling(&omega_body, &gyro.diagonal(), total);
                        // and the array's part has rank at most N − k − 6: on the 3 − rank
                        // directions it misses, Cov(ω) is at least 1/λ_max(gyro)
                        let missed = 3usize.saturating_sub(n_total - k - 6);
                        let mut w = omega_body;
                        w.as_mut_slice().sort_by(f64::total_cmp);
                        let blind = w.iter().take(missed).sum::<f64>()
                            / SymmetricEigen::new(gyro).eigenvalues.max();
                        filled.max(blind) / (sigma_ref * sigma_ref)
                    }
                    _ => 0.0,
                };
                root * root / lambda_robust + force_weight * 9.0 / force_info + omega_part
            }
        };
        Bounds {
            trace: 9.0 / lambda,
            criterion: criterion_bound,
        }
    }
}
