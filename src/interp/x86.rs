//! AVX2 and AVX-512F kernels.
//!
//! Each kernel evaluates, per lane, exactly the f32 operations of its scalar reference in
//! `scalar.rs` / `sinc.rs` (no FMA, same association), so results are bit-identical to
//! the reference on every CPU. Kernels process whole vectors of frames and return how
//! many frames they did; the caller finishes the tail with the scalar reference.
//!
//! # Safety
//!
//! Every function here requires (a) that the CPU supports the features it enables and
//! (b) that the span was bounds-checked by `Interpolator` against `src`, so that every
//! gathered or loaded index (including the tier's neighbours) lies inside `src`.
//! `base` is always `src.as_ptr().add(span.start)`. (c) fewer than 2^24 frames, so that
//! frame numbers counted in f32 (`k as f32`, stepped by the lane count) stay exact.

use std::arch::x86_64::*;

use super::scalar::gain_at;
use super::sinc::{SincParams, SincTable, TABLE_LAST};
use super::{frac_f32, Ramp, Span, FRAC_BITS, FRAC_ONE};

const FRAC_MASK: i32 = (FRAC_ONE - 1) as i32;
const INV_ONE: f32 = 1.0 / FRAC_ONE as f32;

// ---------------------------------------------------------------------------------------
// AVX2, 8 lanes
// ---------------------------------------------------------------------------------------

#[target_feature(enable = "avx2")]
#[inline]
fn frac8(p: __m256i) -> __m256 {
    let m = _mm256_and_si256(p, _mm256_set1_epi32(FRAC_MASK));
    _mm256_mul_ps(_mm256_cvtepi32_ps(m), _mm256_set1_ps(INV_ONE))
}

// The 8-lane kernels read their samples without gathers when they can:
//
// * rate ≤ 1: the eight positions' integer parts span at most 8 samples, so each of the
//   tier's `N` neighbours comes from one 8-sample load at the first lane's index
//   (shifted by the neighbour's offset) and one `permutevar8x32` by the lanes' offsets;
// * rate ≲ 1.9: two 8-sample loads, two permutes and a blend per neighbour;
// * otherwise (or near the end of the source): gathers.
//
// All three read the same sample values, so the choice never changes a result.

/// Which way the 8-lane kernels fetch samples for a call.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Fetch8 {
    One,
    Two,
    Gather,
}

/// Largest offset, from the first lane's integer index, of the `lanes` positions a block
/// reaches at `step`.
fn max_rel(step: u32, lanes: u64) -> u64 {
    (u64::from(FRAC_ONE) - 1 + (lanes - 1) * u64::from(step)) >> FRAC_BITS
}

fn fetch8(step: u32, taps: u64) -> Fetch8 {
    let rel = max_rel(step, 8);
    if rel < 8 {
        Fetch8::One
    } else if rel + taps - 1 < 16 {
        Fetch8::Two
    } else {
        Fetch8::Gather
    }
}

/// The `N` consecutive neighbours (`i - before .. i - before + N`) of each lane's index.
/// `avail` is the number of readable samples from `base` on.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn taps8<const N: usize>(
    base: *const f32,
    avail: usize,
    before: usize,
    p: __m256i,
    p0: u32,
    fetch: Fetch8,
) -> [__m256; N] {
    let i = _mm256_srli_epi32::<FRAC_BITS_I>(p);
    let i0 = (p0 >> FRAC_BITS) as usize;
    let mut x = [_mm256_setzero_ps(); N];
    let rel = _mm256_sub_epi32(i, _mm256_set1_epi32(i0 as i32));
    if fetch == Fetch8::One && i0 + N + 7 - before <= avail {
        let w = base.add(i0).sub(before);
        for (t, v) in x.iter_mut().enumerate() {
            *v = _mm256_permutevar8x32_ps(_mm256_loadu_ps(w.add(t)), rel);
        }
    } else if fetch == Fetch8::Two && i0 + 16 - before <= avail {
        let w = base.add(i0).sub(before);
        let lo = _mm256_loadu_ps(w);
        let hi = _mm256_loadu_ps(w.add(8));
        let seven = _mm256_set1_epi32(7);
        let mut r = rel;
        for v in x.iter_mut() {
            let from_hi = _mm256_castsi256_ps(_mm256_cmpgt_epi32(r, seven));
            let a = _mm256_permutevar8x32_ps(lo, r);
            let b = _mm256_permutevar8x32_ps(hi, r);
            *v = _mm256_blendv_ps(a, b, from_hi);
            r = _mm256_add_epi32(r, _mm256_set1_epi32(1));
        }
    } else {
        let mut b = base.sub(before);
        for v in x.iter_mut() {
            *v = _mm256_i32gather_ps::<4>(b, i);
            b = b.add(1);
        }
    }
    x
}

