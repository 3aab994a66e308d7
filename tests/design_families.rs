//! The design on every family of layouts it meets — generic layouts of 6 to 1000 sensors,
//! planar boards (a rank-deficient nuisance), triads, configuration 1 turned (one or two
//! arms), the presets — under one σ, a spread of one decade and a spread of nine, against
//! references that share none of its code:
//!
//! * the rank decisions (nuisance, observable, joint and force ranks, identifiability)
//!   against an orthonormal basis of each range by Gram–Schmidt ([`common::range_basis`]);
//!   the relative singular values, the condition number and the observable directions
//!   against the eigen-decomposition of the Gram matrix of the projected columns;
//! * the gains, the covariances and the centripetal gains `−K C` against double-double
//!   weighted least squares ([`common::dd::wls`]) on `[B T]` gyro-free (`B` that basis of
//!   the nuisance range: the BLUE of ω̇ depends on the nuisance only through its range) and
//!   on `[F T]` gyro-aided, to the rounding tolerance of `tests/design_numerics.rs`.

mod common;

use common::{EPS, dd, dmatrix, hcat, range_basis, singular_values};
use leverarm::array::{AccelArray, Accelerometer, Layout, config1, config2, tetrahedron};
use leverarm::design::{AccelNoise, Design, DesignOptions, Observability};
use leverarm::error::SolveError;
use leverarm::model::Regressor;
use leverarm::solve::Mode;
use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Safety factor of the rounding tolerances (as in `tests/design_numerics.rs`).
const ROUNDING: f64 = 64.0;
/// Agreement of the singular-value ratios with the Gram reference: squaring the columns
/// costs half the digits below the largest value, so ratios agree to `√ε`-ish relative.
const SINGULAR: f64 = 1e-7;

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
        if v.norm() > 1e-3 {
            return v.normalize();
        }
    }
}

/// `n` sensors at random positions (0.02–0.5 m) with random axes.
fn generic(n: usize, rng: &mut ChaCha8Rng) -> Layout {
    let sensors = (0..n)
        .map(|_| {
            let p = unit(rng) * rng.random_range(0.02..0.5);
            Accelerometer::new(p, unit(rng)).unwrap()
        })
        .collect();
    Layout::new(sensors).unwrap()
}

/// `n` sensors on the board plane z = 0 with random axes: `C` has a zero column, so the
/// gyro-free nuisance has rank 8.
fn board(n: usize, rng: &mut ChaCha8Rng) -> Layout {
    let sensors = (0..n)
        .map(|_| {
            let p = Vector3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                0.0,
            );
            Accelerometer::new(p, unit(rng)).unwrap()
        })
        .collect();
    Layout::new(sensors).unwrap()
}

/// `k` triads at random points, each turned by a random rotation.
fn triads(k: usize, rng: &mut ChaCha8Rng) -> Layout {
    let mut sensors = Vec::new();
    for _ in 0..k {
        let p = unit(rng) * rng.random_range(0.05..0.3);
        let r = Rotation3::from_scaled_axis(unit(rng) * rng.random_range(0.0..3.0));
        for e in [Vector3::x(), Vector3::y(), Vector3::z()] {
            sensors.push(Accelerometer::new(p, r * e).unwrap());
        }
    }
    Layout::new(sensors).unwrap()
}

/// Configuration 1 at arm `l`, and with it a second one at arm `l2` when given, both turned by
/// one random rotation: the gyro-free nuisance has rank 3 (one arm) or 6 (two), not 9.
fn config1_turned(l: f64, l2: Option<f64>, rng: &mut ChaCha8Rng) -> Layout {
    let r = Rotation3::from_scaled_axis(unit(rng) * rng.random_range(0.0..3.0));
    let mut layout = config1(l).unwrap();
    if let Some(l2) = l2 {
        layout = layout.concat(&config1(l2).unwrap()).unwrap();
    }
    layout.rotated(&r)
}

/// Noise models for `n` sensors: one σ, a spread of one decade, a spread of nine decades.
fn noises(n: usize, rng: &mut ChaCha8Rng) -> Vec<AccelNoise> {
    let spread = |decades: f64, rng: &mut ChaCha8Rng| {
        (0..n)
            .map(|_| 1e-3 * 10f64.powf(-rng.random_range(0.0..decades)))
            .collect::<Vec<_>>()
    };
    vec![
        AccelNoise::Uniform(1e-3),
        AccelNoise::PerSensor(spread(1.0, rng)),
        AccelNoise::PerSensor(spread(9.0, rng)),
    ]
}

/// The block scaled by its RMS column norm (the design's equilibration of a block).
fn block_equilibrated(b: &DMatrix<f64>) -> DMatrix<f64> {
    let rms = b.norm() / (b.ncols() as f64).sqrt();
    if rms > 0.0 { b / rms } else { b.clone() }
}

