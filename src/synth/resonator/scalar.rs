//! The reference kernels: the operations every SIMD kernel in `x86.rs` performs, in the
//! same order, written lane by lane.
//!
//! A set of modes is stored in lanes (`W` of them: 16 for f32, 8 for f64), `W` modes
//! per group, padded with zero modes to whole groups. For each output sample `n`:
//!
//! 1. every mode steps: `re' = (pr·re − pi·im) + g·x[n]`, `im' = pr·im + pi·re`
//!    (each product rounded, no fused multiply-add);
//! 2. lane `l` accumulates `acc[n][l] = ((0 + im'(group 0, l)) + im'(group 1, l)) + …`
//!    in group order;
//! 3. the lanes reduce by halving: `a[l] = acc[l] + acc[l + W/2]`, then the same on `a`,
//!    down to one value, which is `y[n]`.
//!
//! Padded lanes hold zeros, so they add exactly `+0.0`.

use std::ops::{Add, Mul, Sub};

/// Samples per kernel call at most (the culling grid of the bank).
pub(super) const CHUNK: usize = 64;
/// Lanes of an f32 set.
pub(super) const W32: usize = 16;
/// Lanes of an f64 set.
pub(super) const W64: usize = 8;

/// f32 or f64.
pub(super) trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self>
{
    const ZERO: Self;
}
impl Real for f32 {
    const ZERO: Self = 0.0;
}
impl Real for f64 {
    const ZERO: Self = 0.0;
}

/// The coefficients and state of one set of modes, `len` a multiple of `W`.
pub(super) struct Lanes<'a, T> {
    pub pr: &'a [T],
    pub pi: &'a [T],
    pub g: &'a [T],
    pub re: &'a mut [T],
    pub im: &'a mut [T],
}

/// Step every mode of `s` over `y.len()` (≤ [`CHUNK`]) samples, driven by `x` (same
/// length) or ringing freely, and write the summed output to `y`. `acc` is scratch
/// for the lane accumulators (at least `W · y.len()`; only that much is cleared, so
/// a one-sample call costs one sample).
pub(super) fn run<T: Real, const W: usize>(
    s: Lanes<'_, T>,
    x: Option<&[T]>,
    y: &mut [T],
    acc: &mut [T],
) {
    let n = y.len();
    debug_assert!(n <= CHUNK && s.pr.len().is_multiple_of(W));
    let acc = &mut acc[..n * W];
    acc.fill(T::ZERO);
    for group in 0..s.pr.len() / W {
        for l in 0..W {
            let m = group * W + l;
            let (pr, pi, g) = (s.pr[m], s.pi[m], s.g[m]);
            let (mut re, mut im) = (s.re[m], s.im[m]);
            for (k, a) in acc.chunks_exact_mut(W).enumerate() {
                let mut r = pr * re - pi * im;
                if let Some(x) = x {
                    r = r + g * x[k];
                }
                im = pr * im + pi * re;
                re = r;
                a[l] = a[l] + im;
            }
            s.re[m] = re;
            s.im[m] = im;
        }
    }
    for (a, y) in acc.chunks_exact_mut(W).zip(y.iter_mut()) {
        *y = reduce(a);
    }
}

/// [`run`] for one sample, returning it: the same operations in the same order, with
/// the lane loop innermost so that it vectorises and a one-sample call (models with
/// per-sample feedback) costs little.
pub(super) fn run1<T: Real, const W: usize>(s: Lanes<'_, T>, x: Option<T>) -> T {
    let mut acc = [T::ZERO; W];
    for group in 0..s.pr.len() / W {
        let o = group * W;
        let pr = &s.pr[o..o + W];
        let pi = &s.pi[o..o + W];
        let g = &s.g[o..o + W];
        let re = &mut s.re[o..o + W];
        let im = &mut s.im[o..o + W];
        for l in 0..W {
            let mut r = pr[l] * re[l] - pi[l] * im[l];
            if let Some(x) = x {
                r = r + g[l] * x;
            }
            im[l] = pr[l] * im[l] + pi[l] * re[l];
            re[l] = r;
            acc[l] = acc[l] + im[l];
        }
    }
    reduce(&mut acc)
}

/// Halving reduction of `a.len()` lanes (a power of two), in place.
fn reduce<T: Real>(a: &mut [T]) -> T {
    let mut half = a.len() / 2;
    while half > 0 {
        for l in 0..half {
            a[l] = a[l] + a[l + half];
        }
        half /= 2;
    }
    a[0]
}