#[target_feature(enable = "avx2")]
#[inline]
unsafe fn nearest8(base: *const f32, avail: usize, p: __m256i, p0: u32, fetch: Fetch8) -> __m256 {
    let [x0] = taps8::<1>(base, avail, 0, p, p0, fetch);
    x0
}

#[target_feature(enable = "avx2")]
#[inline]
unsafe fn linear8(base: *const f32, avail: usize, p: __m256i, p0: u32, fetch: Fetch8) -> __m256 {
    let [x0, x1] = taps8::<2>(base, avail, 0, p, p0, fetch);
    _mm256_add_ps(x0, _mm256_mul_ps(_mm256_sub_ps(x1, x0), frac8(p)))
}

#[target_feature(enable = "avx2")]
#[inline]
unsafe fn cubic8(base: *const f32, avail: usize, p: __m256i, p0: u32, fetch: Fetch8) -> __m256 {
    let [xm1, x0, x1, x2] = taps8::<4>(base, avail, 1, p, p0, fetch);
    let f = frac8(p);
    let half = _mm256_set1_ps(0.5);
    let c1 = _mm256_mul_ps(half, _mm256_sub_ps(x1, xm1));
    let d = _mm256_sub_ps(x0, x1);
    let c3 = _mm256_add_ps(
        d,
        _mm256_mul_ps(half, _mm256_add_ps(d, _mm256_sub_ps(x2, xm1))),
    );
    let c2 = _mm256_add_ps(_mm256_sub_ps(xm1, x0), _mm256_sub_ps(c1, c3));
    let h = _mm256_add_ps(_mm256_mul_ps(c3, f), c2);
    let h = _mm256_add_ps(_mm256_mul_ps(h, f), c1);
    _mm256_add_ps(_mm256_mul_ps(h, f), x0)
}

const FRAC_BITS_I: i32 = FRAC_BITS as i32;

/// Generates the AVX2 `mix` / `mix_pan` drivers around an 8-lane sample function.
macro_rules! avx2_drivers {
    ($mix:ident, $pan:ident, $sample:ident, $taps:expr) => {
        #[target_feature(enable = "avx2")]
        pub(super) unsafe fn $mix(
            base: *const f32,
            avail: usize,
            span: Span,
            gain: Ramp,
            out: &mut [f32],
        ) -> usize {
            let n = out.len() / 8 * 8;
            let fetch = fetch8(span.step, $taps);
            let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
            let mut p = _mm256_add_epi32(
                _mm256_set1_epi32(span.frac as i32),
                _mm256_mullo_epi32(lane, _mm256_set1_epi32(span.step as i32)),
            );
            let dp = _mm256_set1_epi32(span.step.wrapping_mul(8) as i32);
            let mut p0 = span.frac;
            let mut kf = _mm256_cvtepi32_ps(lane);
            let eight = _mm256_set1_ps(8.0);
            let (g0, gd) = (_mm256_set1_ps(gain.start), _mm256_set1_ps(gain.step));
            let o = out.as_mut_ptr();
            let mut k = 0;
            while k < n {
                let s = $sample(base, avail, p, p0, fetch);
                let g = _mm256_add_ps(g0, _mm256_mul_ps(kf, gd));
                let acc = _mm256_loadu_ps(o.add(k));
                _mm256_storeu_ps(o.add(k), _mm256_add_ps(acc, _mm256_mul_ps(s, g)));
                p = _mm256_add_epi32(p, dp);
                p0 = p0.wrapping_add(span.step.wrapping_mul(8));
                kf = _mm256_add_ps(kf, eight);
                k += 8;
            }
            n
        }

        #[target_feature(enable = "avx2")]
        pub(super) unsafe fn $pan(
            base: *const f32,
            avail: usize,
            span: Span,
            gains: [Ramp; 2],
            out_l: &mut [f32],
            out_r: &mut [f32],
        ) -> usize {
            let n = out_l.len().min(out_r.len()) / 8 * 8;
            let fetch = fetch8(span.step, $taps);
            let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
            let mut p = _mm256_add_epi32(
                _mm256_set1_epi32(span.frac as i32),
                _mm256_mullo_epi32(lane, _mm256_set1_epi32(span.step as i32)),
            );
            let dp = _mm256_set1_epi32(span.step.wrapping_mul(8) as i32);
            let mut p0 = span.frac;
            let mut kf = _mm256_cvtepi32_ps(lane);
            let eight = _mm256_set1_ps(8.0);
            let (l0, ld) = (
                _mm256_set1_ps(gains[0].start),
                _mm256_set1_ps(gains[0].step),
            );
            let (r0, rd) = (
                _mm256_set1_ps(gains[1].start),
                _mm256_set1_ps(gains[1].step),
            );
            let (ol, or) = (out_l.as_mut_ptr(), out_r.as_mut_ptr());
            let mut k = 0;
            while k < n {
                let s = $sample(base, avail, p, p0, fetch);
                let gl = _mm256_add_ps(l0, _mm256_mul_ps(kf, ld));
                let gr = _mm256_add_ps(r0, _mm256_mul_ps(kf, rd));
                let al = _mm256_loadu_ps(ol.add(k));
                let ar = _mm256_loadu_ps(or.add(k));
                _mm256_storeu_ps(ol.add(k), _mm256_add_ps(al, _mm256_mul_ps(s, gl)));
                _mm256_storeu_ps(or.add(k), _mm256_add_ps(ar, _mm256_mul_ps(s, gr)));
                p = _mm256_add_epi32(p, dp);
                p0 = p0.wrapping_add(span.step.wrapping_mul(8));
                kf = _mm256_add_ps(kf, eight);
                k += 8;
            }
            n
        }
    };
}

