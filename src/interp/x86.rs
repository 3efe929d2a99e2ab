//! AVX2 and AVX-512F kernels.
//!
//! Each kernel evaluates, per lane, exactly the f32 operations of its scalar reference in
//! `scalar.rs` / `sinc.rs` (no FMA, same association), so results are bit-identical to
//! the reference on every CPU. Kernels process whole vectors of frames and return how
//! many frames they did; the caller finishes the tail with the scalar reference.
//!
//! # Fetching samples
//!
//! Gathers are slow, so the nearest/linear/cubic kernels read their samples from windows
//! of consecutive samples loaded at the first lane's integer index and permuted into
//! place, whenever a block's positions fit in the window:
//!
//! * AVX2, rate ≤ 1: eight positions span at most 8 samples, so each of the tier's `N`
//!   neighbours is one 8-sample load (shifted by the neighbour's offset) and one
//!   `permutevar8x32` by the lanes' offsets from the first lane;
//! * AVX2, rate up to ≈ 1.9: two 8-sample loads, two permutes and a blend per neighbour;
//! * AVX-512, rate up to ≈ 1.9 (cubic) or ≈ 2 (nearest, linear): one two-source
//!   `permutex2var` per neighbour from a 32-sample window;
//! * AVX-512, rate up to ≈ 4: two permutes and a blend per neighbour from a 64-sample
//!   window;
//! * otherwise, and for the last blocks when the window would run past the end of `src`:
//!   gathers.
//!
//! Every path reads the same sample values, so the choice never changes a result.
//!
//! # Safety
//!
//! Every function here requires (a) that the CPU supports the features it enables;
//! (b) that the span was bounds-checked by `Interpolator` against `src`, so that every
//! index the tier reads lies inside `src` — `base` is `src.as_ptr().add(span.start)` and
//! `avail` is `src.len() - span.start`, which bounds the windows; (c) fewer than 2^24
//! frames, so that frame numbers counted in f32 (stepped by the lane count) stay exact.

use std::arch::x86_64::*;

use super::scalar::gain_at;
use super::sinc::{phase, SincParams, SincTable, HALF_TAPS, TABLE_LAST, TAPS};
use super::{frac_f32, Ramp, Span, FRAC_BITS, FRAC_ONE};

const FRAC_MASK: i32 = (FRAC_ONE - 1) as i32;
const INV_ONE: f32 = 1.0 / FRAC_ONE as f32;
const FRAC_BITS_I: i32 = FRAC_BITS as i32;

/// Fetch paths (const-generic parameters of the sample functions).
const ONE: u8 = 0;
const TWO: u8 = 1;
const GATHER: u8 = 2;

/// Largest offset, from the first lane's integer index, of `lanes` consecutive positions
/// at `step` (for any fraction of the first).
fn max_rel(step: u32, lanes: u64) -> u64 {
    (u64::from(FRAC_ONE) - 1 + (lanes - 1) * u64::from(step)) >> FRAC_BITS
}

/// Whole blocks of `lanes` frames, among the first `n` frames, whose window of `extent`
/// samples from the first lane's integer index (`i0 + extent <= avail`) fits in `src`.
/// Returned as a frame count (a multiple of `lanes`). Block starts move forward, so the
/// blocks that fit are a prefix.
fn window_frames(span: Span, n: usize, lanes: usize, avail: usize, extent: usize) -> usize {
    if avail < extent {
        return 0;
    }
    // i0(k) = (frac + k·step) >> FRAC_BITS <= avail - extent  ⇔  frac + k·step < limit.
    let limit = ((avail - extent + 1) as u64) << FRAC_BITS;
    let frac = u64::from(span.frac);
    if limit <= frac {
        return 0;
    }
    let blocks = n / lanes;
    if blocks == 0 {
        return 0;
    }
    // Usually every block fits (the caller leaves `PAD` guard samples): check the last
    // block first and skip the division.
    let last_start = frac + ((blocks - 1) * lanes) as u64 * u64::from(span.step);
    if last_start < limit {
        return blocks * lanes;
    }
    let ok = if span.step == 0 {
        blocks
    } else {
        // Block b starts at frame b·lanes: frac + b·lanes·step < limit.
        let per_block = lanes as u64 * u64::from(span.step);
        (((limit - frac - 1) / per_block + 1) as usize).min(blocks)
    };
    ok * lanes
}

// ---------------------------------------------------------------------------------------
// AVX2, 8 lanes
// ---------------------------------------------------------------------------------------

