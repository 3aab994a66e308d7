//! A centripetal strategy written outside the crate, with nothing but its public API, running
//! in the `LeverArmCompensator` beside the built-in ones.
//!
//! The strategy: "rate-scheduled" compensation. Below a rate magnitude `|ω_g| < ω_on` the
//! gyro's own error dominates the centripetal term it would remove (`ω² r` against
//! `2 ω Δω r`), so it only low-pass filters; above, it subtracts `ω_g × (ω_g × r)` and filters
//! (the paper's mechanical + low-pass), with a hysteresis band. It reports its own mode type,
//! counts the samples the compensator dropped (`Process::skip`), and gets the lever arm and
//! the sample rate from the compensator's `Stream` when it is built.
//!
//! Run with `cargo run --example custom_strategy`.

use leverarm::centripetal::{BuildCentripetal, CentripetalInput, CentripetalStrategy};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator};
use leverarm::error::{ParameterError, Requirement};
use leverarm::filter::{ButterworthLowPass, LowPassSpec, LowPassState};
use leverarm::kinematics::centripetal;
use leverarm::nalgebra::{RealField, Vector3};
use leverarm::prelude::*;
use leverarm::stream::Stream;
use leverarm::tangential::DifferentiatedConfig;
use std::fmt;

/// The mode the strategy reports: its own type, not the crate's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scheduled {
    /// Slow: low-pass only.
    Filtered,
    /// Fast: mechanical + low-pass.
    Compensated,
}

impl fmt::Display for Scheduled {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(match self {
            Scheduled::Filtered => "filtered",
            Scheduled::Compensated => "compensated",
        })
    }
}

/// The configuration: what the user chooses (no lever arm, no rate).
#[derive(Debug, Clone, Copy)]
struct RateScheduledConfig {
    /// Rate magnitude above which to compensate, rad/s.
    on: f64,
    /// Rate magnitude below which to stop, rad/s (< `on`).
    off: f64,
    /// The filter of both modes.
    low_pass: LowPassSpec,
}

/// The built strategy: the stream's lever arm, the filter designed at the stream's rate.
#[derive(Debug, Clone, Copy)]
struct RateScheduled<T: RealField + Copy> {
    lever_arm: Vector3<T>,
    on2: T,
    off2: T,
    filter: ButterworthLowPass<Vector3<T>>,
}

/// The caller-owned state.
#[derive(Debug, Clone, Copy)]
struct RateScheduledState<T: RealField + Copy> {
    filter: LowPassState<Vector3<T>>,
    mode: Scheduled,
    dropped: u64,
}

impl<T: RealField + Copy> BuildCentripetal<T> for RateScheduledConfig {
    type Strategy = RateScheduled<T>;

    fn build(&self, stream: &Stream<T>) -> Result<RateScheduled<T>, ParameterError> {
        Requirement::Positive.check("on", self.on)?;
        Requirement::Between {
            min: 0.0,
            max: self.on,
        }
        .check("off", self.off)?;
        Ok(RateScheduled {
            lever_arm: *stream.lever_arm(),
            on2: nalgebra::convert(self.on * self.on),
            off2: nalgebra::convert(self.off * self.off),
            filter: self.low_pass.design(stream.sample_rate())?,
        })
    }
}

impl<T: RealField + Copy> Process for RateScheduled<T> {
    type Input<'a> = CentripetalInput<T>;
    type Output = Vector3<T>;
    type State = RateScheduledState<T>;

    fn init(&self) -> Self::State {
        RateScheduledState {
            filter: self.filter.init(),
            mode: Scheduled::Filtered,
            dropped: 0,
        }
    }

    fn step(&self, state: &mut Self::State, input: CentripetalInput<T>) -> Vector3<T> {
        let w2 = input.omega_gyro.norm_squared();
        state.mode = match state.mode {
            Scheduled::Filtered if w2 > self.on2 => Scheduled::Compensated,
            Scheduled::Compensated if w2 < self.off2 => Scheduled::Filtered,
            m => m,
        };
        let x = match state.mode {
            Scheduled::Filtered => input.f_p,
            Scheduled::Compensated => input.f_p - centripetal(&input.omega_gyro, &self.lever_arm),
        };
        self.filter.step(&mut state.filter, x)
    }

    fn skip(&self, state: &mut Self::State) {
        state.dropped += 1;
    }
}

impl<T: RealField + Copy> CentripetalStrategy<T> for RateScheduled<T> {
    type Mode = Scheduled;

    fn mode(&self, state: &Self::State) -> Scheduled {
        state.mode
    }

    fn settle(&self, state: &mut Self::State, force: &Vector3<T>) {
        self.filter.settle(&mut state.filter, *force);
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let r = Vector3::new(1.0, 0.0, 0.0);
    let stream = Stream::new(r, 100.0)?;
    let config = RateScheduledConfig {
        on: 0.2,
        off: 0.15,
        low_pass: LowPassSpec::new(2, 1.0)?,
    };
    // the compensator builds it, exactly as it builds its own strategies
    let comp = LeverArmCompensator::new(stream, config, DifferentiatedConfig)?;
    let mut state = comp.init();

    // spin up about z from rest at 0.5 rad/s², gravity on z
    let (g, alpha) = (Vector3::new(0.0, 0.0, 9.80665), Vector3::new(0.0, 0.0, 0.5));
    let mut switched_at = None;
    for k in 0..200 {
        let t = k as f64 * 0.01;
        let w = alpha * t;
        let triad = leverarm::kinematics::transfer_to_point(&g, &w, &alpha, &r);
        // one corrupt sample: the compensator drops it and tells the strategy
        let gyro = if k == 50 {
            Vector3::new(f64::NAN, 0.0, 0.0)
        } else {
            w
        };
        let sample = CompensatorSample::without_array(gyro, triad);
        let out = if k == 0 {
            comp.settle_and_step(&mut state, sample) // start the filter settled
        } else {
            comp.step(&mut state, sample)
        };
        if switched_at.is_none() && out.mode == Scheduled::Compensated {
            switched_at = Some(t);
        }
        if k % 40 == 0 || k == 199 {
            println!(
                "t = {t:4.2} s  |ω| = {:.3} rad/s  mode {:>11}  f = [{:+.4}, {:+.4}, {:+.4}] m/s²  {}",
                w.norm(),
                out.mode,
                out.force.x,
                out.force.y,
                out.force.z,
                out.status
            );
        }
    }
    println!(
        "switched to {} at t = {:.2} s (|ω| > 0.2 rad/s); the compensator dropped {} sample and the strategy counted {}",
        Scheduled::Compensated,
        switched_at.unwrap_or(f64::NAN),
        state.dropped(),
        state.centripetal().dropped
    );
    Ok(())
}
