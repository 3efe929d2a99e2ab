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
//! At rates ≤ 1 the table holds `k(u)` at `TABLE_RES` points per unit of `u`, stored as a
//! polyphase table: phase `ph` (the top 10 bits of the position's fraction) holds the 32
//! tap weights `k(j - ph / 1024)`, next to their differences to phase `ph + 1`, so a
//! frame's weights are `P[ph][n] + D[ph][n] · t` with `t` the remaining 12 fraction bits
//! — linear interpolation between table points, read with contiguous loads.
//!
//! # Rates above 1: one polyphase table per rate band
//!
//! Pitching up by `r > 1` needs the kernel widened to `k(d / r) / r` (cutoff
//! `0.45 fs / r`, `16 r` taps either side) so that content above the new Nyquist does not
//! alias. Computing those weights per tap and per frame (two table gathers per tap) ran at
//! 16–32 M frames/s; instead the rates above 1 are split into [`BANDS`] bands, eight per
//! octave (`r_b = 2^(b/8)`, `b = 1 ..= 24`, their fixed-point steps in [`BAND_STEPS`]),
//! and each band has its own polyphase table, built once with the process-wide table:
//! row `ph` holds `k(|j − ph / P| / r_b) / r_b` for the band's `2 · half` taps
//! (`half = 4 · ceil(4 r_b)`, a multiple of 4 so that rows are whole 8-lane vectors;
//! taps past `16 r_b` are exactly 0). A span at rate `r` uses the first band with
//! `r_b ≥ r`: the positions stay exact, the cutoff is `0.45 fs / r_b`, at most 9 % (an
//! eighth of an octave) lower than `0.45 fs / r` would be, never higher, so the band
//! limit still holds. `P` is 1024, 512 or 256 phases for `r_b` up to 2, 4 and 8 — the
//! kernel is `r_b` times smoother in the phase, so that keeps the spacing in `u` at
//! ≤ 1/1024, as at rates ≤ 1. A frame's weights interpolate between rows `ph` and
//! `ph + 1` (`w = a + (b − a) · t`, one fused multiply-add). All bands take ≈ 5.0 MB.
//!
//! The band kernels use fused multiply-adds (`f32::mul_add` here, FMA in the SIMD
//! kernels: both round once, so they agree bit for bit); the rate ≤ 1 kernel keeps
//! separate multiplies and adds, as it always had, so its renders did not change.
//!
//! # Summation order
//!
//! Rates ≤ 1: tap `n` (counted from the leftmost, `n = 0 .. 32`) is accumulated into
//! partial sum `n mod 8`, in increasing `n`; the eight partial sums are then combined as
//! `((a0+a4) + (a2+a6)) + ((a1+a5) + (a3+a7))`. The AVX2 kernel keeps the eight partial
//! sums in one register and reduces it in the same tree, so results are bit-identical.
//!
//! Bands (rates > 1): tap `n` goes to partial sum `n mod 16` (`acc = w · x + acc`, fused),
//! in increasing `n`; the sixteen are folded to eight as `a_l + a_(l+8)` and those
//! combined as above. The AVX2 kernel keeps the sixteen in two registers (taps
//! `16g .. 16g+8` and `16g+8 .. 16g+16`; a row of `16g + 8` taps ends with one group in
//! the first) and reduces in this tree. Sixteen rather than eight partial sums so that
//! an AVX-512 kernel (one register, a masked last group) can give the same bits; none
//! exists yet, as the machine this was written on has no AVX-512 to check one.

use std::sync::OnceLock;

use super::{Span, FRAC_BITS, FRAC_ONE, MAX_RATE};
use crate::dsp::window::{kaiser_beta, sinc, Kaiser};

/// Cutoff as a fraction of the source Nyquist frequency (at rates ≤ 1).
pub(super) const SINC_CUTOFF: f64 = 0.9;
/// Stop-band attenuation the Kaiser β is chosen for.
pub(super) const SINC_ATTEN_DB: f64 = 100.0;
/// Half-width of the kernel at rates ≤ 1, in source samples.
pub(super) const HALF_TAPS: u32 = 16;
/// Table points per unit of `u` (per source sample at rates ≤ 1).
pub(super) const TABLE_RES: usize = 1024;
/// Table length: `k(u)` for `u = 0 ..= 16` plus two trailing zeros.
const TABLE_LEN: usize = HALF_TAPS as usize * TABLE_RES + 3;
/// Taps of the kernel at rates ≤ 1.
pub(super) const TAPS: usize = 2 * HALF_TAPS as usize;
/// Fraction bits below the polyphase phase: `2^(FRAC_BITS - PHASE_SHIFT) = TABLE_RES`.
pub(super) const PHASE_SHIFT: u32 = FRAC_BITS - TABLE_RES.trailing_zeros();
const _: () = assert!(1 << (FRAC_BITS - PHASE_SHIFT) == TABLE_RES);
/// `1 / 2^PHASE_SHIFT`, turning the bits below the phase into `t` in `[0, 1)` (exact).
pub(super) const INV_PHASE: f32 = 1.0 / (1u32 << PHASE_SHIFT) as f32;

