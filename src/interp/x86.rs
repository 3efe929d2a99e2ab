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
//! `base` is always `src.as_ptr().add(span.start)`.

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

#[target_feature(enable = "avx2")]
#[inline]
unsafe fn nearest8(base: *const f32, p: __m256i) -> __m256 {
    let i = _mm256_srli_epi32::<FRAC_BITS_I>(p);
    _mm256_i32gather_ps::<4>(base, i)
}

#[target_feature(enable = "avx2")]
#[inline]
unsafe fn linear8(base: *const f32, p: __m256i) -> __m256 {
    let i = _mm256_srli_epi32::<FRAC_BITS_I>(p);
    let f = frac8(p);
    let x0 = _mm256_i32gather_ps::<4>(base, i);
    let x1 = _mm256_i32gather_ps::<4>(base.add(1), i);
    _mm256_add_ps(x0, _mm256_mul_ps(_mm256_sub_ps(x1, x0), f))
}

#[target_feature(enable = "avx2")]
#[inline]
unsafe fn cubic8(base: *const f32, p: __m256i) -> __m256 {
    let i = _mm256_srli_epi32::<FRAC_BITS_I>(p);
    let f = frac8(p);
    let xm1 = _mm256_i32gather_ps::<4>(base.sub(1), i);
    let x0 = _mm256_i32gather_ps::<4>(base, i);
    let x1 = _mm256_i32gather_ps::<4>(base.add(1), i);
    let x2 = _mm256_i32gather_ps::<4>(base.add(2), i);
    let half = _mm256_set1_ps(0.5);
    let c1 = _mm256_mul_ps(half, _mm256_sub_ps(x1, xm1));
    let c2 = _mm256_sub_ps(
        _mm256_add_ps(
            _mm256_sub_ps(xm1, _mm256_mul_ps(_mm256_set1_ps(2.5), x0)),
            _mm256_mul_ps(_mm256_set1_ps(2.0), x1),
        ),
        _mm256_mul_ps(half, x2),
    );
    let c3 = _mm256_add_ps(
        _mm256_mul_ps(half, _mm256_sub_ps(x2, xm1)),
        _mm256_mul_ps(_mm256_set1_ps(1.5), _mm256_sub_ps(x0, x1)),
    );
    let h = _mm256_add_ps(_mm256_mul_ps(c3, f), c2);
    let h = _mm256_add_ps(_mm256_mul_ps(h, f), c1);
    _mm256_add_ps(_mm256_mul_ps(h, f), x0)
}

const FRAC_BITS_I: i32 = FRAC_BITS as i32;

/// Generates the AVX2 `mix` / `mix_pan` drivers around an 8-lane sample function.
macro_rules! avx2_drivers {
    ($mix:ident, $pan:ident, $sample:ident) => {
        #[target_feature(enable = "avx2")]
        pub(super) unsafe fn $mix(
            base: *const f32,
            span: Span,
            gain: Ramp,
            out: &mut [f32],
        ) -> usize {
            let n = out.len() / 8 * 8;
            let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
            let mut p = _mm256_add_epi32(
                _mm256_set1_epi32(span.frac as i32),
                _mm256_mullo_epi32(lane, _mm256_set1_epi32(span.step as i32)),
            );
            let dp = _mm256_set1_epi32(span.step.wrapping_mul(8) as i32);
            let mut kv = lane;
            let eight = _mm256_set1_epi32(8);
            let (g0, gd) = (_mm256_set1_ps(gain.start), _mm256_set1_ps(gain.step));
            let o = out.as_mut_ptr();
            let mut k = 0;
            while k < n {
                let s = $sample(base, p);
                let g = _mm256_add_ps(g0, _mm256_mul_ps(_mm256_cvtepi32_ps(kv), gd));
                let acc = _mm256_loadu_ps(o.add(k));
                _mm256_storeu_ps(o.add(k), _mm256_add_ps(acc, _mm256_mul_ps(s, g)));
                p = _mm256_add_epi32(p, dp);
                kv = _mm256_add_epi32(kv, eight);
                k += 8;
            }
            n
        }

        #[target_feature(enable = "avx2")]
        pub(super) unsafe fn $pan(
            base: *const f32,
            span: Span,
            gains: [Ramp; 2],
            out_l: &mut [f32],
            out_r: &mut [f32],
        ) -> usize {
            let n = out_l.len().min(out_r.len()) / 8 * 8;
            let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
            let mut p = _mm256_add_epi32(
                _mm256_set1_epi32(span.frac as i32),
                _mm256_mullo_epi32(lane, _mm256_set1_epi32(span.step as i32)),
            );
            let dp = _mm256_set1_epi32(span.step.wrapping_mul(8) as i32);
            let mut kv = lane;
            let eight = _mm256_set1_epi32(8);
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
                let s = $sample(base, p);
                let kf = _mm256_cvtepi32_ps(kv);
                let gl = _mm256_add_ps(l0, _mm256_mul_ps(kf, ld));
                let gr = _mm256_add_ps(r0, _mm256_mul_ps(kf, rd));
                let al = _mm256_loadu_ps(ol.add(k));
                let ar = _mm256_loadu_ps(or.add(k));
                _mm256_storeu_ps(ol.add(k), _mm256_add_ps(al, _mm256_mul_ps(s, gl)));
                _mm256_storeu_ps(or.add(k), _mm256_add_ps(ar, _mm256_mul_ps(s, gr)));
                p = _mm256_add_epi32(p, dp);
                kv = _mm256_add_epi32(kv, eight);
                k += 8;
            }
            n
        }
    };
}