#[target_feature(enable = "avx2")]
#[inline]
fn frac8(p: __m256i) -> __m256 {
    let m = _mm256_and_si256(p, _mm256_set1_epi32(FRAC_MASK));
    _mm256_mul_ps(_mm256_cvtepi32_ps(m), _mm256_set1_ps(INV_ONE))
}

/// The fetch path for 8-lane blocks of a tier reading `taps` neighbours, and the window
/// extent past the first lane's index `i0 - before` it needs.
fn plan8(step: u32, taps: usize) -> (u8, usize) {
    let rel = max_rel(step, 8);
    if rel < 8 {
        (ONE, taps + 7)
    } else if rel as usize + taps - 1 < 16 {
        (TWO, 16)
    } else {
        (GATHER, 0)
    }
}

/// The `N` consecutive neighbours (`i - before .. i - before + N`) of each lane's index,
/// fetched by path `F`.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn taps8<const N: usize, const F: u8>(
    base: *const f32,
    before: usize,
    p: __m256i,
    p0: u32,
) -> [__m256; N] {
    let i = _mm256_srli_epi32::<FRAC_BITS_I>(p);
    let mut x = [_mm256_setzero_ps(); N];
    if F == GATHER {
        let mut b = base.sub(before);
        for v in x.iter_mut() {
            *v = _mm256_i32gather_ps::<4>(b, i);
            b = b.add(1);
        }
        return x;
    }
    let i0 = (p0 >> FRAC_BITS) as usize;
    let rel = _mm256_sub_epi32(i, _mm256_set1_epi32(i0 as i32));
    let w = base.add(i0).sub(before);
    if F == ONE {
        for (t, v) in x.iter_mut().enumerate() {
            *v = _mm256_permutevar8x32_ps(_mm256_loadu_ps(w.add(t)), rel);
        }
    } else {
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
    }
    x
}

#[target_feature(enable = "avx2")]
#[inline]
unsafe fn nearest8<const F: u8>(base: *const f32, p: __m256i, p0: u32) -> __m256 {
    let [x0] = taps8::<1, F>(base, 0, p, p0);
    x0
}

#[target_feature(enable = "avx2")]
#[inline]
unsafe fn linear8<const F: u8>(base: *const f32, p: __m256i, p0: u32) -> __m256 {
    let [x0, x1] = taps8::<2, F>(base, 0, p, p0);
    _mm256_add_ps(x0, _mm256_mul_ps(_mm256_sub_ps(x1, x0), frac8(p)))
}

#[target_feature(enable = "avx2")]
#[inline]
unsafe fn cubic8<const F: u8>(base: *const f32, p: __m256i, p0: u32) -> __m256 {
    let [xm1, x0, x1, x2] = taps8::<4, F>(base, 1, p, p0);
    let f = frac8(p);
    let half = _mm256_set1_ps(0.5);
    let c1 = _mm256_mul_ps(half, _mm256_sub_ps(x1, xm1));
    let d = _mm256_sub_ps(x0, x1);
    let c3 = _mm256_add_ps(
        d,
        _mm256_mul_ps(half, _mm256_add_ps(d, _mm256_sub_ps(x2, xm1))),
    );
    let c2 = _mm256_add_ps(_mm256_sub_ps(xm1, x0), _mm256_sub_ps(c1, c3));
    let f2 = _mm256_mul_ps(f, f);
    let lo = _mm256_add_ps(_mm256_mul_ps(c1, f), x0);
    let hi = _mm256_add_ps(_mm256_mul_ps(c3, f), c2);
    _mm256_add_ps(lo, _mm256_mul_ps(hi, f2))
}

/// Loop state of an 8-lane driver: positions, first-lane position, frame numbers.
#[derive(Clone, Copy)]
struct Pos8 {
    p: __m256i,
    p0: u32,
    kf: __m256,
    k: usize,
}

