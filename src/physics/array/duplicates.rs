//! The duplicate check of [`super::AccelArray::validate`] in `O(N log N)` (feature `std`): the
//! same answer as the all-pairs scan, from a sorted grid of cells.
//!
//! Two sensors can only be duplicates when every component of their position difference is
//! within [`SAME_POSITION_TOL`] (`same_line_as` tests exactly that first). Positions are
//! binned into cubic cells of side `CELL = 8 · SAME_POSITION_TOL`; then such a pair lies in the
//! same or in adjacent cells along every axis, so only the 27 cells around a sensor hold its
//! candidates. Why adjacent, in floating point: let `X = 1.5 · SAME_POSITION_TOL / u` (`u` the
//! unit roundoff). For `|x| ≤ 2X` the quotient `x / CELL` is off by at most `u · 2X / CELL =
//! 0.375`, so two coordinates whose computed difference is within the tolerance give
//! quotients at most `0.125 + 0.75 < 1` apart, and floors at most 1 apart. Beyond `X` floats
//! are more than `u X = 1.5 · SAME_POSITION_TOL` apart, so a pair with a coordinate above `2X`
//! matches only with that coordinate equal (the same cell). Cell indices are clamped to
//! `±2⁴⁰` (exact as integers): a clamped index is still within 1 of its neighbour's.
//!
//! The cells are sorted lexicographically by `(x, y, z)` index (an integer sort by the x index
//! first, then each run of one x index by the whole key). For each sensor, the forward
//! half of its neighbourhood is five runs of the sorted order: the rest of its own column
//! `(x, y, z..=z+1)`, and the columns `(x, y+1)`, `(x+1, y−1)`, `(x+1, y)`, `(x+1, y+1)`, each
//! over `z−1..=z+1`; the backward half is found from the other side. The start of each run
//! only moves forward as the sweep advances, so the whole sweep is linear after the sort; a
//! sensor whose successor in that order is beyond the x index `x + 1` has no forward
//! candidates at all and costs one comparison (most sensors of a generic layout).
//! Every pair within the tolerance is therefore tested with the exact predicate of the
//! all-pairs scan, and the pair reported is the one that scan reports: the smallest second
//! index that repeats an earlier sensor, and the smallest first index it repeats.
//!
//! Many sensors within one cell (the same point with different axes) are compared pairwise,
//! as in the all-pairs scan: a triad costs three tests.

use super::{Accelerometer, SAME_POSITION_TOL};

/// The side of a cell, m (module docs).
const CELL: f64 = 8.0 * SAME_POSITION_TOL;

/// Cell indices are clamped to `±LIMIT` (2⁴⁰ cells, positions up to about 8.8 km): with `± 1`
/// they stay within `±2⁴¹`, so three of them pack into the 126 low bits of a `u128` whose
/// order is the lexicographic order of the indices.
const LIMIT: f64 = 1_099_511_627_776.0;

/// The bits of one packed index.
const BITS: u32 = 42;

/// The cell index along one axis (module docs).
fn index(x: f64) -> i64 {
    // the clamped floor is an integer within ±2⁴⁰, converted exactly
    (x / CELL).floor().clamp(-LIMIT, LIMIT) as i64
}

/// Three cell indices (each within ±2⁴¹), packed so that the order of the packed values is
/// their lexicographic order.
fn pack(x: i64, y: i64, z: i64) -> u128 {
    let field = |k: i64| (k + (1 << (BITS - 1))) as u128;
    (field(x) << (2 * BITS)) | (field(y) << BITS) | field(z)
}

/// The forward neighbour columns `(dx, dy)` besides the own one.
const COLUMNS: [(i64, i64); 4] = [(0, 1), (1, -1), (1, 0), (1, 1)];

/// The leading entries of `cells` up to the cell `last` (inclusive).
fn run(cells: &[(u128, usize)], last: u128) -> impl Iterator<Item = usize> + '_ {
    cells
        .iter()
        .take_while(move |(k, _)| *k <= last)
        .map(|(_, j)| *j)
}

/// Sensor numbers up to 2²² share a `u64` with a packed x index in the first sort.
const SENSOR_BITS: u32 = 22;

