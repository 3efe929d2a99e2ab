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
/// length) or ringing freely, and write the summed output to `y`.
pub(super) fn run<T: Real, const W: usize>(s: Lanes<'_, T>, x: Option<&[T]>, y: &mut [T]) {
    let n = y.len();
    debug_assert!(n <= CHUNK && s.pr.len().is_multiple_of(W));
    let mut acc = [[T::ZERO; W]; CHUNK];
    for group in 0..s.pr.len() / W {
        for l in 0..W {
            let m = group * W + l;
            let (pr, pi, g) = (s.pr[m], s.pi[m], s.g[m]);
            let (mut re, mut im) = (s.re[m], s.im[m]);
            for (k, a) in acc[..n].iter_mut().enumerate() {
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
    for (a, y) in acc[..n].iter_mut().zip(y.iter_mut()) {
        *y = reduce(a);
    }
}

/// Halving reduction of `W` lanes (a power of two), in place.
fn reduce<T: Real, const W: usize>(a: &mut [T; W]) -> T {
    let mut half = W / 2;
    while half > 0 {
        for l in 0..half {
            a[l] = a[l] + a[l + half];
        }
        half /= 2;
    }
    a[0]
}
