//! The sinc tier's AVX2 (+ FMA) kernel, apart from the generic nearest / linear / cubic
//! driver of the parent module: vectorised across taps, eight frames reduced together,
//! and per block of eight frames the frames' rows, source offsets and weights worked
//! out in vectors ([`ReadPlan`]), the next block's band rows prefetched. The safety
//! contract is the parent's.

use std::arch::x86_64::*;

use super::super::scalar::gain_at;
use super::super::sinc::{phase, SincParams, SincTable, HALF_TAPS, TAPS};
use super::super::{Slope, Span, FRAC_BITS};
use super::{FRAC_BITS_I, FRAC_MASK};
use crate::dsp::simd::Isa;

/// The eight partial sums of a rate ≤ 1 sinc sample from its polyphase rows `a` (the
/// weights) and `d` (their differences to the next phase), `x` the first of its 32
/// source samples and `tv` its weight `t` towards the next phase in every lane (as
/// `sinc::sample_poly` before its reduction). Contiguous loads, no gathers.
#[inline(always)]
unsafe fn poly_dot(a: *const f32, d: *const f32, x: *const f32, tv: __m256) -> __m256 {
    let mut acc = _mm256_setzero_ps();
    for g in 0..TAPS / 8 {
        let w = _mm256_add_ps(
            _mm256_loadu_ps(a.add(8 * g)),
            _mm256_mul_ps(_mm256_loadu_ps(d.add(8 * g)), tv),
        );
        acc = _mm256_add_ps(acc, _mm256_mul_ps(w, _mm256_loadu_ps(x.add(8 * g))));
    }
    acc
}

/// The eight partial sums of one sinc sample at a rate ≤ 1 (one frame: the calls' last
/// frames, after the blocks of eight).
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn poly_acc(table: &SincTable, base: *const f32, p: u32) -> __m256 {
    let i = (p >> FRAC_BITS) as usize;
    let (ph, t) = phase(p);
    let a = table.poly.as_ptr().add(ph * TAPS);
    let d = table.dpoly.as_ptr().add(ph * TAPS);
    let x = base.offset(i as isize + 1 - HALF_TAPS as isize);
    poly_dot(a, d, x, _mm256_set1_ps(t))
}

/// One sinc sample at a rate > 1 from its band's rows `a` (phase `ph`) and `a + taps`
/// (phase `ph + 1`), `x` its first source sample, `tv` its `t` in every lane (as
/// `sinc::sample_band` before its reduction), AVX2 + FMA: the partial sums `n mod 16` in
/// two registers (taps `16g .. 16g+8` and `16g+8 .. 16g+16`), folded to eight
/// (`a_l + a_(l+8)`). Inlined where `taps` is a constant, the loop unrolls completely.
#[inline(always)]
unsafe fn band_dot(a: *const f32, x: *const f32, tv: __m256, taps: usize) -> __m256 {
    let b = a.add(taps);
    let (mut lo, mut hi) = (_mm256_setzero_ps(), _mm256_setzero_ps());
    for g in 0..taps / 16 {
        let o = 16 * g;
        let a0 = _mm256_loadu_ps(a.add(o));
        let a1 = _mm256_loadu_ps(a.add(o + 8));
        let w0 = _mm256_fmadd_ps(_mm256_sub_ps(_mm256_loadu_ps(b.add(o)), a0), tv, a0);
        let w1 = _mm256_fmadd_ps(_mm256_sub_ps(_mm256_loadu_ps(b.add(o + 8)), a1), tv, a1);
        lo = _mm256_fmadd_ps(w0, _mm256_loadu_ps(x.add(o)), lo);
        hi = _mm256_fmadd_ps(w1, _mm256_loadu_ps(x.add(o + 8)), hi);
    }
    if !taps.is_multiple_of(16) {
        // The last 8 taps go to partial sums 0..8 only.
        let o = taps - 8;
        let a0 = _mm256_loadu_ps(a.add(o));
        let w0 = _mm256_fmadd_ps(_mm256_sub_ps(_mm256_loadu_ps(b.add(o)), a0), tv, a0);
        lo = _mm256_fmadd_ps(w0, _mm256_loadu_ps(x.add(o)), lo);
    }
    _mm256_add_ps(lo, hi)
}

