//! AVX2 and AVX-512F kernels.
//!
//! Each kernel evaluates, per lane, exactly the f32 operations of its scalar reference in
//! `scalar.rs` / `sinc.rs` (same association; FMA exactly where the reference calls
//! `mul_add` — only the sinc band kernels above rate 1), so results are bit-identical to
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
//! * AVX2, rate up to 15/7 ≈ 2.1: two 8-sample loads (at the neighbour's offset and 8
//!   after it), two permutes and a blend per neighbour;
//! * AVX-512, rate up to ≈ 1.9 (cubic) or ≈ 2 (nearest, linear): one two-source
//!   `permutex2var` per neighbour from a 32-sample window;
//! * AVX-512, rate up to ≈ 4: two permutes and a blend per neighbour from a 64-sample
//!   window;
//! * otherwise, and for the last blocks when the window would run past the end of `src`:
//!   gathers.
//!
//! Every path reads the same sample values, so the choice never changes a result.
//!
//! # One driver, two widths
//!
//! The nearest, linear and cubic kernels and their `mix` / `mix_pan` loops are written
//! once, generic over a [`Width`]: a marker type ([`Avx2`], 8 lanes, or [`Avx512`], 16
//! lanes) whose associated functions are the few intrinsics the kernels use, plus the
//! width's own window fetch (the paths above). The generic code is `#[inline(always)]`
//! and instantiated only inside the `#[target_feature]` entry points ([`drive_avx2`],
//! [`drive_avx512`]), so each instance compiles to straight-line code for its
//! instruction set, as if written out by hand. Sinc has an AVX2 (+ FMA) kernel only,
//! vectorised across taps and reducing eight frames at a time; AVX-512 CPUs run it too.
//! Per block of eight frames it works out the frames' rows, source offsets and weights
//! in vectors (`sinc::ReadPlan`) and prefetches the next block's table rows: a frame reads
//! 256–384 bytes of table at an unpredictable phase, and the tables a spread of rates
//! touches (≈ 1 MB for rates 0.7–1.4) outgrow the L2 cache, so that traffic, not the
//! arithmetic, sets the speed.
//!
//! # Safety
//!
//! Every function here requires (a) that the CPU supports the features it enables (for
//! the generic code: the features of its [`Width`]);
//! (b) that the span was bounds-checked by `Interpolator` against `src`, so that every
//! index the tier reads lies inside `src` — inside, `base` is `src.as_ptr().add(span.start)`
//! and `avail` is `src.len() - span.start`, which bounds the windows; (c) fewer than 2^24
//! frames, so that frame numbers counted in f32 (stepped by the lane count) stay exact.

use std::arch::x86_64::*;

use super::sinc::SincTable;
use super::{Interpolation, PanVoice, Slope, Span, FRAC_BITS, FRAC_ONE, MANY_FRAMES};
use crate::dsp::simd::Isa;

mod sinc;
use sinc::sinc_on;

const FRAC_MASK: i32 = (FRAC_ONE - 1) as i32;
const INV_ONE: f32 = 1.0 / FRAC_ONE as f32;
const FRAC_BITS_I: i32 = FRAC_BITS as i32;

/// Fetch paths (const-generic parameters of the sample functions): one permute per
/// neighbour from a window (AVX2: an 8-sample load per neighbour; AVX-512: a 32-sample
/// window) …
const ONE: u8 = 0;
/// … two permutes and a blend per neighbour (AVX2: 16 samples; AVX-512: 64) …
const TWO: u8 = 1;
/// … or one gather per neighbour.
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
// The lane widths
// ---------------------------------------------------------------------------------------