/// The packed cells of the sensors with their numbers, in the order of the packed keys.
fn sorted_cells(indices: &[[i64; 3]]) -> Vec<(u128, usize)> {
    let cell = |i: usize| {
        let [x, y, z] = indices[i];
        (pack(x, y, z), i)
    };
    let x_of = |k: u128| k >> (2 * BITS);
    if indices.len() >= 1 << SENSOR_BITS {
        let mut cells: Vec<(u128, usize)> = (0..indices.len()).map(cell).collect();
        cells.sort_unstable();
        return cells;
    }
    // the common case first: an integer sort by the x cell (most cells differ in x), then
    // each run of one x cell by the whole key
    let mut by_x: Vec<u64> = indices
        .iter()
        .enumerate()
        .map(|(i, k)| ((x_of(pack(k[0], 0, 0)) as u64) << SENSOR_BITS) | i as u64)
        .collect();
    by_x.sort_unstable();
    let mask = (1u64 << SENSOR_BITS) - 1;
    let mut cells: Vec<(u128, usize)> = by_x.iter().map(|&v| cell((v & mask) as usize)).collect();
    for run in cells.chunk_by_mut(|a, b| x_of(a.0) == x_of(b.0)) {
        if run.len() > 1 {
            run.sort_unstable();
        }
    }
    cells
}

/// The duplicate pair `(first, second)` the all-pairs scan reports, if any (module docs).
pub(super) fn first_duplicate(sensors: &[Accelerometer]) -> Option<(usize, usize)> {
    let indices: Vec<[i64; 3]> = sensors
        .iter()
        .map(|s| s.position().map(index).into())
        .collect();
    let cells = sorted_cells(&indices);
    // the best pair so far as (second, first): the scan's order
    let mut best: Option<(usize, usize)> = None;
    let mut test = |i: usize, j: usize| {
        let pair = if i < j { (j, i) } else { (i, j) };
        if i != j && best.is_none_or(|b| pair < b) && sensors[pair.1].same_line_as(&sensors[pair.0])
        {
            best = Some(pair);
        }
    };
    let mut starts = [0usize; COLUMNS.len()];
    let x_of = |k: u128| k >> (2 * BITS);
    for (s, &(k, i)) in cells.iter().enumerate() {
        // every forward candidate is in x cell x or x + 1, so at or after the next entry
        match cells.get(s + 1) {
            Some(&(next, _)) if x_of(next) <= x_of(k) + 1 => {}
            _ => continue,
        }
        let [x, y, z] = indices[i];
        for j in run(&cells[s + 1..], pack(x, y, z + 1)) {
            test(i, j);
        }
        for (&(dx, dy), start) in COLUMNS.iter().zip(&mut starts) {
            let (x, y) = (x + dx, y + dy);
            let first = pack(x, y, z - 1);
            while *start < cells.len() && cells[*start].0 < first {
                *start += 1;
            }
            for j in run(&cells[*start..], pack(x, y, z + 1)) {
                test(i, j);
            }
        }
    }
    best.map(|(second, first)| (first, second))
}