/// `(I − Q Qᵀ) m` for an orthonormal `Q`.
fn project_out(q: &DMatrix<f64>, m: &DMatrix<f64>) -> DMatrix<f64> {
    m - q * (q.transpose() * m)
}

/// The number of columns of an orthonormal basis of the range of `m`.
fn rank(m: &DMatrix<f64>) -> usize {
    if m.norm() == 0.0 {
        0
    } else {
        range_basis(m).ncols()
    }
}

/// The nuisance columns of a mode: `[F C]` gyro-free, `F` gyro-aided.
fn nuisance(reg: &Regressor, mode: Mode) -> DMatrix<f64> {
    match mode {
        Mode::GyroFree => hcat(&[&reg.force, &reg.centripetal]),
        _ => reg.force.clone(),
    }
}

/// Every field of `obs` against the references.
fn check_observability(what: &str, reg: &Regressor, obs: &Observability) {
    let mode = obs.mode;
    let nui = nuisance(reg, mode);
    let basis = range_basis(&nui);
    let t = &reg.tangential;
    let projected = project_out(&basis, t);
    let s_t = singular_values(t);
    let s = singular_values(&projected);
    let observable = rank(&hcat(&[&nui, t])) - basis.ncols();
    assert_eq!(obs.nuisance_rank, basis.ncols(), "{what}: nuisance rank");
    assert_eq!(obs.observable_rank, observable, "{what}: observable rank");
    common::assert_orthonormal_split(obs);
    for (k, &got) in obs.relative_singular_values.iter().enumerate() {
        let want = s[k] / s_t[0];
        assert!(
            (got - want).abs() <= SINGULAR * 1f64.max(want),
            "{what}: relative singular value {k}: {got:e} against {want:e}"
        );
    }
    // every observable direction is a right singular vector of the projected columns
    let gram = projected.transpose() * &projected;
    for (k, d) in obs.observable_directions.iter().enumerate() {
        let d = nalgebra::DVector::from_column_slice(d.as_slice());
        let residual = (&gram * &d - &d * (s[k] * s[k])).norm();
        assert!(
            residual <= SINGULAR * s[0] * s[0],
            "{what}: observable direction {k} is not a singular vector ({residual:e})"
        );
    }
    match mode {
        Mode::GyroFree => {
            assert_eq!(obs.design_rank, basis.ncols() + observable, "{what}");
            assert_eq!(
                (obs.force_rank, obs.force_identifiable),
                (0, false),
                "{what}"
            );
            if obs.is_identifiable() {
                let kappa = s[0] / s[2];
                let rel = (obs.condition_number / kappa - 1.0).abs();
                assert!(rel <= SINGULAR, "{what}: condition number {rel:e} relative");
            }
        }
        _ => {
            let joint = hcat(&[
                &block_equilibrated(&reg.force),
                &block_equilibrated(&reg.tangential),
            ]);
            assert_eq!(obs.design_rank, rank(&joint), "{what}: joint rank");
            let force_rank = rank(&hcat(&[t, &reg.force])) - rank(t);
            assert_eq!(obs.force_rank, force_rank, "{what}: force rank");
            assert_eq!(obs.force_identifiable, force_rank == 3, "{what}");
            if obs.is_identifiable() {
                let sj = singular_values(&joint);
                let rel = (obs.condition_number / (sj[0] / sj[5]) - 1.0).abs();
                assert!(rel <= SINGULAR, "{what}: condition number {rel:e} relative");
            }
        }
    }
    if !obs.is_identifiable() {
        assert_eq!(obs.condition_number, f64::INFINITY, "{what}");
    }
}

/// `|a − b|_F ≤ tol · |b|_F`.
fn assert_rel(what: &str, a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) {
    let rel = (a - b).norm() / b.norm();
    assert!(rel <= tol, "{what}: {rel:e} relative (tolerance {tol:e})");
}