/// A lane width: its vector types and the intrinsics the kernels use.
///
/// Every `unsafe fn` here may be called only on a CPU with the width's features, and only
/// from the generic code below, which is instantiated only inside `#[target_feature]`
/// entry points: `#[inline(always)]` makes them part of those functions, compiled for
/// their features. The memory functions also need every address they touch to lie in
/// `src` or the output (see the module documentation).
trait Width {
    /// f32 lanes per vector.
    const LANES: usize;
    /// `LANES` f32.
    type F: Copy;
    /// `LANES` i32.
    type I: Copy;
    /// The fetch path for blocks of a tier reading `taps` neighbours at `step`, and the
    /// window extent past the first lane's index `i0 - before` it needs.
    fn plan(step: u32, taps: usize) -> (u8, usize);
    /// Every lane `x`.
    unsafe fn splat(x: f32) -> Self::F;
    /// Every lane `x`.
    unsafe fn splat_i(x: i32) -> Self::I;
    /// `0, 1, …, LANES − 1`.
    unsafe fn lane_index() -> Self::I;
    unsafe fn add(a: Self::F, b: Self::F) -> Self::F;
    unsafe fn sub(a: Self::F, b: Self::F) -> Self::F;
    unsafe fn mul(a: Self::F, b: Self::F) -> Self::F;
    unsafe fn add_i(a: Self::I, b: Self::I) -> Self::I;
    unsafe fn sub_i(a: Self::I, b: Self::I) -> Self::I;
    /// The low 32 bits of each lane's product.
    unsafe fn mullo_i(a: Self::I, b: Self::I) -> Self::I;
    unsafe fn and_i(a: Self::I, b: Self::I) -> Self::I;
    /// Each lane shifted right (logically) by [`FRAC_BITS`]: a position's integer part.
    unsafe fn int_part(p: Self::I) -> Self::I;
    /// Each lane converted to f32.
    unsafe fn to_f32(i: Self::I) -> Self::F;
    /// `LANES` samples from `p` (unaligned).
    unsafe fn load(p: *const f32) -> Self::F;
    /// `LANES` samples to `p` (unaligned).
    unsafe fn store(p: *mut f32, v: Self::F);
    /// Lane `l` is `base[idx[l]]`.
    unsafe fn gather(base: *const f32, idx: Self::I) -> Self::F;
    /// Neighbour `t` of lane `l` is `w[rel[l] + t]`, for `t < N`, fetched by path `P`
    /// ([`ONE`] or [`TWO`]) from the window of the extent [`plan`](Self::plan) gave.
    unsafe fn window<const N: usize, const P: u8>(w: *const f32, rel: Self::I) -> [Self::F; N];
}

/// Defines [`Width`] functions that are one intrinsic each:
/// `name(args) -> type = intrinsic;` calls the intrinsic on the arguments in order.
macro_rules! one_intrinsic {
    ($($name:ident($($arg:ident: $t:ty),*) -> $r:ty = $intrinsic:expr;)*) => {
        $(
            #[inline(always)]
            unsafe fn $name($($arg: $t),*) -> $r {
                $intrinsic($($arg),*)
            }
        )*
    };
}

/// AVX2, 8 lanes.
enum Avx2 {}

// SAFETY (every function of the impl): each is one or a few AVX2 intrinsics, which
// need only what the trait requires of its callers: an AVX2 CPU, and for `load`,
// `store`, `gather` and `window` addresses inside `src` or the output.
impl Width for Avx2 {
    const LANES: usize = 8;
    type F = __m256;
    type I = __m256i;

