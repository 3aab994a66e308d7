//! The firmware image of a fixed-size estimator: what loads, and every way a wrong or damaged
//! image is refused with an error that says what does not match.

use leverarm::Error;
use leverarm::array::{config1, config2};
use leverarm::design::{AccelNoise, Design};
use leverarm::nalgebra::{SMatrix, Vector3};
use leverarm::solve::{FixedEstimator, ImageError, Mode, ScalarType};

fn config2_f32() -> FixedEstimator<f32, 6> {
    let design = Design::gyro_aided(&config2(0.05).unwrap(), &AccelNoise::Uniform(1e-3)).unwrap();
    design.estimator().cast::<f32>().to_fixed().unwrap()
}

#[test]
fn an_image_loads_back_bit_for_bit() {
    let fixed = config2_f32();
    let image = fixed.to_image();
    assert_eq!(image.len(), FixedEstimator::<f32, 6>::IMAGE_LEN);
    assert_eq!(&image[..4], b"LVAE");
    assert_eq!(FixedEstimator::<f32, 6>::from_image(&image).unwrap(), fixed);
    // gyro-free and f64 too
    let free = Design::gyro_free(&config1(0.05).unwrap(), &AccelNoise::Uniform(1e-3)).unwrap();
    let free: FixedEstimator<f64, 6> = free.estimator().to_fixed().unwrap();
    let loaded = FixedEstimator::<f64, 6>::from_image(&free.to_image()).unwrap();
    assert_eq!((loaded, loaded.mode()), (free, Mode::GyroFree));
    // writing into a buffer that is too short is refused, naming it
    let mut short = [0u8; 100];
    assert_eq!(
        fixed.write_image(&mut short).unwrap_err().field,
        "image buffer"
    );
}

#[test]
fn a_wrong_sensor_count_scalar_or_version_is_named() {
    let image = config2_f32().to_image();
    let e = FixedEstimator::<f32, 7>::from_image(&image).unwrap_err();
    assert_eq!(
        e,
        ImageError::SensorCount {
            expected: 7,
            found: 6
        }
    );
    assert_eq!(
        e.to_string(),
        "estimator image: 6 sensors, the estimator loads 7"
    );
    let e = FixedEstimator::<f64, 6>::from_image(&image).unwrap_err();
    assert_eq!(
        e,
        ImageError::ScalarType {
            expected: ScalarType::F64,
            found: 1
        }
    );
    assert_eq!(
        e.to_string(),
        "estimator image: scalar type f32, the estimator loads f64"
    );
    let mut newer = image.clone();
    newer[4] = 2;
    let e = FixedEstimator::<f32, 6>::from_image(&newer).unwrap_err();
    assert_eq!(
        e,
        ImageError::Version {
            expected: 1,
            found: 2
        }
    );
    assert_eq!(
        e.to_string(),
        "estimator image: format version 2, this build reads version 1"
    );
    // through the umbrella error, as a boot function returns it
    let boot =
        |b: &[u8]| -> Result<FixedEstimator<f32, 7>, Error> { Ok(FixedEstimator::from_image(b)?) };
    assert!(matches!(
        boot(&image),
        Err(Error::Image(ImageError::SensorCount { .. }))
    ));
}

/// A small image (one sensor, gyro-aided, f32: 184 bytes) and every corruption of it.
fn small() -> (FixedEstimator<f32, 1>, Vec<u8>) {
    let k = SMatrix::<f32, 3, 1>::new(1.5, -2.0, 0.25);
    let f = SMatrix::<f32, 3, 1>::new(0.5, 1.0, -3.0);
    let c = SMatrix::<f32, 3, 6>::from_fn(|r, c| (r as f32 - c as f32) * 0.125);
    let e = FixedEstimator::from_gains(Mode::GyroAided, k, Some(f), c, c * 2.0).unwrap();
    let image = e.to_image();
    (e, image)
}

#[test]
fn every_single_byte_change_is_refused() {
    let (e, image) = small();
    assert_eq!(image.len(), 184);
    assert_eq!(FixedEstimator::<f32, 1>::from_image(&image).unwrap(), e);
    let mut refused = 0;
    for at in 0..image.len() {
        for x in 1..=255u8 {
            let mut bad = image.clone();
            bad[at] ^= x;
            let err = FixedEstimator::<f32, 1>::from_image(&bad).expect_err("a changed byte loads");
            // a change in the header is named as the field it hits, anywhere else the checksum
            let expected_kind = match at {
                0..=3 => matches!(err, ImageError::Magic { .. }),
                4..=5 => matches!(err, ImageError::Version { .. }),
                6 => matches!(err, ImageError::ScalarType { .. }),
                8..=11 => matches!(err, ImageError::SensorCount { .. }),
                _ => matches!(err, ImageError::Checksum { .. }),
            };
            assert!(expected_kind, "byte {at} ^ {x:#04x}: {err}");
            refused += 1;
        }
    }
    assert_eq!(refused, 184 * 255);
}

#[test]
fn every_truncation_and_padding_is_refused() {
    let (_, image) = small();
    for len in 0..image.len() {
        let err = FixedEstimator::<f32, 1>::from_image(&image[..len]).unwrap_err();
        let expected = if len < 12 { 12 } else { image.len() };
        assert_eq!(err, ImageError::Length { expected, got: len }, "{len}");
    }
    let mut padded = image.clone();
    padded.push(0);
    assert!(matches!(
        FixedEstimator::<f32, 1>::from_image(&padded),
        Err(ImageError::Length { got: 185, .. })
    ));
}

/// Re-seal an image after changing its bytes (what a writer with bad gains would produce).
fn reseal(image: &mut [u8]) {
    let n = image.len() - 4;
    let crc = crc32(&image[..n]);
    image[n..].copy_from_slice(&crc.to_le_bytes());
}

/// CRC-32 (IEEE), bit by bit: the test's own reference, not the crate's.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

#[test]
fn gains_that_are_not_finite_or_could_overflow_are_refused() {
    let (_, image) = small();
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    // the first ω̇ gain set to NaN, then to 1e30, each with a valid checksum
    for (value, overflow) in [(f32::NAN, false), (1e30f32, true)] {
        let mut bad = image.clone();
        bad[12..16].copy_from_slice(&value.to_le_bytes());
        reseal(&mut bad);
        let err = FixedEstimator::<f32, 1>::from_image(&bad).unwrap_err();
        if overflow {
            // 1e30 × the widest force bound 1e12 is beyond f32
            assert!(
                matches!(err, ImageError::Overflow { bound } if bound >= 1e42),
                "{err}"
            );
        } else {
            assert!(matches!(err, ImageError::Gains(_)), "{err}");
            assert!(err.to_string().contains("wdot_gain"), "{err}");
        }
    }
    // the same 1e30 in f64 loads: the f64 range holds every output
    let k = SMatrix::<f64, 3, 1>::new(1e30, 0.0, 0.0);
    let e = FixedEstimator::from_gains(Mode::GyroFree, k, None, SMatrix::zeros(), SMatrix::zeros())
        .unwrap();
    assert!(FixedEstimator::<f64, 1>::from_image(&e.to_image()).is_ok());
    // and an ordinary image gives finite outputs at the widest bounds
    let (e, _) = small();
    let est = e.estimate(&[1e12], &Vector3::repeat(1e6));
    assert!(est.angular_acceleration.iter().all(|v| v.is_finite()));
}
