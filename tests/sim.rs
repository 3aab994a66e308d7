//! Integration tests of the `sim` module: determinism, the physics of the simulated truth
//! (finite differences, eq. 8), the forward model, and the statistics of the drawn errors.
#![cfg(feature = "sim")]

use leverarm::array::{AccelArray, config1, config2, tetrahedron};
use leverarm::error::{ParameterError, Requirement};
use leverarm::kinematics::{BodyAxes, STANDARD_GRAVITY, specific_force_at_rest};
use leverarm::model::readings_into;
use leverarm::motion::{AngularMotion, AngularVibration, ConstantAngularAcceleration};
use leverarm::sim::{
    AccelErrorModel, AttitudeTracker, GyroErrorModel, MonteCarlo, Sampling, Scenario, SensorModel,
    SimError, SimRun, Simulation, Trajectory, TriadModel, Trial, rotation_angle_between,
};
use nalgebra::Vector3;

/// Every number of a run, as little-endian bytes.
fn bytes(run: &SimRun) -> Vec<u8> {
    let mut out = Vec::new();
    let mut put = |x: f64| out.extend_from_slice(&x.to_le_bytes());
    let e = run.errors();
    e.array_bias.iter().for_each(|&x| put(x));
    e.array_scale_factor.iter().for_each(|&x| put(x));
    for v in [e.gyro_constant_error, e.triad_bias, e.triad_scale_factor] {
        v.iter().for_each(|&x| put(x));
    }
    run.t().iter().for_each(|&x| put(x));
    run.array().iter().for_each(|&x| put(x));
    let columns = [
        run.gyro(),
        run.triad().unwrap_or(&[]),
        run.true_rate(),
        run.true_angular_acceleration(),
        run.true_specific_force(),
    ];
    for col in columns {
        col.iter().flat_map(|v| v.iter()).for_each(|&x| put(x));
    }
    for q in run.true_attitude() {
        q.coords.iter().for_each(|&x| put(x));
    }
    out
}

/// Sensors with every error source switched on.
fn noisy_sensors() -> SensorModel {
    let accel = AccelErrorModel::from_g(1e-4, 5e-4)
        .unwrap()
        .with_scale_factor_std(1e-4)
        .unwrap();
    let gyro = GyroErrorModel::from_paper()
        .with_noise_std(0.05f64.to_radians())
        .unwrap()
        .with_bias_std(0.01f64.to_radians())
        .unwrap();
    SensorModel::new(&config1(0.05).unwrap(), accel, gyro)
        .unwrap()
        .with_triad(TriadModel::from_paper(accel))
}

fn sum_scenario() -> Scenario {
    Scenario::HighDynamic.plus(Scenario::paper_vibration(4.0))
}

#[test]
fn same_seed_gives_the_same_bytes() {
    let sim = Simulation::from_scenario(
        &sum_scenario(),
        Sampling::new(500.0, 1.0).unwrap(),
        noisy_sensors(),
    )
    .unwrap();
    let a = bytes(&sim.run(Trial::new(2020, 3)).unwrap());
    let b = bytes(&sim.run(Trial::new(2020, 3)).unwrap());
    assert_eq!(a, b);
    assert_eq!(a.len(), 8 * (6 + 6 + 9 + 501 * (1 + 6 + 3 * 5 + 4)));
    // another trial or another seed: different draws
    assert_ne!(a, bytes(&sim.run(Trial::new(2020, 4)).unwrap()));
    assert_ne!(a, bytes(&sim.run(Trial::new(2021, 3)).unwrap()));
    // a clone of the simulation reproduces it too
    assert_eq!(a, bytes(&sim.clone().run(Trial::new(2020, 3)).unwrap()));
}