    fn plan(step: u32, taps: usize) -> (u8, usize) {
        let rel = max_rel(step, 8);
        if rel < 8 {
            (ONE, taps + 7)
        } else if rel < 16 {
            // Each neighbour reads its own two 8-sample loads (see `window`).
            (TWO, taps + 15)
        } else {
            (GATHER, 0)
        }
    }
    one_intrinsic! {
        splat(x: f32) -> __m256 = _mm256_set1_ps;
        splat_i(x: i32) -> __m256i = _mm256_set1_epi32;
        add(a: __m256, b: __m256) -> __m256 = _mm256_add_ps;
        sub(a: __m256, b: __m256) -> __m256 = _mm256_sub_ps;
        mul(a: __m256, b: __m256) -> __m256 = _mm256_mul_ps;
        add_i(a: __m256i, b: __m256i) -> __m256i = _mm256_add_epi32;
        sub_i(a: __m256i, b: __m256i) -> __m256i = _mm256_sub_epi32;
        mullo_i(a: __m256i, b: __m256i) -> __m256i = _mm256_mullo_epi32;
        and_i(a: __m256i, b: __m256i) -> __m256i = _mm256_and_si256;
        int_part(p: __m256i) -> __m256i = _mm256_srli_epi32::<FRAC_BITS_I>;
        to_f32(i: __m256i) -> __m256 = _mm256_cvtepi32_ps;
        load(p: *const f32) -> __m256 = _mm256_loadu_ps;
        store(p: *mut f32, v: __m256) -> () = _mm256_storeu_ps;
    }
    #[inline(always)]
    unsafe fn lane_index() -> __m256i {
        _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)
    }
    #[inline(always)]
    unsafe fn gather(base: *const f32, idx: __m256i) -> __m256 {
        _mm256_i32gather_ps::<4>(base, idx)
    }
    #[inline(always)]
    unsafe fn window<const N: usize, const P: u8>(w: *const f32, rel: __m256i) -> [__m256; N] {
        let mut x = [_mm256_setzero_ps(); N];
        if P == ONE {
            // Offsets below 8: one 8-sample load per neighbour, permuted.
            for (t, v) in x.iter_mut().enumerate() {
                *v = _mm256_permutevar8x32_ps(_mm256_loadu_ps(w.add(t)), rel);
            }
        } else {
            // Offsets below 16: neighbour `t` from the loads at `w + t` and `w + t + 8`,
            // so every neighbour permutes by the same `rel` (the permutes use its low 3
            // bits) and blends by the same lanes (`rel > 7`): loads are cheap, the
            // shuffle ports are not (one compare in all, no index additions).
            let from_hi = _mm256_castsi256_ps(_mm256_cmpgt_epi32(rel, _mm256_set1_epi32(7)));
            for (t, v) in x.iter_mut().enumerate() {
                let a = _mm256_permutevar8x32_ps(_mm256_loadu_ps(w.add(t)), rel);
                let b = _mm256_permutevar8x32_ps(_mm256_loadu_ps(w.add(t + 8)), rel);
                *v = _mm256_blendv_ps(a, b, from_hi);
            }
        }
        x
    }
}

/// AVX-512F, 16 lanes.
enum Avx512 {}

// SAFETY (every function of the impl): each is one or a few AVX-512F intrinsics, which
// need only what the trait requires of its callers: an AVX-512F CPU, and for `load`,
// `store`, `gather` and `window` addresses inside `src` or the output.
impl Width for Avx512 {
    const LANES: usize = 16;
    type F = __m512;
    type I = __m512i;

    fn plan(step: u32, taps: usize) -> (u8, usize) {
        let reach = max_rel(step, 16) as usize + taps - 1;
        if reach < 32 {
            (ONE, 32)
        } else if reach < 64 {
            (TWO, 64)
        } else {
            (GATHER, 0)
        }
    }
    one_intrinsic! {
        splat(x: f32) -> __m512 = _mm512_set1_ps;
        splat_i(x: i32) -> __m512i = _mm512_set1_epi32;
        add(a: __m512, b: __m512) -> __m512 = _mm512_add_ps;
        sub(a: __m512, b: __m512) -> __m512 = _mm512_sub_ps;
        mul(a: __m512, b: __m512) -> __m512 = _mm512_mul_ps;
        add_i(a: __m512i, b: __m512i) -> __m512i = _mm512_add_epi32;
        sub_i(a: __m512i, b: __m512i) -> __m512i = _mm512_sub_epi32;
        mullo_i(a: __m512i, b: __m512i) -> __m512i = _mm512_mullo_epi32;
        and_i(a: __m512i, b: __m512i) -> __m512i = _mm512_and_si512;
        int_part(p: __m512i) -> __m512i = _mm512_srli_epi32::<FRAC_BITS>;
        to_f32(i: __m512i) -> __m512 = _mm512_cvtepi32_ps;
        load(p: *const f32) -> __m512 = _mm512_loadu_ps;
        store(p: *mut f32, v: __m512) -> () = _mm512_storeu_ps;
    }
    #[inline(always)]
    unsafe fn lane_index() -> __m512i {
        _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)
    }
    #[inline(always)]
    unsafe fn gather(base: *const f32, idx: __m512i) -> __m512 {
        _mm512_i32gather_ps::<4>(idx, base)
    }
    #[inline(always)]
    unsafe fn window<const N: usize, const P: u8>(w: *const f32, rel: __m512i) -> [__m512; N] {
        let mut x = [_mm512_setzero_ps(); N];
        let mut rel = rel;
        let w0 = _mm512_loadu_ps(w);
        let w1 = _mm512_loadu_ps(w.add(16));
        if P == ONE {
            // Offsets below 32: one two-source permute per neighbour.
            for v in x.iter_mut() {
                *v = _mm512_permutex2var_ps(w0, rel, w1);
                rel = _mm512_add_epi32(rel, _mm512_set1_epi32(1));
            }
        } else {
            // Offsets below 64: the permutes use the low 5 index bits; bit 5 picks the half.
            let w2 = _mm512_loadu_ps(w.add(32));
            let w3 = _mm512_loadu_ps(w.add(48));
            for v in x.iter_mut() {
                let upper = _mm512_cmpge_epi32_mask(rel, _mm512_set1_epi32(32));
                let a = _mm512_permutex2var_ps(w0, rel, w1);
                let b = _mm512_permutex2var_ps(w2, rel, w3);
                *v = _mm512_mask_blend_ps(upper, a, b);
                rel = _mm512_add_epi32(rel, _mm512_set1_epi32(1));
            }
        }
        x
    }
}

