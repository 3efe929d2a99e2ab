//! The Kaiser-windowed sinc kernel: its table, the per-call parameters that scale it to
//! the playback rate, and the scalar reference that every SIMD version must match.
//!
//! # Design
//!
//! The kernel is `k(u) = c · sinc(c · u) · kaiser(u / 16, β)` for `|u| ≤ 16`, with
//! `u` measured in source samples at rates ≤ 1:
//!
//! * **Cutoff** `c = SINC_CUTOFF = 0.9` of the source Nyquist, i.e. 0.45 fs.
//! * **β** from Kaiser's formula for `SINC_ATTEN_DB = 100` dB (β ≈ 10.06). With 32 taps
//!   the transition band is then ≈ 0.2 fs wide centred on the cutoff: the response is flat
//!   (ripple ≈ 1e-5) up to ≈ 0.35 fs and ≥ 100 dB down from ≈ 0.55 fs. So every image of
//!   content below 0.45 fs (which lands above 0.55 fs) is stopped, at the price of a gentle
//!   roll-off between 0.35 and 0.45 fs.
//!
//! At a rate `r > 1` the same table is read at `u = d / r` and the result scaled by
//! `1 / r`: the cutoff moves to `0.45 fs / r` and the kernel widens to `16 r` samples
//! either side, so pitching up does not alias. The tap count per side is rounded up to a
//! multiple of 4 (`half = 4 · ceil(4 r)`, at most 128 for `r ≤ 8`) so that the taps split
//! into whole 8-lane groups; taps past `16 r` have weight exactly 0.
//!
//! The table holds `k(u)` at `TABLE_RES` points per unit of `u` and is read with linear
//! interpolation; it ends with zeros so that out-of-window taps need no branch.
//!
//! At rates ≤ 1 (the 32-tap kernel) the same points are also stored as a polyphase
//! table: phase `ph` (the top 10 bits of the position's fraction) holds the 32 tap
//! weights `k(j - ph / 1024)`, next to their differences to phase `ph + 1`, so a frame's
//! weights are `P[ph][n] + D[ph][n] · t` with `t` the remaining 12 fraction bits — the
//! same linear interpolation between table points, read with contiguous loads instead of
//! gathers. At rates > 1 the weights are computed per tap from `u = |d| / r`.
//!
//! # Summation order
//!
//! Tap `n` (counted from the leftmost, `n = 0 .. 2·half`) is accumulated into partial sum
//! `n mod 8`, in increasing `n`; the eight partial sums are then combined as
//! `((a0+a4) + (a2+a6)) + ((a1+a5) + (a3+a7))`. The AVX2 kernel keeps the eight partial
//! sums in one register and reduces it in the same tree, so results are bit-identical.

use std::sync::OnceLock;

use super::{frac_f32, Span, FRAC_BITS, FRAC_ONE, MAX_RATE};
use crate::dsp::window::{kaiser, kaiser_beta, sinc};

/// Cutoff as a fraction of the source Nyquist frequency (at rates ≤ 1).
pub(super) const SINC_CUTOFF: f64 = 0.9;
/// Stop-band attenuation the Kaiser β is chosen for.
pub(super) const SINC_ATTEN_DB: f64 = 100.0;
/// Half-width of the kernel at rates ≤ 1, in source samples.
pub(super) const HALF_TAPS: u32 = 16;
/// Table points per unit of `u` (per source sample at rates ≤ 1).
pub(super) const TABLE_RES: usize = 1024;
/// Index of the first of the two trailing zeros; table reads clamp to it.
pub(super) const TABLE_LAST: usize = HALF_TAPS as usize * TABLE_RES + 1;
/// Table length: `k(u)` for `u = 0 ..= 16` plus two trailing zeros.
const TABLE_LEN: usize = TABLE_LAST + 2;
/// Taps of the kernel at rates ≤ 1.
pub(super) const TAPS: usize = 2 * HALF_TAPS as usize;
/// Fraction bits below the polyphase phase: `2^(FRAC_BITS - PHASE_SHIFT) = TABLE_RES`.
pub(super) const PHASE_SHIFT: u32 = FRAC_BITS - TABLE_RES.trailing_zeros();
const _: () = assert!(1 << (FRAC_BITS - PHASE_SHIFT) == TABLE_RES);
/// `1 / 2^PHASE_SHIFT`, turning the bits below the phase into `t` in `[0, 1)` (exact).
pub(super) const INV_PHASE: f32 = 1.0 / (1u32 << PHASE_SHIFT) as f32;

/// The sampled kernel `k(u)` for `u ≥ 0` (it is even).
pub(crate) struct SincTable {
    /// `k(n / TABLE_RES)`, then zeros.
    pub(super) k: Box<[f32]>,
    /// Polyphase weights: `poly[ph · TAPS + n] = k(|n - 15 - ph / TABLE_RES|)`.
    pub(super) poly: Box<[f32]>,
    /// `dpoly[ph · TAPS + n]` = weight at phase `ph + 1` minus weight at `ph` (in f32).
    pub(super) dpoly: Box<[f32]>,
}

impl std::fmt::Debug for SincTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SincTable")
            .field("points", &self.k.len())
            .field("phases", &TABLE_RES)
            .finish()
    }
}

