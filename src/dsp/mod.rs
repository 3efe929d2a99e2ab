//! Small DSP building blocks shared by the clip loader, the interpolators and the algorithms.

pub(crate) mod fft;
pub(crate) mod filter;
pub(crate) mod limiter;
pub(crate) mod loudness;
pub(crate) mod random;
pub(crate) mod simd;
pub(crate) mod window;
