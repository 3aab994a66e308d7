//! Unit tests of the run-time estimators (built by designs): sample and batch shape checks,
//! f32 against f64, serde and postcard round trips, the fixed form bit for bit against the
//! heap one.

use super::*;
use crate::array::{config1, config2, tetrahedron};
use crate::design::{AccelNoise, Design, DesignOptions};
use crate::model::readings;
use approx::assert_relative_eq;
use nalgebra::Vector3;

fn motion() -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(0.3, -0.2, 9.7),
        Vector3::new(1.1, -0.7, 0.4),
        Vector3::new(-2.0, 0.5, 3.0),
    )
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
    let mut out = vec![Vector3::zeros(); 2];
    assert!(
        est.angular_acceleration_batch(&[0.0; 12], &[], &mut out)
            .is_ok()
    );
    let shape = |r: Result<(), crate::error::ShapeError>| r.unwrap_err();
    let e = shape(est.angular_acceleration_batch(&[0.0; 13], &[], &mut out));
    assert!(e.field.starts_with("readings"), "{e}");
    let e = shape(est.angular_acceleration_batch(&[0.0; 18], &[], &mut out));
    assert_eq!(
        (e.field, e.expected, e.got),
        ("wdot (one per sample)", 3, 2)
    );
    // gyro-free: no force output, the rates may be given (and are ignored)
    let mut force = vec![Vector3::zeros(); 2];
    let e = shape(est.estimate_batch(&[0.0; 12], &[], &mut out, &mut force));
    assert!(e.field.starts_with("force"), "{e}");
    assert!(
        est.estimate_batch(&[0.0; 12], &[Vector3::zeros(); 2], &mut out, &mut [])
            .is_ok()
    );
    let aided = Estimator::gyro_aided(&config2(0.05).unwrap(), &AccelNoise::default()).unwrap();
    let e = shape(aided.angular_acceleration_batch(&[0.0; 12], &[], &mut out));
    assert!(e.field.starts_with("omegas"), "{e}");
    let e = shape(aided.estimate_batch(&[0.0; 12], &[Vector3::zeros(); 2], &mut out, &mut []));
    assert!(e.field.starts_with("force"), "{e}");
    // columns: every one of the three slices is checked
    let mut x = [0.0; 2];
    let mut y = [0.0; 2];
    let mut z = [0.0; 3];
    let e =
        shape(est.angular_acceleration_batch_soa(&[0.0; 12], [&[]; 3], [&mut x, &mut y, &mut z]));
    assert_eq!((e.expected, e.got), (2, 3));
    let mut z = [0.0; 2];
    let e = shape(aided.angular_acceleration_batch_soa(
        &[0.0; 12],
        [&[0.0; 2], &[0.0; 2], &[0.0; 1]],
        [&mut x, &mut y, &mut z],
    ));
    assert!(e.field.starts_with("omegas"), "{e}");
    let fixed: FixedEstimator<f64, 6> = aided.to_fixed().unwrap();
    let e = shape(fixed.estimate_batch(
        &[0.0; 12],
        &[Vector3::zeros(); 2],
        &mut out,
        &mut force[..1],
    ));
    assert_eq!((e.expected, e.got), (2, 1));
}

/// The heap and the fixed estimators check a batch's shapes in one place: for every
/// combination of slice lengths they accept the same calls and name the same slice.
#[test]
fn heap_and_fixed_batches_report_the_same_shape_errors() {
    let free = Estimator::gyro_free(&config1(0.05).unwrap(), &AccelNoise::default()).unwrap();
    let aided = Estimator::gyro_aided(&config2(0.05).unwrap(), &AccelNoise::default()).unwrap();
    let key = |r: Result<(), crate::error::ShapeError>| r.map_err(|e| (e.field, e.expected, e.got));
    let mut cases = 0;
    for est in [&free, &aided] {
        let fixed: FixedEstimator<f64, 6> = est.to_fixed().unwrap();
        for readings in [11, 12, 13] {
            let a = vec![0.0; readings];
            for (nw, nd, nf) in
                (0..3).flat_map(|w| (1..3).flat_map(move |d| (0..3).map(move |f| (w, d, f))))
            {
                let w = vec![Vector3::zeros(); nw];
                let (mut d1, mut d2) = (vec![Vector3::zeros(); nd], vec![Vector3::zeros(); nd]);
                let (mut f1, mut f2) = (vec![Vector3::zeros(); nf], vec![Vector3::zeros(); nf]);
                assert_eq!(
                    key(est.angular_acceleration_batch(&a, &w, &mut d1)),
                    key(fixed.angular_acceleration_batch(&a, &w, &mut d2))
                );
                assert_eq!(
                    key(est.estimate_batch(&a, &w, &mut d1, &mut f1)),
                    key(fixed.estimate_batch(&a, &w, &mut d2, &mut f2))
                );
                // columns: the last slice of each triple is the odd one out
                let col = |n: usize| vec![0.0; n];
                let (wx, wz) = (col(if nw == 0 { 0 } else { 2 }), col(nw));
                let (mut dx1, mut dy1, mut dz1) = (col(2), col(2), col(nd));
                let (mut dx2, mut dy2, mut dz2) = (col(2), col(2), col(nd));
                let (mut fx1, mut fy1, mut fz1) = (col(nf.min(2)), col(nf.min(2)), col(nf));
                let (mut fx2, mut fy2, mut fz2) = (col(nf.min(2)), col(nf.min(2)), col(nf));
                assert_eq!(
                    key(est.angular_acceleration_batch_soa(
                        &a,
                        [&wx, &wx, &wz],
                        [&mut dx1, &mut dy1, &mut dz1]
                    )),
                    key(fixed.angular_acceleration_batch_soa(
                        &a,
                        [&wx, &wx, &wz],
                        [&mut dx2, &mut dy2, &mut dz2]
                    ))
                );
                assert_eq!(
                    key(est.estimate_batch_soa(
                        &a,
                        [&wx, &wx, &wz],
                        [&mut dx1, &mut dy1, &mut dz1],
                        [&mut fx1, &mut fy1, &mut fz1]
                    )),
                    key(fixed.estimate_batch_soa(
                        &a,
                        [&wx, &wx, &wz],
                        [&mut dx2, &mut dy2, &mut dz2],
                        [&mut fx2, &mut fy2, &mut fz2]
                    ))
                );
                cases += 4;
            }
        }
    }
    assert_eq!(cases, 2 * 3 * 18 * 4);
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
    let back: DynEstimator<f64> = serde_json::from_str(&json).unwrap();
    assert_eq!(back, est);
    // an f32 estimator ships the same way
    let e32 = est.cast::<f32>();
    let back32: DynEstimator<f32> =
        serde_json::from_str(&serde_json::to_string(&e32).unwrap()).unwrap();
    assert_eq!(back32, e32);
    // deserialisation validates: a gyro-free estimator may not carry force gains
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["mode"] = serde_json::Value::String("gyro-free".into());
    assert!(serde_json::from_value::<DynEstimator<f64>>(v).is_err());
    // and the gains must agree on the sensor count
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["force_gain"].as_array_mut().unwrap().pop();
    assert!(serde_json::from_value::<DynEstimator<f64>>(v).is_err());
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

fn assert_fixed_matches_heap<T, const N: usize>(heap: &DynEstimator<T>)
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
    fn for_scalar<T>(heap: &DynEstimator<T>)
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
