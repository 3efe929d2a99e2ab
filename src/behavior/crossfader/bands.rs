//! The `auto` law per octave band: each band of a neighbouring pair keeps its own
//! summed power constant for its own measured correlation.
//!
//! Why: two recordings of one engine agree in their low harmonics (ρ near 1) and not
//! in their crackle above 2 kHz (ρ near 0). One broadband ρ gives gains right for
//! neither: the uncorrelated highs lose up to 3 dB at every midpoint.
//!
//! How, cheaply. The `auto` gains of a pair at position `t` are `(α·n, β·n)` with
//! `α = 1 − t`, `β = t` and `n = 1 / √(α² + β² + 2αβρ)`: the two layers share the
//! normaliser `n`. Per band, only `n` changes, so the pair is mixed with the
//! broadband gains as before and then *one* equaliser, whose gain in band `k` is
//! `n_k / n`, runs over the pair's mix. Both layers go through the same filters, so
//! their relative phase is untouched (no comb filtering in the crossfade), and with
//! equal band gains the equaliser is exactly the identity.
//!
//! The equaliser is a complementary split: with low-passes `LP_k` at the octave
//! crossovers, band `k` is `LP_k − LP_{k−1}` (`LP_0 = 0`, the top band's is the
//! signal itself), so the bands sum back to the signal whatever the filters' phase;
//! gains `g_k` per band telescope into `g_top·x + Σ (g_k − g_{k+1})·LP_k(x)`: eight
//! low-passes fed by one input, run side by side. The same split measures the band
//! correlations at compile time, so they describe exactly the bands that are gained.
//!
//! It runs only while a pair is crossfading (`0 < t < 1` in a set that sounds).

use crate::clip::CONTROL_FRAMES;

/// Bands: below 88 Hz, the octaves centred on 125 Hz … 8 kHz, and above 11.3 kHz.
pub(crate) const BANDS: usize = 9;
/// Crossovers between the bands, Hz: √2 × the ISO octave centres 63 Hz … 8 kHz.
const CROSSOVERS_HZ: [f64; BANDS - 1] = [
    88.388, 176.777, 353.553, 707.107, 1414.214, 2828.427, 5656.854, 11313.708,
];
const STAGES: usize = BANDS - 1;
/// Damping of the crossover low-passes: Q = 0.5, critically damped, so no band
/// overshoots its neighbours.
const Q: f64 = 0.5;

/// A crossover low-pass's coefficients (the topology-preserving state-variable
/// form of `dsp::filter::LowPass`, in f64 for the compile-time measurement).
fn coefficients(cutoff_hz: f64, sample_rate: f64) -> [f64; 3] {
    let fc = cutoff_hz.min(0.45 * sample_rate);
    let g = (std::f64::consts::PI * fc / sample_rate).tan();
    let k = 1.0 / Q;
    let a1 = 1.0 / (1.0 + g * (g + k));
    let a2 = g * a1;
    [a1, a2, g * a2]
}

/// Correlation of `a` and `b` in each band (both at `sample_rate`), clamped to
/// `0..=1`; `fallback` for a band with (almost) no energy in either, whose gain does
/// not matter. The first `warm` samples only settle the filters.
pub(crate) fn band_correlations(
    a: &[f64],
    b: &[f64],
    sample_rate: f64,
    fallback: f64,
) -> [f64; BANDS] {
    let warm = (sample_rate / 40.0) as usize; // 25 ms: many time constants at 88 Hz
    let split = |x: &[f64]| -> Vec<[f64; BANDS]> {
        let c: Vec<[f64; 3]> = CROSSOVERS_HZ
            .iter()
            .map(|&f| coefficients(f, sample_rate))
            .collect();
        let mut s = [[0.0f64; 2]; STAGES];
        x.iter()
            .map(|&v| {
                let mut lp = [0.0f64; STAGES];
                for k in 0..STAGES {
                    let [a1, a2, a3] = c[k];
                    let [ic1, ic2] = s[k];
                    let v3 = v - ic2;
                    let v1 = a1 * ic1 + a2 * v3;
                    let v2 = ic2 + a2 * ic1 + a3 * v3;
                    s[k] = [2.0 * v1 - ic1, 2.0 * v2 - ic2];
                    lp[k] = v2;
                }
                let mut bands = [0.0f64; BANDS];
                for k in 0..BANDS {
                    let upper = if k < STAGES { lp[k] } else { v };
                    let lower = if k > 0 { lp[k - 1] } else { 0.0 };
                    bands[k] = upper - lower;
                }
                bands
            })
            .collect()
    };
    let (sa, sb) = (split(a), split(b));
    let mut sums = [[0.0f64; 3]; BANDS];
    for (x, y) in sa.iter().zip(&sb).skip(warm) {
        for k in 0..BANDS {
            sums[k][0] += x[k] * y[k];
            sums[k][1] += x[k] * x[k];
            sums[k][2] += y[k] * y[k];
        }
    }
    let total: f64 = sums.iter().map(|s| s[1] + s[2]).sum();
    let mut rho = [fallback; BANDS];
    for k in 0..BANDS {
        let [ab, aa, bb] = sums[k];
        if aa + bb > 1e-7 * total && aa > 0.0 && bb > 0.0 {
            rho[k] = (ab / (aa * bb).sqrt()).clamp(0.0, 1.0);
        }
    }
    rho
}