// ---------------------------------------------------------------------------------------
// Nearest, linear and cubic, for any width
// ---------------------------------------------------------------------------------------

/// Each lane's position fraction as f32 (as `frac_f32`).
#[inline(always)]
unsafe fn frac<W: Width>(p: W::I) -> W::F {
    let m = W::and_i(p, W::splat_i(FRAC_MASK));
    W::mul(W::to_f32(m), W::splat(INV_ONE))
}

/// The `N` consecutive neighbours (`i - before .. i - before + N`) of each lane's index,
/// fetched by path `P`; `p0` is the first lane's position.
#[inline(always)]
unsafe fn taps<W: Width, const N: usize, const P: u8>(
    base: *const f32,
    before: usize,
    p: W::I,
    p0: u32,
) -> [W::F; N] {
    let i = W::int_part(p);
    if P == GATHER {
        let mut x = [W::splat(0.0); N];
        let mut b = base.sub(before);
        for v in x.iter_mut() {
            *v = W::gather(b, i);
            b = b.add(1);
        }
        return x;
    }
    let i0 = (p0 >> FRAC_BITS) as usize;
    let rel = W::sub_i(i, W::splat_i(i0 as i32));
    W::window::<N, P>(base.add(i0).sub(before), rel)
}

/// A tier's per-lane arithmetic: the f32 operations of its scalar reference, in order.
trait Tier {
    /// Neighbours read.
    const TAPS: usize;
    /// Of which before the position's integer part.
    const BEFORE: usize;
    /// The interpolated samples at positions `p` (first lane `p0`), fetched by path `P`.
    #[inline(always)]
    unsafe fn sample<W: Width, const P: u8>(base: *const f32, p: W::I, p0: u32) -> W::F {
        Self::combine::<W>(Self::fetch::<W, P>(base, p, p0), p)
    }
    /// The neighbours [`sample`](Self::sample) reads (the first `TAPS`; the rest zero).
    unsafe fn fetch<W: Width, const P: u8>(base: *const f32, p: W::I, p0: u32) -> [W::F; 4];
    /// [`sample`](Self::sample)'s arithmetic on the neighbours `x` at positions `p`.
    unsafe fn combine<W: Width>(x: [W::F; 4], p: W::I) -> W::F;
}

enum Nearest {}
enum Linear {}
enum Cubic {}

// SAFETY (the three impls): arithmetic on `taps`, whose requirements the callers meet.
impl Tier for Nearest {
    const TAPS: usize = 1;
    const BEFORE: usize = 0;
    #[inline(always)]
    unsafe fn fetch<W: Width, const P: u8>(base: *const f32, p: W::I, p0: u32) -> [W::F; 4] {
        let [x0] = taps::<W, 1, P>(base, 0, p, p0);
        [x0, x0, x0, x0]
    }
    #[inline(always)]
    unsafe fn combine<W: Width>(x: [W::F; 4], _p: W::I) -> W::F {
        x[0]
    }
}

