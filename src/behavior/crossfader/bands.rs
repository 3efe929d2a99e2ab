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
//! It runs only while a pair is crossfading (`0 < t < 1` in a set that sounds).

use crate::clip::CONTROL_FRAMES;

/// Bands: below 88 Hz, the octaves centred on 125 Hz … 8 kHz, and above 11.3 kHz.
pub(crate) const BANDS: usize = 9;
/// Crossovers between the bands, Hz: √2 × the ISO octave centres 63 Hz … 8 kHz.
const CROSSOVERS_HZ: [f64; BANDS - 1] = [
    88.388, 176.777, 353.553, 707.107, 1414.214, 2828.427, 5656.854, 11313.708,
];
const STAGES: usize = BANDS - 1;
/// Damping of the crossover low-passes: Butterworth. Critically damped (Q = 0.5)
/// bands overlap so much that the gains solved for them alternate by ±6 dB band
/// to band (and hit their ±12 dB bound at 1500 rpm off-throttle); Butterworth's
/// steeper knees keep them within a few dB of the naive gains. The split sums back
/// to the signal whatever Q is.
const Q: f64 = std::f64::consts::FRAC_1_SQRT_2;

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
    /// Run the AVX2 form of the loop (the CPU has it): the same operations on the
    /// same lanes, so the same bits (`avx2_matches_the_portable_loop`).
    avx2: bool,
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
            avx2: avx2_available(),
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
        let w = weights(g);
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where the CPU runs AVX2 (`avx2_available`).
            unsafe { x86::run(self, &w, top, left, right) };
            self.flush();
            return;
        }
        self.run_portable(&w, top, left, right);
        self.flush();
    }

    /// Equalise two sets' mixes at once, each with its own gains, and add them to
    /// the outputs: `out += eq_a(mix_a)`, then `out += eq_b(mix_b)`, as
    /// [`process`](Self::process) on each and the two adds would, bit for bit, in
    /// about half the time: each equaliser's recursion waits on itself sample after
    /// sample, and the other's four chains fill that wait. The mixes are left as
    /// scratch (their contents are unspecified afterwards). Real-time safe.
    pub(crate) fn process_two_into(
        eqs: [&mut BandEq; 2],
        gains: [&[f32; BANDS]; 2],
        mixes: [(&mut [f32], &mut [f32]); 2],
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        let [a, b] = eqs;
        let [(al, ar), (bl, br)] = mixes;
        let frames = out_l.len();
        debug_assert!(frames <= CONTROL_FRAMES);
        debug_assert!([al.len(), ar.len(), bl.len(), br.len(), out_r.len()]
            .iter()
            .all(|&n| n == frames));
        #[cfg(target_arch = "x86_64")]
        if a.avx2 && b.avx2 && a.shares_coefficients(b) {
            for eq in [&mut *a, &mut *b] {
                if !eq.running {
                    eq.ic1 = [0.0; LANES];
                    eq.ic2 = [0.0; LANES];
                    eq.running = true;
                }
            }
            // Both mixes the same in both channels, and both equalisers' channels in
            // the same state (centred mono layers, the usual crossfader): each
            // channel's lanes would compute the left's, bit for bit (same
            // coefficients, inputs and states), so only the left's are computed.
            let mono =
                same_bits(al, ar) && same_bits(bl, br) && a.channels_alike() && b.channels_alike();
            // SAFETY: `avx2` is set only where the CPU runs AVX2 (`avx2_available`);
            // every buffer is `frames` long (asserted by slicing inside).
            unsafe {
                if mono {
                    x86::run_two_mono(a, b, gains, [al, bl], out_l, out_r);
                } else {
                    x86::run(a, &weights(gains[0]), gains[0][STAGES], al, ar);
                    x86::run(b, &weights(gains[1]), gains[1][STAGES], bl, br);
                    for (l, r) in [(&*al, &*ar), (&*bl, &*br)] {
                        out_l.iter_mut().zip(l.iter()).for_each(|(o, s)| *o += s);
                        out_r.iter_mut().zip(r.iter()).for_each(|(o, s)| *o += s);
                    }
                }
            }
            a.flush();
            b.flush();
            return;
        }
        for (eq, g, (l, r)) in [(a, gains[0], (al, ar)), (b, gains[1], (bl, br))] {
            eq.process(g, l, r);
            out_l.iter_mut().zip(l.iter()).for_each(|(o, s)| *o += s);
            out_r.iter_mut().zip(r.iter()).for_each(|(o, s)| *o += s);
        }
    }

    /// Whether the right channel's states are the left's, bit for bit.
    fn channels_alike(&self) -> bool {
        let bits = |a: &[f32]| -> [u32; STAGES] { std::array::from_fn(|k| a[k].to_bits()) };
        bits(&self.ic1[..STAGES]) == bits(&self.ic1[STAGES..])
            && bits(&self.ic2[..STAGES]) == bits(&self.ic2[STAGES..])
    }

    /// Whether every lane of `self` and of `other` has one set of coefficients per
    /// stage (both channels alike, both equalisers alike): then one vector of each
    /// serves all four chains of [`process_two_into`](Self::process_two_into).
    /// True of any two made at one sample rate; checked, not assumed.
    fn shares_coefficients(&self, other: &BandEq) -> bool {
        let halves = |a: &[f32; LANES]| a[..STAGES] == a[STAGES..];
        self.a1 == other.a1
            && self.a2 == other.a2
            && self.a3 == other.a3
            && halves(&self.a1)
            && halves(&self.a2)
            && halves(&self.a3)
    }

    /// The loop the lanes were written for: each lane's recursion, then the
    /// per-channel sums, sample by sample. The compiler vectorises it for the
    /// baseline CPU (four lanes a vector).
    fn run_portable(&mut self, w: &[f32; LANES], top: f32, left: &mut [f32], right: &mut [f32]) {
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
        self.ic1 = ic1;
        self.ic2 = ic2;
    }

    /// Flush states that decayed below [`FLUSH`] (after each period).
    fn flush(&mut self) {
        // One loop per array, not one over both chained: a chain is walked one
        // element at a time, these two loops are vectorised.
        for states in [&mut self.ic1, &mut self.ic2] {
            for s in states.iter_mut() {
                if s.abs() < FLUSH {
                    *s = 0.0;
                }
            }
        }
    }
}

