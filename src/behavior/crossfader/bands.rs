//! The `auto` law per octave band: at every position of a crossfade, each octave
//! band of the pair's mix holds its two layers' power, interpolated (their mean at
//! the midpoint).
//!
//! Why: two recordings of one engine agree in their low harmonics (ρ near 1) and not
//! in their crackle above 2 kHz (ρ near 0), and pitch-follow plays the lower layer
//! fast and the upper one slow, so at the midpoint the lower is the brighter by up to
//! 11 dB in the top bands. One broadband ρ gives gains right for no band: the highs
//! lost up to 3.7 dB at midpoints.
//!
//! How, cheaply. The `auto` gains of a pair at position `t` are `(α·n, β·n)` with
//! `α = 1 − t`, `β = t` and `n = 1 / √(α² + β² + 2αβρ)`: the two layers share the
//! normaliser `n`. The pair is mixed with those broadband gains and then *one*
//! equaliser runs over the pair's mix. Both layers go through the same filters, so
//! their relative phase is untouched (no comb filtering in the crossfade), and with
//! equal band gains the equaliser is exactly the identity.
//!
//! The equaliser is a complementary split: with low-passes `LP_k` at the octave
//! crossovers, band `k` is `LP_k − LP_{k−1}` (`LP_0 = 0`, the top band's is the
//! signal itself), so the bands sum back to the signal whatever the filters' phase;
//! gains `g_k` per band telescope into `g_top·x + Σ (g_k − g_{k+1})·LP_k(x)`: eight
//! low-passes fed by one input, run side by side.
//!
//! What the gains are. At compile time both layers are played at the midpoint rates
//! through the program's interpolator (`align.rs`) and measured by FFT: each layer's
//! power and their cross-power in 1/8-octave sub-bands. Playback measured the same
//! way showed why an earlier form (a correlation per band from the split itself)
//! missed by up to 3.7 dB: the split's bands are gentle (12 dB/octave), so the top
//! band's measured ρ (0.85) was the 4–8 kHz octave's leaking in, while the octave
//! itself correlates at −0.2…0.3. So the gains are *solved* (least squares with a
//! small pull towards each band's naive gain, Gauss–Newton, per position of
//! a 17-point grid in `t`) for each true octave band's power through the
//! equaliser's actual response, and read from that table at run time: nine
//! interpolated gains per period, no allocation.
//!
//! The equaliser itself, which runs only while a pair is crossfading (`0 < t < 1`
//! in a set that sounds), is `band_eq.rs`.

/// Bands: below 88 Hz, the octaves centred on 125 Hz … 8 kHz, and above 11.3 kHz.
pub(crate) const BANDS: usize = 9;
/// Crossovers between the bands, Hz: √2 × the ISO octave centres 63 Hz … 8 kHz.
pub(super) const CROSSOVERS_HZ: [f64; BANDS - 1] = [
    88.388, 176.777, 353.553, 707.107, 1414.214, 2828.427, 5656.854, 11313.708,
];
/// Crossover low-passes per channel of the run-time equaliser.
pub(super) const STAGES: usize = BANDS - 1;
/// Damping of the crossover low-passes: Butterworth. Critically damped (Q = 0.5)
/// bands overlap so much that the gains solved for them alternate by ±6 dB band
/// to band (and hit their ±12 dB bound at 1500 rpm off-throttle); Butterworth's
/// steeper knees keep them within a few dB of the naive gains. The split sums back
/// to the signal whatever Q is.
const Q: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// A crossover low-pass's coefficients (the topology-preserving state-variable
/// form of `dsp::filter::LowPass`, in f64 for the compile-time measurement).
pub(super) fn coefficients(cutoff_hz: f64, sample_rate: f64) -> [f64; 3] {
    let fc = cutoff_hz.min(0.45 * sample_rate);
    let g = (std::f64::consts::PI * fc / sample_rate).tan();
    let k = 1.0 / Q;
    let a1 = 1.0 / (1.0 + g * (g + k));
    let a2 = g * a1;
    [a1, a2, g * a2]
}

/// Sub-bands per octave band in the compile-time solve: the crossover filters are
/// gentle, so a band's gain reaches into its neighbours and the solve weighs that
/// at this resolution.
const SUB: usize = 8;
/// Sub-bands in all.
const SUBS: usize = BANDS * SUB;
/// Positions of the precomputed gain table: `t = j / GRID`.
const GRID: usize = 16;
/// FFT length of the compile-time measurement (5.9 Hz bins at 48 kHz: the 63 Hz
/// octave is told from a 37.5 Hz half-order harmonic beside it).
const FFT: usize = 8192;

