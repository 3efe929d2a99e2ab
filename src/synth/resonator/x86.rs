//! AVX2 and AVX-512F kernels of the resonator bank.
//!
//! Each kernel performs, lane by lane, exactly the operations of [`scalar::run`] in the
//! same order (separate multiplies and adds, no FMA; lanes accumulate in group order;
//! the same halving reduction), so results are bit-identical to the reference on
//! every CPU. Lanes are modes and the loop over samples runs inside: a tile of groups
//! keeps its poles and states in registers for the whole chunk, with enough
//! independent chains (4 vectors) to hide the latency of the complex multiply.
//! With AVX2 a group is two vectors (its lanes `0..W/2` and `W/2..W`), so the last
//! tile also takes the first halving step of the reduction (the two halves' sum) and
//! stores one vector per sample; the f32 rows then finish the reduction eight
//! samples at a time (see [`rows_f32_avx2`]). Same sums, fewer shuffles: on this
//! kernel's machine (Zen 3, no AVX-512) the shuffles share a port with the
//! multiplies, which bound the loop (four per mode-update).
//!
//! # Safety
//!
//! Every kernel requires that the CPU supports the features it enables, and that the
//! slices of its [`Lanes`] have one common length, a multiple of the set's lane count,
//! `x` (if any) the length of `y`, at most [`CHUNK`], and `acc` at least the lane
//! count times that.
//!
//! [`scalar::run`]: super::scalar::run

use std::arch::x86_64::*;

use super::scalar::{Lanes, CHUNK, W32, W64};

/// Sum of 16 f32 lanes held as `lo` (lanes 0..8) and `hi` (8..16), by halving.
#[target_feature(enable = "avx2")]
#[inline]
fn reduce16(lo: __m256, hi: __m256) -> f32 {
    let a = _mm256_add_ps(lo, hi);
    let b = _mm_add_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps::<1>(a));
    let c = _mm_add_ps(b, _mm_movehl_ps(b, b));
    let d = _mm_add_ss(c, _mm_shuffle_ps::<1>(c, c));
    _mm_cvtss_f32(d)
}

/// Sum of 8 f64 lanes held as `lo` (lanes 0..4) and `hi` (4..8), by halving.
#[target_feature(enable = "avx2")]
#[inline]
fn reduce8(lo: __m256d, hi: __m256d) -> f64 {
    let a = _mm256_add_pd(lo, hi);
    let b = _mm_add_pd(_mm256_castpd256_pd128(a), _mm256_extractf128_pd::<1>(a));
    let d = _mm_add_sd(b, _mm_unpackhi_pd(b, b));
    _mm_cvtsd_f64(d)
}

#[target_feature(enable = "avx512f,avx2")]
#[inline]
fn reduce16_zmm(v: __m512) -> f32 {
    let lo = _mm512_castps512_ps256(v);
    let hi = _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(v)));
    reduce16(lo, hi)
}

#[target_feature(enable = "avx512f,avx2")]
#[inline]
fn reduce8_zmm(v: __m512d) -> f64 {
    reduce8(_mm512_castpd512_pd256(v), _mm512_extractf64x4_pd::<1>(v))
}

