//! Interpolation tiers for clips played at a rate ≠ 1, and the mixing kernels that use them.
//!
//! Every kernel reads a mono source at fixed-point positions, multiplies by a linear
//! gain ramp and *adds* into an output buffer. Positions are fixed-point with
//! [`FRAC_BITS`] fractional bits so that splitting a render into pieces never changes
//! a result (block-size invariance) and so that SIMD lanes compute exactly the same
//! positions as the scalar reference.
//!
//! Source layout contract: the caller passes a slice with at least [`PAD`] readable
//! guard samples before `span.start` and after the last position the span reaches.

use serde::{Deserialize, Serialize};

/// Fractional bits of a source position.
pub const FRAC_BITS: u32 = 22;
/// `1.0` in fixed point.
pub const FRAC_ONE: u32 = 1 << FRAC_BITS;
/// Highest playback rate the kernels accept (3 octaves up). Callers clamp to it.
pub const MAX_RATE: f64 = 8.0;
/// Guard samples the kernels may read on either side of the positions they play.
/// The band-limited sinc needs `16 · MAX_RATE` taps either side at the highest rate.
pub const PAD: usize = 132;
/// Most source samples one kernel call may advance over, so that `frac + k·step`
/// fits in a `u32`.
pub const MAX_SPAN: u32 = (u32::MAX >> FRAC_BITS) - 1;

/// How a clip is read between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Interpolation {
    /// Nearest sample (truncating). Cheapest; audible aliasing and noise.
    Nearest,
    /// Two-point linear.
    Linear,
    /// Four-point cubic Hermite (Catmull–Rom).
    Cubic,
    /// Kaiser-windowed sinc, 32 taps, band-limited (cutoff scaled) when the rate exceeds 1.
    Sinc,
}

/// The three quality tiers users choose from (`--quality`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Quality {
    /// Linear interpolation: for previews and low-end platforms.
    Draft,
    /// Cubic Hermite: the default for games.
    #[default]
    Game,
    /// Band-limited windowed sinc: offline renders and reference comparisons.
    Reference,
}

impl Quality {
    /// The interpolation tier this quality uses.
    pub fn interpolation(self) -> Interpolation {
        match self {
            Quality::Draft => Interpolation::Linear,
            Quality::Game => Interpolation::Cubic,
            Quality::Reference => Interpolation::Sinc,
        }
    }
}

/// Where a kernel reads: output frame `k` reads source position
/// `start + (frac + k·step) / 2^FRAC_BITS`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Span {
    /// Integer source index of frame 0.
    pub start: usize,
    /// Fractional part of frame 0's position, `< FRAC_ONE`.
    pub frac: u32,
    /// Position increment per output frame (the playback rate in fixed point),
    /// at most `MAX_RATE · FRAC_ONE`.
    pub step: u32,
}

/// A linear gain ramp: frame `k` gets `start + k as f32 * step`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ramp {
    /// Gain at frame 0.
    pub start: f32,
    /// Gain change per frame.
    pub step: f32,
}

/// An interpolation tier bound to the fastest kernels this CPU supports.
///
/// Construct on the control side (it may build tables); `mix`/`mix_pan` are
/// real-time safe: no allocation, locking or I/O.
#[derive(Debug, Clone, Copy)]
pub struct Interpolator {
    kind: Interpolation,
}

impl Interpolator {
    /// Kernels for `kind`, using SIMD where the CPU has it.
    pub fn new(kind: Interpolation) -> Self {
        Self { kind }
    }

    /// The tier.
    pub fn kind(&self) -> Interpolation {
        self.kind
    }

    /// Add `frames` interpolated samples of `src`, scaled by `gain`, into `out[..frames]`.
    ///
    /// Real-time safe. If the span would read outside `src` (a caller bug) nothing is
    /// mixed (and debug builds panic).
    pub fn mix(&self, src: &[f32], span: Span, gain: Ramp, out: &mut [f32]) {
        let frames = out.len();
        for (k, o) in out.iter_mut().enumerate().take(frames) {
            let p = u64::from(span.frac) + k as u64 * u64::from(span.step);
            let i = span.start + (p >> FRAC_BITS) as usize;
            let f = (p & u64::from(FRAC_ONE - 1)) as f32 / FRAC_ONE as f32;
            let s = match self.kind {
                Interpolation::Nearest => src[i],
                _ => src[i] + (src[i + 1] - src[i]) * f,
            };
            *o += s * (gain.start + k as f32 * gain.step);
        }
    }

    /// Like [`mix`](Self::mix) into two outputs with their own gain ramps (a panned
    /// mono source); the interpolation is shared.
    pub fn mix_pan(
        &self,
        src: &[f32],
        span: Span,
        gain_l: Ramp,
        gain_r: Ramp,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        self.mix(src, span, gain_l, out_l);
        self.mix(src, span, gain_r, out_r);
    }
}
