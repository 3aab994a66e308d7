//! A strategy written outside the crate does everything a built-in one does, with the public
//! API only: its own mode type, a filter designed at the compensator's rate, the lever arm
//! from the compensator's stream, settling, and the drop notification.
//!
//! The strategy blends: `LPF(f_P − β W(ω_g) r)`. With β = 1 it must be the built-in
//! mechanical + low-pass strategy and with β = 0 the low-pass strategy, bit for bit.

use leverarm::array::config1;
use leverarm::centripetal::{
    BuildCentripetal, CentripetalInput, CentripetalMode, CentripetalStrategy, LowPassConfig,
    MechanicalLowPassConfig,
};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator, SampleStatus};
use leverarm::design::AccelNoise;
use leverarm::error::{ParameterError, Requirement};
use leverarm::filter::{ButterworthLowPass, LowPassSpec, LowPassState};
use leverarm::kinematics::{centripetal, transfer_to_point};
use leverarm::model::readings;
use leverarm::motion::{AngularMotion, AngularVibration};
use leverarm::prelude::*;
use leverarm::solve::{DynEstimator, Estimator};
use leverarm::stream::Stream;
use leverarm::tangential::ArraySolved;
use nalgebra::{RealField, Vector3};
use std::fmt;

/// The blend weight in per cent: the strategy's own mode type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Percent(u8);

impl fmt::Display for Percent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "blend {}%", self.0)
    }
}

#[derive(Debug, Clone, Copy)]
struct BlendConfig {
    beta: f64,
    low_pass: LowPassSpec,
}