/// The gain of each band relative to the broadband `auto` gain at position `t`:
/// `n_k / n` (see the module docs). All 1 at `t` = 0 or 1, and where ρ_k = ρ.
pub(crate) fn band_gains(rho: f64, bands: &[f64; BANDS], t: f64) -> [f32; BANDS] {
    let (a, b) = (1.0 - t, t);
    let norm = |r: f64| 1.0 / (a * a + b * b + 2.0 * a * b * r).sqrt();
    let broadband = norm(rho);
    let mut g = [1.0f32; BANDS];
    for (gk, &rk) in g.iter_mut().zip(bands) {
        *gk = (norm(rk) / broadband) as f32;
    }
    g
}

/// Lanes of the running equaliser: the eight stages of the left channel, then the
/// eight of the right (`lane = channel · STAGES + stage`).
const LANES: usize = 2 * STAGES;

/// The running equaliser of one set's pair mix: eight crossover low-passes per
/// channel, all sixteen side by side.
///
/// Why sixteen lanes: each stage is a two-state recursion whose next state waits on
/// the last (about five dependent operations per sample), so one channel's eight
/// stages leave the CPU waiting. Both channels' stages in one flat `[f32; 16]` per
/// quantity give the compiler four independent 4-lane vectors per operation, and a
/// stereo frame costs about what one channel did. Each lane computes exactly what
/// the per-channel loop computed, in the same order, and the per-channel sums keep
/// their order, so the output is bit-identical to it (`lanes_match_the_reference`).
#[derive(Debug, Clone)]
pub(crate) struct BandEq {
    a1: [f32; LANES],
    a2: [f32; LANES],
    a3: [f32; LANES],
    /// Filter states per lane.
    ic1: [f32; LANES],
    ic2: [f32; LANES],
    /// Whether the states follow the signal (false: silence them before use).
    running: bool,
}

/// States under this are flushed, so a silent tail never reaches denormals.
const FLUSH: f32 = 1e-20;

impl BandEq {
    pub(crate) fn new(sample_rate: f64) -> Self {
        let mut eq = Self {
            a1: [0.0; LANES],
            a2: [0.0; LANES],
            a3: [0.0; LANES],
            ic1: [0.0; LANES],
            ic2: [0.0; LANES],
            running: false,
        };
        for (k, &f) in CROSSOVERS_HZ.iter().enumerate() {
            let [a1, a2, a3] = coefficients(f, sample_rate);
            for c in 0..2 {
                eq.a1[c * STAGES + k] = a1 as f32;
                eq.a2[c * STAGES + k] = a2 as f32;
                eq.a3[c * STAGES + k] = a3 as f32;
            }
        }
        eq
    }

    /// Forget the signal (the set stopped crossfading, or the instance restarts).
    pub(crate) fn stop(&mut self) {
        self.running = false;
    }