/// What a pair of layers holds, as played at the midpoint of their keys, in each
/// sub-band: both layers' powers and their cross-power (the real part of the
/// cross-spectrum), from Hann-windowed FFTs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PairSpectra {
    lo: [f64; SUBS],
    hi: [f64; SUBS],
    cross: [f64; SUBS],
    /// Mean frequency of each sub-band's bins, Hz (0 for a sub-band without bins).
    freq: [f64; SUBS],
}

/// The octave band of `f` (Hz): below the first crossover, between two, or above
/// the last.
fn band_of(f: f64) -> usize {
    CROSSOVERS_HZ.iter().take_while(|&&c| f >= c).count()
}

/// Measure `a` and `b` (both at `sample_rate`, equally long) by Welch's method.
pub(crate) fn pair_spectra(a: &[f64], b: &[f64], sample_rate: f64) -> PairSpectra {
    let mut sp = PairSpectra {
        lo: [0.0; SUBS],
        hi: [0.0; SUBS],
        cross: [0.0; SUBS],
        freq: [0.0; SUBS],
    };
    // Which sub-band each bin falls in: 1/SUB octave steps from each band's lower
    // edge; the lowest band (below 88 Hz) in 1/(SUB/2) octave steps from 22 Hz.
    let sub_of = |k: usize| -> usize {
        let f = k as f64 * sample_rate / FFT as f64;
        let band = band_of(f);
        let (lower, per_octave) = if band == 0 {
            (CROSSOVERS_HZ[0] / 4.0, SUB as f64 / 2.0)
        } else {
            (CROSSOVERS_HZ[band - 1], SUB as f64)
        };
        let s = (per_octave * (f / lower).log2()).floor();
        band * SUB + s.clamp(0.0, (SUB - 1) as f64) as usize
    };
    let mut count = [0usize; SUBS];
    for k in 1..FFT / 2 {
        let j = sub_of(k);
        sp.freq[j] += k as f64 * sample_rate / FFT as f64;
        count[j] += 1;
    }
    for (f, &c) in sp.freq.iter_mut().zip(&count) {
        if c > 0 {
            *f /= c as f64;
        }
    }
    let window: Vec<f64> = (0..FFT)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / FFT as f64).cos())
        .collect();
    // Per frame only the transforms and the sums: the plan, the buffers and each
    // bin's sub-band are made once.
    let subs: Vec<usize> = (0..FFT / 2)
        .map(|k| if k == 0 { 0 } else { sub_of(k) })
        .collect();
    let plan = crate::dsp::fft::Fft::new(FFT);
    let (mut ar, mut ai, mut br, mut bi) = (
        vec![0.0; FFT],
        vec![0.0; FFT],
        vec![0.0; FFT],
        vec![0.0; FFT],
    );
    let len = a.len().min(b.len());
    let mut start = 0;
    while start + FFT <= len {
        for (x, re, im) in [(a, &mut ar, &mut ai), (b, &mut br, &mut bi)] {
            for ((r, v), w) in re.iter_mut().zip(&x[start..start + FFT]).zip(&window) {
                *r = v * w;
            }
            im.fill(0.0);
            plan.run(re, im);
        }
        for k in 1..FFT / 2 {
            let j = subs[k];
            sp.lo[j] += ar[k] * ar[k] + ai[k] * ai[k];
            sp.hi[j] += br[k] * br[k] + bi[k] * bi[k];
            sp.cross[j] += ar[k] * br[k] + ai[k] * bi[k];
        }
        start += FFT / 2;
    }
    sp
}

/// What a pair holds in each octave band (for `inspect`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BandStats {
    pub(crate) lo: [f64; BANDS],
    pub(crate) hi: [f64; BANDS],
    pub(crate) cross: [f64; BANDS],
}

impl BandStats {
    /// Whether band `k` carries (almost) nothing, so its gain does not matter.
    fn empty(&self, k: usize) -> bool {
        let total: f64 = self.lo.iter().chain(&self.hi).sum();
        let (p, q) = (self.lo[k], self.hi[k]);
        p + q <= 1e-7 * total || p <= 0.0 || q <= 0.0
    }

    /// Correlation in each band, in `−1..=1`; `fallback` where a band is empty.
    pub(crate) fn rho(&self, fallback: f64) -> [f64; BANDS] {
        let mut rho = [fallback; BANDS];
        for (k, r) in rho.iter_mut().enumerate() {
            if !self.empty(k) {
                *r = (self.cross[k] / (self.lo[k] * self.hi[k]).sqrt()).clamp(-1.0, 1.0);
            }
        }
        rho
    }
}