#[derive(Debug, Clone, Copy)]
struct Blend<T: RealField + Copy> {
    beta: T,
    percent: u8,
    lever_arm: Vector3<T>,
    filter: ButterworthLowPass<Vector3<T>>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct BlendState<T: RealField + Copy> {
    filter: LowPassState<Vector3<T>>,
    dropped: u64,
}

impl<T: RealField + Copy> BuildCentripetal<T> for BlendConfig {
    type Strategy = Blend<T>;
    fn build(&self, stream: &Stream<T>) -> Result<Blend<T>, ParameterError> {
        let beta = Requirement::Within { min: 0.0, max: 1.0 }.check("beta", self.beta)?;
        Ok(Blend {
            beta: nalgebra::convert(beta),
            percent: (beta * 100.0).round() as u8,
            lever_arm: *stream.lever_arm(),
            filter: self.low_pass.design(stream.sample_rate())?,
        })
    }
}

impl<T: RealField + Copy> Process for Blend<T> {
    type Input<'a> = CentripetalInput<T>;
    type Output = Vector3<T>;
    type State = BlendState<T>;
    fn init(&self) -> BlendState<T> {
        BlendState {
            filter: self.filter.init(),
            dropped: 0,
        }
    }
    fn step(&self, state: &mut BlendState<T>, input: CentripetalInput<T>) -> Vector3<T> {
        let x = if self.beta == T::one() {
            input.f_p - centripetal(&input.omega_gyro, &self.lever_arm)
        } else {
            input.f_p - centripetal(&input.omega_gyro, &self.lever_arm) * self.beta
        };
        self.filter.step(&mut state.filter, x)
    }
    fn skip(&self, state: &mut BlendState<T>) {
        state.dropped += 1;
    }
}

impl<T: RealField + Copy> CentripetalStrategy<T> for Blend<T> {
    type Mode = Percent;
    fn mode(&self, _: &BlendState<T>) -> Percent {
        Percent(self.percent)
    }
    fn settle(&self, state: &mut BlendState<T>, force: &Vector3<T>) {
        self.filter.settle(&mut state.filter, *force);
    }
}

/// Samples of the eq. 5–6 vibration with perfect sensors: gyro, triad at `r`, the array.
fn samples(r: &Vector3<f64>) -> Vec<(Vector3<f64>, Vector3<f64>, Vec<f64>)> {
    let layout = config1(0.05).unwrap();
    let v = AngularVibration::from_degrees_hz(5.0, 5.0, 1.5);
    let g = Vector3::new(0.0, 0.0, 9.80665);
    (0..400)
        .map(|k| {
            let t = k as f64 / 100.0;
            let (w, wd) = (v.rate(t), v.angular_acceleration(t));
            let bias = Vector3::new(2e-3, -1e-3, 3e-3);
            (
                w + bias,
                transfer_to_point(&g, &w, &wd, r),
                readings(&layout, &g, &w, &wd),
            )
        })
        .collect()
}

fn array() -> ArraySolved<DynEstimator<f64>> {
    let layout = config1(0.05).unwrap();
    ArraySolved::new(Estimator::gyro_free(&layout, &AccelNoise::default()).unwrap())
}

#[test]
fn a_custom_strategy_equals_the_built_in_ones_at_its_ends() {
    let r = Vector3::new(0.8, -0.3, 0.4);
    let stream = Stream::new(r, 100.0).unwrap();
    let lp = LowPassSpec::new(2, 0.7).unwrap();
    let data = samples(&r);
    for (beta, percent) in [(1.0, 100), (0.0, 0)] {
        let custom =
            LeverArmCompensator::new(stream, BlendConfig { beta, low_pass: lp }, array()).unwrap();
        let (mut sc, mut sb) = (custom.init(), None);
        let builtin_m =
            LeverArmCompensator::new(stream, MechanicalLowPassConfig::new(lp), array()).unwrap();
        let builtin_l = LeverArmCompensator::new(stream, LowPassConfig::new(lp), array()).unwrap();
        let (mut sm, mut sl) = (builtin_m.init(), builtin_l.init());
        for (k, (w, f, a)) in data.iter().enumerate() {
            let sample = CompensatorSample::new(*w, *f, a);
            let ours = if k == 0 {
                custom.settle_and_step(&mut sc, sample)
            } else {
                custom.step(&mut sc, sample)
            };
            let (theirs, mode) = if beta == 1.0 {
                let o = if k == 0 {
                    builtin_m.settle_and_step(&mut sm, sample)
                } else {
                    builtin_m.step(&mut sm, sample)
                };
                (o, o.mode)
            } else {
                let o = if k == 0 {
                    builtin_l.settle_and_step(&mut sl, sample)
                } else {
                    builtin_l.step(&mut sl, sample)
                };
                (o, o.mode)
            };
            assert_eq!(ours.force, theirs.force, "β = {beta}, sample {k}");
            assert_eq!(ours.angular_acceleration, theirs.angular_acceleration);
            assert_eq!(ours.mode, Percent(percent));
            assert_eq!(
                mode,
                if beta == 1.0 {
                    CentripetalMode::MechanicalLowPass
                } else {
                    CentripetalMode::LowPass
                }
            );
            sb = Some(ours.mode.to_string());
        }
        assert_eq!(sb.unwrap(), format!("blend {percent}%"));
    }
}

#[test]
fn a_custom_strategy_is_built_against_the_stream_and_told_of_drops() {
    let r = Vector3::new(1.0, 0.0, 0.0);
    let lp = LowPassSpec::new(2, 0.7).unwrap();
    // its filter is designed at the compensator's rate, its own rules are checked at build
    let c = LeverArmCompensator::new(
        Stream::new(r, 50.0).unwrap(),
        BlendConfig {
            beta: 0.5,
            low_pass: lp,
        },
        array(),
    )
    .unwrap();
    assert_eq!(c.centripetal().filter.sample_rate(), 50.0);
    assert_eq!(c.centripetal().lever_arm, r);
    let e = LeverArmCompensator::new(
        Stream::new(r, 50.0).unwrap(),
        BlendConfig {
            beta: 1.5,
            low_pass: lp,
        },
        array(),
    )
    .unwrap_err();
    assert_eq!(e.field, "beta");
    let e = LeverArmCompensator::new(
        Stream::new(r, 1.0).unwrap(),
        BlendConfig {
            beta: 0.5,
            low_pass: lp,
        },
        array(),
    )
    .unwrap_err();
    assert_eq!(e.field, "cutoff");
    // a dropped sample reaches the custom strategy through `Process::skip`
    let data = samples(&r);
    let mut s = c.init();
    for (k, (w, f, a)) in data.iter().enumerate().take(20) {
        let mut w = *w;
        if k % 7 == 3 {
            w.z = f64::INFINITY;
        }
        let out = c.step(&mut s, CompensatorSample::new(w, *f, a));
        assert_eq!(out.status == SampleStatus::Dropped, k % 7 == 3);
    }
    assert_eq!(s.dropped(), 3);
    assert_eq!(s.centripetal().dropped, 3);
}