impl Pos8 {
    #[target_feature(enable = "avx2")]
    #[inline]
    fn new(span: Span) -> Self {
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        Self {
            p: _mm256_add_epi32(
                _mm256_set1_epi32(span.frac as i32),
                _mm256_mullo_epi32(lane, _mm256_set1_epi32(span.step as i32)),
            ),
            p0: span.frac,
            kf: _mm256_cvtepi32_ps(lane),
            k: 0,
        }
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn advance(&mut self, step: u32) {
        let dp = step.wrapping_mul(8);
        self.p = _mm256_add_epi32(self.p, _mm256_set1_epi32(dp as i32));
        self.p0 = self.p0.wrapping_add(dp);
        self.kf = _mm256_add_ps(self.kf, _mm256_set1_ps(8.0));
        self.k += 8;
    }
}

/// Generates a module with the AVX2 `mix` / `mix_pan` drivers around an 8-lane sample
/// function reading `taps` neighbours starting `before` samples before the position.
macro_rules! avx2_drivers {
    ($module:ident, $sample:ident, $taps:expr, $before:expr) => {
        pub(super) mod $module {
            use super::*;

            #[target_feature(enable = "avx2")]
            #[inline]
            unsafe fn mix_run<const F: u8>(
                base: *const f32,
                step: u32,
                gain: Ramp,
                o: *mut f32,
                at: &mut Pos8,
                end: usize,
            ) {
                let (g0, gd) = (_mm256_set1_ps(gain.start), _mm256_set1_ps(gain.step));
                while at.k < end {
                    let s = $sample::<F>(base, at.p, at.p0);
                    let g = _mm256_add_ps(g0, _mm256_mul_ps(at.kf, gd));
                    let acc = _mm256_loadu_ps(o.add(at.k));
                    _mm256_storeu_ps(o.add(at.k), _mm256_add_ps(acc, _mm256_mul_ps(s, g)));
                    at.advance(step);
                }
            }

            #[target_feature(enable = "avx2")]
            pub(in crate::interp) unsafe fn mix(
                base: *const f32,
                avail: usize,
                span: Span,
                gain: Ramp,
                out: &mut [f32],
            ) -> usize {
                let n = out.len() / 8 * 8;
                let (fetch, extent) = plan8(span.step, $taps);
                let fast = if fetch == GATHER {
                    0
                } else {
                    window_frames(span, n, 8, avail + $before, extent)
                };
                let o = out.as_mut_ptr();
                let mut at = Pos8::new(span);
                match fetch {
                    ONE => mix_run::<ONE>(base, span.step, gain, o, &mut at, fast),
                    TWO => mix_run::<TWO>(base, span.step, gain, o, &mut at, fast),
                    _ => {}
                }
                mix_run::<GATHER>(base, span.step, gain, o, &mut at, n);
                n
            }

            #[target_feature(enable = "avx2")]
            #[inline]
            unsafe fn pan_run<const F: u8>(
                base: *const f32,
                step: u32,
                gains: &[Ramp; 2],
                o: [*mut f32; 2],
                at: &mut Pos8,
                end: usize,
            ) {
                let (l0, ld) = (
                    _mm256_set1_ps(gains[0].start),
                    _mm256_set1_ps(gains[0].step),
                );
                let (r0, rd) = (
                    _mm256_set1_ps(gains[1].start),
                    _mm256_set1_ps(gains[1].step),
                );
                while at.k < end {
                    let s = $sample::<F>(base, at.p, at.p0);
                    let gl = _mm256_add_ps(l0, _mm256_mul_ps(at.kf, ld));
                    let gr = _mm256_add_ps(r0, _mm256_mul_ps(at.kf, rd));
                    let (ol, or) = (o[0].add(at.k), o[1].add(at.k));
                    let al = _mm256_loadu_ps(ol);
                    let ar = _mm256_loadu_ps(or);
                    _mm256_storeu_ps(ol, _mm256_add_ps(al, _mm256_mul_ps(s, gl)));
                    _mm256_storeu_ps(or, _mm256_add_ps(ar, _mm256_mul_ps(s, gr)));
                    at.advance(step);
                }
            }

            #[target_feature(enable = "avx2")]
            pub(in crate::interp) unsafe fn mix_pan(
                base: *const f32,
                avail: usize,
                span: Span,
                gains: &[Ramp; 2],
                out_l: &mut [f32],
                out_r: &mut [f32],
            ) -> usize {
                let n = out_l.len().min(out_r.len()) / 8 * 8;
                let (fetch, extent) = plan8(span.step, $taps);
                let fast = if fetch == GATHER {
                    0
                } else {
                    window_frames(span, n, 8, avail + $before, extent)
                };
                let o = [out_l.as_mut_ptr(), out_r.as_mut_ptr()];
                let mut at = Pos8::new(span);
                match fetch {
                    ONE => pan_run::<ONE>(base, span.step, gains, o, &mut at, fast),
                    TWO => pan_run::<TWO>(base, span.step, gains, o, &mut at, fast),
                    _ => {}
                }
                pan_run::<GATHER>(base, span.step, gains, o, &mut at, n);
                n
            }
        }
    };
}

avx2_drivers!(nearest_avx2, nearest8, 1, 0);
avx2_drivers!(linear_avx2, linear8, 2, 0);
avx2_drivers!(cubic_avx2, cubic8, 4, 1);

/// One sinc output sample at a rate > 1 (as `sinc::sample_wide`), vectorised across
/// taps (8 strided partial sums).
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
    hsum8(acc) * sp.norm
}