/// Response at `f` (Hz) of each crossover low-pass as the equaliser runs it: the
/// state-variable form is the bilinear transform of `1 / (s² + s/Q + 1)` with its
/// cutoff prewarped, so at `w = tan(π f / rate) / tan(π fc / rate)` it is
/// `1 / (1 − w² + j·w/Q)`.
fn crossover_responses(f: f64, sample_rate: f64) -> [(f64, f64); STAGES] {
    let mut h = [(0.0, 0.0); STAGES];
    for (hk, &c) in h.iter_mut().zip(&CROSSOVERS_HZ) {
        let fc = c.min(0.45 * sample_rate);
        let w = (std::f64::consts::PI * f / sample_rate).tan()
            / (std::f64::consts::PI * fc / sample_rate).tan();
        let (re, im) = (1.0 - w * w, w / Q);
        let d = re * re + im * im;
        *hk = (re / d, -im / d);
    }
    h
}

/// Whether sub-band `j` (mean frequency `f`) counts towards its band's level:
/// the lowest band is the 63 Hz octave (44–88 Hz), as a listener's octave-band
/// meter reads it; what lies below it gets that band's gain but is not weighed.
fn counts(j: usize, f: f64) -> bool {
    f > 0.0 && (j >= SUB || f >= CROSSOVERS_HZ[0] / 2.0)
}

/// `x` with `a·x = b` by Gaussian elimination with partial pivoting; `None` when
/// `a` is singular.
fn solve_linear(mut a: [[f64; BANDS]; BANDS], mut b: [f64; BANDS]) -> Option<[f64; BANDS]> {
    for c in 0..BANDS {
        let p = (c..BANDS).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))?;
        if a[p][c].abs() < 1e-12 {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        let pivot = a[c];
        for r in c + 1..BANDS {
            let f = a[r][c] / pivot[c];
            for (x, y) in a[r][c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * y;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0f64; BANDS];
    for c in (0..BANDS).rev() {
        let s: f64 = (c + 1..BANDS).map(|k| a[c][k] * x[k]).sum();
        x[c] = (b[c] - s) / a[c][c];
    }
    Some(x)
}

/// The `auto` law per band of one pair: the equaliser's band gains, solved at
/// compile time on a grid of crossfade positions, and what was measured.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BandLaw {
    pub(crate) stats: BandStats,
    /// Band gains at `t = j / GRID`, relative to the broadband `auto` gains.
    table: [[f32; BANDS]; GRID + 1],
}

