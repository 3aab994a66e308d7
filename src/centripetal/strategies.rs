//! The three fixed strategies: low-pass (paper §2.1), mechanical (§2.2) and mechanical +
//! low-pass (§3). The switching strategy is in [`super::online`].

use super::{CentripetalMode, CentripetalOutput, CentripetalStrategy, StrategyError};
use crate::filter::{ButterworthLowPass, LowPassState3, vector_is_finite};
use crate::kinematics::centripetal;
use nalgebra::{RealField, Vector3};

/// Low-pass filtering of the reading (paper §2.1): `f̂ = LPF(f_P)`.
///
/// It removes the oscillating part of the centripetal term but not its DC, the rectification
/// residual `⟨W(ω)⟩ r = (Σ − tr Σ I) r` (eq. 8 for the vibration of eq. 5; see
/// [`super::low_pass_dc_residual`]). It needs no lever arm and no gyro (the gyro argument of
/// `step` is only checked for finiteness, so that all strategies skip the same samples); the
/// lever arm enters only the analysis of its residual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass<T> {
    filter: ButterworthLowPass<T>,
}

impl<T: RealField + Copy> LowPass<T> {
    /// The strategy with the given (validated) filter. Cannot fail.
    pub fn new(filter: ButterworthLowPass<T>) -> Self {
        Self { filter }
    }
    /// The filter.
    pub fn filter(&self) -> &ButterworthLowPass<T> {
        &self.filter
    }
}

impl<T: RealField + Copy> CentripetalStrategy<T> for LowPass<T> {
    type State = LowPassState3<T>;

    fn init(&self) -> Self::State {
        self.filter.state3()
    }

    fn settle(&self, state: &mut Self::State, force: &Vector3<T>) {
        self.filter.settle3(state, force);
    }

    fn sample_rate(&self) -> Option<f64> {
        Some(self.filter.sample_rate())
    }

    #[inline]
    fn step(
        &self,
        state: &mut Self::State,
        f_p: &Vector3<T>,
        omega_gyro: &Vector3<T>,
    ) -> CentripetalOutput<T> {
        let skipped = !(vector_is_finite(f_p) && vector_is_finite(omega_gyro));
        let force = if skipped {
            state.skip()
        } else {
            self.filter.process3(state, f_p)
        };
        CentripetalOutput {
            force,
            mode: CentripetalMode::LowPass,
            skipped,
        }
    }
}

/// Mechanical compensation (paper §2.2): `f̂ = f_P − ω_g × (ω_g × r)` with the gyro rate.
///
/// Exact with a perfect gyro; with a gyro error `Δω` it leaves
/// `(W(ω) − W(ω_g)) r`, whose DC is `−(m Δωᵀ + Δω mᵀ − 2(m·Δω) I + W(Δω)) r`
/// ([`super::mechanical_dc_residual`]) and whose AC (`∝ ω(t) Δω`) is not filtered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mechanical<T: RealField + Copy> {
    lever_arm: Vector3<T>,
}

/// The state of [`Mechanical`]: only the last output (returned again for a skipped sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MechanicalState<T: RealField + Copy> {
    last: Vector3<T>,
    skipped: u64,
}

impl<T: RealField + Copy> MechanicalState<T> {
    /// The last output, m/s².
    pub fn last_output(&self) -> Vector3<T> {
        self.last
    }
    /// How many non-finite samples were skipped.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

impl<T: RealField + Copy> Mechanical<T> {
    /// The strategy for a triad at `lever_arm` (m) from the reference point.
    ///
    /// # Errors
    /// [`StrategyError::NonFinite`] (`lever_arm`) if a component is NaN or infinite.
    pub fn new(lever_arm: Vector3<T>) -> Result<Self, StrategyError> {
        super::check_finite_vec(&lever_arm, "lever_arm")?;
        Ok(Self { lever_arm })
    }
    /// The lever arm `r`, m.
    pub fn lever_arm(&self) -> &Vector3<T> {
        &self.lever_arm
    }
}

impl<T: RealField + Copy> CentripetalStrategy<T> for Mechanical<T> {
    type State = MechanicalState<T>;

    fn init(&self) -> Self::State {
        MechanicalState {
            last: Vector3::zeros(),
            skipped: 0,
        }
    }

    fn settle(&self, state: &mut Self::State, force: &Vector3<T>) {
        state.last = if vector_is_finite(force) {
            *force
        } else {
            Vector3::zeros()
        };
    }

    fn configured_lever_arm(&self) -> Option<Vector3<T>> {
        Some(self.lever_arm)
    }

    #[inline]
    fn step(
        &self,
        state: &mut Self::State,
        f_p: &Vector3<T>,
        omega_gyro: &Vector3<T>,
    ) -> CentripetalOutput<T> {
        let out = f_p - centripetal(omega_gyro, &self.lever_arm);
        // a finite input can still overflow in the centripetal term: skipped the same way
        let skipped =
            !(vector_is_finite(f_p) && vector_is_finite(omega_gyro) && vector_is_finite(&out));
        if skipped {
            state.skipped = state.skipped.saturating_add(1);
        } else {
            state.last = out;
        }
        CentripetalOutput {
            force: state.last,
            mode: CentripetalMode::Mechanical,
            skipped,
        }
    }
}

/// Mechanical compensation followed by low-pass filtering (paper §3, the improved method
/// above the threshold): `f̂ = LPF(f_P − ω_g × (ω_g × r))`.
///
/// The filter removes the AC of the gyro-error term; its DC remains
/// ([`super::mechanical_dc_residual`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MechanicalLowPass<T: RealField + Copy> {
    lever_arm: Vector3<T>,
    filter: ButterworthLowPass<T>,
}