/// One sinc output sample at a rate ≤ 1, from the polyphase table (as
/// `sinc::sample_poly`): contiguous loads, no gathers.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn sinc1_poly(table: &SincTable, base: *const f32, p: u32) -> f32 {
    let i = (p >> FRAC_BITS) as usize;
    let (ph, t) = phase(p);
    let tv = _mm256_set1_ps(t);
    let a = table.poly.as_ptr().add(ph * TAPS);
    let d = table.dpoly.as_ptr().add(ph * TAPS);
    let x = base.offset(i as isize + 1 - HALF_TAPS as isize);
    let mut acc = _mm256_setzero_ps();
    for g in 0..TAPS / 8 {
        let w = _mm256_add_ps(
            _mm256_loadu_ps(a.add(8 * g)),
            _mm256_mul_ps(_mm256_loadu_ps(d.add(8 * g)), tv),
        );
        acc = _mm256_add_ps(acc, _mm256_mul_ps(w, _mm256_loadu_ps(x.add(8 * g))));
    }
    hsum8(acc)
}

/// `((a0+a4) + (a2+a6)) + ((a1+a5) + (a3+a7))`, as `sinc::combine8`.
#[target_feature(enable = "avx2")]
#[inline]
fn hsum8(acc: __m256) -> f32 {
    let s4 = _mm_add_ps(_mm256_castps256_ps128(acc), _mm256_extractf128_ps::<1>(acc));
    let s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
    let s1 = _mm_add_ss(s2, _mm_shuffle_ps::<0b01>(s2, s2));
    _mm_cvtss_f32(s1)
}

/// One sinc sample at fixed-point offset `p`, by the path `sp` selects.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn sinc_any(table: &SincTable, sp: &SincParams, base: *const f32, p: u32) -> f32 {
    if sp.poly {
        sinc1_poly(table, base, p)
    } else {
        sinc1(table.k.as_ptr(), sp, base, p)
    }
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
    for (k, o) in out.iter_mut().enumerate() {
        let p = span.frac.wrapping_add((k as u32).wrapping_mul(span.step));
        *o += sinc_any(table, &sp, base, p) * gain_at(gain, k);
    }
    out.len()
}

/// Sinc `mix_pan`, every frame.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn sinc_pan_avx2(
    table: &SincTable,
    base: *const f32,
    span: Span,
    gains: &[Ramp; 2],
    out_l: &mut [f32],
    out_r: &mut [f32],
) -> usize {
    let sp = SincParams::new(span.step);
    let n = out_l.len().min(out_r.len());
    for (k, (l, r)) in out_l.iter_mut().zip(out_r.iter_mut()).enumerate() {
        let p = span.frac.wrapping_add((k as u32).wrapping_mul(span.step));
        let v = sinc_any(table, &sp, base, p);
        *l += v * gain_at(gains[0], k);
        *r += v * gain_at(gains[1], k);
    }
    n
}

// ---------------------------------------------------------------------------------------
// AVX-512F, 16 lanes (nearest, linear, cubic; sinc uses AVX2 on these CPUs)
// ---------------------------------------------------------------------------------------

/// A 32-sample window, one two-source permute per neighbour.
const WINDOW: u8 = 0;
/// A 64-sample window, two permutes and a blend per neighbour.
const WIDE: u8 = 1;

/// The fetch path for 16-lane blocks of a tier reading `taps` neighbours, and the window
/// extent it needs.
fn plan16(step: u32, taps: usize) -> (u8, usize) {
    let reach = max_rel(step, 16) as usize + taps - 1;
    if reach < 32 {
        (WINDOW, 32)
    } else if reach < 64 {
        (WIDE, 64)
    } else {
        (GATHER, 0)
    }
}

#[target_feature(enable = "avx512f")]
#[inline]
fn frac16(p: __m512i) -> __m512 {
    let m = _mm512_and_si512(p, _mm512_set1_epi32(FRAC_MASK));
    _mm512_mul_ps(_mm512_cvtepi32_ps(m), _mm512_set1_ps(INV_ONE))
}

