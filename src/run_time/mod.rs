//! The run time: what runs in firmware, sample by sample — `no_std`, allocation-free and
//! infallible once validated, in `f32` or `f64` (the heap-backed estimators with `std`).

pub mod centripetal;
pub mod compensate;
pub mod correction;
pub mod filter;
pub mod process;
pub mod solve;
pub mod stream;
pub mod tangential;