/// One kernel: element type, vector type, features, lanes per vector, vectors per
/// group, groups per tile, the intrinsics, and how a group's accumulators reduce.
macro_rules! kernel {
    (
        $name:ident, $feat:literal, $t:ty, $v:ty, lanes = $l:expr, per_group = $vpg:expr,
        tile = $tile:expr, width = $w:expr,
        $zero:ident, $load:ident, $store:ident, $set1:ident, $add:ident, $sub:ident, $mul:ident,
        rows = $rows:ident
    ) => {
        #[doc = concat!("[`scalar::run`](super::scalar::run) with ", $feat, ".")]
        ///
        /// # Safety
        /// See the module documentation.
        #[target_feature(enable = $feat)]
        pub(super) unsafe fn $name(
            s: Lanes<'_, $t>,
            x: Option<&[$t]>,
            y: &mut [$t],
            acc: &mut [$t],
        ) {
            /// `V` consecutive vectors from mode `base` over `n` samples.
            // With one vector per group (AVX-512) the half `j % per_group` is always 0.
            #[allow(clippy::modulo_one)]
            #[target_feature(enable = $feat)]
            #[inline]
            unsafe fn tile<const V: usize, const DRIVEN: bool, const FIRST: bool, const LAST: bool>(
                s: &mut Lanes<'_, $t>,
                base: usize,
                x: *const $t,
                acc: *mut $t,
                n: usize,
            ) {
                let mut pr = [$zero(); V];
                let mut pi = [$zero(); V];
                let mut g = [$zero(); V];
                let mut re = [$zero(); V];
                let mut im = [$zero(); V];
                for j in 0..V {
                    let o = base + j * $l;
                    pr[j] = $load(s.pr.as_ptr().add(o));
                    pi[j] = $load(s.pi.as_ptr().add(o));
                    re[j] = $load(s.re.as_ptr().add(o));
                    im[j] = $load(s.im.as_ptr().add(o));
                    if DRIVEN {
                        g[j] = $load(s.g.as_ptr().add(o));
                    }
                }
                for k in 0..n {
                    let xk = if DRIVEN { $set1(*x.add(k)) } else { $zero() };
                    for j in 0..V {
                        let mut r = $sub($mul(pr[j], re[j]), $mul(pi[j], im[j]));
                        if DRIVEN {
                            r = $add(r, $mul(g[j], xk));
                        }
                        im[j] = $add($mul(pr[j], im[j]), $mul(pi[j], re[j]));
                        re[j] = r;
                    }
                    // The lane sums run in registers and meet memory once per
                    // sample: a load-add-store per vector to one address would chain
                    // through store forwarding and cost more than the modes
                    // themselves. The order of the adds (group order) is unchanged,
                    // and the first tile starts from the zero the reference starts
                    // from.
                    let mut sum = [$zero(); $vpg];
                    if !FIRST {
                        for (h, a) in sum.iter_mut().enumerate() {
                            *a = $load(acc.add((k * $vpg + h) * $l));
                        }
                    }
                    for j in 0..V {
                        sum[j % $vpg] = $add(sum[j % $vpg], im[j]);
                    }
                    if LAST && $vpg == 2 {
                        // The last tile also takes the reduction's first halving step
                        // (lanes `l` and `l + W/2` are the two halves' same lane), so
                        // one vector per sample goes to memory instead of two.
                        $store(acc.add(k * $vpg * $l), $add(sum[0], sum[$vpg - 1]));
                    } else {
                        for (h, a) in sum.iter().enumerate() {
                            $store(acc.add((k * $vpg + h) * $l), *a);
                        }
                    }
                }
                for j in 0..V {
                    let o = base + j * $l;
                    $store(s.re.as_mut_ptr().add(o), re[j]);
                    $store(s.im.as_mut_ptr().add(o), im[j]);
                }
            }

            /// [`tile`] with its flags chosen at run time.
            #[target_feature(enable = $feat)]
            #[inline]
            unsafe fn span<const V: usize>(
                s: &mut Lanes<'_, $t>,
                base: usize,
                x: *const $t,
                acc: *mut $t,
                n: usize,
                flags: (bool, bool, bool),
            ) {
                // (driven, first tile, last tile)
                match flags {
                    (false, false, false) => tile::<V, false, false, false>(s, base, x, acc, n),
                    (false, true, false) => tile::<V, false, true, false>(s, base, x, acc, n),
                    (true, false, false) => tile::<V, true, false, false>(s, base, x, acc, n),
                    (true, true, false) => tile::<V, true, true, false>(s, base, x, acc, n),
                    (false, false, true) => tile::<V, false, false, true>(s, base, x, acc, n),
                    (false, true, true) => tile::<V, false, true, true>(s, base, x, acc, n),
                    (true, false, true) => tile::<V, true, false, true>(s, base, x, acc, n),
                    (true, true, true) => tile::<V, true, true, true>(s, base, x, acc, n),
                }
            }

            let n = y.len();
            debug_assert!(n <= CHUNK && s.pr.len().is_multiple_of($w));
            let mut s = s;
            assert!(acc.len() >= n * $w);
            let acc_ptr = acc.as_mut_ptr();
            let groups = s.pr.len() / $w;
            if groups == 0 {
                acc[..n * $w].fill(0.0);
            }
            let xp = x.map_or(std::ptr::null(), <[$t]>::as_ptr);
            let mut group = 0;
            while group < groups {
                let base = group * $w;
                // Whole tiles, then the rest as one narrower tile (1 to tile − 1
                // groups), so that a few groups still run side by side.
                let take = (groups - group).min($tile);
                let flags = (x.is_some(), group == 0, group + take == groups);
                match take {
                    1 => span::<{ $vpg }>(&mut s, base, xp, acc_ptr, n, flags),
                    2 => span::<{ 2 * $vpg }>(&mut s, base, xp, acc_ptr, n, flags),
                    3 => span::<{ 3 * $vpg }>(&mut s, base, xp, acc_ptr, n, flags),
                    _ => span::<{ 4 * $vpg }>(&mut s, base, xp, acc_ptr, n, flags),
                }
                group += take;
            }
            $rows(acc_ptr, y);
        }
    };
}