/// Rate bands above 1: eight per octave up to [`MAX_RATE`].
pub(super) const BANDS: usize = 24;
/// Band `b`'s rate `2^((b + 1) / 8)` as a fixed-point step (rounded to the nearest
/// integer, computed once offline so that no libm result decides which band a step
/// falls in). A step uses the first band whose step is ≥ its own.
pub(super) const BAND_STEPS: [u32; BANDS] = [
    4573921, 4987896, 5439339, 5931642, 6468501, 7053950, 7692387, 8388608, 9147842, 9975792,
    10878679, 11863283, 12937002, 14107901, 15384775, 16777216, 18295684, 19951585, 21757357,
    23726566, 25874004, 28215802, 30769550, 33554432,
];
const _: () = assert!(BAND_STEPS[BANDS - 1] as f64 == MAX_RATE * FRAC_ONE as f64);

/// Taps either side for a band of fixed-point step `s`: `4 · ceil(4 s / FRAC_ONE)`, which
/// is ≥ `16 r` (the kernel's reach) and a multiple of 4.
const fn band_half(s: u32) -> u32 {
    4 * s.div_ceil(FRAC_ONE / 4)
}

/// Phase bits of a band's table: 10, 9 or 8 for rates up to 2, 4 and 8.
const fn band_phase_bits(s: u32) -> u32 {
    if s <= 2 * FRAC_ONE {
        10
    } else if s <= 4 * FRAC_ONE {
        9
    } else {
        8
    }
}

/// One rate band's polyphase table.
pub(super) struct Band {
    /// `2 · half` weights per row, `2^phase_bits + 1` rows: row `ph`, tap `n` is
    /// `k(|n − (half − 1) − ph / P| / r_b) / r_b`.
    pub(super) rows: Box<[f32]>,
}

/// The sampled kernel `k(u)` for `u ≥ 0` (it is even), and the polyphase tables.
pub(crate) struct SincTable {
    /// `k(n / TABLE_RES)`, then zeros.
    pub(super) k: Box<[f32]>,
    /// Polyphase weights: `poly[ph · TAPS + n] = k(|n - 15 - ph / TABLE_RES|)`.
    pub(super) poly: Box<[f32]>,
    /// `dpoly[ph · TAPS + n]` = weight at phase `ph + 1` minus weight at `ph` (in f32).
    pub(super) dpoly: Box<[f32]>,
    /// One table per rate band above 1, built by the first sinc [`Interpolator`]
    /// (`super::Interpolator`) constructed, so that a process playing only the other
    /// tiers never allocates their ≈ 5 MB.
    bands: OnceLock<Box<[Band]>>,
}

impl std::fmt::Debug for SincTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SincTable")
            .field("points", &self.k.len())
            .field("phases", &TABLE_RES)
            .field("bands", &self.bands.get().map_or(0, |b| b.len()))
            .finish()
    }
}

/// The kernel `k(u)` in f64, 0 from `u = 16` on.
fn kernel(u: f64, window: &Kaiser) -> f64 {
    let half = f64::from(HALF_TAPS);
    if u >= half {
        return 0.0;
    }
    SINC_CUTOFF * sinc(SINC_CUTOFF * u) * window.at(u / half)
}