/// Whether `a` and `b` hold the same values bit for bit (`==` would take 0 for −0).
fn same_bits(a: &[f32], b: &[f32]) -> bool {
    // Differences or-ed over the whole slice rather than a search for the first
    // one: no early exit, so the loop is vectorised (the slices are one period).
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .fold(0, |d, (x, y)| d | (x.to_bits() ^ y.to_bits()))
            == 0
}

/// Each lane's weight `g_k − g_{k+1}` (stage `k` = lane mod [`STAGES`]).
fn weights(g: &[f32; BANDS]) -> [f32; LANES] {
    std::array::from_fn(|j| {
        let k = j % STAGES;
        g[k] - g[k + 1]
    })
}

/// Whether this CPU runs the AVX2 form of [`BandEq`]'s loop.
fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use crate::dsp::simd::Isa;
        Isa::detect() >= Isa::Avx2
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// [`BandEq`]'s loop in AVX2: one 8-lane vector per channel (its eight stages)
/// instead of four 4-lane ones. The equaliser is the car engine's largest cost
/// while a pair crossfades, and its recursion is short (five dependent operations
/// a sample), so halving the instructions per sample shows directly.
///
/// Bit for bit the portable loop: the same multiplications and additions in the
/// same order on every lane, and each channel's sum `((a0 + a4) + (a1 + a5)) + ((a2 + a6) + (a3 + a7))` formed
/// as the vector halves added (`a_k + a_{k+4}`), then two horizontal pair sums.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::{BandEq, LANES, STAGES};

    /// # Safety
    /// The CPU must run AVX2 and FMA (`Isa::Avx2` means both).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn run(
        eq: &mut BandEq,
        w: &[f32; LANES],
        top: f32,
        left: &mut [f32],
        right: &mut [f32],
    ) {
        // SAFETY: every load and store is of a `[f32; 16]` at offset 0 or
        // `STAGES` = 8: 8 floats each, in bounds; unaligned forms throughout.
        let ld = |a: &[f32; LANES], half: usize| unsafe { _mm256_loadu_ps(a[half..].as_ptr()) };
        let (a1l, a1r) = (ld(&eq.a1, 0), ld(&eq.a1, STAGES));
        let (a2l, a2r) = (ld(&eq.a2, 0), ld(&eq.a2, STAGES));
        let (a3l, a3r) = (ld(&eq.a3, 0), ld(&eq.a3, STAGES));
        let (wl, wr) = (ld(w, 0), ld(w, STAGES));
        let (mut p1l, mut p1r) = (ld(&eq.ic1, 0), ld(&eq.ic1, STAGES));
        let (mut p2l, mut p2r) = (ld(&eq.ic2, 0), ld(&eq.ic2, STAGES));
        let two = _mm256_set1_ps(2.0);
        // One channel's stages for input `v`: the portable loop's body per lane.
        macro_rules! stage {
            ($v:expr, $p1:ident, $p2:ident, $a1:ident, $a2:ident, $a3:ident, $w:ident) => {{
                let v3 = _mm256_sub_ps($v, $p2);
                let v1 = _mm256_add_ps(_mm256_mul_ps($a1, $p1), _mm256_mul_ps($a2, v3));
                let v2 = _mm256_add_ps(
                    _mm256_add_ps($p2, _mm256_mul_ps($a2, $p1)),
                    _mm256_mul_ps($a3, v3),
                );
                // `2·v − p` fused: doubling is exact, so the one rounding of the
                // fused form is the portable loop's rounding of the difference,
                // bit for bit, and the state's loop-carried chain is two cycles
                // shorter (one fused operation instead of a multiply and a subtract).
                $p1 = _mm256_fmsub_ps(two, v1, $p1);
                $p2 = _mm256_fmsub_ps(two, v2, $p2);
                _mm256_mul_ps($w, v2)
            }};
        }
        for (l, r) in left.iter_mut().zip(right.iter_mut()) {
            let (vl, vr) = (*l, *r);
            let accl = stage!(_mm256_set1_ps(vl), p1l, p2l, a1l, a2l, a3l, wl);
            let accr = stage!(_mm256_set1_ps(vr), p1r, p2r, a1r, a2r, a3r, wr);
            // [l0+l4, l1+l5, l2+l6, l3+l7 | r0+r4, …], then (b0+b1) + (b2+b3) per half.
            let b = _mm256_add_ps(
                _mm256_permute2f128_ps::<0x20>(accl, accr),
                _mm256_permute2f128_ps::<0x31>(accl, accr),
            );
            let c = _mm256_hadd_ps(b, b);
            let d = _mm256_hadd_ps(c, c);
            let sl = _mm256_cvtss_f32(d);
            let sr = _mm_cvtss_f32(_mm256_extractf128_ps::<1>(d));
            *l = top * vl + sl;
            *r = top * vr + sr;
        }
        // SAFETY: as the loads.
        let st = |a: &mut [f32; LANES], half: usize, v| unsafe {
            _mm256_storeu_ps(a[half..].as_mut_ptr(), v)
        };
        st(&mut eq.ic1, 0, p1l);
        st(&mut eq.ic1, STAGES, p1r);
        st(&mut eq.ic2, 0, p2l);
        st(&mut eq.ic2, STAGES, p2r);
    }

    /// [`BandEq::process_two_into`]'s loop where both mixes are the same in both
    /// channels and both equalisers' channels are in the same state: `run`'s left
    /// lanes of both equalisers side by side (two 8-lane chains, each waiting on
    /// itself sample after sample while the other runs), the result added to both
    /// outputs, the first equaliser's before the second's, and the right lanes'
    /// states set to the left's — what `run` twice and the adds give, bit for bit
    /// (the right lanes would compute the same operations on the same values). The
    /// caller checked that one vector of coefficients per quantity serves every
    /// lane (`shares_coefficients`); a set's weights are the same for both
    /// channels (`weights`). 3 coefficient, 2 weight and 4 state vectors: no spills.
    ///
    /// # Safety
    /// The CPU must run AVX2 and FMA; both mixes must be as long as `out_l` and
    /// `out_r`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn run_two_mono(
        a: &mut BandEq,
        b: &mut BandEq,
        gains: [&[f32; super::BANDS]; 2],
        mixes: [&mut [f32]; 2],
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        let n = out_l.len();
        let [ma, mb] = mixes;
        let (ma, mb, out_r) = (&ma[..n], &mb[..n], &mut out_r[..n]);
        // SAFETY: every load and store is of a `[f32; 16]` at offset 0 or
        // `STAGES` = 8: 8 floats each, in bounds; unaligned forms throughout.
        let ld = |x: &[f32; LANES], half: usize| unsafe { _mm256_loadu_ps(x[half..].as_ptr()) };
        let (a1, a2, a3) = (ld(&a.a1, 0), ld(&a.a2, 0), ld(&a.a3, 0));
        let (wa, wb) = (
            ld(&super::weights(gains[0]), 0),
            ld(&super::weights(gains[1]), 0),
        );
        let top = _mm_setr_ps(gains[0][STAGES], gains[1][STAGES], 0.0, 0.0);
        let (mut pa1, mut pa2) = (ld(&a.ic1, 0), ld(&a.ic2, 0));
        let (mut pb1, mut pb2) = (ld(&b.ic1, 0), ld(&b.ic2, 0));
        let two = _mm256_set1_ps(2.0);
        // `run`'s per-channel body.
        macro_rules! stage {
            ($v:expr, $p1:ident, $p2:ident, $w:ident) => {{
                let v3 = _mm256_sub_ps($v, $p2);
                let v1 = _mm256_add_ps(_mm256_mul_ps(a1, $p1), _mm256_mul_ps(a2, v3));
                let v2 = _mm256_add_ps(
                    _mm256_add_ps($p2, _mm256_mul_ps(a2, $p1)),
                    _mm256_mul_ps(a3, v3),
                );
                $p1 = _mm256_fmsub_ps(two, v1, $p1);
                $p2 = _mm256_fmsub_ps(two, v2, $p2);
                _mm256_mul_ps($w, v2)
            }};
        }
        for k in 0..n {
            let (va, vb) = (ma[k], mb[k]);
            let acc_a = stage!(_mm256_set1_ps(va), pa1, pa2, wa);
            let acc_b = stage!(_mm256_set1_ps(vb), pb1, pb2, wb);
            // As in `run`, the two equalisers' left channels in the places of its
            // left and right: [a0+a4, a1+a5, a2+a6, a3+a7 | b0+b4, …], then
            // (·0+·1) + (·2+·3) per half.
            let s = _mm256_add_ps(
                _mm256_permute2f128_ps::<0x20>(acc_a, acc_b),
                _mm256_permute2f128_ps::<0x31>(acc_a, acc_b),
            );
            let c = _mm256_hadd_ps(s, s);
            let d = _mm256_hadd_ps(c, c);
            // [a sum, b sum, ·, ·]
            let sums = _mm_unpacklo_ps(_mm256_castps256_ps128(d), _mm256_extractf128_ps::<1>(d));
            // `top · v + sum`, unfused as in `run`.
            let e = _mm_add_ps(_mm_mul_ps(top, _mm_setr_ps(va, vb, 0.0, 0.0)), sums);
            let (ea, eb) = (_mm_cvtss_f32(e), _mm_cvtss_f32(_mm_movehdup_ps(e)));
            out_l[k] = (out_l[k] + ea) + eb;
            out_r[k] = (out_r[k] + ea) + eb;
        }
        // SAFETY: as the loads.
        let st = |x: &mut [f32; LANES], half: usize, v| unsafe {
            _mm256_storeu_ps(x[half..].as_mut_ptr(), v)
        };
        for half in [0, STAGES] {
            st(&mut a.ic1, half, pa1);
            st(&mut a.ic2, half, pa2);
            st(&mut b.ic1, half, pb1);
            st(&mut b.ic2, half, pb2);
        }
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
        // full periods: every output sample bit-identical to the per-channel loop,
        // for the portable loop and for the AVX2 one where the CPU runs it.
        lanes_match_the_reference_with(false);
        if avx2_available() {
            lanes_match_the_reference_with(true);
        }
    }

    fn lanes_match_the_reference_with(avx2: bool) {
        let rate = 48_000.0;
        let mut eq = BandEq::new(rate);
        eq.avx2 = avx2;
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
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "avx2 {avx2}, period {period}: {a} vs {b}"
                );
            }
        }
    }

    /// Two equalisers run together add to the outputs exactly what each run
    /// alone and added after the other gives: different mixes and gains per
    /// equaliser, mono and stereo mixes, a short period, one equaliser restarting
    /// (its states silenced on entry), on the AVX2 paths where the CPU has them and
    /// the portable one.
    #[test]
    fn two_side_by_side_are_each_alone_then_added() {
        let rate = 48_000.0;
        let mut x = 0x0123_4567_89AB_CDEFu64;
        let mut noise = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        };
        for avx2 in [false, avx2_available()] {
            let mut fused = [BandEq::new(rate), BandEq::new(rate)];
            fused.iter_mut().for_each(|e| e.avx2 = avx2);
            let mut alone = fused.clone();
            for period in 0..30 {
                let frames = if period % 4 == 3 { 29 } else { CONTROL_FRAMES };
                let g: [[f32; BANDS]; 2] =
                    [0, 1].map(|_| std::array::from_fn(|_| 0.6 + 0.8 * noise().abs()));
                let mut mixes: Vec<Vec<f32>> = (0..4)
                    .map(|c| (0..frames).map(|_| (0.2 + c as f32) * noise()).collect())
                    .collect();
                // Mostly centred mono mixes (the equalisers' one-channel path), now and
                // then a stereo period (after which the channels' states differ, so
                // mono mixes take the stereo path until a restart).
                if period % 7 != 5 {
                    mixes[1] = mixes[0].clone();
                    mixes[3] = mixes[2].clone();
                }
                let out: Vec<f32> = (0..frames).map(|_| noise()).collect();
                // The second equaliser sits out the first periods.
                let both = period >= 3;
                let (mut want_l, mut want_r) =
                    (out.clone(), out.iter().map(|v| -v).collect::<Vec<_>>());
                let (mut got_l, mut got_r) = (want_l.clone(), want_r.clone());
                let mut m = mixes.clone();
                let [m0, m1, m2, m3] = &mut m[..] else {
                    unreachable!()
                };
                let [ea, eb] = &mut alone;
                for (eq, g, l, r) in [(ea, &g[0], m0, m1), (eb, &g[1], m2, m3)] {
                    eq.process(g, l, r);
                    want_l.iter_mut().zip(l.iter()).for_each(|(o, s)| *o += s);
                    want_r.iter_mut().zip(r.iter()).for_each(|(o, s)| *o += s);
                }
                let mut m = mixes.clone();
                let [m0, m1, m2, m3] = &mut m[..] else {
                    unreachable!()
                };
                let [fa, fb] = &mut fused;
                BandEq::process_two_into(
                    [fa, fb],
                    [&g[0], &g[1]],
                    [(&mut m0[..], &mut m1[..]), (&mut m2[..], &mut m3[..])],
                    &mut got_l,
                    &mut got_r,
                );
                if !both || period == 20 {
                    // Restart the second equaliser in both forms.
                    alone[1].stop();
                    fused[1].stop();
                }
                let bits = |v: &[f32]| v.iter().map(|s| s.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&got_l),
                    bits(&want_l),
                    "avx2 {avx2}, period {period} left"
                );
                assert_eq!(
                    bits(&got_r),
                    bits(&want_r),
                    "avx2 {avx2}, period {period} right"
                );
                assert!(
                    got_l.iter().zip(&out).any(|(a, b)| a != b),
                    "the equalisers add"
                );
            }
        }
    }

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
