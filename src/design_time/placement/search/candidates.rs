//! The search over a finite list of candidate units: Fedorov's exchange from random
//! selections.

use super::super::PlacementError;
use super::super::objective::{Nuisance, Row, Stage, evaluate};
use super::super::optimize::Control;
use super::super::prepare::Prepared;
use super::super::rng::SplitMix64;
use super::super::space::same_sensor;
use super::has_duplicate;
use crate::array::Accelerometer;
use crate::solve::Mode;
use nalgebra::Vector3;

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
pub(super) fn fedorov(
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

/// The most subsets of a candidate list the search enumerates (every subset evaluated, the
/// exact optimum) instead of exchanging from random starts: a few tens of milliseconds for
/// small layouts, fewer evaluations than the default exchange search spends on them.
pub(crate) const ENUMERATED_SUBSETS: usize = 20_000;

/// The best identifiable selection of every `pool.count` of the units, in lexicographic
/// order (ties keep the first), or `None` when none is identifiable or the run was stopped
/// before one was found.
pub(super) fn exhaustive(
    prep: &Prepared,
    pool: &Pool,
    control: &Control<'_>,
) -> Option<(Vec<usize>, f64)> {
    let fixed = fixed_rows(prep);
    let (n, k) = (pool.units.len(), pool.count);
    let mut sel: Vec<usize> = (0..k).collect();
    let mut best: Option<((u8, f64), Vec<usize>)> = None;
    loop {
        control.count();
        let key = selection_key(prep, pool, &fixed, &sel);
        if key.0 == 0 && best.as_ref().is_none_or(|b| better(key, b.0)) {
            best = Some((key, sel.clone()));
        }
        if control.should_stop() {
            break;
        }
        // the next subset: raise the rightmost index that can be raised, reset those after
        let Some(i) = (0..k).rev().find(|&i| sel[i] < n - k + i) else {
            break;
        };
        sel[i] += 1;
        for j in i + 1..k {
            sel[j] = sel[j - 1] + 1;
        }
    }
    best.map(|(key, sel)| (sel, key.1))
}

fn fixed_rows(prep: &Prepared) -> Vec<Row> {
    let noise = crate::design::AccelNoise::FromLayoutOr(prep.noise);
    let stds = noise.stds(&prep.fixed[..]).unwrap_or_default();
    prep.fixed
        .iter()
        .zip(stds)
        .map(|(s, std)| prep.row_of(s, std))
        .collect()
}