impl SincTable {
    fn build() -> Self {
        let window = Kaiser::new(kaiser_beta(SINC_ATTEN_DB));
        let mut k = vec![0.0f32; TABLE_LEN];
        for (n, v) in k
            .iter_mut()
            .enumerate()
            .take(HALF_TAPS as usize * TABLE_RES)
        {
            *v = kernel(n as f64 / TABLE_RES as f64, &window) as f32;
        }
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
            bands: OnceLock::new(),
        }
    }

    /// The table of the band of step `s`, from the f64 kernel.
    fn band(s: u32, window: &Kaiser) -> Band {
        let r = f64::from(s) / f64::from(FRAC_ONE);
        let half = band_half(s) as i64;
        let taps = 2 * half as usize;
        let phases = 1i64 << band_phase_bits(s);
        // Distances are whole multiples of 1 / phases: tabulate |d| · phases once.
        let dist: Vec<f32> = (0..=half * phases)
            .map(|i| (kernel(i as f64 / (phases as f64 * r), window) / r) as f32)
            .collect();
        let mut rows = vec![0.0f32; (phases as usize + 1) * taps];
        for (ph, row) in rows.chunks_exact_mut(taps).enumerate() {
            for (n, w) in row.iter_mut().enumerate() {
                let d = (n as i64 - (half - 1)) * phases - ph as i64;
                *w = dist[d.unsigned_abs() as usize];
            }
        }
        Band {
            rows: rows.into_boxed_slice(),
        }
    }

    /// The rate-band tables, built on the first call (control side: `Interpolator`
    /// construction for the sinc tier makes it, so kernels only read them).
    pub(super) fn bands(&self) -> &[Band] {
        self.bands.get_or_init(|| {
            let window = Kaiser::new(kaiser_beta(SINC_ATTEN_DB));
            BAND_STEPS.iter().map(|&s| Self::band(s, &window)).collect()
        })
    }

    /// The process-wide table, built on first use (control side).
    pub(crate) fn get() -> &'static SincTable {
        static TABLE: OnceLock<SincTable> = OnceLock::new();
        TABLE.get_or_init(SincTable::build)
    }
}

/// Per-call kernel shape, derived from the span's step only.
#[derive(Debug, Clone, Copy)]
pub(super) struct SincParams {
    /// Taps either side: reads `i - (half - 1) ..= i + half`. 16 at rates ≤ 1, else a
    /// multiple of 4.
    pub half: u32,
    /// Rate ≤ 1: use the 32-tap polyphase table; else `band` is the rate band.
    pub poly: bool,
    /// Index in [`BAND_STEPS`] (0 when `poly`).
    pub band: usize,
    /// Fraction bits below the band's phase.
    pub shift: u32,
}

impl SincParams {
    pub(super) fn new(step: u32) -> Self {
        if step <= FRAC_ONE {
            return Self {
                half: HALF_TAPS,
                poly: true,
                band: 0,
                shift: PHASE_SHIFT,
            };
        }
        // Steps above MAX_RATE (callers clamp) use the last band.
        let band = BAND_STEPS.partition_point(|&s| s < step).min(BANDS - 1);
        let s = BAND_STEPS[band];
        Self {
            half: band_half(s),
            poly: false,
            band,
            shift: FRAC_BITS - band_phase_bits(s),
        }
    }

    /// Weights per row of the band table.
    #[inline]
    pub(super) fn taps(&self) -> usize {
        2 * self.half as usize
    }

    /// A position's band phase (row) and the weight `t` in `[0, 1)` towards the next
    /// row (exact: an integer below 2^14 times a power of two).
    #[inline]
    pub(super) fn band_phase(&self, p: u32) -> (usize, f32) {
        let m = p & (FRAC_ONE - 1);
        let low = m & ((1 << self.shift) - 1);
        let t = low as f32 * f32::from_bits((127 - self.shift) << 23);
        ((m >> self.shift) as usize, t)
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
        sample_band(table, sp, src, span, p)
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

/// Rates > 1: `2 · half` taps from the band's table, rows `ph` and `ph + 1`.
#[inline]
fn sample_band(table: &SincTable, sp: &SincParams, src: &[f32], span: Span, p: u32) -> f32 {
    let i = span.start + (p >> FRAC_BITS) as usize;
    let (ph, t) = sp.band_phase(p);
    let taps = sp.taps();
    let rows = &table.bands()[sp.band].rows[ph * taps..][..2 * taps];
    let (a, b) = rows.split_at(taps);
    let x = &src[i + 1 - sp.half as usize..][..taps];
    let mut acc = [0.0f32; 16];
    for n in 0..taps {
        let w = (b[n] - a[n]).mul_add(t, a[n]);
        acc[n % 16] = w.mul_add(x[n], acc[n % 16]);
    }
    let folded: [f32; 8] = std::array::from_fn(|l| acc[l] + acc[l + 8]);
    combine8(&folded)
}