/// `y[k]` = the halving sum of the 16 f32 lane accumulators of sample `k`, whose first
/// step (`a[l] = acc[l] + acc[l + 8]`) the last tile took: `acc` holds `a` (8 lanes) at
/// `16 · k`. Eight samples at a time the remaining three halving steps run across
/// samples, as in [`rows_f32_avx512`]: two samples' halves side by side, then four
/// samples' quarters, then eight samples' pairs, so each step is one vector add for
/// several samples instead of a shuffle and an add per sample (shuffles share a port
/// with the multiplies, which bound the kernel). Every sum is the reference's
/// `a[l] + a[l + half]`, so the result is bit-identical; the last step leaves samples
/// in the order 0, 2, 4, 6, 1, 3, 5, 7, which one permute undoes. Left-over samples
/// reduce one by one.
///
/// # Safety
/// AVX2; `acc` holds 16 · `y.len()` values.
#[target_feature(enable = "avx2")]
unsafe fn rows_f32_avx2(acc: *const f32, y: &mut [f32]) {
    let whole = y.len() / 8 * 8;
    let order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
    for k0 in (0..whole).step_by(8) {
        let row = |k: usize| _mm256_loadu_ps(acc.add((k0 + k) * W32));
        // Half 4: [lanes 0..4 of row k | of row k + 1] + [lanes 4..8 of each].
        let mut b = [_mm256_setzero_ps(); 4];
        for (i, b) in b.iter_mut().enumerate() {
            let (p, q) = (row(2 * i), row(2 * i + 1));
            *b = _mm256_add_ps(
                _mm256_permute2f128_ps::<0x20>(p, q),
                _mm256_permute2f128_ps::<0x31>(p, q),
            );
        }
        // Half 2, within each 128-bit block: block j of c[i] holds rows 4i + j and
        // 4i + j + 2.
        let mut c = [_mm256_setzero_ps(); 2];
        for (i, c) in c.iter_mut().enumerate() {
            let (p, q) = (b[2 * i], b[2 * i + 1]);
            *c = _mm256_add_ps(
                _mm256_shuffle_ps::<0b01_00_01_00>(p, q),
                _mm256_shuffle_ps::<0b11_10_11_10>(p, q),
            );
        }
        // Half 1: lane i of block j is row j + 2i.
        let d = _mm256_add_ps(
            _mm256_shuffle_ps::<0b10_00_10_00>(c[0], c[1]),
            _mm256_shuffle_ps::<0b11_01_11_01>(c[0], c[1]),
        );
        _mm256_storeu_ps(
            y.as_mut_ptr().add(k0),
            _mm256_permutevar8x32_ps(d, order),
        );
    }
    for (k, y) in y.iter_mut().enumerate().skip(whole) {
        let a = _mm256_loadu_ps(acc.add(k * W32));
        let b = _mm_add_ps(_mm256_castps256_ps128(a), _mm256_extractf128_ps::<1>(a));
        let c = _mm_add_ps(b, _mm_movehl_ps(b, b));
        let d = _mm_add_ss(c, _mm_shuffle_ps::<1>(c, c));
        *y = _mm_cvtss_f32(d);
    }
}

/// As [`rows_f32_avx2`] for 8 f64 lanes, one sample at a time: `acc` holds the first
/// halving step's 4 lanes at `8 · k`.
///
/// # Safety
/// AVX2; `acc` holds 8 · `y.len()` values.
#[target_feature(enable = "avx2")]
unsafe fn rows_f64_avx2(acc: *const f64, y: &mut [f64]) {
    for (k, y) in y.iter_mut().enumerate() {
        let a = _mm256_loadu_pd(acc.add(k * W64));
        let b = _mm_add_pd(_mm256_castpd256_pd128(a), _mm256_extractf128_pd::<1>(a));
        let d = _mm_add_sd(b, _mm_unpackhi_pd(b, b));
        *y = _mm_cvtsd_f64(d);
    }
}

/// As [`rows_f64_avx2`] with AVX-512F (one vector per sample).
///
/// # Safety
/// AVX-512F and AVX2; `acc` holds 8 · `y.len()` values.
#[target_feature(enable = "avx512f,avx2")]
unsafe fn rows_f64_avx512(acc: *const f64, y: &mut [f64]) {
    for (k, y) in y.iter_mut().enumerate() {
        *y = reduce8_zmm(_mm512_loadu_pd(acc.add(k * W64)));
    }
}

