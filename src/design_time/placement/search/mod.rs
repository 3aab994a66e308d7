//! The multi-start search: the starts, each run to its end (in `continuous` over a region,
//! in `candidates` over a candidate list), the best refined, and the final check of the best
//! layouts against [`crate::design::Design`].

use super::objective::Row;
use super::optimize::Control;
use super::prepare::{Prepared, Search};
use super::rng::SplitMix64;
use super::space::{Point, Space, same_sensor};
use super::truth::reported;
use super::{
    PlacementError, PlacementProblem, PlacementResult, Progress, RunOptions, RunStats, Start,
    StartFound, StartsResult, Stop,
};
use crate::array::{Accelerometer, Layout, Preset};
use crate::budget::ErrorBudget;
use std::time::Instant;

mod candidates;
mod continuous;

pub(crate) use candidates::Pool;
use candidates::{ENUMERATED_SUBSETS, exhaustive, fedorov};
use continuous::{continuous, preset_extra, preset_point, presets, refine};

/// How many of the best starts' results are refined by continuous exchange.
const REFINED: usize = 2;

/// Where a start begins.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Seed {
    Random(usize),
    Preset(Preset),
    /// Every subset of a short candidate list: the search's one start.
    Exhaustive,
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

/// Whether two of the rows are the same sensor ([`same_sensor`]).
fn has_duplicate(rows: &[Row]) -> bool {
    rows.iter()
        .enumerate()
        .any(|(j, b)| rows[..j].iter().any(|a| same_sensor(a, b)))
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
    // a short candidate list: every subset, one start
    if let Search::Discrete(pool) = &prep.search
        && super::prepare::binomial(pool.units.len(), pool.count) <= ENUMERATED_SUBSETS
    {
        return vec![Seed::Exhaustive];
    }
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
    let (found, starts_run) = run_range(
        prep,
        problem,
        &seeds,
        0..seeds.len(),
        &control,
        &mut options,
        t0,
    );
    conclude(
        prep,
        problem,
        found,
        starts_run,
        0,
        seeds.len(),
        &control,
        &mut options,
        t0,
    )
}

/// The number of starts of the search: the presets that fit, then the random ones.
pub(crate) fn start_count(prep: &Prepared, problem: &PlacementProblem) -> usize {
    seeds(prep, problem.starts, problem.preset_starts).len()
}

/// The starts `range` only (of [`start_count`]), and what they found.
pub(crate) fn run_starts(
    prep: &Prepared,
    problem: &PlacementProblem,
    range: core::ops::Range<usize>,
    mut options: RunOptions<'_>,
) -> StartsResult {
    let t0 = Instant::now();
    let control = Control::new(options.max_time.map(|d| t0 + d), options.cancel);
    let seeds = seeds(prep, problem.starts, problem.preset_starts);
    let first = range.start;
    let (found, starts_run) = run_range(prep, problem, &seeds, range, &control, &mut options, t0);
    StartsResult {
        first,
        starts_run,
        complete: control.stop().is_none(),
        evaluations: control.evaluations(),
        found: found.iter().map(start_found).collect(),
    }
}

/// End a search from the results of every range of its starts, given in start order.
pub(crate) fn finish(
    prep: &Prepared,
    problem: &PlacementProblem,
    parts: &[StartsResult],
    mut options: RunOptions<'_>,
) -> Result<PlacementResult, PlacementError> {
    let t0 = Instant::now();
    let control = Control::new(options.max_time.map(|d| t0 + d), options.cancel);
    let seeds = seeds(prep, problem.starts, problem.preset_starts);
    let mut next = 0;
    let mut found = Vec::new();
    let mut evaluations = 0;
    for part in parts {
        if part.first != next || !part.complete {
            return Err(PlacementError::Starts(format!(
                "expected the complete range of starts from {next}, got {} from {}{}",
                part.starts_run,
                part.first,
                if part.complete {
                    ""
                } else {
                    " (stopped early)"
                }
            )));
        }
        next += part.starts_run;
        if next > seeds.len() {
            return Err(PlacementError::Starts(format!(
                "{next} starts, the search has {}",
                seeds.len()
            )));
        }
        for f in &part.found {
            found.push(found_of(prep, &seeds[part.first..next], f)?);
        }
        evaluations += part.evaluations;
    }
    if next != seeds.len() {
        return Err(PlacementError::Starts(format!(
            "{next} of the {} starts were run",
            seeds.len()
        )));
    }
    conclude(
        prep,
        problem,
        found,
        next,
        evaluations,
        seeds.len(),
        &control,
        &mut options,
        t0,
    )
}

/// Run the starts `range` of `seeds` in turn, reporting progress after each.
fn run_range(
    prep: &Prepared,
    problem: &PlacementProblem,
    seeds: &[Seed],
    range: core::ops::Range<usize>,
    control: &Control<'_>,
    options: &mut RunOptions<'_>,
    t0: Instant,
) -> (Vec<Found>, usize) {
    let mut found: Vec<Found> = Vec::new();
    let mut starts_run = 0;
    let total = range.len();
    for &seed in &seeds[range] {
        if control.should_stop() {
            break;
        }
        starts_run += 1;
        found.extend(start_one(prep, seed, problem.seed, control));
        if let Some(cb) = options.progress.as_mut() {
            let best = found.iter().map(|f| f.value).fold(f64::INFINITY, f64::min);
            cb(&progress(
                prep,
                starts_run,
                total,
                best.is_finite().then_some(best),
                t0,
            ));
        }
    }
    (found, starts_run)
}

