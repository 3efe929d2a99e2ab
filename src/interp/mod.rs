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
//!
//! Kernels: a scalar reference for every tier, plus AVX2 (8 lanes) and AVX-512F
//! (16 lanes) versions picked at construction by runtime feature detection. The SIMD
//! versions are bit-identical to the reference (same f32 operations in the same order,
//! fused multiply-adds exactly where the reference uses `mul_add`), so a render never
//! depends on the CPU. See `bench_interp` in `tools/` for
//! quality and speed figures.
//!
//! ```
//! use animaudio::interp::{Interpolation, Interpolator, Slope, Span, FRAC_ONE, PAD};
//!
//! // A clip with guard samples on both sides.
//! let mut src = vec![0.0f32; PAD + 1000 + PAD];
//! for (n, s) in src[PAD..PAD + 1000].iter_mut().enumerate() {
//!     *s = (n as f32 * 0.05).sin();
//! }
//! let cubic = Interpolator::new(Interpolation::Cubic); // control side
//!
//! // Audio side: 64 frames at 1.5x speed, fading in, panned left.
//! let span = Span { start: PAD, frac: 0, step: FRAC_ONE / 2 * 3 };
//! let (mut left, mut right) = ([0.0f32; 64], [0.0f32; 64]);
//! let fade = |g: f32| Slope { start: 0.0, step: g / 64.0 };
//! cubic.mix_pan(&src, span, fade(0.8), fade(0.2), &mut left, &mut right);
//! assert!(left[63].abs() > right[63].abs());
//! ```

use serde::{Deserialize, Serialize};

mod scalar;
mod sinc;
#[cfg(test)]
mod tests;
#[cfg(target_arch = "x86_64")]
mod x86;

use crate::dsp::simd::Isa;
use sinc::{SincParams, SincTable};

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
    /// Kaiser-windowed sinc, 32 taps, band-limited (cutoff scaled, per eighth-octave rate
    /// band) when the rate exceeds 1.
    Sinc,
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

/// A gain moving linearly across one kernel call: frame `k` gets
/// `start + k as f32 * step` (the stateful ramp is [`crate::engine`]'s `Ramp`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slope {
    /// Gain at frame 0.
    pub start: f32,
    /// Gain change per frame.
    pub step: f32,
}

/// Frames of one [`Interpolator::mix_pan_many`] call: one control period.
pub const MANY_FRAMES: usize = 64;

/// One mono voice of an [`Interpolator::mix_pan_many`] call: where it reads and its two
/// gain ramps, as the arguments of [`Interpolator::mix_pan`].
#[derive(Debug, Clone, Copy)]
pub struct PanVoice<'a> {
    /// The voice's source, with guard samples (see the module documentation).
    pub src: &'a [f32],
    /// Where it reads.
    pub span: Span,
    /// Left and right gain ramps.
    pub gains: [Slope; 2],
}

impl PanVoice<'_> {
    /// A voice that reads nothing: fills a fixed-size batch's unused places.
    pub const SILENT: PanVoice<'static> = PanVoice {
        src: &[],
        span: Span {
            start: 0,
            frac: 0,
            step: 0,
        },
        gains: [Slope {
            start: 0.0,
            step: 0.0,
        }; 2],
    };
}

/// Fraction of a fixed-point position as f32 in `[0, 1)`; exact (22-bit integer times a
/// power of two), so every kernel derives the same value.
#[inline]
fn frac_f32(p: u32) -> f32 {
    (p & (FRAC_ONE - 1)) as f32 * (1.0 / FRAC_ONE as f32)
}

/// An interpolation tier bound to the fastest kernels this CPU supports.
///
/// Construct on the control side (it may build tables); `mix`/`mix_pan` are
/// real-time safe: no allocation, locking or I/O.
///
/// Every kernel family (scalar, AVX2, AVX-512) gives bit-identical output, so a render
/// does not depend on the CPU it runs on.
#[derive(Debug, Clone, Copy)]
pub struct Interpolator {
    kind: Interpolation,
    isa: Isa,
    /// The sinc kernel table, shared process-wide (built once, on first construction).
    table: &'static SincTable,
}

impl Interpolator {
    /// Kernels for `kind`, using SIMD where the CPU has it.
    ///
    /// Detects CPU features and, on first use, builds the sinc table (allocates; the
    /// sinc tier's first construction adds its rate bands, ≈ 5 MB): call it on the
    /// control side, not on the audio thread.
    pub fn new(kind: Interpolation) -> Self {
        Self::with_isa(kind, Isa::detect())
    }

    /// Kernels for `kind` on the family `isa`; builds what the tier's kernels read.
    fn with_isa(kind: Interpolation, isa: Isa) -> Self {
        let table = SincTable::get();
        if kind == Interpolation::Sinc {
            // The rate bands, so that the audio thread only reads them.
            table.bands();
        }
        Self { kind, isa, table }
    }

    /// The scalar reference kernels for `kind`, whatever the CPU. Their results are
    /// bit-identical to [`new`](Self::new)'s; this exists for tests and benchmarks.
    pub fn reference(kind: Interpolation) -> Self {
        Self::with_isa(kind, Isa::Scalar)
    }

    /// Kernels for `kind` from a named family — `"scalar"` (the reference), `"avx2"` or
    /// `"avx512f"` (AVX-512F for nearest, linear and cubic; AVX2 for sinc) — or `None` if
    /// this CPU or build lacks it. All families give bit-identical output; this exists
    /// so benchmarks and tests can compare them. Prefer [`new`](Self::new).
    pub fn with_backend(kind: Interpolation, backend: &str) -> Option<Self> {
        Some(Self::with_isa(kind, Isa::from_name(backend)?))
    }