/// As [`rows_f32_avx2`] with AVX-512F, 16 samples at a time: the four halving steps
/// run across samples (two rows' halves side by side, then four rows' quarters, …),
/// so each step is one vector add for several samples instead of a shuffle and an add
/// per sample. Every sum is the reference's `a[l] + a[l + half]`, so the result is
/// bit-identical; the last step leaves sample `j + 4i` in lane `4j + i`, which one
/// permute puts in order. Left-over samples reduce one by one.
///
/// # Safety
/// AVX-512F and AVX2; `acc` holds 16 · `y.len()` values.
#[target_feature(enable = "avx512f,avx2")]
unsafe fn rows_f32_avx512(acc: *const f32, y: &mut [f32]) {
    let whole = y.len() / 16 * 16;
    // Lane p of the last step holds sample 4·(p % 4) + p / 4: the inverse of itself.
    let order = _mm512_setr_epi32(0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10, 14, 3, 7, 11, 15);
    for k0 in (0..whole).step_by(16) {
        let row = |k: usize| _mm512_loadu_ps(acc.add((k0 + k) * W32));
        // Half 8: [lanes 0..8 of row k | of row k + 1] + [lanes 8..16 of each].
        let mut d = [_mm512_setzero_ps(); 8];
        for (i, d) in d.iter_mut().enumerate() {
            let (a, b) = (row(2 * i), row(2 * i + 1));
            *d = _mm512_add_ps(
                _mm512_shuffle_f32x4::<0b01_00_01_00>(a, b),
                _mm512_shuffle_f32x4::<0b11_10_11_10>(a, b),
            );
        }
        // Half 4: four rows' first quarters + their second quarters.
        let mut e = [_mm512_setzero_ps(); 4];
        for (i, e) in e.iter_mut().enumerate() {
            let (a, b) = (d[2 * i], d[2 * i + 1]);
            *e = _mm512_add_ps(
                _mm512_shuffle_f32x4::<0b10_00_10_00>(a, b),
                _mm512_shuffle_f32x4::<0b11_01_11_01>(a, b),
            );
        }
        // Half 2, within each 128-bit block: block j of f[0] holds rows j and j + 4.
        let mut f = [_mm512_setzero_ps(); 2];
        for (i, f) in f.iter_mut().enumerate() {
            let (a, b) = (e[2 * i], e[2 * i + 1]);
            *f = _mm512_add_ps(
                _mm512_shuffle_ps::<0b01_00_01_00>(a, b),
                _mm512_shuffle_ps::<0b11_10_11_10>(a, b),
            );
        }
        // Half 1: lane i of block j is row j + 4i.
        let g = _mm512_add_ps(
            _mm512_shuffle_ps::<0b10_00_10_00>(f[0], f[1]),
            _mm512_shuffle_ps::<0b11_01_11_01>(f[0], f[1]),
        );
        _mm512_storeu_ps(
            y.as_mut_ptr().add(k0),
            _mm512_permutexvar_ps(order, g),
        );
    }
    for (k, y) in y.iter_mut().enumerate().skip(whole) {
        *y = reduce16_zmm(_mm512_loadu_ps(acc.add(k * W32)));
    }
}

kernel!(
    run_f32_avx2,
    "avx2",
    f32,
    __m256,
    lanes = 8,
    per_group = 2,
    tile = 2,
    width = W32,
    _mm256_setzero_ps,
    _mm256_loadu_ps,
    _mm256_storeu_ps,
    _mm256_set1_ps,
    _mm256_add_ps,
    _mm256_sub_ps,
    _mm256_mul_ps,
    rows = rows_f32_avx2
);

kernel!(
    run_f64_avx2,
    "avx2",
    f64,
    __m256d,
    lanes = 4,
    per_group = 2,
    tile = 2,
    width = W64,
    _mm256_setzero_pd,
    _mm256_loadu_pd,
    _mm256_storeu_pd,
    _mm256_set1_pd,
    _mm256_add_pd,
    _mm256_sub_pd,
    _mm256_mul_pd,
    rows = rows_f64_avx2
);

kernel!(
    run_f32_avx512,
    "avx512f,avx2",
    f32,
    __m512,
    lanes = 16,
    per_group = 1,
    tile = 4,
    width = W32,
    _mm512_setzero_ps,
    _mm512_loadu_ps,
    _mm512_storeu_ps,
    _mm512_set1_ps,
    _mm512_add_ps,
    _mm512_sub_ps,
    _mm512_mul_ps,
    rows = rows_f32_avx512
);

kernel!(
    run_f64_avx512,
    "avx512f,avx2",
    f64,
    __m512d,
    lanes = 8,
    per_group = 1,
    tile = 4,
    width = W64,
    _mm512_setzero_pd,
    _mm512_loadu_pd,
    _mm512_storeu_pd,
    _mm512_set1_pd,
    _mm512_add_pd,
    _mm512_sub_pd,
    _mm512_mul_pd,
    rows = rows_f64_avx512
);