impl SincTable {
    fn build() -> Self {
        let beta = kaiser_beta(SINC_ATTEN_DB);
        let half = f64::from(HALF_TAPS);
        let mut k = vec![0.0f32; TABLE_LEN];
        for (n, v) in k
            .iter_mut()
            .enumerate()
            .take(HALF_TAPS as usize * TABLE_RES + 1)
        {
            let u = n as f64 / TABLE_RES as f64;
            let w = kaiser(u / half, beta);
            *v = (SINC_CUTOFF * sinc(SINC_CUTOFF * u) * w) as f32;
        }
        // The window is 0 at u = 16 only in the limit; force the edge and the guard zeros.
        k[HALF_TAPS as usize * TABLE_RES] = 0.0;
        // Phase ph, tap n (j = n - 15): distance |1024 j - ph| in table points.
        let at = |ph: usize, n: usize| {
            let x = (TABLE_RES * n) as i64 - (TABLE_RES * (HALF_TAPS as usize - 1) + ph) as i64;
            k[x.unsigned_abs() as usize]
        };
        let mut poly = vec![0.0f32; TABLE_RES * TAPS];
        let mut dpoly = vec![0.0f32; TABLE_RES * TAPS];
        for ph in 0..TABLE_RES {
            for n in 0..TAPS {
                poly[ph * TAPS + n] = at(ph, n);
                dpoly[ph * TAPS + n] = at(ph + 1, n) - at(ph, n);
            }
        }
        Self {
            k: k.into_boxed_slice(),
            poly: poly.into_boxed_slice(),
            dpoly: dpoly.into_boxed_slice(),
        }
    }

    /// The process-wide table, built on first use (control side).
    pub(crate) fn get() -> &'static SincTable {
        static TABLE: OnceLock<SincTable> = OnceLock::new();
        TABLE.get_or_init(SincTable::build)
    }

    /// Kernel weight at table coordinate `x = |d| · scale` (reference definition).
    #[inline]
    pub(super) fn weight(&self, x: f32) -> f32 {
        let i = (x as i32).min(TABLE_LAST as i32);
        let t = x - i as f32;
        let a = self.k[i as usize];
        let b = self.k[i as usize + 1];
        a + (b - a) * t
    }
}

/// Per-call kernel shape, derived from the span's step only.
#[derive(Debug, Clone, Copy)]
pub(super) struct SincParams {
    /// Taps either side: reads `i - (half - 1) ..= i + half`. A multiple of 4, ≥ 16.
    pub half: u32,
    /// Table points per source sample of distance: `TABLE_RES · min(1, 1/r)`.
    pub scale: f32,
    /// Output scale `min(1, 1/r)`, keeping unity DC gain when the kernel is widened.
    pub norm: f32,
    /// Rate ≤ 1: use the polyphase table (32 taps, no scaling).
    pub poly: bool,
}

impl SincParams {
    pub(super) fn new(step: u32) -> Self {
        let max_step = (MAX_RATE * f64::from(FRAC_ONE)) as u32;
        let step = step.min(max_step);
        if step <= FRAC_ONE {
            return Self {
                half: HALF_TAPS,
                scale: TABLE_RES as f32,
                norm: 1.0,
                poly: true,
            };
        }
        // 4 · ceil(16 r / 4), computed exactly in integers.
        let quarters = (u64::from(step) * u64::from(HALF_TAPS) / 4).div_ceil(u64::from(FRAC_ONE));
        let inv_rate = FRAC_ONE as f32 / step as f32;
        Self {
            half: 4 * quarters as u32,
            scale: TABLE_RES as f32 * inv_rate,
            norm: inv_rate,
            poly: false,
        }
    }
}

/// Combine eight partial sums in the fixed tree the SIMD reduction uses.
#[inline]
pub(super) fn combine8(a: &[f32; 8]) -> f32 {
    let b0 = a[0] + a[4];
    let b1 = a[1] + a[5];
    let b2 = a[2] + a[6];
    let b3 = a[3] + a[7];
    (b0 + b2) + (b1 + b3)
}

/// Reference sinc sample at fixed-point offset `p` from `span.start`.
#[inline]
pub(super) fn sample(table: &SincTable, sp: &SincParams, src: &[f32], span: Span, p: u32) -> f32 {
    if sp.poly {
        sample_poly(table, src, span, p)
    } else {
        sample_wide(table, sp, src, span, p)
    }
}

/// Split a position's fraction into the polyphase phase and the interpolation weight `t`.
#[inline]
pub(super) fn phase(p: u32) -> (usize, f32) {
    let m = p & (FRAC_ONE - 1);
    let t = (m & ((1 << PHASE_SHIFT) - 1)) as f32 * INV_PHASE;
    ((m >> PHASE_SHIFT) as usize, t)
}

/// Rates ≤ 1: 32 taps from the polyphase table.
#[inline]
fn sample_poly(table: &SincTable, src: &[f32], span: Span, p: u32) -> f32 {
    let i = span.start + (p >> FRAC_BITS) as usize;
    let (ph, t) = phase(p);
    let a = &table.poly[ph * TAPS..][..TAPS];
    let d = &table.dpoly[ph * TAPS..][..TAPS];
    let x = &src[i + 1 - HALF_TAPS as usize..][..TAPS];
    let mut acc = [0.0f32; 8];
    for n in 0..TAPS {
        acc[n % 8] += (a[n] + d[n] * t) * x[n];
    }
    combine8(&acc)
}

/// Rates > 1: `2 · half` taps, weights from the table at `u = |d| / r`.
#[inline]
fn sample_wide(table: &SincTable, sp: &SincParams, src: &[f32], span: Span, p: u32) -> f32 {
    let i = span.start + (p >> FRAC_BITS) as usize;
    let f = frac_f32(p);
    let first = i + 1 - sp.half as usize;
    let j0 = 1 - sp.half as i32;
    let mut acc = [0.0f32; 8];
    for n in 0..2 * sp.half as usize {
        let d = (j0 + n as i32) as f32 - f;
        let w = table.weight(d.abs() * sp.scale);
        acc[n % 8] += w * src[first + n];
    }
    combine8(&acc) * sp.norm
}
