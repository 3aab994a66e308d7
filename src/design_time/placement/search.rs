//! The multi-start search: the starts, the stages of one continuous start, the exchange of
//! discrete choices, Fedorov's exchange for candidate lists, and the final check of the best
//! layouts against [`crate::design::Design`].

use super::manifold;
use super::objective::{Gradient, Kind, Nuisance, RANK_TOLERANCE, Row, Spec, Stage, evaluate};
use super::optimize::{Control, Lbfgs, lbfgs};
use super::prepare::{Prepared, Search};
use super::rng::SplitMix64;
use super::space::{AxisFreedom, Point, Space, same_sensor};
use super::truth::reported;
use super::{
    PlacementError, PlacementProblem, PlacementResult, Progress, RunOptions, RunStats, Start, Stop,
};
use crate::array::{Accelerometer, Layout, Preset};
use crate::budget::ErrorBudget;
use crate::solve::Mode;
use nalgebra::Vector3;
use std::time::Instant;

/// The regularisation schedule of the gyro-free nuisance (τ, in units of the signal).
const TAUS: [f64; 10] = [0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1e3, 3e3, 1e4];

/// The regularisation continued towards [`FULL_RANK_TAU`] when the layout's nuisance keeps
/// its full rank.
const LATE_TAUS: [f64; 4] = [1e5, 1e6, 1e7, 1e8];

/// The powers of the smoothed E criterion, stage by stage.
const E_POWERS: [f64; 5] = [4.0, 16.0, 64.0, 256.0, 1024.0];

/// The powers of the smoothed worst case over failures, stage by stage.
const ROBUST_POWERS: [f64; 5] = [8.0, 32.0, 128.0, 512.0, 2048.0];

/// Singular values of the gyro-free nuisance below this fraction of the largest, after the
/// regularised stages, are taken to be zero at the optimum (the layout is then projected on
/// the rank-deficient set).
const RANK_GAP: f64 = 1e-4;

/// The regularisation that stands in for the exact gyro-free criterion on layouts whose
/// nuisance has full rank (every singular value above [`RANK_GAP`] of the largest): it differs
/// from the exact one by at most `(τ s_min)⁻² ≤ 1e-8` relative.
const FULL_RANK_TAU: f64 = 1e8;

/// How many of the best starts' results are refined by continuous exchange.
const REFINED: usize = 2;

/// A finite list of candidate units (single sensors or triads).
#[derive(Debug, Clone)]
pub(crate) struct Pool {
    /// The rows of each unit.
    pub units: Vec<Vec<Row>>,
    /// The body-frame sensors of each unit.
    pub sensors: Vec<Vec<Accelerometer>>,
    /// Units to choose.
    pub count: usize,
}

impl Pool {
    pub(crate) fn new(
        prep: &Prepared,
        candidates: &[Accelerometer],
        set: Option<&[Vector3<f64>]>,
        triads: bool,
        fixed_rows: &[Row],
    ) -> Result<Self, PlacementError> {
        let env = &prep.envelope;
        let std_of = |c: &Accelerometer| c.noise_std().unwrap_or(prep.noise);
        let sensor =
            |c: &Accelerometer, axis: Vector3<f64>| -> Result<Accelerometer, PlacementError> {
                let s = Accelerometer::new(env.to_body(c.position()), env.rotation() * axis)?;
                Ok(match c.noise_std() {
                    Some(n) => s.with_noise_std(n)?,
                    None => s,
                })
            };
        let mut groups: Vec<Vec<(Accelerometer, f64)>> = Vec::new();
        if set.is_none() && !triads {
            for c in candidates {
                groups.push(vec![(sensor(c, c.axis().into_inner())?, std_of(c))]);
            }
        } else {
            // distinct positions, each with the set's axes or a triad
            let tol = 1e-12 * env.radius();
            let mut positions: Vec<&Accelerometer> = Vec::new();
            for c in candidates {
                if !positions
                    .iter()
                    .any(|p| (p.position() - c.position()).amax() <= tol)
                {
                    positions.push(c);
                }
            }
            let triad = [Vector3::x(), Vector3::y(), Vector3::z()];
            for c in positions {
                if triads {
                    let g = triad
                        .iter()
                        .map(|a| Ok((sensor(c, *a)?, std_of(c))))
                        .collect::<Result<Vec<_>, PlacementError>>()?;
                    groups.push(g);
                } else {
                    for a in set.expect("a set of axes") {
                        groups.push(vec![(sensor(c, *a)?, std_of(c))]);
                    }
                }
            }
        }
        let mut units = Vec::new();
        let mut sensors = Vec::new();
        for g in groups {
            let rows: Vec<Row> = g.iter().map(|(s, std)| prep.row_of(s, *std)).collect();
            if rows
                .iter()
                .any(|r| fixed_rows.iter().any(|f| same_sensor(f, r)))
            {
                continue;
            }
            units.push(rows);
            sensors.push(g.into_iter().map(|(s, _)| s).collect());
        }
        if units.is_empty() {
            return Err(PlacementError::Unsatisfiable {
                field: "envelope",
                reason: "every candidate repeats a fixed sensor",
            });
        }
        Ok(Self {
            units,
            sensors,
            count: 0,
        })
    }

