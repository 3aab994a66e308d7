//! Unit tests of the solvers: identifiability facts, closed forms against the general solver.

use super::*;
use crate::array::{Layout, config1, config2, tetrahedron, triad};
use crate::error::SolveError;
use crate::model::readings;
use approx::assert_relative_eq;
use nalgebra::{Rotation3, Vector3};

fn motion() -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(0.3, -0.2, 9.7),
        Vector3::new(1.1, -0.7, 0.4),
        Vector3::new(-2.0, 0.5, 3.0),
    )
}

#[test]
fn config1_is_gyro_free_with_three_nuisance_dimensions() {
    let layout = config1(0.05).unwrap();
    let obs = Design::analyse(
        &layout,
        &AccelNoise::Default(1e-3),
        Mode::GyroFree,
        &DesignOptions::default(),
    )
    .unwrap();
    assert!(obs.is_identifiable());
    assert_eq!(obs.nuisance_rank, 3);
    // eq. 24 and the general solver agree on every reading combination
    let est = Estimator::gyro_free(&layout, &AccelNoise::Default(1e-3)).unwrap();
    let closed = Config1ClosedForm::<f64>::new(0.05).unwrap();
    for i in 0..6 {
        let mut a = [0.0; 6];
        a[i] = 1.0;
        let g = est.angular_acceleration(&a, &Vector3::zeros());
        assert_relative_eq!(g, closed.angular_acceleration(&a), epsilon = 1e-9);
    }
    let (f, w, wd) = motion();
    let r = readings(&layout, &f, &w, &wd);
    assert_relative_eq!(closed.solve(&r, &w), wd, epsilon = 1e-9);
}

