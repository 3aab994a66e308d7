//! The firmware image of a [`FixedEstimator`]: the bytes a desktop design writes and a device
//! loads, with a header that says what they are and a checksum that says they are intact.
//!
//! ```text
//! offset  size          field
//! 0       4             magic, the bytes "LVAE"
//! 4       2             format version, u16 little-endian (IMAGE_VERSION)
//! 6       1             scalar type: 1 = f32, 2 = f64 (ScalarType)
//! 7       1             mode: 0 = gyro-free, 1 = gyro-aided
//! 8       4             sensor count N, u32 little-endian
//! 12      (6N + 36) s   payload, s = 4 (f32) or 8 (f64) bytes per scalar, little-endian:
//!                       the ω̇ gain K (3×N, column by column), the force gain (3×N, zero
//!                       gyro-free), the centripetal gains −K C and −K_f C (3×6 each)
//! end − 4 4             CRC-32 (IEEE) of every byte before it, u32 little-endian
//! ```
//!
//! [`FixedEstimator::from_image`] refuses, with an [`ImageError`] that names what does not
//! match, an image of another format, version, scalar type or sensor count, one of the wrong
//! length, one whose checksum fails, and gains that are not finite or with which an output
//! could overflow the scalar for some sample inside the widest [`SampleBounds`]
//! ([`MAX_RATE_BOUND`], [`MAX_FORCE_BOUND`]). CRC-32 detects every error burst of up to 32
//! bits, so every single changed byte is refused (`tests/firmware_image.rs` flips each one).
//!
//! [`SampleBounds`]: crate::stream::SampleBounds

use super::Mode;
use super::estimator::{EstimatorError, FixedEstimator};
use crate::error::ShapeError;
use crate::stream::{MAX_FORCE_BOUND, MAX_RATE_BOUND};
use core::fmt;
use nalgebra::{RealField, SMatrix};

/// The first four bytes of every image.
pub const IMAGE_MAGIC: [u8; 4] = *b"LVAE";
/// The format version this crate writes and reads.
pub const IMAGE_VERSION: u16 = 1;
/// Bytes before the payload: magic, version, scalar type, mode, sensor count.
const HEADER_LEN: usize = 12;
/// Bytes of the checksum after the payload.
const CRC_LEN: usize = 4;

/// The scalar type of an image's gains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScalarType {
    /// IEEE 754 binary32, 4 bytes.
    F32,
    /// IEEE 754 binary64, 8 bytes.
    F64,
}

impl ScalarType {
    /// The header byte of the type.
    pub const fn code(self) -> u8 {
        match self {
            ScalarType::F32 => 1,
            ScalarType::F64 => 2,
        }
    }

    /// The type of a header byte, if it names one.
    pub const fn from_code(code: u8) -> Option<Self> {
        match code {
            1 => Some(ScalarType::F32),
            2 => Some(ScalarType::F64),
            _ => None,
        }
    }
}

impl fmt::Display for ScalarType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ScalarType::F32 => "f32",
            ScalarType::F64 => "f64",
        })
    }
}

/// A scalar an image can carry: `f32` or `f64`, little-endian.
pub trait ImageScalar: RealField + Copy + private::Sealed {
    /// Its [`ScalarType`].
    const TYPE: ScalarType;
    /// Bytes per value.
    const BYTES: usize;
    /// The largest finite value, as `f64`.
    const MAX: f64;
    /// Write the value's little-endian bytes to `out` (`BYTES` long).
    fn write_le(self, out: &mut [u8]);
    /// The value of `BYTES` little-endian bytes.
    fn read_le(bytes: &[u8]) -> Self;
    /// The value as `f64` (exact).
    fn to_f64(self) -> f64;
}