/// One sinc sample at a rate > 1 from its band's table `rows` (one frame: the calls' last
/// frames, after the blocks of eight).
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn band_acc(rows: *const f32, sp: &SincParams, base: *const f32, p: u32) -> __m256 {
    let i = (p >> FRAC_BITS) as isize;
    let (ph, t) = sp.band_phase(p);
    let taps = sp.taps();
    let x = base.offset(i + 1 - sp.half as isize);
    band_dot(rows.add(ph * taps), x, _mm256_set1_ps(t), taps)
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

/// Halves `[x.lo, y.lo] + [x.hi, y.hi]`: frames `x` and `y` folded 8 → 4
/// (`a_l + a_(l+4)`), one per 128-bit half.
#[target_feature(enable = "avx2")]
#[inline]
fn fold4(x: __m256, y: __m256) -> __m256 {
    _mm256_add_ps(
        _mm256_permute2f128_ps::<0x20>(x, y),
        _mm256_permute2f128_ps::<0x31>(x, y),
    )
}

/// Eight frames' partial sums reduced together, frame `f` in lane `f`: [`hsum8`]'s
/// tree on each, with the frames transposed through shuffles, so each sum is
/// bit-identical to the one-frame reduction (IEEE addition commutes) in about half its
/// instructions, and the gains can then be applied eight frames at a time.
#[target_feature(enable = "avx2")]
#[inline]
fn reduce8(a: &[__m256; 8]) -> __m256 {
    // Half h of bXY holds frame X (h = 0) or Y (h = 1): b0..b3.
    let b01 = fold4(a[0], a[1]);
    let b23 = fold4(a[2], a[3]);
    let b45 = fold4(a[4], a[5]);
    let b67 = fold4(a[6], a[7]);
    // Per half [x.b0 + x.b2, x.b1 + x.b3, y.b0 + y.b2, y.b1 + y.b3]: r0 has frames 0, 2
    // (low half) and 1, 3 (high); r1 frames 4, 6 and 5, 7.
    let r0 = _mm256_add_ps(
        _mm256_shuffle_ps::<0x44>(b01, b23),
        _mm256_shuffle_ps::<0xEE>(b01, b23),
    );
    let r1 = _mm256_add_ps(
        _mm256_shuffle_ps::<0x44>(b45, b67),
        _mm256_shuffle_ps::<0xEE>(b45, b67),
    );
    // Per half: c0 + c1 of each frame: low [f0, f2, f4, f6], high [f1, f3, f5, f7].
    let t = _mm256_add_ps(
        _mm256_shuffle_ps::<0x88>(r0, r1),
        _mm256_shuffle_ps::<0xDD>(r0, r1),
    );
    _mm256_permutevar8x32_ps(t, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7))
}

/// Which sinc kernel a loop runs (const-generic parameter of [`sinc_frames`]).
const POLY: u8 = 0;
const BAND: u8 = 1;

/// Where eight consecutive frames read, worked out in vectors (the scalar set-up per
/// frame — phase, weight, two pointers — cost about as many instructions as a 48-tap
/// frame's multiply-adds): per frame, its row's offset in the table, its first source
/// sample's offset from `base` and its weight `t` towards the next row.
struct Reads8 {
    row: [i32; 8],
    x: [i32; 8],
    t: [f32; 8],
}

/// The fixed set-up of a call's [`Reads8`]: each lane's position offset `f · step`, the
/// phase shift (bits below the phase), `2^-shift`, the floats per row and the first
/// tap's offset from a position's integer part.
#[derive(Clone, Copy)]
struct ReadPlan {
    lane_steps: __m256i,
    shift: __m128i,
    low_mask: __m256i,
    inv: __m256,
    row_len: __m256i,
    first_tap: __m256i,
}

