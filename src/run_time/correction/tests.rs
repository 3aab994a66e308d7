//! The corrections against independent references: the layout's own per-sensor formula, and
//! the stacked least-squares problem solved by SVD.

use super::*;
use crate::array::{Accelerometer, GyroTriad, Layout};
use approx::assert_relative_eq;
use nalgebra::{DMatrix, DVector, Rotation3};
use proptest::prelude::*;

fn calibrated_layout(scales: &[f64], biases: &[f64]) -> Layout {
    let sensors = scales
        .iter()
        .zip(biases)
        .enumerate()
        .map(|(i, (s, b))| {
            let p = Vector3::new(i as f64 * 0.01, 0.02, -0.01);
            Accelerometer::new(p, Vector3::new(1.0, i as f64, 0.5))
                .unwrap()
                .with_calibration(*s, *b)
                .unwrap()
        })
        .collect();
    Layout::new(sensors).unwrap()
}

#[test]
fn nominal_correction_returns_its_input_bit_for_bit() {
    let c = FixedAccelCorrection::<f64, 3>::new(&[1.0; 3], &[0.0; 3]).unwrap();
    assert!(c.is_identity());
    let raw = [1.234_567_890_123, -9.806_65, 1e-300];
    let mut y = raw;
    c.correct(&mut y);
    assert_eq!(y.map(f64::to_bits), raw.map(f64::to_bits));
}

#[test]
fn correction_matches_the_sensors_own_formula() {
    let (scales, biases) = ([1.02, 0.97, 1.0, 1.1], [0.1, -0.3, 0.0, 0.98]);
    let layout = calibrated_layout(&scales, &biases);
    let c = DynAccelCorrection::from_layout(&layout);
    assert!(!c.is_identity());
    let raw = [9.9, -3.0, 0.5, 12.0];
    let mut y = raw.to_vec();
    c.correct(&mut y);
    for (i, s) in layout.sensors().iter().enumerate() {
        assert_relative_eq!(y[i], s.corrected(raw[i]), max_relative = 1e-15);
    }
    // the fixed-size and f32 forms agree
    let fixed = c.to_fixed::<4>().unwrap();
    let mut z = raw;
    fixed.correct(&mut z);
    assert_eq!(y, z.to_vec());
    let mut w = raw.map(|v| v as f32);
    c.cast::<f32>().to_fixed::<4>().unwrap().correct(&mut w);
    for i in 0..4 {
        assert_relative_eq!(w[i] as f64, y[i], max_relative = 1e-6);
    }
    assert!(c.to_fixed::<3>().is_err());
}

#[test]
fn unusable_scales_and_biases_are_refused_naming_the_sensor() {
    let e = DynAccelCorrection::<f64>::new(&[1.0, 0.0], &[0.0, 0.0]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "sensor a2: scale must be finite and positive, got 0"
    );
    let e = DynAccelCorrection::<f64>::new(&[1.0, 1.0], &[0.0, f64::NAN]).unwrap_err();
    assert!(
        e.to_string().starts_with("sensor a2: bias must be finite"),
        "{e}"
    );
    assert!(matches!(
        DynAccelCorrection::<f64>::new(&[1.0], &[0.0, 0.0]),
        Err(CorrectionError::Shape(_))
    ));
    assert!(matches!(
        DynAccelCorrection::<f64>::new(&[], &[]),
        Err(CorrectionError::Shape(_))
    ));
    assert!(matches!(
        FixedAccelCorrection::<f64, 3>::new(&[1.0; 2], &[0.0; 2]),
        Err(CorrectionError::Shape(_))
    ));
}

/// The stacked weighted least-squares answer over the channels `keep` keeps, by SVD.
fn stacked(
    triads: &[TriadModel<f64>],
    g: &[[f64; 3]],
    keep: impl Fn(usize, usize) -> bool,
) -> Vector3<f64> {
    let mut rows = Vec::new();
    let mut rhs = Vec::new();
    for (j, t) in triads.iter().enumerate() {
        for (k, row) in t.gain.iter().enumerate() {
            if keep(j, k) {
                let w = t.weight.sqrt();
                rows.extend(row.iter().map(|v| v * w));
                rhs.push((g[j][k] - t.bias[k]) * w);
            }
        }
    }
    let a = DMatrix::from_row_slice(rhs.len(), 3, &rows);
    let x = a.svd(true, true).solve(&DVector::from(rhs), 1e-12).unwrap();
    Vector3::new(x[0], x[1], x[2])
}

/// `Σ w (g − G ω − c)²` over the channels `keep` keeps.
fn weighted_cost(
    triads: &[TriadModel<f64>],
    g: &[[f64; 3]],
    keep: impl Fn(usize, usize) -> bool,
    w: &Vector3<f64>,
) -> f64 {
    let mut cost = 0.0;
    for (j, t) in triads.iter().enumerate() {
        for (k, row) in t.gain.iter().enumerate() {
            if keep(j, k) {
                let e = g[j][k] - t.bias[k] - Vector3::from(*row).dot(w);
                cost += t.weight * e * e;
            }
        }
    }
    cost
}

fn triad(gain: Matrix3<f64>, bias: [f64; 3], sigma: f64, range: Option<f64>) -> TriadModel<f64> {
    TriadModel {
        gain: core::array::from_fn(|r| core::array::from_fn(|c| gain[(r, c)])),
        bias,
        weight: 1.0 / (sigma * sigma),
        range,
    }
}