avx2_drivers!(nearest_mix_avx2, nearest_pan_avx2, nearest8, 1);
avx2_drivers!(linear_mix_avx2, linear_pan_avx2, linear8, 2);
avx2_drivers!(cubic_mix_avx2, cubic_pan_avx2, cubic8, 4);

/// One sinc output sample, vectorised across taps (8 strided partial sums).
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn sinc1(table: *const f32, sp: &SincParams, base: *const f32, p: u32) -> f32 {
    let half = sp.half as i32;
    let i = (p >> FRAC_BITS) as isize;
    let f = _mm256_set1_ps(frac_f32(p));
    let scale = _mm256_set1_ps(sp.scale);
    let sign = _mm256_set1_ps(-0.0);
    let last = _mm256_set1_epi32(TABLE_LAST as i32);
    let first = base.offset(i + 1 - half as isize);
    let mut j = _mm256_add_epi32(
        _mm256_set1_epi32(1 - half),
        _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
    );
    let eight = _mm256_set1_epi32(8);
    let mut acc = _mm256_setzero_ps();
    for g in 0..(2 * half as usize) / 8 {
        let d = _mm256_sub_ps(_mm256_cvtepi32_ps(j), f);
        let x = _mm256_mul_ps(_mm256_andnot_ps(sign, d), scale);
        let idx = _mm256_min_epi32(_mm256_cvttps_epi32(x), last);
        let t = _mm256_sub_ps(x, _mm256_cvtepi32_ps(idx));
        let a = _mm256_i32gather_ps::<4>(table, idx);
        let b = _mm256_i32gather_ps::<4>(table.add(1), idx);
        let w = _mm256_add_ps(a, _mm256_mul_ps(_mm256_sub_ps(b, a), t));
        let s = _mm256_loadu_ps(first.add(8 * g));
        acc = _mm256_add_ps(acc, _mm256_mul_ps(w, s));
        j = _mm256_add_epi32(j, eight);
    }
    // ((a0+a4) + (a2+a6)) + ((a1+a5) + (a3+a7)), as `sinc::combine8`.
    let s4 = _mm_add_ps(_mm256_castps256_ps128(acc), _mm256_extractf128_ps::<1>(acc));
    let s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
    let s1 = _mm_add_ss(s2, _mm_shuffle_ps::<0b01>(s2, s2));
    _mm_cvtss_f32(s1) * sp.norm
}

/// Sinc `mix`, every frame (no scalar tail needed).
#[target_feature(enable = "avx2")]
pub(super) unsafe fn sinc_mix_avx2(
    table: &SincTable,
    base: *const f32,
    span: Span,
    gain: Ramp,
    out: &mut [f32],
) -> usize {
    let sp = SincParams::new(span.step);
    let t = table.k.as_ptr();
    for (k, o) in out.iter_mut().enumerate() {
        let p = span.frac.wrapping_add((k as u32).wrapping_mul(span.step));
        *o += sinc1(t, &sp, base, p) * gain_at(gain, k);
    }
    out.len()
}

