//! The run-time half of the `auto` law per octave band: the equaliser `BandEq` that
//! runs over a crossfading pair's mix with the gains `bands.rs` solved at compile
//! time (eight crossover low-passes per channel, side by side, and their AVX2
//! loops).
//!
//! Why a file of its own: `bands.rs` is the compile-time law (spectra, the solve,
//! the gain table), f64 and free to allocate; this is audio-path code, f32, no
//! allocation, vectorised, and bit-identical between its portable and AVX2 forms.
//! The two share only the crossover frequencies and the filter design
//! (`bands::coefficients`), so the equaliser's response is the one the law was
//! solved through.

use super::bands::{coefficients, BANDS, CROSSOVERS_HZ, STAGES};
use crate::clip::CONTROL_FRAMES;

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
    /// The sample rate's bits, where both channels' coefficients came out alike
    /// (always, in practice): see [`shares_coefficients`](Self::shares_coefficients).
    uniform_at: Option<u64>,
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
            uniform_at: None,
        };
        for (k, &f) in CROSSOVERS_HZ.iter().enumerate() {
            let [a1, a2, a3] = coefficients(f, sample_rate);
            for c in 0..2 {
                eq.a1[c * STAGES + k] = a1 as f32;
                eq.a2[c * STAGES + k] = a2 as f32;
                eq.a3[c * STAGES + k] = a3 as f32;
            }
        }
        eq.uniform_at = eq
            .channels_share_coefficients()
            .then_some(sample_rate.to_bits());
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
    /// True of any two made at one sample rate. Asked every period, so answered
    /// from what [`new`](Self::new) found: the coefficients are set there only, a
    /// function of the rate alone, so two equalisers made at one rate hold the same
    /// bits (`coefficients_shared_where_made_at_one_rate`).
    fn shares_coefficients(&self, other: &BandEq) -> bool {
        matches!((self.uniform_at, other.uniform_at), (Some(x), Some(y)) if x == y)
    }

    /// The comparison [`new`](Self::new) makes once: both channels' lanes alike.
    fn channels_share_coefficients(&self) -> bool {
        let halves = |a: &[f32; LANES]| a[..STAGES] == a[STAGES..];
        halves(&self.a1) && halves(&self.a2) && halves(&self.a3)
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

    /// What `shares_coefficients` answers from the sample rate is what comparing
    /// the coefficients says: equalisers made at one rate hold the same bits in
    /// every lane, and at two rates they differ.
    #[test]
    fn coefficients_shared_where_made_at_one_rate() {
        for rate in [22_050.0, 44_100.0, 48_000.0, 96_000.0] {
            let (a, b) = (BandEq::new(rate), BandEq::new(rate));
            assert!(a.channels_share_coefficients(), "{rate}");
            assert_eq!((a.a1, a.a2, a.a3), (b.a1, b.a2, b.a3), "{rate}");
            assert!(a.shares_coefficients(&b), "{rate}");
            let c = BandEq::new(rate * 1.5);
            assert_ne!(a.a1, c.a1, "{rate}");
            assert!(!a.shares_coefficients(&c), "{rate}");
        }
    }
}
