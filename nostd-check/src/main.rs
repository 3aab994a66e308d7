//! leverarm's run-time core without `std` (see `Cargo.toml`): a compensator step with the
//! frequency-threshold strategy and a fixed-size estimator loaded with postcard, in `f32`,
//! checked against the physics. Exit code 0 on success, the number of the failed check
//! otherwise.
#![no_std]
#![no_main]

use leverarm::array::Accelerometer;
use leverarm::centripetal::{CentripetalMode, FrequencyThresholdConfig};
use leverarm::compensate::{CompensatorSample, LeverArmCompensator, SampleStatus};
use leverarm::filter::LowPassSpec;
use leverarm::kinematics::{BodyAxes, transfer_to_point};
use leverarm::model::readings_into;
use leverarm::prelude::*;
use leverarm::solve::{FixedEstimator, Mode};
use leverarm::stream::Stream;
use leverarm::tangential::ArraySolved;
use nalgebra::{SMatrix, Vector3};

/// The paper's configuration 1 with l = 5 cm, built without a heap: a fixed array of sensors
/// is an `AccelArray`.
fn config1() -> [Accelerometer; 6] {
    let l = 0.05;
    let p = [
        [0.0, 0.0, -l],
        [0.0, -l, 0.0],
        [-l, 0.0, 0.0],
        [l, 0.0, 0.0],
        [0.0, l, 0.0],
        [0.0, 0.0, l],
    ];
    let u = [
        [1.0, 1.0, 0.0],
        [1.0, 0.0, 1.0],
        [0.0, 1.0, 1.0],
        [0.0, -1.0, 1.0],
        [-1.0, 0.0, 1.0],
        [-1.0, 1.0, 0.0],
    ];
    core::array::from_fn(|i| {
        Accelerometer::new(Vector3::from(p[i]), Vector3::from(u[i])).unwrap_or_else(|_| fail(10))
    })
}

/// The gains of eq. 24 as a fixed-size estimator, through a postcard round trip and through
/// its firmware image (what a firmware does with the bytes a desktop design wrote); a
/// corrupted image is refused.
fn estimator() -> FixedEstimator<f32, 6> {
    let k = core::f32::consts::SQRT_2 / (4.0 * 0.05);
    // rows of eq. 24: ω̇x = k(A1 + A5 − A2 − A6), ω̇y = k(A3 − A1 − A4 − A6), ω̇z = k(A2 + A5 − A3 − A4)
    let gain = SMatrix::<f32, 3, 6>::from_row_slice(&[
        k, -k, 0.0, 0.0, k, -k, //
        -k, 0.0, k, -k, 0.0, -k, //
        0.0, k, -k, -k, k, 0.0,
    ]);
    let z = SMatrix::<f32, 3, 6>::zeros();
    let est =
        FixedEstimator::from_gains(Mode::GyroFree, gain, None, z, z).unwrap_or_else(|_| fail(20));
    let mut buf = [0u8; 512];
    let bytes = postcard::to_slice(&est, &mut buf).unwrap_or_else(|_| fail(21));
    let back: FixedEstimator<f32, 6> = postcard::from_bytes(bytes).unwrap_or_else(|_| fail(22));
    if back != est {
        fail(23);
    }
    // the firmware image: header, gains, CRC-32, written and checked without an allocator
    let mut image = [0u8; FixedEstimator::<f32, 6>::IMAGE_LEN];
    back.write_image(&mut image).unwrap_or_else(|_| fail(24));
    let loaded = FixedEstimator::<f32, 6>::from_image(&image).unwrap_or_else(|_| fail(25));
    image[20] ^= 1;
    if loaded != est || FixedEstimator::<f32, 6>::from_image(&image).is_ok() {
        fail(26);
    }
    loaded
}

fn run() {
    let sensors = config1();
    let r = Vector3::new(1.0f32, 0.0, 0.0);
    let stream = Stream::new(r, 100.0).unwrap_or_else(|_| fail(30));
    let low_pass = LowPassSpec::new(2, 0.5).unwrap_or_else(|_| fail(31));
    let comp = LeverArmCompensator::new(
        stream,
        FrequencyThresholdConfig::from_degrees(low_pass, 0.2),
        ArraySolved::new(estimator()),
    )
    .unwrap_or_else(|_| fail(33));
    let mut state = comp.init();

    // a spinning, accelerating body: the readings of the array (f64 forward model, cast) and
    // of the triad at r
    let (f, w, wd) = (
        Vector3::new(0.0, 0.0, 9.80665f64),
        Vector3::new(0.3, -0.2, 0.5),
        Vector3::new(1.0, -2.0, 0.5),
    );
    let mut a = [0.0f64; 6];
    readings_into(&sensors[..], &f, &w, &wd, &mut a);
    let a32 = a.map(|x| x as f32);
    let triad = transfer_to_point(&f, &w, &wd, &r.cast()).cast::<f32>();
    let sample = CompensatorSample::new(w.cast::<f32>(), triad, &a32);

    let first = comp.settle_and_step(&mut state, sample);
    if first.status != SampleStatus::Valid {
        fail(40);
    }
    // the estimator apply: ω̇ from the array to f32 accuracy
    let wd_est = first.angular_acceleration.unwrap_or_else(|| fail(41));
    if (wd_est - wd.cast::<f32>()).norm() > 1e-3 {
        fail(42);
    }
    // in mechanical + low-pass mode the compensated force is the reference-point force,
    // level; in low-pass mode it keeps the centripetal term (paper §2.1)
    for _ in 0..100 {
        let out = comp.step(&mut state, sample);
        if !out.force.iter().all(|x| x.is_finite()) {
            fail(43);
        }
        if out.mode == CentripetalMode::MechanicalLowPass {
            if (out.force - f.cast::<f32>()).norm() > 1e-3 {
                fail(44);
            }
            let level = out.level(BodyAxes::RightForwardUp);
            if level.roll.abs() > 1e-4 || level.pitch.abs() > 1e-4 {
                fail(45);
            }
        }
    }
    // a NaN is dropped, not absorbed
    let bad = CompensatorSample::new(Vector3::new(f32::NAN, 0.0, 0.0), triad, &a32);
    if !comp.step(&mut state, bad).is_dropped() {
        fail(46);
    }
}

// The host's C library: start-up code (`_start` calls `main`), `exit`, and `memcpy`/`memset`,
// which `core` expects from the platform. A firmware target gets these from its runtime
// crate (e.g. cortex-m-rt) instead.
#[link(name = "c")]
unsafe extern "C" {
    fn exit(code: i32) -> !;
}

/// Exit with `code` (the check that failed).
fn fail(code: i32) -> ! {
    // SAFETY: the C library's `exit` takes any status and does not return.
    unsafe { exit(code) }
}

/// The host's precompiled `core` was built for unwinding and names this symbol even though
/// this binary aborts on panic (`panic = "abort"`); it is never called. (A real `no_std`
/// target's `core` does not need it.)
#[unsafe(no_mangle)]
pub extern "C" fn rust_eh_personality() {}

/// The C entry point (the host's start-up code calls it).
#[unsafe(no_mangle)]
pub extern "C" fn main(_argc: i32, _argv: *const *const u8) -> i32 {
    run();
    0
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    fail(101)
}