impl<T: RealField + Copy> MechanicalLowPass<T> {
    /// The strategy for a triad at `lever_arm` (m) with the given filter.
    ///
    /// # Errors
    /// [`StrategyError::NonFinite`] (`lever_arm`) if a component is NaN or infinite.
    pub fn new(
        lever_arm: Vector3<T>,
        filter: ButterworthLowPass<T>,
    ) -> Result<Self, StrategyError> {
        super::check_finite_vec(&lever_arm, "lever_arm")?;
        Ok(Self { lever_arm, filter })
    }
    /// The lever arm `r`, m.
    pub fn lever_arm(&self) -> &Vector3<T> {
        &self.lever_arm
    }
    /// The filter.
    pub fn filter(&self) -> &ButterworthLowPass<T> {
        &self.filter
    }
}

impl<T: RealField + Copy> CentripetalStrategy<T> for MechanicalLowPass<T> {
    type State = LowPassState3<T>;

    fn init(&self) -> Self::State {
        self.filter.state3()
    }

    fn settle(&self, state: &mut Self::State, force: &Vector3<T>) {
        self.filter.settle3(state, force);
    }

    fn configured_lever_arm(&self) -> Option<Vector3<T>> {
        Some(self.lever_arm)
    }

    fn sample_rate(&self) -> Option<f64> {
        Some(self.filter.sample_rate())
    }

    #[inline]
    fn step(
        &self,
        state: &mut Self::State,
        f_p: &Vector3<T>,
        omega_gyro: &Vector3<T>,
    ) -> CentripetalOutput<T> {
        let input = f_p - centripetal(omega_gyro, &self.lever_arm);
        // a finite input can still overflow in the centripetal term: skipped the same way
        let skipped =
            !(vector_is_finite(f_p) && vector_is_finite(omega_gyro) && vector_is_finite(&input));
        let force = if skipped {
            state.skip()
        } else {
            self.filter.process3(state, &input)
        };
        CentripetalOutput {
            force,
            mode: CentripetalMode::MechanicalLowPass,
            skipped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn lpf() -> ButterworthLowPass<f64> {
        ButterworthLowPass::new(2, 1.0, 100.0).unwrap()
    }

    #[test]
    fn perfect_gyro_mechanical_is_exact() {
        let r = Vector3::new(0.3, -0.2, 1.0);
        let m = Mechanical::new(r).unwrap();
        let ml = MechanicalLowPass::new(r, lpf()).unwrap();
        let f = Vector3::new(0.1, -0.2, 9.8);
        let (mut s, mut sl) = (m.init(), ml.init());
        ml.settle(&mut sl, &f);
        for k in 0..100 {
            let w = Vector3::new((0.1 * k as f64).sin(), 2.0, -0.5);
            let fp = f + w.cross(&w.cross(&r));
            assert_relative_eq!(m.step(&mut s, &fp, &w).force, f, epsilon = 1e-12);
            assert_relative_eq!(ml.step(&mut sl, &fp, &w).force, f, epsilon = 1e-12);
        }
    }

    #[test]
    fn low_pass_keeps_the_dc_of_a_steady_spin() {
        // a steady spin: the centripetal term is constant, low-pass keeps all of it
        let r = Vector3::new(1.0, 0.0, 0.0);
        let s = LowPass::new(lpf());
        let w = Vector3::new(0.0, 0.0, 1.0);
        let fp = w.cross(&w.cross(&r));
        let mut st = s.init();
        s.settle(&mut st, &fp);
        let out = s.step(&mut st, &fp, &w);
        assert_relative_eq!(out.force, Vector3::new(-1.0, 0.0, 0.0), epsilon = 1e-12);
        assert_eq!(out.mode, CentripetalMode::LowPass);
    }

    #[test]
    fn non_finite_samples_are_skipped_and_flagged() {
        let r = Vector3::new(1.0, 0.0, 0.0);
        let f = Vector3::new(0.0, 0.0, 9.8);
        let w = Vector3::new(0.0, 0.1, 0.3);
        let fp = f + w.cross(&w.cross(&r));
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        let lp = LowPass::new(lpf());
        let me = Mechanical::new(r).unwrap();
        let ml = MechanicalLowPass::new(r, lpf()).unwrap();

        let mut s = lp.init();
        let good = lp.step(&mut s, &fp, &w);
        for (a, b) in [(&nan, &w), (&fp, &nan)] {
            let o = lp.step(&mut s, a, b);
            assert!(o.skipped);
            assert_eq!(o.force, good.force);
        }
        assert_eq!(s.skipped(), 2);
        assert!(!lp.step(&mut s, &fp, &w).skipped);

        let mut s = me.init();
        let good = me.step(&mut s, &fp, &w);
        for (a, b) in [(&nan, &w), (&fp, &nan)] {
            let o = me.step(&mut s, a, b);
            assert!(o.skipped);
            assert_eq!(o.force, good.force);
        }
        assert_eq!(s.skipped(), 2);

        let mut s = ml.init();
        let good = ml.step(&mut s, &fp, &w);
        for (a, b) in [(&nan, &w), (&fp, &nan)] {
            let o = ml.step(&mut s, a, b);
            assert!(o.skipped);
            assert_eq!(o.force, good.force);
        }
        assert_eq!(s.skipped(), 2);
        let o = ml.step(&mut s, &fp, &w);
        assert!(!o.skipped && o.force.iter().all(|c| c.is_finite()));
    }

    #[test]
    fn lever_arm_must_be_finite() {
        let bad = Vector3::new(0.0, f64::INFINITY, 0.0);
        assert_eq!(
            Mechanical::new(bad),
            Err(StrategyError::NonFinite { field: "lever_arm" })
        );
        assert_eq!(
            MechanicalLowPass::new(bad, lpf()),
            Err(StrategyError::NonFinite { field: "lever_arm" })
        );
    }
}