/// Sinc `mix_pan`, every frame.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn sinc_pan_avx2(
    table: &SincTable,
    base: *const f32,
    span: Span,
    gains: [Ramp; 2],
    out_l: &mut [f32],
    out_r: &mut [f32],
) -> usize {
    let sp = SincParams::new(span.step);
    let t = table.k.as_ptr();
    let n = out_l.len().min(out_r.len());
    for (k, (l, r)) in out_l.iter_mut().zip(out_r.iter_mut()).enumerate() {
        let p = span.frac.wrapping_add((k as u32).wrapping_mul(span.step));
        let v = sinc1(t, &sp, base, p);
        *l += v * gain_at(gains[0], k);
        *r += v * gain_at(gains[1], k);
    }
    n
}

// ---------------------------------------------------------------------------------------
// AVX-512F, 16 lanes (nearest, linear, cubic; sinc uses AVX2 on these CPUs)
// ---------------------------------------------------------------------------------------

// The 16-lane kernels read their samples with two-source permutes from a 32-sample window
// loaded at the first lane's index when the block's positions fit in it (rates up to ≈ 1.9
// for cubic, ≈ 2 for nearest and linear), and fall back to gathers otherwise. Both paths
// produce the same sample values, so the choice never changes a result.

/// `true` if 16 consecutive positions at `step`, plus `before + after` neighbours, always
/// fit in a 32-sample window: `(FRAC_ONE - 1 + 15·step) >> FRAC_BITS + before + after < 32`.
fn window_fits(step: u32, before: u64, after: u64) -> bool {
    ((u64::from(FRAC_ONE) - 1 + 15 * u64::from(step)) >> FRAC_BITS) + before + after < 32
}

/// The `N` consecutive neighbours (`i - before .. i - before + N`) of each lane's index.
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn taps16<const N: usize>(
    base: *const f32,
    avail: usize,
    before: usize,
    p: __m512i,
    p0: u32,
    window: bool,
) -> [__m512; N] {
    let i = _mm512_srli_epi32::<FRAC_BITS>(p);
    let i0 = (p0 >> FRAC_BITS) as usize;
    let mut x = [_mm512_setzero_ps(); N];
    if window && i0 + 32 - before <= avail {
        let w = base.add(i0).sub(before);
        let lo = _mm512_loadu_ps(w);
        let hi = _mm512_loadu_ps(w.add(16));
        let mut rel = _mm512_sub_epi32(i, _mm512_set1_epi32(i0 as i32));
        for v in x.iter_mut() {
            *v = _mm512_permutex2var_ps(lo, rel, hi);
            rel = _mm512_add_epi32(rel, _mm512_set1_epi32(1));
        }
    } else {
        let mut b = base.sub(before);
        for v in x.iter_mut() {
            *v = _mm512_i32gather_ps::<4>(i, b);
            b = b.add(1);
        }
    }
    x
}

#[target_feature(enable = "avx512f")]
#[inline]
fn frac16(p: __m512i) -> __m512 {
    let m = _mm512_and_si512(p, _mm512_set1_epi32(FRAC_MASK));
    _mm512_mul_ps(_mm512_cvtepi32_ps(m), _mm512_set1_ps(INV_ONE))
}

#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn nearest16(base: *const f32, avail: usize, p: __m512i, p0: u32, window: bool) -> __m512 {
    let [x0] = taps16::<1>(base, avail, 0, p, p0, window);
    x0
}

#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn linear16(base: *const f32, avail: usize, p: __m512i, p0: u32, window: bool) -> __m512 {
    let [x0, x1] = taps16::<2>(base, avail, 0, p, p0, window);
    _mm512_add_ps(x0, _mm512_mul_ps(_mm512_sub_ps(x1, x0), frac16(p)))
}

#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn cubic16(base: *const f32, avail: usize, p: __m512i, p0: u32, window: bool) -> __m512 {
    let [xm1, x0, x1, x2] = taps16::<4>(base, avail, 1, p, p0, window);
    let f = frac16(p);
    let half = _mm512_set1_ps(0.5);
    let c1 = _mm512_mul_ps(half, _mm512_sub_ps(x1, xm1));
    let d = _mm512_sub_ps(x0, x1);
    let c3 = _mm512_add_ps(
        d,
        _mm512_mul_ps(half, _mm512_add_ps(d, _mm512_sub_ps(x2, xm1))),
    );
    let c2 = _mm512_add_ps(_mm512_sub_ps(xm1, x0), _mm512_sub_ps(c1, c3));
    let h = _mm512_add_ps(_mm512_mul_ps(c3, f), c2);
    let h = _mm512_add_ps(_mm512_mul_ps(h, f), c1);
    _mm512_add_ps(_mm512_mul_ps(h, f), x0)
}