/// The `N` consecutive neighbours (`i - before .. i - before + N`) of each lane's index,
/// fetched by path `F`.
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn taps16<const N: usize, const F: u8>(
    base: *const f32,
    before: usize,
    p: __m512i,
    p0: u32,
) -> [__m512; N] {
    let i = _mm512_srli_epi32::<FRAC_BITS>(p);
    let mut x = [_mm512_setzero_ps(); N];
    if F == GATHER {
        let mut b = base.sub(before);
        for v in x.iter_mut() {
            *v = _mm512_i32gather_ps::<4>(i, b);
            b = b.add(1);
        }
        return x;
    }
    let i0 = (p0 >> FRAC_BITS) as usize;
    let w = base.add(i0).sub(before);
    let mut rel = _mm512_sub_epi32(i, _mm512_set1_epi32(i0 as i32));
    let w0 = _mm512_loadu_ps(w);
    let w1 = _mm512_loadu_ps(w.add(16));
    if F == WINDOW {
        for v in x.iter_mut() {
            *v = _mm512_permutex2var_ps(w0, rel, w1);
            rel = _mm512_add_epi32(rel, _mm512_set1_epi32(1));
        }
    } else {
        let w2 = _mm512_loadu_ps(w.add(32));
        let w3 = _mm512_loadu_ps(w.add(48));
        for v in x.iter_mut() {
            // The permutes use the low 5 index bits; bit 5 picks the half.
            let upper = _mm512_cmpge_epi32_mask(rel, _mm512_set1_epi32(32));
            let a = _mm512_permutex2var_ps(w0, rel, w1);
            let b = _mm512_permutex2var_ps(w2, rel, w3);
            *v = _mm512_mask_blend_ps(upper, a, b);
            rel = _mm512_add_epi32(rel, _mm512_set1_epi32(1));
        }
    }
    x
}

#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn nearest16<const F: u8>(base: *const f32, p: __m512i, p0: u32) -> __m512 {
    let [x0] = taps16::<1, F>(base, 0, p, p0);
    x0
}

#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn linear16<const F: u8>(base: *const f32, p: __m512i, p0: u32) -> __m512 {
    let [x0, x1] = taps16::<2, F>(base, 0, p, p0);
    _mm512_add_ps(x0, _mm512_mul_ps(_mm512_sub_ps(x1, x0), frac16(p)))
}

#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn cubic16<const F: u8>(base: *const f32, p: __m512i, p0: u32) -> __m512 {
    let [xm1, x0, x1, x2] = taps16::<4, F>(base, 1, p, p0);
    let f = frac16(p);
    let half = _mm512_set1_ps(0.5);
    let c1 = _mm512_mul_ps(half, _mm512_sub_ps(x1, xm1));
    let d = _mm512_sub_ps(x0, x1);
    let c3 = _mm512_add_ps(
        d,
        _mm512_mul_ps(half, _mm512_add_ps(d, _mm512_sub_ps(x2, xm1))),
    );
    let c2 = _mm512_add_ps(_mm512_sub_ps(xm1, x0), _mm512_sub_ps(c1, c3));
    let f2 = _mm512_mul_ps(f, f);
    let lo = _mm512_add_ps(_mm512_mul_ps(c1, f), x0);
    let hi = _mm512_add_ps(_mm512_mul_ps(c3, f), c2);
    _mm512_add_ps(lo, _mm512_mul_ps(hi, f2))
}

/// Loop state of a 16-lane driver.
#[derive(Clone, Copy)]
struct Pos16 {
    p: __m512i,
    p0: u32,
    kf: __m512,
    k: usize,
}