fn arb_gain() -> impl Strategy<Value = Matrix3<f64>> {
    (
        prop::array::uniform3(-3.0..3.0f64),
        prop::array::uniform9(-0.05..0.05f64),
    )
        .prop_map(|(angles, e)| {
            let r = Rotation3::from_euler_angles(angles[0], angles[1], angles[2]);
            r.matrix() + Matrix3::from_row_slice(&e)
        })
}

proptest! {
    #[test]
    fn combination_is_the_stacked_least_squares_answer(
        gains in prop::collection::vec(arb_gain(), 1..5),
        omega in prop::array::uniform3(-20.0..20.0f64),
        noise in prop::collection::vec(prop::array::uniform3(-0.05..0.05f64), 5),
        sigmas in prop::collection::vec(0.001..0.1f64, 5),
    ) {
        let w = Vector3::from(omega);
        let triads: Vec<_> = gains
            .iter()
            .enumerate()
            .map(|(j, g)| triad(*g, [0.01 * j as f64, -0.02, 0.03], sigmas[j], Some(25.0)))
            .collect();
        let readings: Vec<[f64; 3]> = triads
            .iter()
            .zip(&gains)
            .enumerate()
            .map(|(j, (t, g))| {
                let v = g * w + Vector3::from(t.bias) + Vector3::from(noise[j]);
                [v.x, v.y, v.z]
            })
            .collect();
        let c = DynGyroCombination::new(&triads).unwrap();
        let got = c.rate(&readings);
        let range = |j: usize, k: usize| readings[j][k].abs() < 25.0;
        let kept: Vec<Vector3<f64>> = (0..triads.len())
            .flat_map(|j| (0..3).map(move |k| (j, k)))
            .filter(|&(j, k)| range(j, k))
            .map(|(j, k)| Vector3::from(triads[j].gain[k]))
            .collect();
        let spans = kept.len() >= 3
            && DMatrix::from_fn(kept.len(), 3, |r, c| kept[r][c]).rank(1e-6) == 3;
        match got {
            Some(got) => {
                // as good a least-squares fit as the SVD's: its weighted cost no higher, to
                // rounding of the data's energy (the two can differ along a direction the
                // kept channels barely see)
                let want = stacked(&triads, &readings, range);
                let cost = |w: &Vector3<f64>| weighted_cost(&triads, &readings, range, w);
                let energy = weighted_cost(&triads, &readings, range, &Vector3::zeros());
                prop_assert!(
                    cost(&got) <= cost(&want) + 1e-12 * (1.0 + energy),
                    "{got} ({}) vs {want} ({})", cost(&got), cost(&want)
                );
            }
            None => prop_assert!(!spans, "no rate although the channels in range span"),
        }
    }
}

#[test]
fn one_nominal_triad_reads_the_rate_through_its_axes() {
    let axes = Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let layout = calibrated_layout(&[1.0], &[0.0]).with_gyros(vec![GyroTriad::new(axes).unwrap()]);
    let c = DynGyroCombination::from_layout(&layout).unwrap();
    let w = c.rate(&[[0.1, -0.2, 0.3]]).unwrap();
    assert_relative_eq!(w, Vector3::new(0.2, -0.1, -0.3), epsilon = 1e-15);
}

#[test]
fn clipped_channels_are_left_out() {
    let t = |r: Option<f64>| triad(Matrix3::identity(), [0.0; 3], 0.01, r);
    let c = FixedGyroCombination::<f64, 2>::new(&[t(Some(10.0)), t(Some(10.0))]).unwrap();
    // the x channel of the first triad clips: ω_x comes from the second alone
    let w = c.rate(&[[10.0, 1.0, 2.0], [3.0, 1.2, 2.2]]).unwrap();
    assert_relative_eq!(w, Vector3::new(3.0, 1.1, 2.1), epsilon = 1e-12);
    // x clips in both: no rate
    assert_eq!(c.rate(&[[10.0, 1.0, 2.0], [-11.0, 1.2, 2.2]]), None);
    // the f32 form agrees
    let w32 = c
        .cast::<f32>()
        .rate(&[[10.0, 1.0, 2.0], [3.0, 1.2, 2.2]])
        .unwrap();
    assert_relative_eq!(w32, Vector3::new(3.0, 1.1, 2.1), epsilon = 1e-5);
}

#[test]
fn unusable_triads_are_refused_naming_the_gyro() {
    let good = triad(Matrix3::identity(), [0.0; 3], 0.01, None);
    let mut bad = good;
    bad.gain[1][2] = f64::INFINITY;
    let e = DynGyroCombination::new(&[good, bad]).unwrap_err();
    assert!(
        e.to_string().starts_with("gyro g2: gain[5] must be finite"),
        "{e}"
    );
    let mut flat = good;
    flat.gain[2] = [0.0; 3];
    assert_eq!(
        DynGyroCombination::new(&[flat]).unwrap_err(),
        CorrectionError::Unobservable
    );
    assert!(matches!(
        DynGyroCombination::<f64>::new(&[]),
        Err(CorrectionError::Shape(_))
    ));
    let l = calibrated_layout(&[1.0], &[0.0]);
    assert!(matches!(
        DynGyroCombination::from_layout(&l),
        Err(CorrectionError::Shape(_))
    ));
    let g = GyroTriad::new(Matrix3::identity()).unwrap();
    let l = l.with_gyros(vec![g.clone().with_noise_std(0.01).unwrap(), g]);
    assert_eq!(
        DynGyroCombination::from_layout(&l).unwrap_err().to_string(),
        "gyro g2: no noise_std, while other gyros give theirs (give all or none)"
    );
}