impl ReadPlan {
    /// For `step` with `shift` fraction bits below the phase, rows of `row_len` floats
    /// and `half` taps either side (reads `i - (half - 1) ..= i + half`).
    #[inline(always)]
    unsafe fn new(step: u32, shift: u32, row_len: usize, half: u32) -> Self {
        let s = step as i32;
        // Exact in i32 arithmetic: `in_range` bounds frac + (frames - 1)·step by u32::MAX,
        // and wrapping adds of the bit patterns are the u32 sums.
        let lane_steps = _mm256_mullo_epi32(
            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
            _mm256_set1_epi32(s),
        );
        Self {
            lane_steps,
            shift: _mm_cvtsi32_si128(shift as i32),
            low_mask: _mm256_set1_epi32((1i32 << shift) - 1),
            inv: _mm256_set1_ps(f32::from_bits((127 - shift) << 23)),
            row_len: _mm256_set1_epi32(row_len as i32),
            first_tap: _mm256_set1_epi32(1 - half as i32),
        }
    }

    /// The reads of frames at `p0 + f · step`, `f = 0 .. 8`: as `SincParams::band_phase`
    /// and `sinc::phase` per lane (the same integer operations; `t` is exact, a
    /// 14-bit-or-less integer times a power of two, so every path gets the same value).
    #[inline(always)]
    unsafe fn reads(&self, p0: u32) -> Reads8 {
        let p = _mm256_add_epi32(_mm256_set1_epi32(p0 as i32), self.lane_steps);
        let m = _mm256_and_si256(p, _mm256_set1_epi32(FRAC_MASK));
        let ph = _mm256_srl_epi32(m, self.shift);
        let low = _mm256_and_si256(m, self.low_mask);
        let t = _mm256_mul_ps(_mm256_cvtepi32_ps(low), self.inv);
        let i = _mm256_srli_epi32::<FRAC_BITS_I>(p);
        let mut r = Reads8 {
            row: [0; 8],
            x: [0; 8],
            t: [0.0; 8],
        };
        _mm256_storeu_si256(
            r.row.as_mut_ptr().cast(),
            _mm256_mullo_epi32(ph, self.row_len),
        );
        _mm256_storeu_si256(r.x.as_mut_ptr().cast(), _mm256_add_epi32(i, self.first_tap));
        _mm256_storeu_ps(r.t.as_mut_ptr(), t);
        r
    }
}

/// Asks for the cache lines of `bytes` bytes from `p` (any address: a prefetch never
/// faults).
#[inline(always)]
unsafe fn prefetch(p: *const f32, bytes: usize) {
    let p = p.cast::<i8>();
    // Every line the span touches, wherever it starts in its first line.
    for o in (0..bytes + 63).step_by(64) {
        _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(o));
    }
}