impl BandLaw {
    /// Solve the band gains for a pair measured as `sp`, crossfaded with the
    /// broadband `auto` law for correlation `rho`.
    ///
    /// At position `t` the pair is mixed with gains `(α·n, β·n)`, `α = 1 − t`,
    /// `β = t`, so the mix holds `n²·(α²·P + β²·Q + 2αβ·C)` at each frequency for
    /// the layers' powers `P`, `Q` and cross-power `C`; each octave band of the
    /// equalised mix should hold `α·P + β·Q` summed over the band: the layers'
    /// powers interpolated, their mean at the midpoint, each alone at its key. Why
    /// powers and not a correlation alone: pitch-follow plays the lower layer fast
    /// and the upper one slow, so at the midpoint the lower is brighter in the top
    /// bands than the upper, and a law for equal powers loses there however well it
    /// knows ρ. Why measured by FFT and solved: the crossover filters are gentle, so
    /// a band's share of the split (and its gain) reaches into the next octaves,
    /// where the layers can correlate quite differently; the gains are iterated
    /// until each band's power through the equaliser's actual response is right.
    pub(crate) fn solve(sp: &PairSpectra, rho: f64, sample_rate: f64) -> Self {
        let mut stats = BandStats {
            lo: [0.0; BANDS],
            hi: [0.0; BANDS],
            cross: [0.0; BANDS],
        };
        for j in 0..SUBS {
            stats.lo[j / SUB] += sp.lo[j];
            stats.hi[j / SUB] += sp.hi[j];
            stats.cross[j / SUB] += sp.cross[j];
        }
        // Each band's share of the split at each sub-band: `LP_k − LP_{k−1}`
        // (`LP_{−1}` = 0, the top band's upper part the signal itself).
        let share: Vec<[(f64, f64); BANDS]> = sp
            .freq
            .iter()
            .map(|&f| {
                let lp = crossover_responses(f, sample_rate);
                let mut a = [(0.0, 0.0); BANDS];
                for (k, ak) in a.iter_mut().enumerate() {
                    let up = if k < STAGES { lp[k] } else { (1.0, 0.0) };
                    let down = if k > 0 { lp[k - 1] } else { (0.0, 0.0) };
                    *ak = (up.0 - down.0, up.1 - down.1);
                }
                a
            })
            .collect();
        let mut table = [[1.0f32; BANDS]; GRID + 1];
        for (i, row) in table.iter_mut().enumerate().take(GRID).skip(1) {
            let t = i as f64 / GRID as f64;
            let (a, b) = (1.0 - t, t);
            let n2 = 1.0 / (a * a + b * b + 2.0 * a * b * rho);
            // Band `m` of the equalised mix holds `gᵀ·H_m·g` (the equaliser is
            // `Σ g_k·share_k`): H_m sums `mix · Re(share_k · conj share_l)` over the
            // band's sub-bands. Wanted: `gᵀ·H_m·g = want_m` for every band.
            let mut h = [[[0.0f64; BANDS]; BANDS]; BANDS];
            let mut want = [0.0f64; BANDS];
            for (j, sh) in share.iter().enumerate() {
                if !counts(j, sp.freq[j]) {
                    continue;
                }
                let m = j / SUB;
                let mix = n2 * (a * a * sp.lo[j] + b * b * sp.hi[j] + 2.0 * a * b * sp.cross[j]);
                want[m] += a * sp.lo[j] + b * sp.hi[j];
                for k in 0..BANDS {
                    for l in 0..BANDS {
                        let (p, q) = (sh[k], sh[l]);
                        h[m][k][l] += mix * (p.0 * q.0 + p.1 * q.1);
                    }
                }
            }
            let fixed: [bool; BANDS] = std::array::from_fn(|k| stats.empty(k) || want[k] <= 0.0);
            let heard = |g: &[f64; BANDS], m: usize| -> f64 {
                let mut e = 0.0;
                for k in 0..BANDS {
                    for l in 0..BANDS {
                        e += g[k] * h[m][k][l] * g[l];
                    }
                }
                e
            };
            // Where a band would want its gain: its ideal power ratio, as if the
            // split's bands did not overlap.
            let mut naive = [1.0f64; BANDS];
            for (m, gm) in naive.iter_mut().enumerate() {
                let mix: f64 = (0..SUBS)
                    .filter(|&j| j / SUB == m && counts(j, sp.freq[j]))
                    .map(|j| n2 * (a * a * sp.lo[j] + b * b * sp.hi[j] + 2.0 * a * b * sp.cross[j]))
                    .sum();
                if !fixed[m] && mix > 0.0 {
                    *gm = (want[m] / mix).sqrt().clamp(0.25, 4.0);
                }
            }
            // The overlapping bands make the exact solve ill-conditioned (it finds
            // gains alternating by ±6 dB band to band, a rippled response that meets
            // the band powers through phase): least squares on the band powers with
            // a small pull towards the naive gains keeps the response smooth.
            const PULL: f64 = 0.002;
            let objective = |g: &[f64; BANDS]| -> f64 {
                let misses: f64 = (0..BANDS)
                    .filter(|&m| !fixed[m])
                    .map(|m| (heard(g, m) / want[m] - 1.0).powi(2))
                    .sum();
                let pull: f64 = (0..BANDS).map(|k| (g[k] / naive[k] - 1.0).powi(2)).sum();
                misses + PULL * pull
            };
            let mut g = naive;
            for _ in 0..30 {
                // Gauss–Newton normal equations of the objective.
                let mut jac = [[0.0f64; BANDS]; BANDS];
                let mut res = [0.0f64; BANDS];
                for m in 0..BANDS {
                    if fixed[m] {
                        continue;
                    }
                    res[m] = heard(&g, m) / want[m] - 1.0;
                    for k in 0..BANDS {
                        let hg: f64 = (0..BANDS).map(|l| (h[m][k][l] + h[m][l][k]) * g[l]).sum();
                        jac[m][k] = hg / want[m];
                    }
                }
                let mut lhs = [[0.0f64; BANDS]; BANDS];
                let mut rhs = [0.0f64; BANDS];
                for k in 0..BANDS {
                    for l in 0..BANDS {
                        lhs[k][l] = (0..BANDS).map(|m| jac[m][k] * jac[m][l]).sum();
                    }
                    let w = PULL / (naive[k] * naive[k]);
                    lhs[k][k] += w;
                    rhs[k] = -(0..BANDS).map(|m| jac[m][k] * res[m]).sum::<f64>()
                        - w * (g[k] - naive[k]);
                }
                let Some(step) = solve_linear(lhs, rhs) else {
                    break;
                };
                // Backtrack until the objective falls, inside ±12 dB per band.
                let before = objective(&g);
                let mut scale = 1.0;
                let mut moved = false;
                for _ in 0..12 {
                    let next: [f64; BANDS] =
                        std::array::from_fn(|k| (g[k] + scale * step[k]).clamp(0.25, 4.0));
                    if objective(&next) < before {
                        g = next;
                        moved = true;
                        break;
                    }
                    scale *= 0.5;
                }
                if !moved {
                    break;
                }
            }
            for (r, gk) in row.iter_mut().zip(g) {
                *r = gk as f32;
            }
        }
        Self { stats, table }
    }