avx2_drivers!(nearest_mix_avx2, nearest_pan_avx2, nearest8);
avx2_drivers!(linear_mix_avx2, linear_pan_avx2, linear8);
avx2_drivers!(cubic_mix_avx2, cubic_pan_avx2, cubic8);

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
// AVX-512F, 16 lanes (cubic only; the other tiers use AVX2 on these CPUs)
// ---------------------------------------------------------------------------------------

#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn cubic16(base: *const f32, p: __m512i) -> __m512 {
    let i = _mm512_srli_epi32::<FRAC_BITS>(p);
    let m = _mm512_and_si512(p, _mm512_set1_epi32(FRAC_MASK));
    let f = _mm512_mul_ps(_mm512_cvtepi32_ps(m), _mm512_set1_ps(INV_ONE));
    let xm1 = _mm512_i32gather_ps::<4>(i, base.sub(1));
    let x0 = _mm512_i32gather_ps::<4>(i, base);
    let x1 = _mm512_i32gather_ps::<4>(i, base.add(1));
    let x2 = _mm512_i32gather_ps::<4>(i, base.add(2));
    let half = _mm512_set1_ps(0.5);
    let c1 = _mm512_mul_ps(half, _mm512_sub_ps(x1, xm1));
    let c2 = _mm512_sub_ps(
        _mm512_add_ps(
            _mm512_sub_ps(xm1, _mm512_mul_ps(_mm512_set1_ps(2.5), x0)),
            _mm512_mul_ps(_mm512_set1_ps(2.0), x1),
        ),
        _mm512_mul_ps(half, x2),
    );
    let c3 = _mm512_add_ps(
        _mm512_mul_ps(half, _mm512_sub_ps(x2, xm1)),
        _mm512_mul_ps(_mm512_set1_ps(1.5), _mm512_sub_ps(x0, x1)),
    );
    let h = _mm512_add_ps(_mm512_mul_ps(c3, f), c2);
    let h = _mm512_add_ps(_mm512_mul_ps(h, f), c1);
    _mm512_add_ps(_mm512_mul_ps(h, f), x0)
}

#[target_feature(enable = "avx512f")]
#[inline]
fn lanes16() -> __m512i {
    _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)
}

#[target_feature(enable = "avx512f")]
pub(super) unsafe fn cubic_mix_avx512(
    base: *const f32,
    span: Span,
    gain: Ramp,
    out: &mut [f32],
) -> usize {
    let n = out.len() / 16 * 16;
    let lane = lanes16();
    let mut p = _mm512_add_epi32(
        _mm512_set1_epi32(span.frac as i32),
        _mm512_mullo_epi32(lane, _mm512_set1_epi32(span.step as i32)),
    );
    let dp = _mm512_set1_epi32(span.step.wrapping_mul(16) as i32);
    let mut kv = lane;
    let sixteen = _mm512_set1_epi32(16);
    let (g0, gd) = (_mm512_set1_ps(gain.start), _mm512_set1_ps(gain.step));
    let o = out.as_mut_ptr();
    let mut k = 0;
    while k < n {
        let s = cubic16(base, p);
        let g = _mm512_add_ps(g0, _mm512_mul_ps(_mm512_cvtepi32_ps(kv), gd));
        let acc = _mm512_loadu_ps(o.add(k));
        _mm512_storeu_ps(o.add(k), _mm512_add_ps(acc, _mm512_mul_ps(s, g)));
        p = _mm512_add_epi32(p, dp);
        kv = _mm512_add_epi32(kv, sixteen);
        k += 16;
    }
    n
}

#[target_feature(enable = "avx512f")]
pub(super) unsafe fn cubic_pan_avx512(
    base: *const f32,
    span: Span,
    gains: [Ramp; 2],
    out_l: &mut [f32],
    out_r: &mut [f32],
) -> usize {
    let n = out_l.len().min(out_r.len()) / 16 * 16;
    let lane = lanes16();
    let mut p = _mm512_add_epi32(
        _mm512_set1_epi32(span.frac as i32),
        _mm512_mullo_epi32(lane, _mm512_set1_epi32(span.step as i32)),
    );
    let dp = _mm512_set1_epi32(span.step.wrapping_mul(16) as i32);
    let mut kv = lane;
    let sixteen = _mm512_set1_epi32(16);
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
        let s = cubic16(base, p);
        let kf = _mm512_cvtepi32_ps(kv);
        let gl = _mm512_add_ps(l0, _mm512_mul_ps(kf, ld));
        let gr = _mm512_add_ps(r0, _mm512_mul_ps(kf, rd));
        let al = _mm512_loadu_ps(ol.add(k));
        let ar = _mm512_loadu_ps(or.add(k));
        _mm512_storeu_ps(ol.add(k), _mm512_add_ps(al, _mm512_mul_ps(s, gl)));
        _mm512_storeu_ps(or.add(k), _mm512_add_ps(ar, _mm512_mul_ps(s, gr)));
        p = _mm512_add_epi32(p, dp);
        kv = _mm512_add_epi32(kv, sixteen);
        k += 16;
    }
    n
}