impl Tier for Linear {
    const TAPS: usize = 2;
    const BEFORE: usize = 0;
    #[inline(always)]
    unsafe fn fetch<W: Width, const P: u8>(base: *const f32, p: W::I, p0: u32) -> [W::F; 4] {
        let [x0, x1] = taps::<W, 2, P>(base, 0, p, p0);
        [x0, x1, x0, x1]
    }
    #[inline(always)]
    unsafe fn combine<W: Width>(x: [W::F; 4], p: W::I) -> W::F {
        let [x0, x1, ..] = x;
        W::add(x0, W::mul(W::sub(x1, x0), frac::<W>(p)))
    }
}

impl Tier for Cubic {
    const TAPS: usize = 4;
    const BEFORE: usize = 1;
    #[inline(always)]
    unsafe fn fetch<W: Width, const P: u8>(base: *const f32, p: W::I, p0: u32) -> [W::F; 4] {
        taps::<W, 4, P>(base, 1, p, p0)
    }
    #[inline(always)]
    unsafe fn combine<W: Width>(x: [W::F; 4], p: W::I) -> W::F {
        let [xm1, x0, x1, x2] = x;
        let f = frac::<W>(p);
        let half = W::splat(0.5);
        let c1 = W::mul(half, W::sub(x1, xm1));
        let d = W::sub(x0, x1);
        let c3 = W::add(d, W::mul(half, W::add(d, W::sub(x2, xm1))));
        let c2 = W::add(W::sub(xm1, x0), W::sub(c1, c3));
        let f2 = W::mul(f, f);
        let lo = W::add(W::mul(c1, f), x0);
        let hi = W::add(W::mul(c3, f), c2);
        W::add(lo, W::mul(hi, f2))
    }
}

/// Loop state of a driver: positions, first-lane position, frame numbers (as f32).
struct Pos<W: Width> {
    p: W::I,
    p0: u32,
    kf: W::F,
    k: usize,
}

impl<W: Width> Pos<W> {
    #[inline(always)]
    unsafe fn new(span: Span) -> Self {
        let lane = W::lane_index();
        Self {
            p: W::add_i(
                W::splat_i(span.frac as i32),
                W::mullo_i(lane, W::splat_i(span.step as i32)),
            ),
            p0: span.frac,
            kf: W::to_f32(lane),
            k: 0,
        }
    }

    #[inline(always)]
    unsafe fn advance(&mut self, step: u32) {
        let dp = step.wrapping_mul(W::LANES as u32);
        self.p = W::add_i(self.p, W::splat_i(dp as i32));
        self.p0 = self.p0.wrapping_add(dp);
        self.kf = W::add(self.kf, W::splat(W::LANES as f32));
        self.k += W::LANES;
    }
}

/// Frames `at.k .. end` (whole vectors) by fetch path `P`, into `C` outputs with their
/// own gain ramps: output `c` gets `+= sample · (start_c + k · step_c)`.
#[inline(always)]
unsafe fn run<W: Width, T: Tier, const C: usize, const P: u8>(
    base: *const f32,
    step: u32,
    gains: &[Slope; C],
    out: [*mut f32; C],
    at: &mut Pos<W>,
    end: usize,
) {
    let g0 = gains.map(|g| W::splat(g.start));
    let gd = gains.map(|g| W::splat(g.step));
    while at.k < end {
        let s = T::sample::<W, P>(base, at.p, at.p0);
        for ((o, &g0), &gd) in out.iter().zip(&g0).zip(&gd) {
            let g = W::add(g0, W::mul(at.kf, gd));
            let o = o.add(at.k);
            W::store(o, W::add(W::load(o), W::mul(s, g)));
        }
        at.advance(step);
    }
}