    fn rows(&self, fixed: &[Row], selection: &[usize]) -> Vec<Row> {
        let mut rows = fixed.to_vec();
        for &u in selection {
            rows.extend_from_slice(&self.units[u]);
        }
        rows
    }
}

/// Where a start begins.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Seed {
    Random(usize),
    Preset(Preset),
}

/// What one start ended on.
#[derive(Debug, Clone)]
enum Solution {
    Point(Point),
    Selection(Vec<usize>),
}

#[derive(Debug, Clone)]
struct Found {
    solution: Solution,
    /// The exact criterion (positive form, placement's units).
    value: f64,
    start: Start,
}

/// The (p, ρ) of the smoothing stages.
fn ramp(spec: &Spec) -> Vec<(f64, f64)> {
    let e: &[f64] = if spec.kind == Kind::E {
        &E_POWERS
    } else {
        &[f64::INFINITY]
    };
    let r: &[f64] = if spec.cases.len() > 1 {
        &ROBUST_POWERS
    } else {
        &[f64::INFINITY]
    };
    (0..e.len().max(r.len()))
        .map(|i| (e[i.min(e.len() - 1)], r[i.min(r.len() - 1)]))
        .collect()
}

fn has_duplicate(rows: &[Row]) -> bool {
    rows.iter()
        .enumerate()
        .any(|(j, b)| rows[..j].iter().any(|a| same_sensor(a, b)))
}

/// Improve the discrete choices of `pt` one unit at a time (best single change first) until
/// none helps; whether anything changed.
fn exchange(
    space: &Space,
    spec: &Spec,
    stage: &Stage,
    pt: &mut Point,
    control: &Control<'_>,
) -> bool {
    let alts = space.alternatives();
    let value = |p: &Point| {
        control.count();
        evaluate(&space.rows(p), spec, stage, None)
    };
    let mut current = value(pt).unwrap_or(f64::INFINITY);
    let mut changed = false;
    loop {
        let mut best: Option<(f64, usize, usize)> = None;
        for k in 0..space.units {
            let orig = space.alternative(pt, k);
            for alt in (0..alts).filter(|&a| a != orig) {
                let mut trial = pt.clone();
                space.set_alternative(&mut trial, k, alt);
                if has_duplicate(&space.rows(&trial)) {
                    continue;
                }
                if let Some(v) = value(&trial)
                    && v < best.map_or(current, |b| b.0) * (1.0 - 1e-12)
                {
                    best = Some((v, k, alt));
                }
            }
            if control.should_stop() {
                return changed;
            }
        }
        match best {
            Some((v, k, alt)) => {
                space.set_alternative(pt, k, alt);
                current = v;
                changed = true;
            }
            None => return changed,
        }
    }
}