mod private {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

impl ImageScalar for f32 {
    const TYPE: ScalarType = ScalarType::F32;
    const BYTES: usize = 4;
    const MAX: f64 = f32::MAX as f64;
    fn write_le(self, out: &mut [u8]) {
        out.copy_from_slice(&self.to_le_bytes());
    }
    fn read_le(bytes: &[u8]) -> Self {
        let mut b = [0; 4];
        b.copy_from_slice(bytes);
        f32::from_le_bytes(b)
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

impl ImageScalar for f64 {
    const TYPE: ScalarType = ScalarType::F64;
    const BYTES: usize = 8;
    const MAX: f64 = f64::MAX;
    fn write_le(self, out: &mut [u8]) {
        out.copy_from_slice(&self.to_le_bytes());
    }
    fn read_le(bytes: &[u8]) -> Self {
        let mut b = [0; 8];
        b.copy_from_slice(bytes);
        f64::from_le_bytes(b)
    }
    fn to_f64(self) -> f64 {
        self
    }
}

/// Why an image does not load as the estimator asked for: each variant names what does not
/// match.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ImageError {
    /// The image is shorter or longer than its header says (a cut or padded image).
    #[error("estimator image: expected {expected} bytes, got {got} (truncated or padded)")]
    Length {
        /// The length the header (or, before a whole header, the header itself) calls for.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// The first bytes are not [`IMAGE_MAGIC`]: not an estimator image.
    #[error("not a leverarm estimator image: the magic bytes are {found:?}, expected \"LVAE\"")]
    Magic {
        /// The first four bytes.
        found: [u8; 4],
    },
    /// The format version is not the one this crate reads.
    #[error("estimator image: format version {found}, this build reads version {expected}")]
    Version {
        /// [`IMAGE_VERSION`].
        expected: u16,
        /// The image's.
        found: u16,
    },
    /// The gains are of another scalar type than the estimator asked for (`found` is the raw
    /// header byte: 1 = f32, 2 = f64, anything else is no type).
    #[error("estimator image: scalar type {}, the estimator loads {expected}", scalar_name(*found))]
    ScalarType {
        /// The scalar of the estimator asked for.
        expected: ScalarType,
        /// The image's header byte.
        found: u8,
    },
    /// The image has another sensor count than the estimator asked for.
    #[error("estimator image: {found} sensors, the estimator loads {expected}")]
    SensorCount {
        /// The estimator's `N`.
        expected: usize,
        /// The image's.
        found: u32,
    },
    /// The mode byte is neither gyro-free (0) nor gyro-aided (1).
    #[error("estimator image: mode byte {found} is neither gyro-free (0) nor gyro-aided (1)")]
    Mode {
        /// The image's mode byte.
        found: u8,
    },
    /// The checksum does not match the bytes: the image was changed after it was written.
    #[error(
        "estimator image: CRC-32 {found:#010x} does not match the bytes' {computed:#010x} (corrupted)"
    )]
    Checksum {
        /// The CRC-32 of the bytes.
        computed: u32,
        /// The CRC-32 stored in the image.
        found: u32,
    },
    /// The gains do not make an estimator (not finite, or non-zero where the mode needs
    /// zero).
    #[error("estimator image: {0}")]
    Gains(#[from] EstimatorError),
    /// With these gains an output could overflow the scalar for a sample inside the widest
    /// sample bounds: `bound` is the largest `|output|` such a sample can give.
    #[error(
        "estimator image: gains so large that an output could reach {bound:e}, beyond the \
         scalar's range for samples within the widest bounds"
    )]
    Overflow {
        /// The bound on an output's magnitude, as `f64`.
        bound: f64,
    },
}

fn scalar_name(code: u8) -> &'static str {
    match ScalarType::from_code(code) {
        Some(ScalarType::F32) => "f32",
        Some(ScalarType::F64) => "f64",
        None => "unknown",
    }
}

/// CRC-32 (IEEE 802.3, the one of zip and PNG) of `bytes`.
fn crc32(bytes: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(bytes);
    h.finalize()
}