/// The whole vectors among `frames` frames of tier `T` into `C` outputs: the windowed
/// path while the windows fit in `src`, then gathers. Returns the frames done.
#[inline(always)]
unsafe fn drive<W: Width, T: Tier, const C: usize>(
    base: *const f32,
    avail: usize,
    span: Span,
    gains: &[Slope; C],
    out: [*mut f32; C],
    frames: usize,
) -> usize {
    let n = frames / W::LANES * W::LANES;
    let (fetch, extent) = W::plan(span.step, T::TAPS);
    let fast = if fetch == GATHER {
        0
    } else {
        window_frames(span, n, W::LANES, avail + T::BEFORE, extent)
    };
    let mut at = Pos::<W>::new(span);
    match fetch {
        ONE => run::<W, T, C, ONE>(base, span.step, gains, out, &mut at, fast),
        TWO => run::<W, T, C, TWO>(base, span.step, gains, out, &mut at, fast),
        _ => {}
    }
    run::<W, T, C, GATHER>(base, span.step, gains, out, &mut at, n);
    n
}

/// [`drive`] compiled for AVX2.
#[target_feature(enable = "avx2")]
unsafe fn drive_avx2<T: Tier, const C: usize>(
    base: *const f32,
    avail: usize,
    span: Span,
    gains: &[Slope; C],
    out: [*mut f32; C],
    frames: usize,
) -> usize {
    drive::<Avx2, T, C>(base, avail, span, gains, out, frames)
}

/// [`drive`] compiled for AVX-512F.
#[target_feature(enable = "avx512f")]
unsafe fn drive_avx512<T: Tier, const C: usize>(
    base: *const f32,
    avail: usize,
    span: Span,
    gains: &[Slope; C],
    out: [*mut f32; C],
    frames: usize,
) -> usize {
    drive::<Avx512, T, C>(base, avail, span, gains, out, frames)
}

/// [`drive`] on the family `isa` (nothing for the scalar reference).
#[inline(always)]
unsafe fn drive_on<T: Tier, const C: usize>(
    isa: Isa,
    base: *const f32,
    avail: usize,
    span: Span,
    gains: &[Slope; C],
    out: [*mut f32; C],
    frames: usize,
) -> usize {
    match isa {
        Isa::Scalar => 0,
        Isa::Avx2 => drive_avx2::<T, C>(base, avail, span, gains, out, frames),
        Isa::Avx512 => drive_avx512::<T, C>(base, avail, span, gains, out, frames),
    }
}

// ---------------------------------------------------------------------------------------
// Several panned voices per call, the outputs kept out of the voices' memory traffic
// ---------------------------------------------------------------------------------------

/// `B` whole vectors (the whole call) of one voice by fetch path `P`, added into the
/// stereo accumulators `acc` exactly as [`run`] adds into memory (`acc + s · g`, lane
/// by lane), so the result is the same as mixing the voices one after the other.
#[inline(always)]
unsafe fn run_acc<W: Width, T: Tier, const B: usize, const P: u8>(
    base: *const f32,
    step: u32,
    gains: &[Slope; 2],
    acc: &mut [[W::F; 2]; B],
    at: &mut Pos<W>,
) {
    let g0 = gains.map(|g| W::splat(g.start));
    let gd = gains.map(|g| W::splat(g.step));
    // Software-pipelined: the neighbours of vector `b + 1` are fetched before vector
    // `b`'s arithmetic, so the loads and permutes (the chain's first ~10 cycles) are done
    // by the time the arithmetic that needs them is issued, and fewer waiting
    // operations fill the out-of-order window. Same operations on the same values.
    let mut x = T::fetch::<W, P>(base, at.p, at.p0);
    for (b, a) in acc.iter_mut().enumerate() {
        let (p, kf) = (at.p, at.kf);
        at.advance(step);
        // The last vector fetches nothing more: the window check covered `B` vectors.
        let next = if b + 1 < B {
            T::fetch::<W, P>(base, at.p, at.p0)
        } else {
            x
        };
        let s = T::combine::<W>(x, p);
        for ((v, &g0), &gd) in a.iter_mut().zip(&g0).zip(&gd) {
            let g = W::add(g0, W::mul(kf, gd));
            *v = W::add(*v, W::mul(s, g));
        }
        x = next;
    }
}