/// One stage: L-BFGS on the continuous parameters, alternating with exchanges of the
/// discrete ones. The final value, `None` if the criterion is not defined at the start.
fn optimise(
    space: &Space,
    spec: &Spec,
    stage: &Stage,
    pt: &mut Point,
    opts: &Lbfgs,
    control: &Control<'_>,
) -> Option<f64> {
    let mut value = None;
    for _ in 0..4 {
        let (choice, plane) = (pt.choice.clone(), pt.plane.clone());
        let mut f = |x: &[f64], g: Option<&mut [f64]>| -> Option<f64> {
            let p = Point {
                x: x.to_vec(),
                choice: choice.clone(),
                plane: plane.clone(),
            };
            match g {
                Some(g) => {
                    let mut jac = Vec::new();
                    let rows = space.rows_with(&p, Some(&mut jac));
                    let mut rg = Gradient::zeros(rows.len());
                    let v = evaluate(&rows, spec, stage, Some(&mut rg))?;
                    space.chain(&jac, &rg, g);
                    Some(v)
                }
                None => evaluate(&space.rows(&p), spec, stage, None),
            }
        };
        value = lbfgs(&mut f, &mut pt.x, opts, control);
        space.normalize(pt);
        value?;
        if space.alternatives() <= 1 || control.should_stop() {
            break;
        }
        if !exchange(space, spec, stage, pt, control) {
            break;
        }
    }
    value
}

/// Optimise unit `k` alone, the others fixed; its value.
fn optimise_unit(
    space: &Space,
    spec: &Spec,
    stage: &Stage,
    pt: &mut Point,
    k: usize,
    control: &Control<'_>,
) -> Option<f64> {
    let m = space.unit_params();
    let off = k * m;
    let base = pt.clone();
    let mut f = |xk: &[f64], g: Option<&mut [f64]>| -> Option<f64> {
        let mut p = base.clone();
        p.x[off..off + m].copy_from_slice(xk);
        match g {
            Some(g) => {
                let mut jac = Vec::new();
                let rows = space.rows_with(&p, Some(&mut jac));
                let mut rg = Gradient::zeros(rows.len());
                let v = evaluate(&rows, spec, stage, Some(&mut rg))?;
                let mut full = vec![0.0; p.x.len()];
                space.chain(&jac, &rg, &mut full);
                g.copy_from_slice(&full[off..off + m]);
                Some(v)
            }
            None => evaluate(&space.rows(&p), spec, stage, None),
        }
    };
    let mut xk = pt.x[off..off + m].to_vec();
    let opts = Lbfgs {
        max_iter: 40,
        ..Lbfgs::default()
    };
    let v = lbfgs(&mut f, &mut xk, &opts, control)?;
    pt.x[off..off + m].copy_from_slice(&xk);
    Some(v)
}