/// Every frame of a sinc call into `C` outputs with their own gain ramps, as the scalar
/// `mix_with` / `mix_pan_with` (output `c` gets `+= sample · gain_c(k)`): eight frames at
/// a time, their reads worked out together ([`ReadPlan`]), reduced together
/// ([`reduce8`]) with the gains applied in vectors, then the last frames one by one.
/// `ROW` is the band's row length when the caller knows it at compile time (the band
/// loop then unrolls), 0 when not (read from `sp`). Inlined into the `#[target_feature]`
/// entry point, so that the sample kernels inline into it.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // the kernel's inputs, outputs and frame count
unsafe fn sinc_frames<const C: usize, const K: u8, const ROW: usize>(
    table: &SincTable,
    sp: &SincParams,
    base: *const f32,
    span: Span,
    gains: &[Slope; C],
    out: [*mut f32; C],
    frames: usize,
) {
    let taps = if ROW == 0 { sp.taps() } else { ROW };
    let rows = if K == POLY {
        std::ptr::null()
    } else {
        table.bands()[sp.band].rows.as_ptr()
    };
    // Rates ≤ 1: `sp` has the polyphase table's shift, 16 taps either side, rows of 32.
    let plan = ReadPlan::new(span.step, sp.shift, taps, sp.half);
    let (poly, dpoly) = (table.poly.as_ptr(), table.dpoly.as_ptr());
    let pos = |k: usize| span.frac.wrapping_add((k as u32).wrapping_mul(span.step));
    let g0 = gains.map(|g| _mm256_set1_ps(g.start));
    let gd = gains.map(|g| _mm256_set1_ps(g.step));
    let mut kf = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let whole = frames / 8 * 8;
    // Bytes of table to prefetch per frame: two band rows. At rates ≤ 1 only the first line of each row (`prefetch` of 0 bytes): the one
    // polyphase table (256 KB) stays in L2, and whole rows measured slower (0.84–0.9×,
    // 64 voices at rates 0.71–0.99).
    let row_bytes = if K == POLY { 0 } else { 8 * taps };
    let mut r = plan.reads(pos(0));
    for k in (0..whole).step_by(8) {
        // The next block's rows, fetched while this one computes: the voices' tables
        // together outgrow the L2 cache and each frame's rows are at an unpredictable
        // phase, so without this the loads wait on L3. (After the last block this
        // fetches rows no frame reads: in the tables, harmless, cheaper than a branch.)
        let next = plan.reads(pos(k + 8));
        for &row in &next.row {
            let row = row as usize;
            if K == POLY {
                prefetch(poly.wrapping_add(row), row_bytes);
                prefetch(dpoly.wrapping_add(row), row_bytes);
            } else {
                prefetch(rows.wrapping_add(row), row_bytes);
            }
        }
        let mut sums = [_mm256_setzero_ps(); 8];
        for (f, s) in sums.iter_mut().enumerate() {
            let tv = _mm256_set1_ps(r.t[f]);
            let x = base.offset(r.x[f] as isize);
            let row = r.row[f] as usize;
            *s = if K == POLY {
                poly_dot(poly.add(row), dpoly.add(row), x, tv)
            } else {
                band_dot(rows.add(row), x, tv, taps)
            };
        }
        let v = reduce8(&sums);
        for c in 0..C {
            let g = _mm256_add_ps(g0[c], _mm256_mul_ps(kf, gd[c]));
            let o = out[c].add(k);
            _mm256_storeu_ps(o, _mm256_add_ps(_mm256_loadu_ps(o), _mm256_mul_ps(v, g)));
        }
        kf = _mm256_add_ps(kf, _mm256_set1_ps(8.0));
        r = next;
    }
    for k in whole..frames {
        let acc = if K == POLY {
            poly_acc(table, base, pos(k))
        } else {
            band_acc(rows, sp, base, pos(k))
        };
        let v = hsum8(acc);
        for (o, &g) in out.iter().zip(gains) {
            *o.add(k) += v * gain_at(g, k);
        }
    }
}

/// Sinc on AVX2 + FMA, every frame (no scalar tail needed). AVX-512 CPUs run it too:
/// this machine has no AVX-512, so a 16-lane version could not be checked against the
/// reference here and is not included. The first octave's bands (40 to 64 taps: the
/// usual pitch-ups) get loops compiled for their row length.
#[target_feature(enable = "avx2,fma")]
unsafe fn sinc_avx2<const C: usize>(
    table: &SincTable,
    base: *const f32,
    span: Span,
    gains: &[Slope; C],
    out: [*mut f32; C],
    frames: usize,
) -> usize {
    let sp = SincParams::new(span.step);
    if sp.poly {
        sinc_frames::<C, POLY, 0>(table, &sp, base, span, gains, out, frames);
    } else {
        match sp.taps() {
            40 => sinc_frames::<C, BAND, 40>(table, &sp, base, span, gains, out, frames),
            48 => sinc_frames::<C, BAND, 48>(table, &sp, base, span, gains, out, frames),
            56 => sinc_frames::<C, BAND, 56>(table, &sp, base, span, gains, out, frames),
            64 => sinc_frames::<C, BAND, 64>(table, &sp, base, span, gains, out, frames),
            _ => sinc_frames::<C, BAND, 0>(table, &sp, base, span, gains, out, frames),
        }
    }
    frames
}

/// Sinc on the family `isa` (nothing for the scalar reference).
#[inline(always)]
pub(super) unsafe fn sinc_on<const C: usize>(
    isa: Isa,
    table: &SincTable,
    base: *const f32,
    span: Span,
    gains: &[Slope; C],
    out: [*mut f32; C],
    frames: usize,
) -> usize {
    match isa {
        Isa::Scalar => 0,
        Isa::Avx2 | Isa::Avx512 => sinc_avx2::<C>(table, base, span, gains, out, frames),
    }
}