/// The design's gains and covariances against the double-double BLUE.
fn check_blue(what: &str, reg: &Regressor, d: &Design) {
    let stds = d.noise_std();
    let n = stds.len();
    let tol = ROUNDING * EPS * (d.observability().condition_number + n as f64);
    let mode = d.mode();
    let g = match mode {
        Mode::GyroFree => hcat(&[&range_basis(&nuisance(reg, mode)), &reg.tangential]),
        _ => hcat(&[&reg.force, &reg.tangential]),
    };
    let p = g.ncols();
    let (k, cov) = dd::wls(&g, stds);
    let sigma = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(stds));
    let e = d.estimator();
    let k_wdot = k.rows(p - 3, 3).into_owned();
    // gains in the whitened norm (where gain errors become estimate errors on noise)
    assert_rel(
        &format!("{what}: whitened ω̇ gain"),
        &(dmatrix(&e.wdot_gain()) * &sigma),
        &(&k_wdot * &sigma),
        tol,
    );
    let cov_wdot = Matrix3::from_fn(|i, j| cov[(p - 3 + i, p - 3 + j)]);
    let c = (d.wdot_covariance() - cov_wdot).norm() / cov_wdot.norm();
    assert!(c <= 2.0 * tol, "{what}: ω̇ covariance {c:e} relative");
    if mode == Mode::GyroAided {
        let k_force = k.rows(0, 3).into_owned();
        let kf = e.force_gain().expect("gyro-aided");
        assert_rel(
            &format!("{what}: whitened force gain"),
            &(dmatrix(&kf) * &sigma),
            &(&k_force * &sigma),
            tol,
        );
        let cov_f = Matrix3::from_fn(|i, j| cov[(i, j)]);
        let got = d.force_covariance().expect("gyro-aided");
        let c = (got - cov_f).norm() / cov_f.norm();
        assert!(c <= 2.0 * tol, "{what}: force covariance {c:e} relative");
        // −K C against the reference −K C, relative to the size of its terms
        let c_mat = &reg.centripetal;
        for (name, got, k_ref) in [
            ("ω̇", e.wdot_centripetal_gain(), &k_wdot),
            ("force", e.force_centripetal_gain(), &k_force),
        ] {
            let want = -(k_ref * c_mat);
            let scale = (k_ref.abs() * c_mat.abs()).amax();
            let diff = (DMatrix::from_column_slice(3, 6, got.as_slice()) - &want).amax();
            assert!(
                diff <= 2.0 * tol * scale,
                "{what}: {name} centripetal gain off by {diff:e} of {scale:e}"
            );
        }
    } else {
        assert_eq!(e.wdot_centripetal_gain().amax(), 0.0, "{what}");
        assert!(e.force_gain().is_none(), "{what}");
    }
}

/// Analyse and design `layout` in both modes and compare with the references.
fn compare(what: &str, layout: &Layout, noise: &AccelNoise) {
    let reg = Regressor::of(layout);
    for mode in [Mode::GyroFree, Mode::GyroAided] {
        let what = format!("{what}, {mode}");
        let obs = Design::analyse(layout, noise, mode, &DesignOptions::default()).unwrap();
        check_observability(&what, &reg, &obs);
        match Design::new(layout, noise, mode, &DesignOptions::default()) {
            Ok(d) => {
                assert!(
                    obs.is_identifiable(),
                    "{what}: designed though not identifiable"
                );
                assert_eq!(d.observability(), &obs, "{what}");
                check_blue(&what, &reg, &d);
            }
            Err(SolveError::NotIdentifiable { observability }) => {
                assert!(!obs.is_identifiable(), "{what}: identifiable but refused");
                assert_eq!(*observability, obs, "{what}");
            }
            Err(other) => panic!("{what}: {other}"),
        }
    }
}

#[test]
fn generic_layouts_of_6_to_1000_sensors() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x11_de51_u64);
    for n in [6, 7, 9, 10, 12, 24, 100, 1000] {
        for rep in 0..if n >= 100 { 2 } else { 6 } {
            let layout = generic(n, &mut rng);
            for (k, noise) in noises(n, &mut rng).iter().enumerate() {
                compare(
                    &format!("generic N = {n} #{rep}, noise {k}"),
                    &layout,
                    noise,
                );
            }
        }
    }
}

#[test]
fn boards_triads_and_presets() {
    let mut rng = ChaCha8Rng::seed_from_u64(0xb0a2d);
    for n in [6, 9, 12, 40, 300] {
        let layout = board(n, &mut rng);
        for (k, noise) in noises(n, &mut rng).iter().enumerate() {
            compare(&format!("board N = {n}, noise {k}"), &layout, noise);
        }
    }
    for (l, l2) in [
        (0.05, None),
        (0.3, None),
        (0.05, Some(0.2)),
        (0.1, Some(0.12)),
    ] {
        let layout = config1_turned(l, l2, &mut rng);
        for (k, noise) in noises(layout.len(), &mut rng).iter().enumerate() {
            compare(
                &format!("config1 ({l}, {l2:?}) turned, noise {k}"),
                &layout,
                noise,
            );
        }
    }
    for k in [2, 4, 5, 16] {
        let layout = triads(k, &mut rng);
        for (j, noise) in noises(3 * k, &mut rng).iter().enumerate() {
            compare(&format!("{k} triads, noise {j}"), &layout, noise);
        }
    }
    for (name, layout) in [
        ("config1", config1(0.05).unwrap()),
        ("config2", config2(0.05).unwrap()),
        ("tetrahedron", tetrahedron(0.1).unwrap()),
    ] {
        for (j, noise) in noises(layout.len(), &mut rng).iter().enumerate() {
            compare(&format!("{name}, noise {j}"), &layout, noise);
        }
    }
}