/// Bytes of the payload of `n` sensors of `s` bytes a scalar.
const fn payload_len(n: usize, s: usize) -> usize {
    (6 * n + 36) * s
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

impl<T: ImageScalar, const N: usize> FixedEstimator<T, N> {
    /// The length of this estimator's image, bytes: `12 + (6N + 36)·s + 4` with `s` the
    /// scalar's size (304 for six sensors in `f32`).
    pub const IMAGE_LEN: usize = HEADER_LEN + payload_len(N, T::BYTES) + CRC_LEN;

    /// Write the firmware image (module docs) to the start of `out`, returning its length
    /// ([`Self::IMAGE_LEN`]). Allocation-free (`no_std`); with `std`, [`Self::to_image`].
    ///
    /// # Errors
    /// A [`ShapeError`] (`image buffer`) when `out` is shorter than [`Self::IMAGE_LEN`].
    pub fn write_image(&self, out: &mut [u8]) -> Result<usize, ShapeError> {
        let len = Self::IMAGE_LEN;
        if out.len() < len {
            return Err(ShapeError::new("image buffer", len, out.len()));
        }
        let out = &mut out[..len];
        out[..4].copy_from_slice(&IMAGE_MAGIC);
        out[4..6].copy_from_slice(&IMAGE_VERSION.to_le_bytes());
        out[6] = T::TYPE.code();
        out[7] = match self.mode() {
            Mode::GyroFree => 0,
            Mode::GyroAided => 1,
        };
        // N fits in u32: an estimator's gains are in memory, 24 N bytes of them at least
        out[8..12].copy_from_slice(&(N as u32).to_le_bytes());
        let mut at = HEADER_LEN;
        let mut put = |v: T| {
            v.write_le(&mut out[at..at + T::BYTES]);
            at += T::BYTES;
        };
        self.wdot_gain().iter().for_each(|&v| put(v));
        match self.force_gain() {
            Some(f) => f.iter().for_each(|&v| put(v)),
            None => (0..3 * N).for_each(|_| put(T::zero())),
        }
        self.wdot_centripetal_gain().iter().for_each(|&v| put(v));
        self.force_centripetal_gain().iter().for_each(|&v| put(v));
        let crc = crc32(&out[..len - CRC_LEN]);
        out[len - CRC_LEN..].copy_from_slice(&crc.to_le_bytes());
        Ok(len)
    }

    /// The firmware image (module docs) in a vector of its own (feature `std`).
    #[cfg(feature = "std")]
    pub fn to_image(&self) -> std::vec::Vec<u8> {
        let mut out = std::vec![0; Self::IMAGE_LEN];
        // the buffer is exactly IMAGE_LEN long
        let _ = self.write_image(&mut out);
        out
    }

    /// Load an estimator of `N` sensors in `T` from its firmware image (module docs),
    /// checking, in this order, the length of the header, the magic bytes, the format
    /// version, the scalar type, the sensor count, the whole length, the checksum, the mode
    /// and the gains (finite, and no output overflowing `T` for samples inside the widest
    /// sample bounds). Allocation-free (`no_std`).
    ///
    /// # Errors
    /// The [`ImageError`] of the first check that fails.
    pub fn from_image(image: &[u8]) -> Result<Self, ImageError> {
        if image.len() < HEADER_LEN {
            return Err(ImageError::Length {
                expected: HEADER_LEN,
                got: image.len(),
            });
        }
        let magic = [image[0], image[1], image[2], image[3]];
        if magic != IMAGE_MAGIC {
            return Err(ImageError::Magic { found: magic });
        }
        let version = u16_at(image, 4);
        if version != IMAGE_VERSION {
            return Err(ImageError::Version {
                expected: IMAGE_VERSION,
                found: version,
            });
        }
        if image[6] != T::TYPE.code() {
            return Err(ImageError::ScalarType {
                expected: T::TYPE,
                found: image[6],
            });
        }
        let sensors = u32_at(image, 8);
        if usize::try_from(sensors) != Ok(N) {
            return Err(ImageError::SensorCount {
                expected: N,
                found: sensors,
            });
        }
        let len = Self::IMAGE_LEN;
        if image.len() != len {
            return Err(ImageError::Length {
                expected: len,
                got: image.len(),
            });
        }
        let (computed, found) = (crc32(&image[..len - CRC_LEN]), u32_at(image, len - CRC_LEN));
        if computed != found {
            return Err(ImageError::Checksum { computed, found });
        }
        let mode = match image[7] {
            0 => Mode::GyroFree,
            1 => Mode::GyroAided,
            found => return Err(ImageError::Mode { found }),
        };
        let mut at = HEADER_LEN;
        let mut next = || {
            let v = T::read_le(&image[at..at + T::BYTES]);
            at += T::BYTES;
            v
        };
        let wdot = SMatrix::<T, 3, N>::from_fn(|_, _| next());
        let force = SMatrix::<T, 3, N>::from_fn(|_, _| next());
        let wdot_c = SMatrix::<T, 3, 6>::from_fn(|_, _| next());
        let force_c = SMatrix::<T, 3, 6>::from_fn(|_, _| next());
        let estimator = Self::from_gains(
            mode,
            wdot,
            (mode == Mode::GyroAided).then_some(force),
            wdot_c,
            force_c,
        )?;
        let bound = output_bound(&estimator);
        // half the range: the kernel's rounding cannot carry a sum of terms bounded by this
        // beyond the range (the gains are finite, so the bound is a number)
        if bound > T::MAX / 2.0 {
            return Err(ImageError::Overflow { bound });
        }
        Ok(estimator)
    }
}

/// The largest `|output|` (ω̇ or f, any component) the estimator can give for readings of at
/// most [`MAX_FORCE_BOUND`] and rates of at most [`MAX_RATE_BOUND`] per component:
/// `Σ_i |K_ri| F + Σ_j |K_c,rj| 2 Ω²` (each centripetal product is at most `2 Ω²`), in `f64`.
fn output_bound<T: ImageScalar, const N: usize>(e: &FixedEstimator<T, N>) -> f64 {
    let products = 2.0 * MAX_RATE_BOUND * MAX_RATE_BOUND;
    let row = |gain: &dyn Fn(usize, usize) -> f64, cols: usize, r: usize| {
        (0..cols).map(|c| gain(r, c).abs()).sum::<f64>()
    };
    let (k, kc, fc) = (
        e.wdot_gain(),
        e.wdot_centripetal_gain(),
        e.force_centripetal_gain(),
    );
    let force = e.force_gain();
    (0..3)
        .map(|r| {
            let wdot = row(&|r, c| k[(r, c)].to_f64(), N, r) * MAX_FORCE_BOUND
                + row(&|r, c| kc[(r, c)].to_f64(), 6, r) * products;
            let f = match &force {
                Some(f) => {
                    row(&|r, c| f[(r, c)].to_f64(), N, r) * MAX_FORCE_BOUND
                        + row(&|r, c| fc[(r, c)].to_f64(), 6, r) * products
                }
                None => 0.0,
            };
            wdot.max(f)
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_is_the_ieee_one() {
        // the check value of CRC-32/ISO-HDLC, from the catalogue of parametrised CRCs
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn image_length_formula() {
        assert_eq!(FixedEstimator::<f32, 6>::IMAGE_LEN, 304);
        assert_eq!(FixedEstimator::<f64, 1>::IMAGE_LEN, 12 + 42 * 8 + 4);
    }
}