#[test]
fn monte_carlo_is_independent_of_the_thread_count() {
    let sim = Simulation::from_scenario(
        &Scenario::paper_vibration(5.0),
        Sampling::new(200.0, 0.5).unwrap(),
        noisy_sensors(),
    )
    .unwrap();
    // per trial: the sum of squares of a1 and the last gyro x
    let trial_stat = |trial: Trial| {
        let mut ss = 0.0;
        let mut last = 0.0;
        sim.for_each_sample(trial, |s| {
            ss += s.array[0] * s.array[0];
            last = s.gyro.x;
        });
        (ss, last)
    };
    let mc = MonteCarlo::new(99, 37);
    let run_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let all = mc.map(trial_stat);
            // an order-sensitive floating-point reduction
            let reduced = mc.map_reduce(|t| trial_stat(t).0.sqrt(), || 0.0, |a, b| a * 0.5 + b);
            (all, reduced)
        })
    };
    let (one, r1) = run_on(1);
    let (two, r2) = run_on(2);
    let bits = |v: &[(f64, f64)]| -> Vec<(u64, u64)> {
        v.iter().map(|(a, b)| (a.to_bits(), b.to_bits())).collect()
    };
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(r1.to_bits(), r2.to_bits());
    // trial i does not depend on how many trials there are
    let short = MonteCarlo::new(99, 5).map(trial_stat);
    assert_eq!(bits(&short), bits(&one[..5]));
    // and equals a single run of that trial
    assert_eq!(
        trial_stat(Trial::new(99, 4)).0.to_bits(),
        one[4].0.to_bits()
    );
}

#[test]
fn rates_agree_with_finite_differences_of_the_attitude() {
    // closed-form (vibration) and integrated (ramp + vibration) attitudes
    let dt = 1e-4;
    for scenario in [Scenario::paper_vibration(5.0), sum_scenario()] {
        let sim = Simulation::from_scenario(
            &scenario,
            Sampling::new(1.0 / dt, 0.25).unwrap(),
            SensorModel::ideal(&config2(0.05).unwrap()).unwrap(),
        )
        .unwrap();
        let run = sim.run(Trial::new(0, 0)).unwrap();
        let (q, w, wd) = (
            run.true_attitude(),
            run.true_rate(),
            run.true_angular_acceleration(),
        );
        let mut worst_rate = 0.0f64;
        let mut worst_acc = 0.0f64;
        for k in (1..run.len() - 1).step_by(7) {
            // log(q_{k−1}⁻¹ q_{k+1}) / 2dt = ω(t_k) + O(dt²)
            let fd = (q[k - 1].inverse() * q[k + 1]).scaled_axis() / (2.0 * dt);
            worst_rate = worst_rate.max((fd - w[k]).norm() / (1.0 + w[k].norm()));
            let fd = (w[k + 1] - w[k - 1]) / (2.0 * dt);
            worst_acc = worst_acc.max((fd - wd[k]).norm() / (1.0 + wd[k].norm()));
        }
        // O(dt²) truncation: ≈ dt² ω⁽³⁾/6 ≈ 1e-6 relative here
        assert!(worst_rate < 2e-5, "{scenario:?}: rate {worst_rate:e}");
        assert!(worst_acc < 2e-5, "{scenario:?}: acceleration {worst_acc:e}");
    }
}

#[test]
fn reference_specific_force_is_gravity_in_body_axes() {
    let sim = Simulation::from_scenario(
        &Scenario::Vibration {
            freq_hz: 2.0,
            amplitude_deg: 10.0,
        },
        Sampling::new(100.0, 1.0).unwrap(),
        SensorModel::ideal(&config2(0.05).unwrap()).unwrap(),
    )
    .unwrap()
    .with_gravity(9.8)
    .unwrap();
    let vib = AngularVibration::from_degrees_hz(10.0, 10.0, 2.0);
    sim.for_each_sample(Trial::new(1, 0), |s| {
        let l = vib.attitude(s.t);
        let expect = specific_force_at_rest(l.roll, l.pitch, 9.8, BodyAxes::RightForwardUp);
        assert!((s.truth.specific_force - expect).norm() < 1e-12);
        assert!((s.truth.specific_force.norm() - 9.8).abs() < 1e-12);
    });
    // the ramps start level: f_ref(0) = [0, 0, g]
    let sim = Simulation::from_scenario(
        &Scenario::LowDynamic,
        Sampling::new(10.0, 1.0).unwrap(),
        SensorModel::ideal(&config2(0.05).unwrap()).unwrap(),
    )
    .unwrap();
    let run = sim.run(Trial::new(1, 0)).unwrap();
    assert_eq!(
        run.true_specific_force()[0],
        Vector3::new(0.0, 0.0, STANDARD_GRAVITY)
    );
}

