//! What the centripetal tests share (`tests/centripetal_*.rs`): the paper's gyro error, the
//! analytic residual norms, filters, strategies built on a stream, inputs.

use leverarm::centripetal::{BuildCentripetal, CentripetalInput};
use leverarm::filter::LowPassSpec;
use leverarm::motion::AngularVibration;
use leverarm::rectification::{low_pass_dc_residual, mechanical_dc_residual};
use leverarm::stream::Stream;
use nalgebra::{RealField, Vector3};

pub const TAU: f64 = std::f64::consts::TAU;

pub fn gyro_error() -> Vector3<f64> {
    Vector3::repeat(0.2f64.to_radians())
}

pub fn analytic_norms(v: &AngularVibration, r: &Vector3<f64>, dw: &Vector3<f64>) -> (f64, f64) {
    let m = v.rate_moments();
    (
        low_pass_dc_residual(&m, r).norm(),
        mechanical_dc_residual(&m, r, dw).norm(),
    )
}

pub fn lpf() -> LowPassSpec {
    LowPassSpec::new(4, 0.5).unwrap()
}

pub fn spec(order: usize, cutoff: f64) -> LowPassSpec {
    LowPassSpec::new(order, cutoff).unwrap()
}

/// The strategy `config` builds for the triad at r = x sampled at `fs`.
pub fn build<T: RealField + Copy, C: BuildCentripetal<T>>(config: &C, fs: f64) -> C::Strategy {
    config
        .build(&Stream::new(to::<T>(&Vector3::x()), fs).unwrap())
        .unwrap()
}

pub fn input<T: RealField + Copy>(f_p: Vector3<T>, omega_gyro: Vector3<T>) -> CentripetalInput<T> {
    CentripetalInput { f_p, omega_gyro }
}

/// Sample rate for a vibration at `hz`: at least 20 samples per period, at least 20 Hz.
pub fn rate_for(hz: f64) -> f64 {
    (20.0 * hz).max(20.0)
}

/// `f64` → `T`, componentwise.
pub fn to<T: RealField + Copy>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(|x| nalgebra::convert::<f64, T>(x))
}