/// Continuous exchange: each unit in turn is taken out and put back where it does most good
/// (tried at every vertex of the region, at random boundary points and where it was, each
/// try optimised for that unit alone), then everything is optimised together; repeated while
/// it helps. This moves sensors between corners, which no continuous path does without
/// passing through worse layouts. Whether the point improved.
fn reinsert(
    space: &Space,
    spec: &Spec,
    stage: &Stage,
    pt: &mut Point,
    rng: &mut SplitMix64,
    opts: &Lbfgs,
    control: &Control<'_>,
) -> bool {
    let (d, m) = (space.map.dim(), space.unit_params());
    let Some(mut current) = evaluate(&space.rows(pt), spec, stage, None) else {
        return false;
    };
    let mut improved = false;
    for _sweep in 0..3 {
        let mut changed = false;
        for k in 0..space.units {
            let mut trials: Vec<(Vector3<f64>, usize)> = space.map.vertices();
            for _ in 0..3 {
                trials.push(space.map.sample_boundary(rng));
            }
            let mut best: Option<(f64, Point)> = None;
            for (p, plane) in trials {
                let Some((z, plane)) = space.map.invert(&p).map(|(z, _)| (z, plane)) else {
                    continue;
                };
                let alternatives: Vec<usize> = match &space.axes {
                    AxisFreedom::Set(set) => (0..set.len()).collect(),
                    _ => vec![0],
                };
                for choice in alternatives {
                    let mut trial = pt.clone();
                    trial.x[k * m..k * m + d].copy_from_slice(&z[..d]);
                    trial.plane[k] = plane;
                    trial.choice[k] = choice;
                    if space.axes == AxisFreedom::Any {
                        let n = p.try_normalize(1e-12).unwrap_or_else(Vector3::zeros);
                        let v = rng.unit_vector();
                        let u = (v - n * n.dot(&v)).try_normalize(1e-6).unwrap_or(v);
                        trial.x[k * m + d..k * m + m].copy_from_slice(u.as_slice());
                    }
                    if has_duplicate(&space.rows(&trial)) {
                        continue;
                    }
                    if let Some(v) = optimise_unit(space, spec, stage, &mut trial, k, control)
                        && v < best.as_ref().map_or(f64::INFINITY, |b| b.0)
                    {
                        best = Some((v, trial));
                    }
                }
            }
            if control.should_stop() {
                return improved;
            }
            // the best place for unit k, everything re-optimised from there
            if let Some((_, mut trial)) = best
                && let Some(v) = optimise(space, spec, stage, &mut trial, opts, control)
                && v < current * (1.0 - 1e-9)
            {
                *pt = trial;
                current = v;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        improved = true;
    }
    improved
}

/// The final stage of a continuous search, with the largest smoothing powers: exact, or for
/// a gyro-free layout whose nuisance has full rank the regularisation [`FULL_RANK_TAU`] (the
/// exact criterion to `(τ s_min)⁻²` relative, through the cheap normal-equation form).
fn final_stage(spec: &Spec, full_rank: bool) -> Stage {
    let (p, rho) = *ramp(spec).last().expect("non-empty");
    Stage {
        nuisance: if spec.mode == Mode::GyroFree && full_rank {
            Nuisance::Regularized(FULL_RANK_TAU)
        } else {
            Nuisance::Exact(RANK_TOLERANCE)
        },
        e_power: p,
        robust_power: rho,
    }
}

/// Refine a start's result by [`reinsert`] when the exact criterion is smooth around it
/// (gyro-aided, or gyro-free with a nuisance of full rank); the new exact value if it
/// improved.
fn refine(
    prep: &Prepared,
    space: &Space,
    pt: &mut Point,
    index: u64,
    base_seed: u64,
    control: &Control<'_>,
) -> Option<f64> {
    let spec = &prep.spec;
    let full = prep.mode == Mode::GyroAided || {
        let rows = space.rows(pt);
        let s = manifold::nuisance_singular_values(&rows)?;
        s.iter().filter(|&&v| v > RANK_GAP * s[0]).count() == rows.len().min(9)
    };
    let mut rng = SplitMix64::for_start(base_seed ^ 0x5EED_5EED, index);
    let opts = Lbfgs {
        max_iter: 600,
        ..Lbfgs::default()
    };
    let mut trial = pt.clone();
    let (v, end) = if full {
        if !reinsert(
            space,
            spec,
            &final_stage(spec, true),
            &mut trial,
            &mut rng,
            &opts,
            control,
        ) {
            return None;
        }
        (
            evaluate(&space.rows(&trial), spec, &Stage::EXACT, None)?,
            trial,
        )
    } else {
        // a rank-deficient gyro-free layout: exchange on the regularised criterion (an
        // exchange breaks the rank deficiency), then finish as a start does
        let (p, rho) = *ramp(spec).last().expect("non-empty");
        let stage = Stage {
            nuisance: Nuisance::Regularized(TAUS[TAUS.len() - 1]),
            e_power: p,
            robust_power: rho,
        };
        if !reinsert(space, spec, &stage, &mut trial, &mut rng, &opts, control) {
            return None;
        }
        let (end, v) = gyro_free_finish(prep, space, &trial, control)?;
        (v, end)
    };
    let before = evaluate(&space.rows(pt), spec, &Stage::EXACT, None).unwrap_or(f64::INFINITY);
    if v >= before {
        return None;
    }
    *pt = end;
    Some(v)
}

/// The point of a preset fitted to the envelope, with random units for the rest.
fn preset_point(space: &Space, preset: Preset, rng: &mut SplitMix64) -> Option<Point> {
    use super::envelope::PositionMap;
    let l = match &space.map {
        PositionMap::Box { half } => {
            let h = half.min();
            if preset == Preset::Tetrahedron {
                h * 3f64.sqrt()
            } else {
                h
            }
        }
        PositionMap::Ball { radius } => *radius,
        PositionMap::Planes { .. } => return None,
    };
    let layout = preset.layout(l).ok()?;
    // (position, axis) of every unit of the preset
    let units: Vec<(Vector3<f64>, Vector3<f64>)> = match &space.axes {
        AxisFreedom::Any | AxisFreedom::Set(_) => layout
            .sensors()
            .iter()
            .map(|s| (*s.position(), s.axis().into_inner()))
            .collect(),
        AxisFreedom::Triad => {
            let mut out = Vec::new();
            for t in layout.sensors().chunks(3) {
                let aligned = t.len() == 3
                    && t.iter()
                        .zip([Vector3::x(), Vector3::y(), Vector3::z()])
                        .all(|(s, a)| {
                            (s.axis().into_inner() - a).amax() < 1e-12
                                && s.position() == t[0].position()
                        });
                if !aligned {
                    return None;
                }
                out.push((*t[0].position(), Vector3::x()));
            }
            out
        }
    };
    if units.len() > space.units {
        return None;
    }
    let mut pt = space.random_point(rng);
    let (d, m) = (space.map.dim(), space.unit_params());
    for (k, (p, u)) in units.iter().enumerate() {
        let (z, plane) = space.map.invert(p)?;
        pt.x[k * m..k * m + d].copy_from_slice(&z[..d]);
        pt.plane[k] = plane;
        match &space.axes {
            AxisFreedom::Any => pt.x[k * m + d..k * m + m].copy_from_slice(u.as_slice()),
            AxisFreedom::Set(set) => {
                pt.choice[k] = set
                    .iter()
                    .position(|a| (a - u).amax() < 1e-12 || (a + u).amax() < 1e-12)?;
            }
            AxisFreedom::Triad => {}
        }
    }
    Some(pt)
}

/// The presets worth starting from in `mode`.
fn presets(mode: Mode) -> &'static [Preset] {
    match mode {
        Mode::GyroFree => &[Preset::Config1, Preset::Tetrahedron],
        Mode::GyroAided => &[Preset::Config1, Preset::Config2, Preset::Tetrahedron],
    }
}

/// The extra units a preset start leaves to chance.
fn preset_extra(space: &Space, preset: Preset) -> usize {
    let units = match (preset, &space.axes) {
        (Preset::Tetrahedron, AxisFreedom::Triad) => 4,
        (Preset::Tetrahedron, _) => 12,
        _ => 6,
    };
    space.units.saturating_sub(units) * space.rows_per_unit()
}

/// The end of a gyro-free start, from the last regularised stage: decide the nuisance's
/// rank at the optimum (by the gap [`RANK_GAP`] and by the widest gap of the spectrum), and
/// for each candidate rank relax the regularisation (full rank) or project onto the
/// rank-deficient set, then polish on the exact criterion; the best point and its exact value.
fn gyro_free_finish(
    prep: &Prepared,
    space: &Space,
    pt: &Point,
    control: &Control<'_>,
) -> Option<(Point, f64)> {
    let spec = &prep.spec;
    let ramp = ramp(spec);
    let early = Lbfgs {
        max_iter: 150,
        ..Lbfgs::default()
    };
    let last = Lbfgs {
        max_iter: 600,
        ..Lbfgs::default()
    };
    let rows = space.rows(pt);
    let s = manifold::nuisance_singular_values(&rows)?;
    // every failure case must keep 3 rows outside the nuisance
    let most = rows.len().checked_sub(3 + prep.tolerate)?;
    let mut ranks = vec![s.iter().filter(|&&v| v > RANK_GAP * s[0]).count().min(most)];
    // and the rank at the widest gap of the spectrum, when it is a clear one
    if let Some((j, ratio)) = s
        .windows(2)
        .enumerate()
        .map(|(j, w)| (j + 1, w[0] / w[1].max(f64::MIN_POSITIVE)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        && ratio > 100.0
        && j.min(most) != ranks[0]
    {
        ranks.push(j.min(most));
    }
    let mut best: Option<(Point, f64)> = None;
    for r in ranks {
        let mut start = pt.clone();
        let full_rank = r == rows.len().min(9);
        if full_rank {
            // the exact criterion is reached smoothly: relax the regularisation further
            for &tau in &LATE_TAUS {
                let stage = Stage {
                    nuisance: Nuisance::Regularized(tau),
                    e_power: ramp[ramp.len() - 1].0,
                    robust_power: ramp[ramp.len() - 1].1,
                };
                optimise(space, spec, &stage, &mut start, &early, control)?;
            }
        }
        let stage = final_stage(spec, full_rank);
        let Some((end, _)) = manifold::polish(space, spec, &stage, &start, r, &last, control)
        else {
            continue;
        };
        if let Some(v) = evaluate(&space.rows(&end), spec, &Stage::EXACT, None)
            && best.as_ref().is_none_or(|b| v < b.1)
        {
            best = Some((end, v));
        }
    }
    best
}

/// One continuous start; the point it ends on and the exact criterion there.
fn continuous(
    prep: &Prepared,
    space: &Space,
    seed: Seed,
    base_seed: u64,
    control: &Control<'_>,
) -> Option<(Point, f64)> {
    let spec = &prep.spec;
    let (mut pt, taus): (Point, &[f64]) = match seed {
        Seed::Random(i) => {
            let mut rng = SplitMix64::for_start(base_seed, i as u64);
            (space.random_point(&mut rng), &TAUS)
        }
        Seed::Preset(p) => {
            let mut rng = SplitMix64::for_start(base_seed, u64::MAX - p as u64);
            (preset_point(space, p, &mut rng)?, &TAUS[TAUS.len() - 1..])
        }
    };
    let ramp = ramp(spec);
    let early = Lbfgs {
        max_iter: 150,
        ..Lbfgs::default()
    };
    let last = Lbfgs {
        max_iter: 600,
        ..Lbfgs::default()
    };
    match prep.mode {
        Mode::GyroAided => {
            for (i, &(p, rho)) in ramp.iter().enumerate() {
                let stage = Stage {
                    nuisance: Nuisance::Exact(RANK_TOLERANCE),
                    e_power: p,
                    robust_power: rho,
                };
                let opts = if i + 1 == ramp.len() { &last } else { &early };
                optimise(space, spec, &stage, &mut pt, opts, control)?;
            }
        }
        Mode::GyroFree => {
            let tau_max = TAUS[TAUS.len() - 1];
            for &tau in taus {
                let stage = Stage {
                    nuisance: Nuisance::Regularized(tau),
                    e_power: ramp[0].0,
                    robust_power: ramp[0].1,
                };
                optimise(space, spec, &stage, &mut pt, &early, control)?;
            }
            for &(p, rho) in &ramp[1..] {
                let stage = Stage {
                    nuisance: Nuisance::Regularized(tau_max),
                    e_power: p,
                    robust_power: rho,
                };
                optimise(space, spec, &stage, &mut pt, &early, control)?;
            }
            return gyro_free_finish(prep, space, &pt, control);
        }
    }
    let rows = space.rows(&pt);
    let v = evaluate(&rows, spec, &Stage::EXACT, None)?;
    Some((pt, v))
}

/// The selection's key: identifiable first, then the exact criterion; unidentifiable
/// gyro-free selections are ranked by the regularised criterion, so that exchanges lead
/// towards identifiable ones.
fn selection_key(prep: &Prepared, pool: &Pool, fixed: &[Row], sel: &[usize]) -> (u8, f64) {
    let rows = pool.rows(fixed, sel);
    if has_duplicate(&rows) {
        return (3, 0.0);
    }
    if let Some(v) = evaluate(&rows, &prep.spec, &Stage::EXACT, None) {
        return (0, v);
    }
    if prep.mode == Mode::GyroFree {
        let stage = Stage {
            nuisance: Nuisance::Regularized(1e3),
            ..Stage::EXACT
        };
        if let Some(v) = evaluate(&rows, &prep.spec, &stage, None) {
            return (1, v);
        }
    }
    (2, 0.0)
}

fn better(a: (u8, f64), b: (u8, f64)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1 * (1.0 - 1e-12))
}

/// Fedorov's exchange from a random selection: for each selected unit in turn, the best
/// swap with an unselected one, until a full pass changes nothing.
fn fedorov(
    prep: &Prepared,
    pool: &Pool,
    index: usize,
    base_seed: u64,
    control: &Control<'_>,
) -> Option<(Vec<usize>, f64)> {
    let fixed = fixed_rows(prep);
    let mut rng = SplitMix64::for_start(base_seed, index as u64);
    let n = pool.units.len();
    // a random selection: a partial Fisher–Yates shuffle
    let mut all: Vec<usize> = (0..n).collect();
    for i in 0..pool.count {
        let j = i + rng.below(n - i);
        all.swap(i, j);
    }
    let mut sel: Vec<usize> = all[..pool.count].to_vec();
    let mut current = selection_key(prep, pool, &fixed, &sel);
    loop {
        let mut changed = false;
        for slot in 0..pool.count {
            let mut best: Option<((u8, f64), usize)> = None;
            for j in 0..n {
                if sel.contains(&j) {
                    continue;
                }
                let mut trial = sel.clone();
                trial[slot] = j;
                control.count();
                let key = selection_key(prep, pool, &fixed, &trial);
                if better(key, best.map_or(current, |b| b.0)) {
                    best = Some((key, j));
                }
            }
            if let Some((key, j)) = best {
                sel[slot] = j;
                current = key;
                changed = true;
            }
            if control.should_stop() {
                break;
            }
        }
        if !changed || control.should_stop() {
            break;
        }
    }
    (current.0 == 0).then_some((sel, current.1))
}

fn fixed_rows(prep: &Prepared) -> Vec<Row> {
    let noise = crate::design::AccelNoise::Default(prep.noise);
    let stds = noise.stds(&prep.fixed[..]).unwrap_or_default();
    prep.fixed
        .iter()
        .zip(stds)
        .map(|(s, std)| prep.row_of(s, std))
        .collect()
}

/// The body-frame sensors of a solution: fixed first, then the added ones. Added sensors
/// that coincide with another sensor (which a layout rejects; it happens when two of them
/// reach the same corner with the same axis) are moved towards the centre by a few parts
/// per million of R, which changes the criterion by as little.
fn sensors_of(prep: &Prepared, found: &Found) -> Result<Vec<Accelerometer>, PlacementError> {
    let mut out = prep.fixed.clone();
    match (&found.solution, &prep.search) {
        (Solution::Point(pt), Search::Continuous(space)) => {
            let rows = space.rows(pt);
            let nf = space.fixed.len();
            let mut placed: Vec<Row> = rows[..nf].to_vec();
            for r in &rows[nf..] {
                let mut r = *r;
                let mut shrink = 1.0;
                while placed.iter().any(|q| same_sensor(q, &r)) {
                    shrink -= 2e-6;
                    r.p.x *= shrink;
                    r.p.y *= shrink;
                    if !matches!(space.map, super::envelope::PositionMap::Planes { .. }) {
                        r.p.z *= shrink;
                    }
                }
                placed.push(r);
                out.push(Accelerometer::new(
                    prep.body_position(&r.p),
                    prep.body_axis(&r.u),
                )?);
            }
        }
        (Solution::Selection(sel), Search::Discrete(pool)) => {
            for &u in sel {
                out.extend(pool.sensors[u].iter().cloned());
            }
        }
        _ => unreachable!("a solution of its own search"),
    }
    Ok(out)
}

fn seeds(prep: &Prepared, random: usize, presets_on: bool) -> Vec<Seed> {
    let mut out = Vec::new();
    if let (true, Search::Continuous(space)) = (presets_on, &prep.search) {
        for &p in presets(prep.mode) {
            let mut rng = SplitMix64::new(0);
            if preset_point(space, p, &mut rng).is_some() {
                out.push(Seed::Preset(p));
            }
        }
    }
    out.extend((0..random).map(Seed::Random));
    out
}

/// The search of [`PlacementProblem::run_with`]: every start in turn, the best ones refined,
/// and the first of them (best first) that the library's own designs accept.
pub(crate) fn run(
    prep: &Prepared,
    problem: &PlacementProblem,
    mut options: RunOptions<'_>,
) -> Result<PlacementResult, PlacementError> {
    let t0 = Instant::now();
    let control = Control::new(options.max_time.map(|d| t0 + d), options.cancel);
    let seeds = seeds(prep, problem.starts, problem.preset_starts);
    let mut found: Vec<Found> = Vec::new();
    let mut starts_run = 0;
    let report = |starts_done: usize, best: Option<f64>| Progress {
        starts_done,
        starts_total: seeds.len(),
        best_criterion: best.map(|v| reported(&prep.criterion, v * prep.scale())),
        best_ratio: best.map(|v| v / prep.bounds.criterion),
        elapsed: t0.elapsed(),
    };
    for &seed in &seeds {
        if control.should_stop() {
            break;
        }
        starts_run += 1;
        found.extend(start_one(prep, seed, problem.seed, &control));
        if let Some(cb) = options.progress.as_mut() {
            let best = found.iter().map(|f| f.value).fold(f64::INFINITY, f64::min);
            cb(&report(starts_run, best.is_finite().then_some(best)));
        }
    }
    let feasible = found.len();
    found.sort_by(|a, b| a.value.total_cmp(&b.value));
    if let Search::Continuous(space) = &prep.search {
        let refined = refine_best(prep, space, &mut found, problem.seed, &control);
        if let (true, Some(cb)) = (refined, options.progress.as_mut()) {
            cb(&report(starts_run, found.first().map(|f| f.value)));
        }
    }
    let stop = control.stop().unwrap_or(Stop::Completed);
    for f in &found {
        let sensors = sensors_of(prep, f)?;
        let Ok(layout) = Layout::new(sensors) else {
            continue;
        };
        let Ok(truth) = prep.truth(layout.sensors()) else {
            continue;
        };
        let budget = ErrorBudget::new(&truth.design, &prep.budget)?;
        let (fused_design, fused) = truth.fused.unzip();
        return Ok(PlacementResult {
            layout,
            design: truth.design,
            budget,
            fused_design,
            fused,
            evaluation: truth.evaluation,
            start: f.start,
            stats: RunStats {
                starts_run,
                starts_feasible: feasible,
                evaluations: control.evaluations(),
                elapsed: t0.elapsed(),
                stop,
            },
        });
    }
    Err(PlacementError::NoFeasibleLayout {
        starts: starts_run,
        stop,
    })
}

/// One start: the optimiser of the search space from `seed`, and what it found.
fn start_one(prep: &Prepared, seed: Seed, problem_seed: u64, control: &Control) -> Option<Found> {
    let (solution, value) = match &prep.search {
        Search::Continuous(space) => continuous(prep, space, seed, problem_seed, control)
            .map(|(pt, v)| (Solution::Point(pt), v)),
        Search::Discrete(pool) => {
            let Seed::Random(i) = seed else {
                unreachable!("candidate searches start at random")
            };
            fedorov(prep, pool, i, problem_seed, control).map(|(s, v)| (Solution::Selection(s), v))
        }
    }?;
    let start = match seed {
        Seed::Random(index) => Start::Random { index },
        Seed::Preset(preset) => Start::Preset {
            preset,
            extra: match &prep.search {
                Search::Continuous(space) => preset_extra(space, preset),
                Search::Discrete(_) => 0,
            },
        },
    };
    Some(Found {
        solution,
        value,
        start,
    })
}

/// Refine the best results (sorted, best first) by continuous exchange, and sort them again;
/// `true` when any was refined (the search was not stopped first).
fn refine_best(
    prep: &Prepared,
    space: &Space,
    found: &mut [Found],
    problem_seed: u64,
    control: &Control,
) -> bool {
    let mut refined = false;
    for (i, f) in found.iter_mut().take(REFINED).enumerate() {
        if control.should_stop() {
            break;
        }
        refined = true;
        if let Solution::Point(pt) = &mut f.solution
            && let Some(v) = refine(prep, space, pt, i as u64, problem_seed, control)
            && v < f.value
        {
            f.value = v;
        }
    }
    found.sort_by(|a, b| a.value.total_cmp(&b.value));
    refined
}