#[test]
fn centripetal_dc_at_the_triad_matches_eq8() {
    // small amplitude: eq. 7–8 hold to O(γ_m²) ≈ 1e-4 relative
    let (freq, amp) = (5.0, 0.5);
    let r = Vector3::new(1.0, 0.4, -0.3);
    let rate = 1000.0;
    let sim = Simulation::from_scenario(
        &Scenario::Vibration {
            freq_hz: freq,
            amplitude_deg: amp,
        },
        Sampling::new(rate, 2.0).unwrap(), // 10 whole periods
        SensorModel::ideal(&config1(0.05).unwrap())
            .unwrap()
            .with_triad(TriadModel::new(r, AccelErrorModel::ideal()).unwrap()),
    )
    .unwrap();
    let run = sim.run(Trial::new(3, 0)).unwrap();
    // whole periods: drop the endpoint, which repeats t = 0
    let samples = run.len() - 1;
    let mut dc_centripetal = Vector3::zeros();
    let mut dc_lever_arm = Vector3::zeros();
    for s in run.iter().take(samples) {
        let delta = s.triad.unwrap() - s.truth.specific_force;
        dc_lever_arm += delta;
        dc_centripetal += delta - s.truth.angular_acceleration.cross(&r);
    }
    dc_centripetal /= samples as f64;
    dc_lever_arm /= samples as f64;
    // eq. 8: Σ = diag(θ_m²Ω²/2, γ_m²Ω²/2, 3γ_m²θ_m²Ω²/8), DC = (Σ − tr Σ I) r
    let eq8 = AngularVibration::from_degrees_hz(amp, amp, freq).eq8_squared_rate_dc();
    let sigma = nalgebra::Matrix3::from_diagonal(&eq8);
    let expect = (sigma - nalgebra::Matrix3::identity() * sigma.trace()) * r;
    let scale = expect.norm();
    assert!(
        (dc_centripetal - expect).norm() < 2e-4 * scale,
        "{dc_centripetal} vs {expect}"
    );
    // the tangential term has no DC: the whole lever-arm effect rectifies to the same
    assert!((dc_lever_arm - dc_centripetal).norm() < 1e-9 * scale);
    // and against the exact moments of eq. 6 the agreement is to rounding
    let m = AngularVibration::from_degrees_hz(amp, amp, freq).rate_moments();
    let s = m.second_moment;
    let exact = (s - nalgebra::Matrix3::identity() * s.trace()) * r;
    assert!((dc_centripetal - exact).norm() < 1e-9 * scale);
}

#[test]
fn noise_free_array_readings_are_the_forward_model() {
    let layout = tetrahedron(0.05).unwrap();
    let sim = Simulation::from_scenario(
        &sum_scenario(),
        Sampling::new(100.0, 2.0).unwrap(),
        SensorModel::ideal(&layout).unwrap(),
    )
    .unwrap();
    let run = sim.run(Trial::new(8, 0)).unwrap();
    let mut expect = vec![0.0; layout.len()];
    for (k, s) in run.iter().enumerate() {
        readings_into(
            &layout,
            &s.truth.specific_force,
            &s.truth.rate,
            &s.truth.angular_acceleration,
            &mut expect,
        );
        assert_eq!(s.array, &expect[..], "sample {k}");
        assert_eq!(s.gyro, s.truth.rate);
    }
    // with bias and the paper's gyro error only: readings = forward model + b, ω + Δω
    let sensors = SensorModel::new(
        &layout,
        AccelErrorModel::from_paper(),
        GyroErrorModel::from_paper(),
    )
    .unwrap();
    let sim =
        Simulation::from_scenario(&sum_scenario(), Sampling::new(100.0, 0.5).unwrap(), sensors)
            .unwrap();
    let run = sim.run(Trial::new(8, 0)).unwrap();
    let b = &run.errors().array_bias;
    assert!(b.iter().all(|&x| x != 0.0));
    for s in run.iter() {
        readings_into(
            &layout,
            &s.truth.specific_force,
            &s.truth.rate,
            &s.truth.angular_acceleration,
            &mut expect,
        );
        for i in 0..layout.len() {
            assert!((s.array[i] - expect[i] - b[i]).abs() < 1e-14);
        }
        let dw = Vector3::repeat(0.2f64.to_radians());
        assert!((s.gyro - s.truth.rate - dw).norm() < 1e-14);
    }
}

/// `E[χ_n] / √n` and `sd(χ_n) / √n` for large `n` (Stirling series of ln Γ).
fn chi_mean_sd_over_sqrt_n(n: f64) -> (f64, f64) {
    fn ln_gamma(x: f64) -> f64 {
        // accurate to ~1e-15 for x > 50
        (x - 0.5) * x.ln() - x + 0.5 * (2.0 * std::f64::consts::PI).ln() + 1.0 / (12.0 * x)
            - 1.0 / (360.0 * x.powi(3))
            + 1.0 / (1260.0 * x.powi(5))
    }
    let mean = 2f64.sqrt() * (ln_gamma((n + 1.0) / 2.0) - ln_gamma(n / 2.0)).exp();
    let var = n - mean * mean;
    (mean / n.sqrt(), var.sqrt() / n.sqrt())
}