impl Pos16 {
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn new(span: Span) -> Self {
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        Self {
            p: _mm512_add_epi32(
                _mm512_set1_epi32(span.frac as i32),
                _mm512_mullo_epi32(lane, _mm512_set1_epi32(span.step as i32)),
            ),
            p0: span.frac,
            kf: _mm512_cvtepi32_ps(lane),
            k: 0,
        }
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    fn advance(&mut self, step: u32) {
        let dp = step.wrapping_mul(16);
        self.p = _mm512_add_epi32(self.p, _mm512_set1_epi32(dp as i32));
        self.p0 = self.p0.wrapping_add(dp);
        self.kf = _mm512_add_ps(self.kf, _mm512_set1_ps(16.0));
        self.k += 16;
    }
}

/// Generates a module with the AVX-512 `mix` / `mix_pan` drivers around a 16-lane sample
/// function reading `taps` neighbours starting `before` samples before the position.
macro_rules! avx512_drivers {
    ($module:ident, $sample:ident, $taps:expr, $before:expr) => {
        pub(super) mod $module {
            use super::*;

            #[target_feature(enable = "avx512f")]
            #[inline]
            unsafe fn mix_run<const F: u8>(
                base: *const f32,
                step: u32,
                gain: Ramp,
                o: *mut f32,
                at: &mut Pos16,
                end: usize,
            ) {
                let (g0, gd) = (_mm512_set1_ps(gain.start), _mm512_set1_ps(gain.step));
                while at.k < end {
                    let s = $sample::<F>(base, at.p, at.p0);
                    let g = _mm512_add_ps(g0, _mm512_mul_ps(at.kf, gd));
                    let acc = _mm512_loadu_ps(o.add(at.k));
                    _mm512_storeu_ps(o.add(at.k), _mm512_add_ps(acc, _mm512_mul_ps(s, g)));
                    at.advance(step);
                }
            }

            #[target_feature(enable = "avx512f")]
            pub(in crate::interp) unsafe fn mix(
                base: *const f32,
                avail: usize,
                span: Span,
                gain: Ramp,
                out: &mut [f32],
            ) -> usize {
                let n = out.len() / 16 * 16;
                let (fetch, extent) = plan16(span.step, $taps);
                let fast = if fetch == GATHER {
                    0
                } else {
                    window_frames(span, n, 16, avail + $before, extent)
                };
                let o = out.as_mut_ptr();
                let mut at = Pos16::new(span);
                match fetch {
                    WINDOW => mix_run::<WINDOW>(base, span.step, gain, o, &mut at, fast),
                    WIDE => mix_run::<WIDE>(base, span.step, gain, o, &mut at, fast),
                    _ => {}
                }
                mix_run::<GATHER>(base, span.step, gain, o, &mut at, n);
                n
            }

            #[target_feature(enable = "avx512f")]
            #[inline]
            unsafe fn pan_run<const F: u8>(
                base: *const f32,
                step: u32,
                gains: &[Ramp; 2],
                o: [*mut f32; 2],
                at: &mut Pos16,
                end: usize,
            ) {
                let (l0, ld) = (
                    _mm512_set1_ps(gains[0].start),
                    _mm512_set1_ps(gains[0].step),
                );
                let (r0, rd) = (
                    _mm512_set1_ps(gains[1].start),
                    _mm512_set1_ps(gains[1].step),
                );
                while at.k < end {
                    let s = $sample::<F>(base, at.p, at.p0);
                    let gl = _mm512_add_ps(l0, _mm512_mul_ps(at.kf, ld));
                    let gr = _mm512_add_ps(r0, _mm512_mul_ps(at.kf, rd));
                    let (ol, or) = (o[0].add(at.k), o[1].add(at.k));
                    let al = _mm512_loadu_ps(ol);
                    let ar = _mm512_loadu_ps(or);
                    _mm512_storeu_ps(ol, _mm512_add_ps(al, _mm512_mul_ps(s, gl)));
                    _mm512_storeu_ps(or, _mm512_add_ps(ar, _mm512_mul_ps(s, gr)));
                    at.advance(step);
                }
            }

            #[target_feature(enable = "avx512f")]
            pub(in crate::interp) unsafe fn mix_pan(
                base: *const f32,
                avail: usize,
                span: Span,
                gains: &[Ramp; 2],
                out_l: &mut [f32],
                out_r: &mut [f32],
            ) -> usize {
                let n = out_l.len().min(out_r.len()) / 16 * 16;
                let (fetch, extent) = plan16(span.step, $taps);
                let fast = if fetch == GATHER {
                    0
                } else {
                    window_frames(span, n, 16, avail + $before, extent)
                };
                let o = [out_l.as_mut_ptr(), out_r.as_mut_ptr()];
                let mut at = Pos16::new(span);
                match fetch {
                    WINDOW => pan_run::<WINDOW>(base, span.step, gains, o, &mut at, fast),
                    WIDE => pan_run::<WIDE>(base, span.step, gains, o, &mut at, fast),
                    _ => {}
                }
                pan_run::<GATHER>(base, span.step, gains, o, &mut at, n);
                n
            }
        }
    };
}

avx512_drivers!(nearest_avx512, nearest16, 1, 0);
avx512_drivers!(linear_avx512, linear16, 2, 0);
avx512_drivers!(cubic_avx512, cubic16, 4, 1);
