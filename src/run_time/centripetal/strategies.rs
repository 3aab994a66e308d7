//! The three fixed strategies: low-pass (paper §2.1), mechanical (§2.2) and mechanical +
//! low-pass (§3). The switching strategy is in [`super::online`].

use super::{BuildCentripetal, CentripetalInput, CentripetalMode, CentripetalStrategy};
use crate::error::ParameterError;
use crate::filter::{ButterworthLowPass, LowPassSpec, LowPassState};
use crate::kinematics::centripetal;
use crate::process::Process;
use crate::stream::Stream;
use nalgebra::{RealField, Vector3};

/// Low-pass filtering of the reading (paper §2.1): `f̂ = LPF(f_P)`.
///
/// It removes the oscillating part of the centripetal term but not its DC, the rectification
/// residual `⟨W(ω)⟩ r = (Σ − tr Σ I) r` (eq. 8 for the vibration of eq. 5; see
/// [`crate::rectification::low_pass_dc_residual`]). It needs no lever arm and no gyro; the lever arm enters
/// only the analysis of its residual. Built from a [`LowPassConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass<T: RealField + Copy> {
    filter: ButterworthLowPass<Vector3<T>>,
}

/// The configuration of [`LowPass`]: the filter design, designed at the stream's rate.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LowPassConfig {
    /// The low-pass filter.
    pub low_pass: LowPassSpec,
}

impl LowPassConfig {
    /// Low-pass filtering with `low_pass`.
    pub const fn new(low_pass: LowPassSpec) -> Self {
        Self { low_pass }
    }
}

impl<T: RealField + Copy> BuildCentripetal<T> for LowPassConfig {
    type Strategy = LowPass<T>;
    fn build(&self, stream: &Stream<T>) -> Result<LowPass<T>, ParameterError> {
        Ok(LowPass {
            filter: self.low_pass.design(stream.sample_rate())?,
        })
    }
}

impl<T: RealField + Copy> LowPass<T> {
    /// The filter. Body frame.
    pub fn filter(&self) -> &ButterworthLowPass<Vector3<T>> {
        &self.filter
    }
}

impl<T: RealField + Copy> Process for LowPass<T> {
    type Input<'a> = CentripetalInput<T>;
    type Output = Vector3<T>;
    type State = LowPassState<Vector3<T>>;

    fn init(&self) -> Self::State {
        self.filter.init()
    }

    #[inline(always)]
    fn step(&self, state: &mut Self::State, input: CentripetalInput<T>) -> Vector3<T> {
        self.filter.step(state, input.f_p)
    }
}

impl<T: RealField + Copy> CentripetalStrategy<T> for LowPass<T> {
    type Mode = CentripetalMode;
    fn mode(&self, _: &Self::State) -> CentripetalMode {
        CentripetalMode::LowPass
    }
    fn settle(&self, state: &mut Self::State, force: &Vector3<T>) {
        self.filter.settle(state, *force);
    }
}

/// Mechanical compensation (paper §2.2): `f̂ = f_P − ω_g × (ω_g × r)` with the gyro rate.
///
/// Exact with a perfect gyro; with a gyro error `Δω` it leaves
/// `(W(ω) − W(ω_g)) r`, whose DC is `−(m Δωᵀ + Δω mᵀ − 2(m·Δω) I + W(Δω)) r`
/// ([`crate::rectification::mechanical_dc_residual`]) and whose AC (`∝ ω(t) Δω`) is not filtered. Stateless.
/// Built from a [`MechanicalConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mechanical<T: RealField + Copy> {
    lever_arm: Vector3<T>,
}

/// The configuration of [`Mechanical`]: nothing but the stream's lever arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MechanicalConfig;

impl<T: RealField + Copy> BuildCentripetal<T> for MechanicalConfig {
    type Strategy = Mechanical<T>;
    fn build(&self, stream: &Stream<T>) -> Result<Mechanical<T>, ParameterError> {
        Ok(Mechanical {
            lever_arm: *stream.lever_arm(),
        })
    }
}

impl<T: RealField + Copy> Mechanical<T> {
    /// The lever arm `r`, m (the stream's). Body frame.
    pub fn lever_arm(&self) -> &Vector3<T> {
        &self.lever_arm
    }
}

impl<T: RealField + Copy> Process for Mechanical<T> {
    type Input<'a> = CentripetalInput<T>;
    type Output = Vector3<T>;
    type State = ();

    fn init(&self) {}

    #[inline(always)]
    fn step(&self, _: &mut (), input: CentripetalInput<T>) -> Vector3<T> {
        input.f_p - centripetal(&input.omega_gyro, &self.lever_arm)
    }
}

impl<T: RealField + Copy> CentripetalStrategy<T> for Mechanical<T> {
    type Mode = CentripetalMode;
    fn mode(&self, _: &()) -> CentripetalMode {
        CentripetalMode::Mechanical
    }
    fn settle(&self, _: &mut (), _: &Vector3<T>) {}
}