#[test]
fn config2_is_not_gyro_free_but_is_gyro_aided() {
    let layout = config2(0.05).unwrap();
    let noise = AccelNoise::Default(1e-3);
    let e = Design::gyro_free(&layout, &noise).unwrap_err();
    match &e {
        SolveError::NotIdentifiable {
            mode,
            observable_rank,
            ..
        } => {
            assert_eq!(*mode, Mode::GyroFree);
            assert_eq!(*observable_rank, 0);
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("try gyro-aided"));
    let obs = Design::analyse(&layout, &noise, Mode::GyroFree, &DesignOptions::default()).unwrap();
    assert_eq!(obs.nuisance_rank, 6);
    let d = Design::gyro_aided(&layout, &noise).unwrap();
    let est = d.estimator();
    let closed = Config2ClosedForm::<f64>::new(0.05).unwrap();
    let (f, w, wd) = motion();
    let r: [f64; 6] = readings(&layout, &f, &w, &wd).try_into().unwrap();
    let e = est.estimate(&r, &w);
    assert_relative_eq!(e.angular_acceleration, wd, epsilon = 1e-9);
    assert_relative_eq!(e.force.unwrap(), f, epsilon = 1e-9);
    assert_relative_eq!(closed.angular_acceleration(&r, &w), wd, epsilon = 1e-9);
    assert_relative_eq!(closed.force(&r), f, epsilon = 1e-9);
}

#[test]
fn four_triads_are_gyro_free_unless_coplanar() {
    let noise = AccelNoise::Default(1e-3);
    let t = tetrahedron(0.1).unwrap();
    let d = Design::gyro_free(&t, &noise).unwrap();
    let (f, w, wd) = motion();
    let r = readings(&t, &f, &w, &wd);
    assert_relative_eq!(
        d.estimator().angular_acceleration(&r, &Vector3::zeros()),
        wd,
        epsilon = 1e-8
    );

    let id = Rotation3::identity();
    let mut square = triad(Vector3::new(0.1, 0.0, 0.0), &id).unwrap();
    for p in [[-0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, -0.1, 0.0]] {
        square = square
            .concat(&triad(Vector3::from(p), &id).unwrap())
            .unwrap();
    }
    let obs = Design::analyse(&square, &noise, Mode::GyroFree, &DesignOptions::default()).unwrap();
    assert!(!obs.is_identifiable());
    // in the plane z = 0 the rotation about z is still observable
    assert_eq!(obs.observable_rank, 1);
    assert_relative_eq!(obs.observable_directions[0].z.abs(), 1.0, epsilon = 1e-9);
    // gyro-aided the coplanar square is fine
    assert!(Design::gyro_aided(&square, &noise).is_ok());
}

#[test]
fn a_single_triad_observes_no_angular_acceleration() {
    let t = triad(Vector3::new(0.1, 0.2, 0.3), &Rotation3::identity()).unwrap();
    let e = Design::gyro_aided(&t, &AccelNoise::Default(1e-3)).unwrap_err();
    assert!(matches!(
        e,
        SolveError::NotIdentifiable {
            mode: Mode::GyroAided,
            ..
        }
    ));
}

#[test]
fn parallel_axes_cannot_give_force() {
    // six z sensors around the origin: ω̇x, ω̇y are observable, f only along z
    let p = [
        [0.1, 0.0, 0.0],
        [-0.1, 0.0, 0.0],
        [0.0, 0.1, 0.0],
        [0.0, -0.1, 0.0],
        [0.1, 0.1, 0.0],
        [0.0, 0.0, 0.1],
    ];
    let l = Layout::from_arrays(&p, &[[0.0, 0.0, 1.0]; 6]).unwrap();
    let e = Design::gyro_aided(&l, &AccelNoise::Default(1e-3)).unwrap_err();
    match e {
        SolveError::NotIdentifiable {
            observable_rank,
            observable_directions,
            force_identifiable,
            ..
        } => {
            assert_eq!(observable_rank, 2);
            assert!(!force_identifiable);
            for d in observable_directions {
                assert!(d[2].abs() < 1e-9, "ω̇z is not observable from z axes: {d:?}");
            }
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn design_rejects_bad_inputs() {
    let l = config1(0.05).unwrap();
    assert!(matches!(
        Design::gyro_free(&l, &AccelNoise::Default(-1.0)),
        Err(SolveError::InvalidNoise { index: 0, .. })
    ));
    for bad in [0.0, 1.0, f64::NAN, -1e-9] {
        assert!(matches!(
            Design::new(
                &l,
                &AccelNoise::Default(1e-3),
                Mode::GyroFree,
                &DesignOptions {
                    rank_tolerance: bad
                }
            ),
            Err(SolveError::Parameter(crate::error::ParameterError {
                field: "rank_tolerance",
                ..
            }))
        ));
    }
    let dup = vec![l.sensors()[0].clone(), l.sensors()[0].clone()];
    assert!(matches!(
        Design::gyro_aided(&dup, &AccelNoise::Default(1e-3)),
        Err(SolveError::Layout(
            crate::error::LayoutError::Duplicate { .. }
        ))
    ));
}

#[test]
fn estimator_length_checks() {
    let est = Estimator::gyro_free(&config1(0.05).unwrap(), &AccelNoise::default()).unwrap();
    assert!(matches!(
        est.try_estimate(&[0.0; 5], &Vector3::zeros()),
        Err(crate::error::ShapeError {
            expected: 6,
            got: 5,
            ..
        })
    ));
    let mut out = vec![
        Estimate {
            angular_acceleration: Vector3::zeros(),
            force: None
        };
        2
    ];
    assert!(est.estimate_batch(&[0.0; 12], &[], &mut out).is_ok());
    assert!(matches!(
        est.estimate_batch(&[0.0; 13], &[], &mut out),
        Err(crate::error::ShapeError { .. })
    ));
    assert!(matches!(
        est.estimate_batch(&[0.0; 18], &[], &mut out),
        Err(crate::error::ShapeError { .. })
    ));
    let aided = Estimator::gyro_aided(&config2(0.05).unwrap(), &AccelNoise::default()).unwrap();
    assert!(matches!(
        aided.estimate_batch(&[0.0; 12], &[], &mut out),
        Err(crate::error::ShapeError { field, .. }) if field.starts_with("omegas")
    ));
}

#[test]
fn f32_estimator_agrees_with_f64() {
    let layout = tetrahedron(0.1).unwrap();
    let est = Estimator::gyro_aided(&layout, &AccelNoise::default()).unwrap();
    let e32 = est.cast::<f32>();
    let (f, w, wd) = motion();
    let r = readings(&layout, &f, &w, &wd);
    let r32: Vec<f32> = r.iter().map(|&x| x as f32).collect();
    let got = e32.estimate(&r32, &w.cast());
    assert_relative_eq!(got.angular_acceleration, wd.cast::<f32>(), epsilon = 2e-3);
    assert_relative_eq!(got.force.unwrap(), f.cast::<f32>(), epsilon = 1e-4);
}

#[cfg(feature = "serde")]
#[test]
fn estimator_serde_round_trip_and_validation() {
    let est = Estimator::gyro_aided(&config2(0.05).unwrap(), &AccelNoise::default()).unwrap();
    let json = serde_json::to_string(&est).unwrap();
    let back: Estimator<f64> = serde_json::from_str(&json).unwrap();
    assert_eq!(back, est);
    // an f32 estimator ships the same way
    let e32 = est.cast::<f32>();
    let back32: Estimator<f32> =
        serde_json::from_str(&serde_json::to_string(&e32).unwrap()).unwrap();
    assert_eq!(back32, e32);
    // deserialisation validates: a gyro-free estimator may not carry force gains
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["mode"] = serde_json::Value::String("gyro-free".into());
    assert!(serde_json::from_value::<Estimator<f64>>(v).is_err());
    // and the gains must agree on the sensor count
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["force_gain"].as_array_mut().unwrap().pop();
    assert!(serde_json::from_value::<Estimator<f64>>(v).is_err());
}

/// Every reading combination and a few gyro rates, in the scalar `T`.
fn probe_samples<T: nalgebra::RealField + Copy>(n: usize) -> Vec<(Vec<T>, Vector3<T>)> {
    let mut out = Vec::new();
    for k in 0..n + 3 {
        let readings: Vec<T> = (0..n)
            .map(|i| nalgebra::convert(((i * 7 + k * 3) % 11) as f64 * 0.37 - 1.9))
            .collect();
        let w = Vector3::new(0.3 * k as f64, -1.1, 0.05 * k as f64 * k as f64).cast::<f64>();
        out.push((readings, w.map(nalgebra::convert)));
    }
    out
}

fn assert_fixed_matches_heap<T, const N: usize>(heap: &Estimator<T>)
where
    T: nalgebra::RealField + Copy,
{
    let fixed: FixedEstimator<T, N> = heap.to_fixed().unwrap();
    assert_eq!(fixed.mode(), heap.mode());
    for (readings, w) in probe_samples::<T>(N) {
        let arr: [T; N] = readings.clone().try_into().unwrap();
        // bit for bit: one kernel, the same data
        assert_eq!(fixed.estimate(&arr, &w), heap.estimate(&readings, &w));
        assert_eq!(fixed.solve(&readings, &w), heap.solve(&readings, &w));
        assert_eq!(
            fixed.angular_acceleration(&arr, &w),
            heap.estimate(&readings, &w).angular_acceleration
        );
    }
    // and back
    assert_eq!(Estimator::from(fixed), *heap);
}

#[test]
fn fixed_estimator_is_bit_identical_to_the_heap_one_in_f32_and_f64() {
    for layout in [config1(0.05).unwrap(), config2(0.05).unwrap()] {
        for mode in [Mode::GyroFree, Mode::GyroAided] {
            let Ok(d) = Design::new(
                &layout,
                &AccelNoise::default(),
                mode,
                &DesignOptions::default(),
            ) else {
                continue; // config2 is not gyro-free
            };
            assert_fixed_matches_heap::<f64, 6>(d.estimator());
            assert_fixed_matches_heap::<f32, 6>(&d.estimator().cast::<f32>());
        }
    }
    let t = Estimator::gyro_aided(&tetrahedron(0.1).unwrap(), &AccelNoise::default()).unwrap();
    assert_fixed_matches_heap::<f64, 12>(&t);
    assert_fixed_matches_heap::<f32, 12>(&t.cast());
    // the wrong count is an error, not a panic
    let e = t.to_fixed::<6>().unwrap_err();
    assert_eq!((e.expected, e.got), (6, 12));
}

#[cfg(feature = "serde")]
#[test]
fn fixed_estimator_round_trips_through_postcard() {
    for (layout, mode) in [
        (config1(0.05).unwrap(), Mode::GyroFree),
        (config2(0.05).unwrap(), Mode::GyroAided),
    ] {
        let d = Design::new(
            &layout,
            &AccelNoise::default(),
            mode,
            &DesignOptions::default(),
        )
        .unwrap();
        for_scalar::<f64>(d.estimator());
        for_scalar::<f32>(&d.estimator().cast());
    }
    fn for_scalar<T>(heap: &Estimator<T>)
    where
        T: nalgebra::RealField + Copy + serde::Serialize + serde::de::DeserializeOwned,
    {
        let fixed: FixedEstimator<T, 6> = heap.to_fixed().unwrap();
        let bytes = postcard::to_allocvec(&fixed).unwrap();
        // what firmware does: borrow the bytes, no allocator
        let back: FixedEstimator<T, 6> = postcard::from_bytes(&bytes).unwrap();
        assert_eq!(back, fixed);
        // inconsistent gains are refused on load, not applied: a gyro-free estimator with a
        // centripetal gain
        let mut value = serde_json::to_value(fixed).unwrap();
        value["mode"] = serde_json::Value::from("gyro-free");
        value["force_gain"] = serde_json::Value::Null;
        value["wdot_centripetal"][0] = serde_json::Value::from(1.0);
        let e = serde_json::from_value::<FixedEstimator<f64, 6>>(value).unwrap_err();
        assert!(
            e.to_string().contains("wdot_centripetal must be zero"),
            "{e}"
        );
        // the wrong sensor count does not load
        assert!(postcard::from_bytes::<FixedEstimator<T, 5>>(&bytes).is_err());
    }
}