#[test]
fn drawn_biases_have_the_paper_std() {
    let sigma_b = AccelErrorModel::PAPER_BIAS_STD;
    let model = SensorModel::from_paper(&config1(0.05).unwrap()).unwrap();
    let trials = 2000;
    // biases of the 6 array sensors and the 3 triad axes, per trial, via the runner
    let draws: Vec<f64> = MonteCarlo::new(4, trials)
        .map(|t| {
            let e = model.draw_errors(&t);
            let mut v = e.array_bias.clone();
            v.extend(e.triad_bias.iter());
            v
        })
        .concat();
    let n = draws.len() as f64;
    assert_eq!(n, 18_000.0);
    let s = (draws.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    // √n s/σ_b ~ χ_n (known zero mean): accept within 5 sd of its mean (two-sided
    // probability of a false failure ≈ 6e-7 under the normal approximation of χ_n)
    let (mean, sd) = chi_mean_sd_over_sqrt_n(n);
    assert!((sd - 1.0 / (2.0 * n).sqrt()).abs() < 1e-6);
    let ratio = s / sigma_b;
    assert!(
        (ratio - mean).abs() < 5.0 * sd,
        "s/σ_b = {ratio}, expected {mean} ± {}",
        5.0 * sd
    );
    // the mean is zero within 5 standard errors
    let m = draws.iter().sum::<f64>() / n;
    assert!(m.abs() < 5.0 * sigma_b / n.sqrt(), "mean {m:e}");
}

#[test]
fn white_noise_has_its_std_and_no_memory() {
    let sigma_g = 0.1f64.to_radians();
    let sigma_n = 1e-3;
    let sensors = SensorModel::new(
        &config2(0.05).unwrap(),
        AccelErrorModel::new(0.0, sigma_n).unwrap(),
        GyroErrorModel::ideal().with_noise_std(sigma_g).unwrap(),
    )
    .unwrap();
    let sim = Simulation::from_scenario(
        &Scenario::LowDynamic,
        Sampling::new(1000.0, 3.0).unwrap(),
        sensors.clone(),
    )
    .unwrap();
    let noisy = sim.run(Trial::new(6, 0)).unwrap();
    let clean = Simulation::from_scenario(
        &Scenario::LowDynamic,
        Sampling::new(1000.0, 3.0).unwrap(),
        SensorModel::ideal(&config2(0.05).unwrap()).unwrap(),
    )
    .unwrap()
    .run(Trial::new(6, 0))
    .unwrap();
    let gyro: Vec<f64> = noisy
        .gyro()
        .iter()
        .zip(clean.gyro())
        .flat_map(|(a, b)| (a - b).iter().copied().collect::<Vec<_>>())
        .collect();
    let accel: Vec<f64> = noisy
        .array()
        .iter()
        .zip(clean.array())
        .map(|(a, b)| a - b)
        .collect();
    for (e, sigma) in [(&gyro, sigma_g), (&accel, sigma_n)] {
        let n = e.len() as f64;
        let (mean, sd) = chi_mean_sd_over_sqrt_n(n);
        let s = (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
        assert!((s / sigma - mean).abs() < 5.0 * sd, "{s} vs {sigma}");
        // lag-1 correlation of white noise: |ρ| < 5/√n
        let rho = e.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (n * s * s);
        assert!(rho.abs() < 5.0 / n.sqrt(), "rho {rho}");
    }
}

#[test]
fn attitude_integration_matches_the_closed_forms() {
    // the paper's hardest vibration (20 Hz, 10°), 2 s at the default step
    let vib = AngularVibration::from_degrees_hz(10.0, 10.0, 20.0);
    let mut tr = AttitudeTracker::integrating(&vib, leverarm::sim::DEFAULT_MAX_STEP).unwrap();
    let mut worst = 0.0f64;
    for k in 1..=2000 {
        let t = k as f64 * 1e-3;
        let q = tr.attitude_at(t);
        worst = worst.max(rotation_angle_between(
            &q,
            &vib.closed_form_attitude(t).unwrap(),
        ));
    }
    // measured ≈1e-10 rad after 2 s (2.5e-9 rad after 40 s, growing linearly)
    assert!(worst < 3e-10, "vibration: {worst:e} rad");
    // the fixed-axis high-dynamic ramp, 60 s: exact up to rounding
    let ramp = ConstantAngularAcceleration::from_degrees_per_axis(0.5);
    let mut tr = AttitudeTracker::integrating(&ramp, 1e-3).unwrap();
    let q = tr.attitude_at(60.0);
    let e = rotation_angle_between(&q, &ramp.closed_form_attitude(60.0).unwrap());
    assert!(e < 1e-11, "ramp: {e:e} rad");
}

#[test]
#[ignore = "measurement for the docs: cargo test --release --test sim -- --ignored --nocapture"]
fn measure_attitude_integration_accuracy() {
    let vib = AngularVibration::from_degrees_hz(10.0, 10.0, 20.0);
    for h in [1e-3, 3e-4, 1e-4, 3e-5] {
        let mut tr = AttitudeTracker::integrating(&vib, h).unwrap();
        let mut worst = 0.0f64;
        for k in 1..=4000 {
            let t = k as f64 * 1e-2;
            worst = worst.max(rotation_angle_between(
                &tr.attitude_at(t),
                &vib.closed_form_attitude(t).unwrap(),
            ));
        }
        println!("vibration 20 Hz 10°, 40 s, h = {h:e}: max error {worst:e} rad");
    }
    let ramp = ConstantAngularAcceleration::from_degrees_per_axis(0.5);
    let mut tr = AttitudeTracker::integrating(&ramp, 1e-4).unwrap();
    let mut worst = 0.0f64;
    for k in 1..=650 {
        let t = k as f64;
        worst = worst.max(rotation_angle_between(
            &tr.attitude_at(t),
            &ramp.closed_form_attitude(t).unwrap(),
        ));
    }
    println!("high-dynamic ramp, 650 s, h = 1e-4: max error {worst:e} rad");
}

#[test]
fn invalid_parameters_are_errors_that_name_the_field() {
    let expect = |e: SimError, name: &str| {
        assert!(e.to_string().starts_with(name), "{e}");
    };
    expect(Sampling::new(0.0, 1.0).unwrap_err(), "rate_hz");
    expect(Sampling::new(100.0, -1.0).unwrap_err(), "duration_s");
    expect(
        AccelErrorModel::new(-1.0, 0.0).unwrap_err(),
        "accel.bias_std",
    );
    expect(
        GyroErrorModel::from_degrees(Vector3::new(0.2, 0.2, f64::NAN), 0.0).unwrap_err(),
        "gyro.constant_error[2]",
    );
    expect(
        GyroErrorModel::from_paper()
            .with_noise_std(f64::NEG_INFINITY)
            .unwrap_err(),
        "gyro.noise_std",
    );
    expect(
        Scenario::Vibration {
            freq_hz: f64::NAN,
            amplitude_deg: 1.0,
        }
        .motion()
        .unwrap_err(),
        "freq_hz",
    );
    let e = Simulation::from_scenario(
        &Scenario::Vibration {
            freq_hz: 1.0,
            amplitude_deg: -10.0,
        },
        Sampling::new(10.0, 1.0).unwrap(),
        SensorModel::ideal(&config1(0.05).unwrap()).unwrap(),
    )
    .unwrap_err();
    assert_eq!(
        e,
        SimError::Parameter(ParameterError::new(
            "amplitude_deg",
            Requirement::NonNegative,
            -10.0
        ))
    );
}

#[test]
fn a_tumbling_trajectory_is_integrated_and_consistent() {
    // a user trajectory without a closed form: ω₀ not parallel to α
    let m = ConstantAngularAcceleration {
        initial_rate: Vector3::new(0.3, -0.2, 0.1),
        acceleration: Vector3::new(0.0, 0.5, -0.4),
    };
    let sim = Simulation::new(
        m,
        Sampling::new(1000.0, 1.0).unwrap(),
        SensorModel::ideal(&config1(0.05).unwrap()).unwrap(),
    );
    let run = sim.run(Trial::new(0, 0)).unwrap();
    let q = run.true_attitude();
    for k in (1..run.len() - 1).step_by(50) {
        let fd = (q[k - 1].inverse() * q[k + 1]).scaled_axis() / 2e-3;
        assert!((fd - m.rate(run.t()[k])).norm() < 1e-6);
    }
}