#[cfg(test)]
mod tests {
    use super::super::first_duplicate_all_pairs;
    use super::*;
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Sensors on a lattice of step `step` around `base` with axes from a small set (exact and
    /// near repeats, opposite signs), so that duplicates, near misses and cell boundaries all
    /// occur.
    fn lattice(
        rng: &mut ChaCha8Rng,
        n: usize,
        base: Vector3<f64>,
        step: f64,
    ) -> Vec<Accelerometer> {
        let t = SAME_POSITION_TOL;
        let axes = [
            Vector3::x(),
            -Vector3::x(),
            Vector3::new(1.0, 0.5 * t, 0.0),
            Vector3::new(1.0, 2.0 * t, 0.0),
            Vector3::y(),
            Vector3::new(0.6, 0.0, -0.8),
        ];
        (0..n)
            .map(|_| {
                let m = Vector3::from_fn(|_, _| f64::from(rng.random_range(-5i32..=5)));
                let jitter = Vector3::from_fn(|_, _| {
                    if rng.random_bool(0.2) {
                        rng.random_range(-0.2..0.2) * t
                    } else {
                        0.0
                    }
                });
                let p = base + m * step + jitter;
                Accelerometer::new(p, axes[rng.random_range(0..axes.len())]).unwrap()
            })
            .collect()
    }

    #[test]
    fn the_grid_reports_what_the_all_pairs_scan_reports() {
        let t = SAME_POSITION_TOL;
        let mut rng = ChaCha8Rng::seed_from_u64(0xd0b1e);
        let steps = [
            0.0,
            0.3 * t,
            t * (1.0 - 1e-6),
            t,
            t * (1.0 + 1e-6),
            2.0 * t,
            CELL * (1.0 - 1e-9),
            CELL,
            CELL * (1.0 + 1e-9),
            2.0 * CELL,
            1e-3,
        ];
        let bases = [
            0.0,
            -0.0,
            0.5 * CELL,
            -0.5 * CELL,
            -0.1,
            0.123_456_789,
            8_388_608.0, // 2²³: float spacing crosses the tolerance here
            13_510_798.0,
            -27_021_597.0,
            8_796.093, // the clamping of the cell index (2⁴⁰ cells)
            1e12,
            -1e300,
        ];
        let mut found = 0;
        for _ in 0..400 {
            let step = steps[rng.random_range(0..steps.len())];
            let base = Vector3::from_fn(|_, _| bases[rng.random_range(0..bases.len())]);
            let n = rng.random_range(33..120);
            let sensors = lattice(&mut rng, n, base, step);
            let want = first_duplicate_all_pairs(&sensors);
            assert_eq!(
                first_duplicate(&sensors),
                want,
                "base {base:?}, step {step:e}, {n} sensors"
            );
            found += usize::from(want.is_some());
        }
        // both answers occur
        assert!(
            (40..360).contains(&found),
            "{found} of 400 with a duplicate"
        );
    }

    #[test]
    fn pairs_across_cell_corners_are_found() {
        // sensors scattered within ±2 tolerances of a few cell corners: pairs within the
        // tolerance straddle the cell boundaries in every direction
        let t = SAME_POSITION_TOL;
        let mut rng = ChaCha8Rng::seed_from_u64(0xc0a2e2);
        let axes: Vec<Vector3<f64>> = (0..8)
            .map(|i| Vector3::new(1.0, f64::from(i) * 0.1, -0.3))
            .collect();
        let mut found = 0;
        for _ in 0..400 {
            let corners: Vec<Vector3<f64>> = (0..12)
                .map(|_| Vector3::from_fn(|_, _| f64::from(rng.random_range(-2i32..=2)) * CELL))
                .collect();
            let sensors: Vec<Accelerometer> = (0..rng.random_range(33..60))
                .map(|_| {
                    let c = corners[rng.random_range(0..corners.len())];
                    let p = c + Vector3::from_fn(|_, _| rng.random_range(-2.0..2.0) * t);
                    Accelerometer::new(p, axes[rng.random_range(0..axes.len())]).unwrap()
                })
                .collect();
            let want = first_duplicate_all_pairs(&sensors);
            assert_eq!(first_duplicate(&sensors), want, "{sensors:?}");
            found += usize::from(want.is_some());
        }
        assert!(
            (40..360).contains(&found),
            "{found} of 400 with a duplicate"
        );
    }

    #[test]
    fn one_point_many_axes_and_no_duplicates() {
        // 64 sensors at one point with distinct axes: all compared pairwise, none equal
        let sensors: Vec<Accelerometer> = (0..64)
            .map(|i| {
                let a = f64::from(i) * 0.049;
                Accelerometer::new(Vector3::zeros(), Vector3::new(a.cos(), a.sin(), 0.0)).unwrap()
            })
            .collect();
        assert_eq!(first_duplicate(&sensors), None);
        assert_eq!(first_duplicate_all_pairs(&sensors), None);
        // a repeat far down the list is found, and reported as the scan reports it
        let mut more = sensors.clone();
        more.push(sensors[40].clone());
        more.push(sensors[3].translated(&Vector3::new(0.0, 0.0, 0.5 * SAME_POSITION_TOL)));
        assert_eq!(first_duplicate(&more), Some((40, 64)));
        assert_eq!(first_duplicate_all_pairs(&more), Some((40, 64)));
    }
}