    /// The tier.
    pub fn kind(&self) -> Interpolation {
        self.kind
    }

    /// Name of the kernel family this interpolator runs for its tier: `"scalar"`,
    /// `"avx2"` or `"avx512f"`.
    pub fn backend(&self) -> &'static str {
        match self.isa {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 if self.kind == Interpolation::Sinc => Isa::Avx2.name(),
            isa => isa.name(),
        }
    }

    /// Source samples the tier reads before and after a position's integer part
    /// (an encoded clip decodes exactly this window around a span).
    pub(crate) fn reach(&self, step: u32) -> (usize, usize) {
        match self.kind {
            Interpolation::Nearest => (0, 0),
            Interpolation::Linear => (0, 1),
            Interpolation::Cubic => (1, 2),
            Interpolation::Sinc => {
                let h = SincParams::new(step).half as usize;
                (h - 1, h)
            }
        }
    }

    /// `true` if `frames` frames of `span` stay inside `src` (with the tier's neighbours)
    /// and the positions fit in `u32`. Once per call, O(1).
    fn in_range(&self, src: &[f32], span: Span, frames: usize) -> bool {
        let last = u64::from(span.frac) + (frames as u64 - 1) * u64::from(span.step);
        if last > u64::from(u32::MAX) {
            return false;
        }
        let (before, after) = self.reach(span.step);
        span.start >= before
            && span
                .start
                .checked_add((last >> FRAC_BITS) as usize + after)
                .is_some_and(|end| end < src.len())
    }

    /// The kernel family for a call of `frames` frames: the SIMD kernels count frames in
    /// f32, exact only below 2^24, so longer calls (only possible at step 0) use the
    /// reference.
    fn simd_isa(&self, frames: usize) -> Isa {
        if frames >= 1 << 24 {
            Isa::Scalar
        } else {
            self.isa
        }
    }

    /// Add `frames` interpolated samples of `src`, scaled by `gain`, into `out[..frames]`.
    ///
    /// Real-time safe. If the span would read outside `src` (a caller bug) nothing is
    /// mixed (and debug builds panic).
    pub fn mix(&self, src: &[f32], span: Span, gain: Slope, out: &mut [f32]) {
        let frames = out.len();
        if frames == 0 {
            return;
        }
        if !self.in_range(src, span, frames) {
            debug_assert!(
                false,
                "interp::mix: span {span:?} x {frames} frames reads outside a source of {} samples",
                src.len()
            );
            return;
        }
        let done = match self.simd_isa(frames) {
            Isa::Scalar => 0,
            #[cfg(target_arch = "x86_64")]
            isa => {
                // SAFETY: `isa` is only ever a family this CPU runs (`Isa::detect`,
                // `Isa::from_name`); `in_range` checked every index the tier reads.
                unsafe { x86::mix(isa, self.kind, self.table, src, span, gain, out) }
            }
        };
        if done < frames {
            scalar::mix(self.kind, self.table, src, span, gain, out, done);
        }
    }

    /// Mix several panned mono voices into one period of stereo output: the same
    /// result, bit for bit, as [`mix_pan`](Self::mix_pan) on each voice in order, in
    /// less time — the SIMD kernels carry the outputs from voice to voice in their own
    /// accumulators (a stack array on AVX2, which has too few registers for a whole
    /// period), so a voice costs its interpolation only, not a call and a pass over the
    /// caller's outputs.
    /// Real-time safe; a voice whose span reads outside its source is skipped (and
    /// debug builds panic), as in `mix_pan`.
    pub fn mix_pan_many(
        &self,
        voices: &[PanVoice<'_>],
        out_l: &mut [f32; MANY_FRAMES],
        out_r: &mut [f32; MANY_FRAMES],
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            let ok = |v: &PanVoice<'_>| {
                let fits = self.in_range(v.src, v.span, MANY_FRAMES);
                debug_assert!(
                    fits,
                    "interp::mix_pan_many: span {:?} x {MANY_FRAMES} frames reads outside a source of {} samples",
                    v.span,
                    v.src.len()
                );
                fits
            };
            // SAFETY: `self.isa` is a family this CPU runs; `ok` bounds-checks every
            // voice before the kernels read it.
            if unsafe { x86::mix_pan_many(self.isa, self.kind, voices, &ok, out_l, out_r) } {
                return;
            }
        }
        for v in voices {
            let [gl, gr] = v.gains;
            self.mix_pan(v.src, v.span, gl, gr, out_l, out_r);
        }
    }

    /// Like [`mix`](Self::mix) into two outputs with their own gain ramps (a panned
    /// mono source); the interpolation is shared.
    pub fn mix_pan(
        &self,
        src: &[f32],
        span: Span,
        gain_l: Slope,
        gain_r: Slope,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        debug_assert_eq!(
            out_l.len(),
            out_r.len(),
            "interp::mix_pan: output lengths differ"
        );
        let frames = out_l.len().min(out_r.len());
        let (out_l, out_r) = (&mut out_l[..frames], &mut out_r[..frames]);
        if frames == 0 {
            return;
        }
        if !self.in_range(src, span, frames) {
            debug_assert!(false, "interp::mix_pan: span {span:?} x {frames} frames reads outside a source of {} samples", src.len());
            return;
        }
        let gains = [gain_l, gain_r];
        let done = match self.simd_isa(frames) {
            Isa::Scalar => 0,
            #[cfg(target_arch = "x86_64")]
            isa => {
                // SAFETY: as in `mix`.
                unsafe { x86::mix_pan(isa, self.kind, self.table, src, span, &gains, out_l, out_r) }
            }
        };
        if done < frames {
            scalar::mix_pan(self.kind, self.table, src, span, gains, out_l, out_r, done);
        }
    }
}