/// Mono voices of tier `T` into stereo outputs of exactly `B · LANES` frames, in
/// order. The accumulators `acc` live across voices whose windows fit in their
/// sources (the usual case); any other voice goes through [`drive`] and the scalar
/// reference between a store and a reload. Voices that fail `ok` are skipped (as
/// `mix_pan` skips an out-of-range span).
///
/// On AVX2 the sixteen accumulators (8 vectors × 2 channels) are all sixteen `ymm`
/// registers, so the compiler keeps them in a stack array (one load-add and one store
/// per vector and channel, forwarded from the store before) and rolls the `B` loop: 60
/// instructions per 8 frames of cubic at rates ≤ 1, 73 at rates up to 2.1 (2026-12,
/// objdump). Measured on Zen 3 (AVX2, no AVX-512), `bench_voices` kernel column, and
/// kept as it is because both were slower: block-outer (every voice into one block's two
/// accumulators, held in registers, set-up once per call) lost ≈ 10 %, and with one
/// fetch path per batch of voices (no branch per voice and block) ≈ 20 %: the cost
/// is in the window permutes, not in the accumulators' memory traffic. Fused
/// multiply-adds in the Hermite polynomial and the mix bought 1.08–1.12× on the kernel,
/// below the 1.25× that would justify changing the game tier's bits, so the reference
/// stays unfused.
#[inline(always)]
unsafe fn drive_many<W: Width, T: Tier, const B: usize>(
    voices: &[PanVoice<'_>],
    ok: &impl Fn(&PanVoice<'_>) -> bool,
    out: [*mut f32; 2],
) {
    let n = B * W::LANES;
    // acc[b][c]: vector `b` of channel `c`.
    let mut acc = [[W::splat(0.0); 2]; B];
    let load = |acc: &mut [[W::F; 2]; B]| {
        for (b, a) in acc.iter_mut().enumerate() {
            for (v, o) in a.iter_mut().zip(out) {
                *v = W::load(o.add(b * W::LANES));
            }
        }
    };
    let store = |acc: &[[W::F; 2]; B]| {
        for (b, a) in acc.iter().enumerate() {
            for (v, o) in a.iter().zip(out) {
                W::store(o.add(b * W::LANES), *v);
            }
        }
    };
    load(&mut acc);
    for v in voices {
        if !ok(v) {
            continue;
        }
        // SAFETY: `ok` checked the span against `src`.
        let base = v.src.as_ptr().add(v.span.start);
        let avail = v.src.len() - v.span.start;
        let (fetch, extent) = W::plan(v.span.step, T::TAPS);
        let windowed = fetch != GATHER
            && window_frames(v.span, n, W::LANES, avail + T::BEFORE, extent) == n;
        if windowed {
            let mut at = Pos::<W>::new(v.span);
            if fetch == ONE {
                run_acc::<W, T, B, ONE>(base, v.span.step, &v.gains, &mut acc, &mut at);
            } else {
                run_acc::<W, T, B, TWO>(base, v.span.step, &v.gains, &mut acc, &mut at);
            }
        } else {
            store(&acc);
            drive::<W, T, 2>(base, avail, v.span, &v.gains, out, n);
            load(&mut acc);
        }
    }
    store(&acc);
}

/// [`drive_many`] compiled for AVX2 (64 frames: 8 vectors).
#[target_feature(enable = "avx2")]
unsafe fn drive_many_avx2<T: Tier>(
    voices: &[PanVoice<'_>],
    ok: &impl Fn(&PanVoice<'_>) -> bool,
    out: [*mut f32; 2],
) {
    drive_many::<Avx2, T, 8>(voices, ok, out);
}

/// [`drive_many`] compiled for AVX-512F (64 frames: 4 vectors).
#[target_feature(enable = "avx512f")]
unsafe fn drive_many_avx512<T: Tier>(
    voices: &[PanVoice<'_>],
    ok: &impl Fn(&PanVoice<'_>) -> bool,
    out: [*mut f32; 2],
) {
    drive_many::<Avx512, T, 4>(voices, ok, out);
}

/// `Interpolator::mix_pan_many` of tier `kind` on the family `isa` for outputs of
/// [`MANY_FRAMES`] frames: returns `false` (nothing done) for the scalar family and
/// for sinc, which the caller then mixes voice by voice.
pub(super) unsafe fn mix_pan_many(
    isa: Isa,
    kind: Interpolation,
    voices: &[PanVoice<'_>],
    // Generic, not `dyn`: inlined into the kernels, no call (and `vzeroupper`) per voice.
    ok: &impl Fn(&PanVoice<'_>) -> bool,
    out_l: &mut [f32; MANY_FRAMES],
    out_r: &mut [f32; MANY_FRAMES],
) -> bool {
    let out = [out_l.as_mut_ptr(), out_r.as_mut_ptr()];
    match (isa, kind) {
        (Isa::Scalar, _) | (_, Interpolation::Sinc) => return false,
        (Isa::Avx2, Interpolation::Nearest) => drive_many_avx2::<Nearest>(voices, ok, out),
        (Isa::Avx2, Interpolation::Linear) => drive_many_avx2::<Linear>(voices, ok, out),
        (Isa::Avx2, Interpolation::Cubic) => drive_many_avx2::<Cubic>(voices, ok, out),
        (Isa::Avx512, Interpolation::Nearest) => drive_many_avx512::<Nearest>(voices, ok, out),
        (Isa::Avx512, Interpolation::Linear) => drive_many_avx512::<Linear>(voices, ok, out),
        (Isa::Avx512, Interpolation::Cubic) => drive_many_avx512::<Cubic>(voices, ok, out),
    }
    true
}

// ---------------------------------------------------------------------------------------
// Entry points
// ---------------------------------------------------------------------------------------

/// `Interpolator::mix` of tier `kind` on the family `isa`: returns the frames done, from
/// the first (whole vectors; every frame for sinc, none for the scalar family).
pub(super) unsafe fn mix(
    isa: Isa,
    kind: Interpolation,
    table: &SincTable,
    src: &[f32],
    span: Span,
    gain: Slope,
    out: &mut [f32],
) -> usize {
    // SAFETY: the span was checked against `src`, so `span.start <= src.len()`.
    let base = src.as_ptr().add(span.start);
    let avail = src.len() - span.start;
    let (gains, frames, o) = ([gain], out.len(), [out.as_mut_ptr()]);
    match kind {
        Interpolation::Nearest => drive_on::<Nearest, 1>(isa, base, avail, span, &gains, o, frames),
        Interpolation::Linear => drive_on::<Linear, 1>(isa, base, avail, span, &gains, o, frames),
        Interpolation::Cubic => drive_on::<Cubic, 1>(isa, base, avail, span, &gains, o, frames),
        Interpolation::Sinc => sinc_on::<1>(isa, table, base, span, &gains, o, frames),
    }
}

/// `Interpolator::mix_pan` of tier `kind` on the family `isa`, like [`mix`]; the outputs
/// have one length.
#[allow(clippy::too_many_arguments)] // `mix`'s arguments and a second output
pub(super) unsafe fn mix_pan(
    isa: Isa,
    kind: Interpolation,
    table: &SincTable,
    src: &[f32],
    span: Span,
    gains: &[Slope; 2],
    out_l: &mut [f32],
    out_r: &mut [f32],
) -> usize {
    // SAFETY: as in `mix`.
    let base = src.as_ptr().add(span.start);
    let avail = src.len() - span.start;
    let frames = out_l.len().min(out_r.len());
    let o = [out_l.as_mut_ptr(), out_r.as_mut_ptr()];
    match kind {
        Interpolation::Nearest => drive_on::<Nearest, 2>(isa, base, avail, span, gains, o, frames),
        Interpolation::Linear => drive_on::<Linear, 2>(isa, base, avail, span, gains, o, frames),
        Interpolation::Cubic => drive_on::<Cubic, 2>(isa, base, avail, span, gains, o, frames),
        Interpolation::Sinc => sinc_on::<2>(isa, table, base, span, gains, o, frames),
    }
}
