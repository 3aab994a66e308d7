//! Unit tests of the estimator design: identifiability facts of the presets and of
//! degenerate layouts, the closed forms against the general solver, field-named errors, and
//! the observability a refusal carries.

use super::*;
use crate::array::{Accelerometer, Layout, config1, config2, tetrahedron, triad};
use crate::error::SolveError;
use crate::model::readings;
use crate::solve::{AngularAccelSolver, Config1ClosedForm, Config2ClosedForm, Estimator, Mode};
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
        &AccelNoise::Uniform(1e-3),
        Mode::GyroFree,
        &DesignOptions::default(),
    )
    .unwrap();
    assert!(obs.is_identifiable());
    assert_eq!(obs.nuisance_rank, 3);
    // eq. 24 and the general solver agree on every reading combination
    let est = Estimator::gyro_free(&layout, &AccelNoise::Uniform(1e-3)).unwrap();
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
    let noise = AccelNoise::Uniform(1e-3);
    let e = Design::gyro_free(&layout, &noise).unwrap_err();
    match &e {
        SolveError::NotIdentifiable { observability } => {
            assert_eq!(observability.mode, Mode::GyroFree);
            assert_eq!(observability.observable_rank, 0);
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
    let noise = AccelNoise::Uniform(1e-3);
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
    let e = Design::gyro_aided(&t, &AccelNoise::Uniform(1e-3)).unwrap_err();
    assert!(matches!(
        e,
        SolveError::NotIdentifiable { ref observability } if observability.mode == Mode::GyroAided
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
    let e = Design::gyro_aided(&l, &AccelNoise::Uniform(1e-3)).unwrap_err();
    match e {
        SolveError::NotIdentifiable { observability } => {
            assert_eq!(observability.observable_rank, 2);
            assert!(!observability.force_identifiable);
            for d in &observability.observable_directions {
                assert!(d.z.abs() < 1e-9, "ω̇z is not observable from z axes: {d:?}");
            }
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn design_rejects_bad_inputs() {
    let l = config1(0.05).unwrap();
    assert!(matches!(
        Design::gyro_free(&l, &AccelNoise::Uniform(-1.0)),
        Err(SolveError::InvalidNoise { index: 0, .. })
    ));
    for bad in [0.0, 1.0, f64::NAN, -1e-9] {
        assert!(matches!(
            Design::new(
                &l,
                &AccelNoise::Uniform(1e-3),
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
        Design::gyro_aided(&dup, &AccelNoise::Uniform(1e-3)),
        Err(SolveError::Layout(
            crate::error::LayoutError::Duplicate { .. }
        ))
    ));
}

/// `tests/design_numerics.rs`): at h = 1e-9 m ω̇ and f are each observable to the tolerance but
/// `[F T]` is not of rank 6 jointly, which `Observability` must report (`design_rank`).
fn joint_edge_layout(h: f64) -> Layout {
    let mut sensors = Vec::new();
    for x in [0.1, -0.1] {
        for u in [Vector3::x(), Vector3::y(), Vector3::z()] {
            sensors.push(Accelerometer::new(Vector3::new(x, 0.3, 0.0), u).unwrap());
        }
    }
    sensors.push(Accelerometer::new(Vector3::new(0.0, 0.3 + h, 0.0), Vector3::z()).unwrap());
    Layout::new(sensors).unwrap()
}

#[test]
fn not_identifiable_carries_the_observability_of_analyse() {
    let noise = AccelNoise::Uniform(1e-3);
    let opts = DesignOptions::default();
    let mut seen_joint = false;
    for k in 0..100 {
        let h = 6e-10 * 1.01f64.powi(k);
        let l = joint_edge_layout(h);
        let obs = Design::analyse(&l, &noise, Mode::GyroAided, &opts).unwrap();
        match Design::new(&l, &noise, Mode::GyroAided, &opts) {
            Ok(d) => {
                assert!(obs.is_identifiable());
                assert_eq!(d.observability(), &obs);
                assert_eq!(obs.design_rank, 6);
            }
            Err(SolveError::NotIdentifiable { observability }) => {
                assert!(!obs.is_identifiable());
                assert_eq!(*observability, obs);
                let msg = SolveError::NotIdentifiable {
                    observability: observability.clone(),
                }
                .to_string();
                if obs.observable_rank == 3 && obs.force_rank == 3 {
                    seen_joint = true;
                    assert!(obs.design_rank < 6);
                    assert!(msg.contains("not jointly identifiable gyro-aided"), "{msg}");
                    assert!(msg.contains("[F T] has rank 5 of 6"), "{msg}");
                } else if obs.observable_rank < 3 {
                    assert!(msg.contains("only 2 of 3 directions"), "{msg}");
                }
            }
            Err(other) => panic!("{other}"),
        }
    }
    assert!(seen_joint, "the sweep crosses the joint-rank edge");
}

#[test]
fn not_identifiable_names_the_part_at_fault() {
    let noise = AccelNoise::Uniform(1e-3);
    // ω̇: a single triad observes none of it
    let t = triad(Vector3::new(0.1, 0.2, 0.3), &Rotation3::identity()).unwrap();
    let msg = Design::gyro_aided(&t, &noise).unwrap_err().to_string();
    assert!(
        msg.starts_with(
            "angular acceleration is not identifiable gyro-aided: only 0 of 3 directions"
        ),
        "{msg}"
    );
    // f: all axes in the xy plane, positions in 3-D
    let p = [
        [0.1, 0.0, 0.05],
        [-0.1, 0.02, 0.0],
        [0.0, 0.1, -0.07],
        [0.03, -0.1, 0.1],
        [0.1, 0.1, -0.1],
        [-0.05, -0.08, 0.12],
        [0.07, -0.03, -0.09],
    ];
    let u = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
        [1.0, -1.0, 0.0],
        [0.3, 1.0, 0.0],
        [1.0, 0.2, 0.0],
        [-0.4, 1.0, 0.0],
    ];
    let l = Layout::from_arrays(&p, &u).unwrap();
    match Design::gyro_aided(&l, &noise).unwrap_err() {
        e @ SolveError::NotIdentifiable { .. } => {
            let msg = e.to_string();
            assert!(
                msg.starts_with("specific force is not identifiable gyro-aided: the sensing axes span only 2 of 3"),
                "{msg}"
            );
        }
        other => panic!("{other}"),
    }
    // the error stays small: the observability is boxed
    assert!(std::mem::size_of::<SolveError>() < std::mem::size_of::<Observability>());
    let e = SolveError::Factorization {
        stage: "QR of the whitened regressor",
    };
    assert_eq!(
        e.to_string(),
        "numerical factorisation failed: QR of the whitened regressor"
    );
}
