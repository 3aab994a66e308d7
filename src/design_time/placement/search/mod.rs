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
    PlacementError, PlacementProblem, PlacementResult, Progress, RunOptions, RunStats, Start, Stop,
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
    // a short candidate list: every subset, one "start"
    let enumerated = match &prep.search {
        Search::Discrete(pool) => {
            super::prepare::binomial(pool.units.len(), pool.count) <= ENUMERATED_SUBSETS
        }
        Search::Continuous(_) => false,
    };
    let seeds = if enumerated {
        Vec::new()
    } else {
        seeds(prep, problem.starts, problem.preset_starts)
    };
    let starts_total = if enumerated { 1 } else { seeds.len() };
    let mut found: Vec<Found> = Vec::new();
    let mut starts_run = 0;
    let report = |starts_done: usize, best: Option<f64>| Progress {
        starts_done,
        starts_total,
        best_criterion: best.map(|v| reported(&prep.criterion, v * prep.scale())),
        best_ratio: best.map(|v| v / prep.bounds.criterion),
        elapsed: t0.elapsed(),
    };
    if let (true, Search::Discrete(pool)) = (enumerated, &prep.search) {
        starts_run = 1;
        if let Some((sel, value)) = exhaustive(prep, pool, &control) {
            found.push(Found {
                solution: Solution::Selection(sel),
                value,
                start: Start::Exhaustive,
            });
        }
        if let Some(cb) = options.progress.as_mut() {
            cb(&report(1, found.first().map(|f| f.value)));
        }
    }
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