fn progress(
    prep: &Prepared,
    done: usize,
    total: usize,
    best: Option<f64>,
    t0: Instant,
) -> Progress {
    Progress {
        starts_done: done,
        starts_total: total,
        best_criterion: best.map(|v| reported(&prep.criterion, v * prep.scale())),
        best_ratio: best.map(|v| v / prep.bounds.criterion),
        elapsed: t0.elapsed(),
    }
}

/// Sort what the starts found (stably: ties keep start order), refine the best, and return
/// the first that the library's designs accept.
#[allow(clippy::too_many_arguments)]
fn conclude(
    prep: &Prepared,
    problem: &PlacementProblem,
    mut found: Vec<Found>,
    starts_run: usize,
    earlier_evaluations: u64,
    total: usize,
    control: &Control<'_>,
    options: &mut RunOptions<'_>,
    t0: Instant,
) -> Result<PlacementResult, PlacementError> {
    let feasible = found.len();
    found.sort_by(|a, b| a.value.total_cmp(&b.value));
    if let Search::Continuous(space) = &prep.search {
        let refined = refine_best(prep, space, &mut found, problem.seed, control);
        if let (true, Some(cb)) = (refined, options.progress.as_mut()) {
            cb(&progress(
                prep,
                starts_run,
                total,
                found.first().map(|f| f.value),
                t0,
            ));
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
                evaluations: earlier_evaluations + control.evaluations(),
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

/// A start's result as the public, serialisable [`StartFound`].
fn start_found(f: &Found) -> StartFound {
    let (x, choice, plane, selection) = match &f.solution {
        Solution::Point(p) => (p.x.clone(), p.choice.clone(), p.plane.clone(), Vec::new()),
        Solution::Selection(s) => (Vec::new(), Vec::new(), Vec::new(), s.clone()),
    };
    StartFound {
        start: f.start,
        value: f.value,
        x,
        choice,
        plane,
        selection,
    }
}

/// A [`StartFound`] of one of `seeds` back as a start's result, checked against the search
/// space: dimensions, indices and numbers.
fn found_of(prep: &Prepared, seeds: &[Seed], f: &StartFound) -> Result<Found, PlacementError> {
    let bad = |what: &str| Err(PlacementError::Starts(format!("{:?}: {what}", f.start)));
    let seed = match f.start {
        Start::Random { index } => Seed::Random(index),
        Start::Preset { preset, .. } => Seed::Preset(preset),
        Start::Exhaustive => Seed::Exhaustive,
    };
    if !seeds.contains(&seed) || !f.value.is_finite() {
        return bad("not a start of this range, or its criterion is not finite");
    }
    let solution = match &prep.search {
        Search::Continuous(space) => {
            let choices = match &space.axes {
                super::space::AxisFreedom::Set(s) => s.len(),
                _ => 1,
            };
            let units = space.units;
            if f.x.len() != units * space.unit_params()
                || f.choice.len() != units
                || f.plane.len() != units
                || !f.selection.is_empty()
            {
                return bad("the point has the dimensions of another search");
            }
            if f.x.iter().any(|v| !v.is_finite())
                || f.choice.iter().any(|&c| c >= choices)
                || f.plane.iter().any(|&p| p >= space.map.planes())
            {
                return bad("the point is outside the search space");
            }
            Solution::Point(Point {
                x: f.x.clone(),
                choice: f.choice.clone(),
                plane: f.plane.clone(),
            })
        }
        Search::Discrete(pool) => {
            if f.selection.len() != pool.count
                || f.selection.iter().any(|&u| u >= pool.units.len())
                || !(f.x.is_empty() && f.choice.is_empty() && f.plane.is_empty())
            {
                return bad("the selection is not one of these candidates");
            }
            Solution::Selection(f.selection.clone())
        }
    };
    Ok(Found {
        solution,
        value: f.value,
        start: f.start,
    })
}

/// One start: the optimiser of the search space from `seed`, and what it found.
fn start_one(prep: &Prepared, seed: Seed, problem_seed: u64, control: &Control) -> Option<Found> {
    let (solution, value) = match &prep.search {
        Search::Continuous(space) => continuous(prep, space, seed, problem_seed, control)
            .map(|(pt, v)| (Solution::Point(pt), v)),
        Search::Discrete(pool) => match seed {
            Seed::Random(i) => fedorov(prep, pool, i, problem_seed, control),
            Seed::Exhaustive => exhaustive(prep, pool, control),
            Seed::Preset(_) => unreachable!("candidate searches have no preset starts"),
        }
        .map(|(s, v)| (Solution::Selection(s), v)),
    }?;
    let start = match seed {
        Seed::Exhaustive => Start::Exhaustive,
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
