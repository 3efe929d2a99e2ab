//! Scalar reference kernels.
//!
//! These define the results: every SIMD kernel evaluates exactly these f32 operations,
//! in this order, per output frame. They are also the fallback on CPUs without SIMD
//! support and the tail of every SIMD loop (hence the `k0` start frame).
//!
//! All functions assume the span was bounds-checked by the caller (`Interpolator`), so
//! the indexing here never fails; it stays checked because this is the readable version.

use super::sinc::{self, SincParams, SincTable};
use super::{frac_f32, Interpolation, Slope, Span, FRAC_BITS};

/// Source position offset of frame `k` (fits in `u32` by the caller's contract).
#[inline]
pub(super) fn pos(span: Span, k: usize) -> u32 {
    span.frac.wrapping_add((k as u32).wrapping_mul(span.step))
}

/// Gain of frame `k`.
#[inline]
pub(super) fn gain_at(r: Slope, k: usize) -> f32 {
    r.start + k as f32 * r.step
}

#[inline]
pub(super) fn nearest(src: &[f32], span: Span, p: u32) -> f32 {
    src[span.start + (p >> FRAC_BITS) as usize]
}

#[inline]
pub(super) fn linear(src: &[f32], span: Span, p: u32) -> f32 {
    let i = span.start + (p >> FRAC_BITS) as usize;
    let f = frac_f32(p);
    let x0 = src[i];
    let x1 = src[i + 1];
    x0 + (x1 - x0) * f
}

/// 4-point cubic Hermite with Catmull–Rom tangents, in Horner form.
#[inline]
pub(super) fn cubic(src: &[f32], span: Span, p: u32) -> f32 {
    let i = span.start + (p >> FRAC_BITS) as usize;
    let f = frac_f32(p);
    let xm1 = src[i - 1];
    let x0 = src[i];
    let x1 = src[i + 1];
    let x2 = src[i + 2];
    // c1 = (x1 - xm1) / 2, c3 = 3 (x0 - x1) / 2 + (x2 - xm1) / 2 and
    // c2 = xm1 - 5 x0 / 2 + 2 x1 - x2 / 2 = (xm1 - x0) + (c1 - c3); 17 operations in all.
    let c1 = 0.5 * (x1 - xm1);
    let d = x0 - x1;
    let c3 = d + 0.5 * (d + (x2 - xm1));
    let c2 = (xm1 - x0) + (c1 - c3);
    // Estrin's scheme: a shorter dependency chain than Horner's, for the SIMD kernels.
    let f2 = f * f;
    (c1 * f + x0) + (c3 * f + c2) * f2
}

fn mix_with(span: Span, gain: Slope, out: &mut [f32], k0: usize, s: impl Fn(u32) -> f32) {
    for (k, o) in out.iter_mut().enumerate().skip(k0) {
        *o += s(pos(span, k)) * gain_at(gain, k);
    }
}

fn mix_pan_with(
    span: Span,
    gains: [Slope; 2],
    out_l: &mut [f32],
    out_r: &mut [f32],
    k0: usize,
    s: impl Fn(u32) -> f32,
) {
    for (k, (l, r)) in out_l.iter_mut().zip(out_r.iter_mut()).enumerate().skip(k0) {
        let v = s(pos(span, k));
        *l += v * gain_at(gains[0], k);
        *r += v * gain_at(gains[1], k);
    }
}

/// Reference `mix` over frames `k0..out.len()`.
pub(super) fn mix(
    kind: Interpolation,
    table: &'static SincTable,
    src: &[f32],
    span: Span,
    gain: Slope,
    out: &mut [f32],
    k0: usize,
) {
    match kind {
        Interpolation::Nearest => mix_with(span, gain, out, k0, |p| nearest(src, span, p)),
        Interpolation::Linear => mix_with(span, gain, out, k0, |p| linear(src, span, p)),
        Interpolation::Cubic => mix_with(span, gain, out, k0, |p| cubic(src, span, p)),
        Interpolation::Sinc => {
            let sp = SincParams::new(span.step);
            mix_with(span, gain, out, k0, |p| {
                sinc::sample(table, &sp, src, span, p)
            });
        }
    }
}

/// Reference `mix_pan` over frames `k0..out_l.len()` (`out_r` has the same length).
#[allow(clippy::too_many_arguments)] // mirrors the public signature plus the tier and start frame
pub(super) fn mix_pan(
    kind: Interpolation,
    table: &'static SincTable,
    src: &[f32],
    span: Span,
    gains: [Slope; 2],
    out_l: &mut [f32],
    out_r: &mut [f32],
    k0: usize,
) {
    match kind {
        Interpolation::Nearest => {
            mix_pan_with(span, gains, out_l, out_r, k0, |p| nearest(src, span, p));
        }
        Interpolation::Linear => {
            mix_pan_with(span, gains, out_l, out_r, k0, |p| linear(src, span, p));
        }
        Interpolation::Cubic => {
            mix_pan_with(span, gains, out_l, out_r, k0, |p| cubic(src, span, p));
        }
        Interpolation::Sinc => {
            let sp = SincParams::new(span.step);
            mix_pan_with(span, gains, out_l, out_r, k0, |p| {
                sinc::sample(table, &sp, src, span, p)
            });
        }
    }
}