/// Mechanical compensation followed by low-pass filtering (paper §3, the improved method
/// above the threshold): `f̂ = LPF(f_P − ω_g × (ω_g × r))`.
///
/// The filter removes the AC of the gyro-error term; its DC remains
/// ([`crate::rectification::mechanical_dc_residual`]). Built from a [`MechanicalLowPassConfig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MechanicalLowPass<T: RealField + Copy> {
    lever_arm: Vector3<T>,
    filter: ButterworthLowPass<Vector3<T>>,
}

/// The configuration of [`MechanicalLowPass`]: the filter design.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MechanicalLowPassConfig {
    /// The low-pass filter.
    pub low_pass: LowPassSpec,
}

impl MechanicalLowPassConfig {
    /// Mechanical compensation followed by `low_pass`.
    pub const fn new(low_pass: LowPassSpec) -> Self {
        Self { low_pass }
    }
}

impl<T: RealField + Copy> BuildCentripetal<T> for MechanicalLowPassConfig {
    type Strategy = MechanicalLowPass<T>;
    fn build(&self, stream: &Stream<T>) -> Result<MechanicalLowPass<T>, ParameterError> {
        Ok(MechanicalLowPass {
            lever_arm: *stream.lever_arm(),
            filter: self.low_pass.design(stream.sample_rate())?,
        })
    }
}

impl<T: RealField + Copy> MechanicalLowPass<T> {
    /// The lever arm `r`, m (the stream's). Body frame.
    pub fn lever_arm(&self) -> &Vector3<T> {
        &self.lever_arm
    }
    /// The filter. Body frame.
    pub fn filter(&self) -> &ButterworthLowPass<Vector3<T>> {
        &self.filter
    }
}

impl<T: RealField + Copy> Process for MechanicalLowPass<T> {
    type Input<'a> = CentripetalInput<T>;
    type Output = Vector3<T>;
    type State = LowPassState<Vector3<T>>;

    fn init(&self) -> Self::State {
        self.filter.init()
    }

    #[inline(always)]
    fn step(&self, state: &mut Self::State, input: CentripetalInput<T>) -> Vector3<T> {
        let x = input.f_p - centripetal(&input.omega_gyro, &self.lever_arm);
        self.filter.step(state, x)
    }
}

impl<T: RealField + Copy> CentripetalStrategy<T> for MechanicalLowPass<T> {
    type Mode = CentripetalMode;
    fn mode(&self, _: &Self::State) -> CentripetalMode {
        CentripetalMode::MechanicalLowPass
    }
    fn settle(&self, state: &mut Self::State, force: &Vector3<T>) {
        self.filter.settle(state, *force);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn spec() -> LowPassSpec {
        LowPassSpec::new(2, 1.0).unwrap()
    }

    #[test]
    fn perfect_gyro_mechanical_is_exact() {
        let r = Vector3::new(0.3, -0.2, 1.0);
        let stream = Stream::new(r, 100.0).unwrap();
        let m = MechanicalConfig.build(&stream).unwrap();
        let ml = MechanicalLowPassConfig::new(spec()).build(&stream).unwrap();
        let f = Vector3::new(0.1, -0.2, 9.8);
        let (mut s, mut sl) = (m.init(), ml.init());
        ml.settle(&mut sl, &f);
        for k in 0..100 {
            let w = Vector3::new((0.1 * k as f64).sin(), 2.0, -0.5);
            let input = CentripetalInput {
                f_p: f + w.cross(&w.cross(&r)),
                omega_gyro: w,
            };
            assert_relative_eq!(m.step(&mut s, input), f, epsilon = 1e-12);
            assert_relative_eq!(ml.step(&mut sl, input), f, epsilon = 1e-12);
        }
        assert_eq!(m.mode(&s), CentripetalMode::Mechanical);
        assert_eq!(ml.mode(&sl), CentripetalMode::MechanicalLowPass);
        assert_eq!(*ml.lever_arm(), r);
    }

    #[test]
    fn low_pass_keeps_the_dc_of_a_steady_spin() {
        // a steady spin: the centripetal term is constant, low-pass keeps all of it
        let r = Vector3::new(1.0, 0.0, 0.0);
        let s = LowPassConfig::new(spec())
            .build(&Stream::new(r, 100.0).unwrap())
            .unwrap();
        let w = Vector3::new(0.0, 0.0, 1.0);
        let fp = w.cross(&w.cross(&r));
        let mut st = s.init();
        s.settle(&mut st, &fp);
        let out = s.step(
            &mut st,
            CentripetalInput {
                f_p: fp,
                omega_gyro: w,
            },
        );
        assert_relative_eq!(out, Vector3::new(-1.0, 0.0, 0.0), epsilon = 1e-12);
        assert_eq!(s.mode(&st), CentripetalMode::LowPass);
    }

    #[test]
    fn the_filter_is_designed_at_the_stream_rate() {
        let stream = Stream::<f64>::new(Vector3::x(), 50.0).unwrap();
        let s = LowPassConfig::new(spec()).build(&stream).unwrap();
        assert_eq!(s.filter().sample_rate(), 50.0);
        // a cutoff above the stream's Nyquist rate is refused when building
        let high = LowPassSpec::new(2, 30.0).unwrap();
        let e = MechanicalLowPassConfig::new(high)
            .build(&stream)
            .unwrap_err();
        assert_eq!(e.field, "cutoff");
    }
}