    /// Equalise `left` and `right` (one period at most, equal lengths) in place
    /// with band gains `g`. Real-time safe.
    pub(crate) fn process(&mut self, g: &[f32; BANDS], left: &mut [f32], right: &mut [f32]) {
        debug_assert!(left.len() <= CONTROL_FRAMES);
        debug_assert_eq!(left.len(), right.len());
        if !self.running {
            self.ic1 = [0.0; LANES];
            self.ic2 = [0.0; LANES];
            self.running = true;
        }
        // y = g_top·x + Σ (g_k − g_{k+1})·LP_k(x)
        let top = g[STAGES];
        let mut w = [0.0f32; LANES];
        for (j, wj) in w.iter_mut().enumerate() {
            let k = j % STAGES;
            *wj = g[k] - g[k + 1];
        }
        let (a1, a2, a3) = (self.a1, self.a2, self.a3);
        let (mut ic1, mut ic2) = (self.ic1, self.ic2);
        for (l, r) in left.iter_mut().zip(right.iter_mut()) {
            let (vl, vr) = (*l, *r);
            let mut v = [vl; LANES];
            v[STAGES..].fill(vr);
            let mut acc = [0.0f32; LANES];
            for j in 0..LANES {
                let v3 = v[j] - ic2[j];
                let v1 = a1[j] * ic1[j] + a2[j] * v3;
                let v2 = ic2[j] + a2[j] * ic1[j] + a3[j] * v3;
                ic1[j] = 2.0 * v1 - ic1[j];
                ic2[j] = 2.0 * v2 - ic2[j];
                acc[j] = w[j] * v2;
            }
            // The per-channel loop's order: stage k with stage k + 4, then pairs.
            let sum = |a: &[f32]| ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]));
            *l = top * vl + sum(&acc[..STAGES]);
            *r = top * vr + sum(&acc[STAGES..]);
        }
        for s in ic1.iter_mut().chain(ic2.iter_mut()) {
            if s.abs() < FLUSH {
                *s = 0.0;
            }
        }
        self.ic1 = ic1;
        self.ic2 = ic2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_band_gains_give_back_the_signal() {
        // The complementary split sums to the input: with every band at gain 0.8
        // the output is 0.8 × the input (to f32 rounding), whatever the phase.
        let mut eq = BandEq::new(48_000.0);
        let x: Vec<f32> = (0..CONTROL_FRAMES)
            .map(|n| ((n * 7919) % 113) as f32 / 56.0 - 1.0)
            .collect();
        let (mut l, mut r) = (x.clone(), x.clone());
        eq.process(&[0.8; BANDS], &mut l, &mut r);
        for (y, x) in l.iter().zip(&x) {
            assert!((y - 0.8 * x).abs() < 1e-5, "{y} vs {}", 0.8 * x);
        }
    }

    /// The per-channel loop the lanes replaced, kept as the reference they must
    /// match bit for bit: states `[channel][stage]`, one channel at a time.
    fn reference(
        states: &mut [[[f32; STAGES]; 2]; 2],
        sample_rate: f64,
        g: &[f32; BANDS],
        left: &mut [f32],
        right: &mut [f32],
    ) {
        let c: Vec<[f32; 3]> = CROSSOVERS_HZ
            .iter()
            .map(|&f| coefficients(f, sample_rate).map(|a| a as f32))
            .collect();
        let top = g[STAGES];
        for (ch, buf) in [left, right].into_iter().enumerate() {
            let (mut ic1, mut ic2) = (states[0][ch], states[1][ch]);
            for x in buf.iter_mut() {
                let v = *x;
                let mut acc = [0.0f32; STAGES];
                for k in 0..STAGES {
                    let [a1, a2, a3] = c[k];
                    let v3 = v - ic2[k];
                    let v1 = a1 * ic1[k] + a2 * v3;
                    let v2 = ic2[k] + a2 * ic1[k] + a3 * v3;
                    ic1[k] = 2.0 * v1 - ic1[k];
                    ic2[k] = 2.0 * v2 - ic2[k];
                    acc[k] = (g[k] - g[k + 1]) * v2;
                }
                let sum = ((acc[0] + acc[4]) + (acc[1] + acc[5]))
                    + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
                *x = top * v + sum;
            }
            for s in ic1.iter_mut().chain(ic2.iter_mut()) {
                if s.abs() < FLUSH {
                    *s = 0.0;
                }
            }
            states[0][ch] = ic1;
            states[1][ch] = ic2;
        }
    }

    #[test]
    fn lanes_match_the_reference() {
        // Different signals per channel, gains changing every period, short and
        // full periods: every output sample bit-identical to the per-channel loop.
        let rate = 48_000.0;
        let mut eq = BandEq::new(rate);
        let mut states = [[[0.0f32; STAGES]; 2]; 2];
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let mut noise = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        };
        for period in 0..40 {
            let frames = if period % 3 == 2 { 37 } else { CONTROL_FRAMES };
            let mut g = [0.0f32; BANDS];
            g.iter_mut().for_each(|gk| *gk = 0.7 + 0.6 * noise().abs());
            let l: Vec<f32> = (0..frames).map(|_| noise()).collect();
            let r: Vec<f32> = (0..frames).map(|_| 0.3 * noise()).collect();
            let (mut fl, mut fr) = (l.clone(), r.clone());
            let (mut rl, mut rr) = (l, r);
            eq.process(&g, &mut fl, &mut fr);
            reference(&mut states, rate, &g, &mut rl, &mut rr);
            for (a, b) in fl.iter().chain(&fr).zip(rl.iter().chain(&rr)) {
                assert_eq!(a.to_bits(), b.to_bits(), "period {period}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn band_gains_are_one_at_the_keys_and_where_rho_is_broadband() {
        let bands = [0.9, 0.9, 0.8, 0.7, 0.5, 0.3, 0.1, 0.0, 0.0];
        for t in [0.0, 1.0] {
            assert!(band_gains(0.6, &bands, t).iter().all(|&g| g == 1.0));
        }
        let g = band_gains(0.7, &bands, 0.5);
        assert!((g[3] - 1.0).abs() < 1e-6);
        // Uncorrelated highs get more gain than the broadband law gives them.
        assert!(g[8] > 1.0 && g[0] < 1.0);
    }
}
