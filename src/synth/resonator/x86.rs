//! AVX2 and AVX-512F kernels of the resonator bank.
//!
//! Each kernel performs, lane by lane, exactly the operations of [`scalar::run`] in the
//! same order (separate multiplies and adds, no FMA; lanes accumulate in group order;
//! the same halving reduction), so results are bit-identical to the reference on
//! every CPU. Lanes are modes and the loop over samples runs inside: a tile of groups
//! keeps its poles and states in registers for the whole chunk, with enough
//! independent chains (4 vectors) to hide the latency of the complex multiply.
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
        |$acc:ident| $reduce:expr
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
            unsafe fn tile<const V: usize, const DRIVEN: bool>(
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
                    for j in 0..V {
                        let a = acc.add((k * $vpg + j % $vpg) * $l);
                        $store(a, $add($load(a), im[j]));
                    }
                }
                for j in 0..V {
                    let o = base + j * $l;
                    $store(s.re.as_mut_ptr().add(o), re[j]);
                    $store(s.im.as_mut_ptr().add(o), im[j]);
                }
            }

            let n = y.len();
            debug_assert!(n <= CHUNK && s.pr.len().is_multiple_of($w));
            let mut s = s;
            assert!(acc.len() >= n * $w);
            acc[..n * $w].fill(0.0);
            let acc_ptr = acc.as_mut_ptr();
            let groups = s.pr.len() / $w;
            let xp = x.map_or(std::ptr::null(), <[$t]>::as_ptr);
            let mut group = 0;
            while group < groups {
                let base = group * $w;
                let whole = groups - group >= $tile;
                match (whole, x.is_some()) {
                    (true, false) => tile::<{ $tile * $vpg }, false>(&mut s, base, xp, acc_ptr, n),
                    (true, true) => tile::<{ $tile * $vpg }, true>(&mut s, base, xp, acc_ptr, n),
                    (false, false) => tile::<{ $vpg }, false>(&mut s, base, xp, acc_ptr, n),
                    (false, true) => tile::<{ $vpg }, true>(&mut s, base, xp, acc_ptr, n),
                }
                group += if whole { $tile } else { 1 };
            }
            for (k, y) in y.iter_mut().enumerate() {
                let $acc = |h: usize| $load(acc_ptr.add((k * $vpg + h) * $l));
                *y = $reduce;
            }
        }
    };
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
    |a| reduce16(a(0), a(1))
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
    |a| reduce8(a(0), a(1))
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
    |a| reduce16_zmm(a(0))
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
    |a| reduce8_zmm(a(0))
);