    /// The band gains at position `t` in `0..=1` (interpolated in the table): all 1
    /// at `t` = 0 or 1. Real-time safe.
    pub(crate) fn gains(&self, t: f64) -> [f32; BANDS] {
        let x = t.clamp(0.0, 1.0) * GRID as f64;
        let i = (x.floor() as usize).min(GRID - 1);
        let f = (x - i as f64) as f32;
        let (p, q) = (&self.table[i], &self.table[i + 1]);
        let mut g = [1.0f32; BANDS];
        for k in 0..BANDS {
            g[k] = p[k] + (q[k] - p[k]) * f;
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::super::band_eq::BandEq;
    use super::*;
    use crate::clip::CONTROL_FRAMES;

    #[test]
    fn solved_gains_give_each_band_its_layers_power_mean() {
        // Two noise layers at 48 kHz: below 1.4 kHz one signal in both (ρ = 1);
        // above, independent noises, the upper layer 15 dB down (pitch-follow's dark
        // upper layer). The equaliser with the solved midpoint gains, run on the mix,
        // must leave each band at the layers' power mean within 0.5 dB.
        let rate = 48_000.0;
        let mut x = 0x2545_F491_4F6C_DD1Du64;
        let mut noise = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let len = 1 << 16;
        let (c, la, lb): (Vec<f64>, Vec<f64>, Vec<f64>) =
            (0..len).map(|_| (noise(), noise(), noise())).fold(
                (Vec::new(), Vec::new(), Vec::new()),
                |(mut c, mut a, mut b), (x, y, z)| {
                    c.push(x);
                    a.push(y);
                    b.push(z);
                    (c, a, b)
                },
            );
        // Crude complementary split by a one-pole low-pass at ~1.4 kHz.
        let lp = |x: &[f64]| -> Vec<f64> {
            let k = 1.0 - (-2.0 * std::f64::consts::PI * 1414.0 / rate).exp();
            let mut y = 0.0;
            x.iter()
                .map(|&v| {
                    y += k * (v - y);
                    y
                })
                .collect()
        };
        let (cl, al, bl) = (lp(&c), lp(&la), lp(&lb));
        let a: Vec<f64> = (0..len).map(|i| cl[i] + (la[i] - al[i])).collect();
        let b: Vec<f64> = (0..len).map(|i| cl[i] + 0.18 * (lb[i] - bl[i])).collect();
        let rho = 0.5;
        let law = BandLaw::solve(&pair_spectra(&a, &b, rate), rho, rate);
        assert!(law
            .gains(0.0)
            .iter()
            .chain(&law.gains(1.0))
            .all(|&g| g == 1.0));
        let n = 1.0 / (0.5f64 * (1.0 + rho)).sqrt();
        let g = law.gains(0.5);
        let mut eq = BandEq::new(rate);
        let mut out = Vec::with_capacity(len);
        for chunk in (0..len).collect::<Vec<_>>().chunks(CONTROL_FRAMES) {
            let mut l: Vec<f32> = chunk
                .iter()
                .map(|&i| (0.5 * n * (a[i] + b[i])) as f32)
                .collect();
            let mut r = l.clone();
            eq.process(&g, &mut l, &mut r);
            out.extend(l.iter().map(|&v| f64::from(v)));
        }
        let heard = pair_spectra(&out, &out, rate);
        let alone = pair_spectra(&a, &b, rate);
        let band = |s: &[f64; SUBS], k: usize| s[k * SUB..(k + 1) * SUB].iter().sum::<f64>();
        for k in 1..BANDS {
            let mean = 0.5 * (band(&alone.lo, k) + band(&alone.hi, k));
            let db = 10.0 * (band(&heard.lo, k) / mean).log10();
            assert!(db.abs() < 0.5, "band {k}: {db:+.2} dB off the layers' mean");
        }
    }
}
