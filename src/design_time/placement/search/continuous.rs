//! One continuous start: the stages of smoothing and regularisation, L-BFGS alternating
//! with exchanges of the discrete choices, the gyro-free finish, and the continuous exchange
//! that refines the best results.

use super::super::manifold;
use super::super::objective::{Gradient, Kind, Nuisance, RANK_TOLERANCE, Spec, Stage, evaluate};
use super::super::optimize::{Control, Lbfgs, lbfgs};
use super::super::prepare::Prepared;
use super::super::rng::SplitMix64;
use super::super::space::{AxisFreedom, Point, Space};
use super::{Seed, has_duplicate};
use crate::array::Preset;
use crate::solve::Mode;
use nalgebra::Vector3;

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
pub(super) fn refine(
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
pub(super) fn preset_point(space: &Space, preset: Preset, rng: &mut SplitMix64) -> Option<Point> {
    use super::super::envelope::PositionMap;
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
pub(super) fn presets(mode: Mode) -> &'static [Preset] {
    match mode {
        Mode::GyroFree => &[Preset::Config1, Preset::Tetrahedron],
        Mode::GyroAided => &[Preset::Config1, Preset::Config2, Preset::Tetrahedron],
    }
}

/// The extra units a preset start leaves to chance.
pub(super) fn preset_extra(space: &Space, preset: Preset) -> usize {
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
pub(super) fn continuous(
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
        // only a candidate list is searched exhaustively
        Seed::Exhaustive => return None,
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