#[target_feature(enable = "avx512f")]
#[inline]
fn lanes16() -> __m512i {
    _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)
}

/// Generates the AVX-512 `mix` / `mix_pan` drivers around a 16-lane sample function.
/// `avail` is the number of readable samples from `base` on (`src.len() - span.start`).
macro_rules! avx512_drivers {
    ($mix:ident, $pan:ident, $sample:ident, $before:expr, $after:expr) => {
        #[target_feature(enable = "avx512f")]
        pub(super) unsafe fn $mix(
            base: *const f32,
            avail: usize,
            span: Span,
            gain: Ramp,
            out: &mut [f32],
        ) -> usize {
            let n = out.len() / 16 * 16;
            let window = window_fits(span.step, $before, $after);
            let lane = lanes16();
            let mut p = _mm512_add_epi32(
                _mm512_set1_epi32(span.frac as i32),
                _mm512_mullo_epi32(lane, _mm512_set1_epi32(span.step as i32)),
            );
            let dp = _mm512_set1_epi32(span.step.wrapping_mul(16) as i32);
            let mut p0 = span.frac;
            let mut kf = _mm512_cvtepi32_ps(lane);
            let sixteen = _mm512_set1_ps(16.0);
            let (g0, gd) = (_mm512_set1_ps(gain.start), _mm512_set1_ps(gain.step));
            let o = out.as_mut_ptr();
            let mut k = 0;
            while k < n {
                let s = $sample(base, avail, p, p0, window);
                let g = _mm512_add_ps(g0, _mm512_mul_ps(kf, gd));
                let acc = _mm512_loadu_ps(o.add(k));
                _mm512_storeu_ps(o.add(k), _mm512_add_ps(acc, _mm512_mul_ps(s, g)));
                p = _mm512_add_epi32(p, dp);
                p0 = p0.wrapping_add(span.step.wrapping_mul(16));
                kf = _mm512_add_ps(kf, sixteen);
                k += 16;
            }
            n
        }

        #[target_feature(enable = "avx512f")]
        pub(super) unsafe fn $pan(
            base: *const f32,
            avail: usize,
            span: Span,
            gains: [Ramp; 2],
            out_l: &mut [f32],
            out_r: &mut [f32],
        ) -> usize {
            let n = out_l.len().min(out_r.len()) / 16 * 16;
            let window = window_fits(span.step, $before, $after);
            let lane = lanes16();
            let mut p = _mm512_add_epi32(
                _mm512_set1_epi32(span.frac as i32),
                _mm512_mullo_epi32(lane, _mm512_set1_epi32(span.step as i32)),
            );
            let dp = _mm512_set1_epi32(span.step.wrapping_mul(16) as i32);
            let mut p0 = span.frac;
            let mut kf = _mm512_cvtepi32_ps(lane);
            let sixteen = _mm512_set1_ps(16.0);
            let (l0, ld) = (
                _mm512_set1_ps(gains[0].start),
                _mm512_set1_ps(gains[0].step),
            );
            let (r0, rd) = (
                _mm512_set1_ps(gains[1].start),
                _mm512_set1_ps(gains[1].step),
            );
            let (ol, or) = (out_l.as_mut_ptr(), out_r.as_mut_ptr());
            let mut k = 0;
            while k < n {
                let s = $sample(base, avail, p, p0, window);
                let gl = _mm512_add_ps(l0, _mm512_mul_ps(kf, ld));
                let gr = _mm512_add_ps(r0, _mm512_mul_ps(kf, rd));
                let al = _mm512_loadu_ps(ol.add(k));
                let ar = _mm512_loadu_ps(or.add(k));
                _mm512_storeu_ps(ol.add(k), _mm512_add_ps(al, _mm512_mul_ps(s, gl)));
                _mm512_storeu_ps(or.add(k), _mm512_add_ps(ar, _mm512_mul_ps(s, gr)));
                p = _mm512_add_epi32(p, dp);
                p0 = p0.wrapping_add(span.step.wrapping_mul(16));
                kf = _mm512_add_ps(kf, sixteen);
                k += 16;
            }
            n
        }
    };
}

avx512_drivers!(nearest_mix_avx512, nearest_pan_avx512, nearest16, 0, 0);
avx512_drivers!(linear_mix_avx512, linear_pan_avx512, linear16, 0, 1);
avx512_drivers!(cubic_mix_avx512, cubic_pan_avx512, cubic16, 1, 2);
