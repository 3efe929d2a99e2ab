//! Low-pass filters whose cutoff may move every control tick.

use std::f32::consts::PI;

use serde::{Deserialize, Serialize};

/// Which low-pass a route's cutoff drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "kebab-case")]
pub enum FilterKind {
    /// One pole, 6 dB/octave: cheap, gentle.
    OnePole,
    /// Two poles, 12 dB/octave, with resonance `q`. A topology-preserving
    /// state-variable filter, so sweeping the cutoff never blows up or clicks.
    #[default]
    Biquad,
}

/// A low-pass filter's running state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LowPass {
    kind: FilterKind,
    q: f32,
    // One-pole: coefficient `a`; SVF: a1, a2, a3.
    c: [f32; 3],
    s: [f32; 2],
}

/// State below this is flushed to zero so silent tails never reach denormals.
const FLUSH: f32 = 1e-20;

impl LowPass {
    pub(crate) fn new(kind: FilterKind, q: f32) -> Self {
        Self {
            kind,
            q: q.max(0.05),
            c: [1.0, 0.0, 0.0],
            s: [0.0; 2],
        }
    }

    /// Set the cutoff; `cutoff_hz` is clamped to `10 Hz ..= 0.49·rate`.
    pub(crate) fn set_cutoff(&mut self, cutoff_hz: f32, sample_rate: f32) {
        let fc = cutoff_hz.clamp(10.0, 0.49 * sample_rate);
        match self.kind {
            FilterKind::OnePole => self.c[0] = 1.0 - (-2.0 * PI * fc / sample_rate).exp(),
            FilterKind::Biquad => {
                let g = (PI * fc / sample_rate).tan();
                let k = 1.0 / self.q;
                let a1 = 1.0 / (1.0 + g * (g + k));
                let a2 = g * a1;
                self.c = [a1, a2, g * a2];
            }
        }
    }

    /// Set both filters of a stereo pair to one cutoff. Where the two are alike
    /// (kind and resonance: a layer's pair always is) the coefficients are computed
    /// once and copied, the same bits as [`set_cutoff`](Self::set_cutoff) on each
    /// (one function of the same inputs) for half the `tan` calls.
    pub(crate) fn tune_pair(pair: &mut [LowPass; 2], cutoff_hz: f32, sample_rate: f32) {
        let [a, b] = pair;
        a.set_cutoff(cutoff_hz, sample_rate);
        if a.kind == b.kind && a.q.to_bits() == b.q.to_bits() {
            b.c = a.c;
        } else {
            b.set_cutoff(cutoff_hz, sample_rate);
        }
    }

    /// Tune `self` to `other`'s coefficients where the two filters are alike (the
    /// same kind and resonance, so `set_cutoff` would give the same bits), else
    /// `false` and nothing changes.
    pub(crate) fn copy_tuning(&mut self, other: &LowPass) -> bool {
        let alike = self.kind == other.kind && self.q.to_bits() == other.q.to_bits();
        if alike {
            self.c = other.c;
        }
        alike
    }

    /// Filter `buf` in place. Real-time safe.
    pub(crate) fn process(&mut self, buf: &mut [f32]) {
        match self.kind {
            FilterKind::OnePole => {
                let a = self.c[0];
                let mut y = self.s[0];
                for x in buf.iter_mut() {
                    y += a * (*x - y);
                    *x = y;
                }
                self.s[0] = y;
            }
            FilterKind::Biquad => {
                let [a1, a2, a3] = self.c;
                let [mut ic1, mut ic2] = self.s;
                for x in buf.iter_mut() {
                    let v3 = *x - ic2;
                    let v1 = a1 * ic1 + a2 * v3;
                    let v2 = ic2 + a2 * ic1 + a3 * v3;
                    ic1 = 2.0 * v1 - ic1;
                    ic2 = 2.0 * v2 - ic2;
                    *x = v2;
                }
                self.s = [ic1, ic2];
            }
        }
        for s in &mut self.s {
            if s.abs() < FLUSH {
                *s = 0.0;
            }
        }
    }

    /// Filter a stereo pair in place, `pair[0]` over `left` and `pair[1]` over
    /// `right` (same lengths): bit for bit what [`process`](Self::process) on each
    /// gives, in about half the time — a recursive filter waits on its own previous
    /// output every sample, and two independent channels in one loop share that wait.
    pub(crate) fn process_pair(pair: &mut [LowPass; 2], left: &mut [f32], right: &mut [f32]) {
        let [a, b] = pair;
        if a.kind != FilterKind::Biquad || b.kind != FilterKind::Biquad {
            a.process(left);
            b.process(right);
            return;
        }
        let ([a1, a2, a3], [b1, b2, b3]) = (a.c, b.c);
        let ([mut p1, mut p2], [mut q1, mut q2]) = (a.s, b.s);
        for (x, y) in left.iter_mut().zip(right.iter_mut()) {
            let v3 = *x - p2;
            let v1 = a1 * p1 + a2 * v3;
            let v2 = p2 + a2 * p1 + a3 * v3;
            p1 = 2.0 * v1 - p1;
            p2 = 2.0 * v2 - p2;
            *x = v2;
            let w3 = *y - q2;
            let w1 = b1 * q1 + b2 * w3;
            let w2 = q2 + b2 * q1 + b3 * w3;
            q1 = 2.0 * w1 - q1;
            q2 = 2.0 * w2 - q2;
            *y = w2;
        }
        a.s = [p1, p2];
        b.s = [q1, q2];
        for s in a.s.iter_mut().chain(b.s.iter_mut()) {
            if s.abs() < FLUSH {
                *s = 0.0;
            }
        }
    }

    /// Filter two stereo pairs in place (`a` over `bufs[0..2]`, `b` over
    /// `bufs[2..4]`, same lengths): bit for bit [`process`](Self::process) on each,
    /// with four independent recursions sharing each sample's wait.
    pub(crate) fn process_two_pairs(
        a: &mut [LowPass; 2],
        b: &mut [LowPass; 2],
        bufs: [&mut [f32]; 4],
    ) {
        let biquads = a
            .iter()
            .chain(b.iter())
            .all(|f| f.kind == FilterKind::Biquad);
        let n = bufs.iter().map(|b| b.len()).min().unwrap_or(0);
        let [l0, r0, l1, r1] = bufs;
        if !biquads {
            LowPass::process_pair(a, l0, r0);
            LowPass::process_pair(b, l1, r1);
            return;
        }
        let (l0, r0, l1, r1) = (&mut l0[..n], &mut r0[..n], &mut l1[..n], &mut r1[..n]);
        let c = [a[0].c, a[1].c, b[0].c, b[1].c];
        let mut st = [a[0].s, a[1].s, b[0].s, b[1].s];
        #[cfg(target_arch = "x86_64")]
        if crate::dsp::simd::Isa::detect() >= crate::dsp::simd::Isa::Avx2 {
            // SAFETY: `Isa::Avx2` is detected only where the CPU runs AVX2 and FMA; the
            // four buffers were cut to one length `n` above.
            unsafe { x86::two_pairs(&c, &mut st, [l0, r0, l1, r1]) };
        } else {
            two_pairs_portable(&c, &mut st, [l0, r0, l1, r1]);
        }
        #[cfg(not(target_arch = "x86_64"))]
        two_pairs_portable(&c, &mut st, [l0, r0, l1, r1]);
        for (f, s) in a.iter_mut().chain(b.iter_mut()).zip(st) {
            f.s = s;
            for s in &mut f.s {
                if s.abs() < FLUSH {
                    *s = 0.0;
                }
            }
        }
    }

    pub(crate) fn reset(&mut self) {
        self.s = [0.0; 2];
    }
}

/// [`LowPass::process_two_pairs`]' loop: four state-variable recursions, one per
/// buffer, sample by sample (the reference the x86 form matches bit for bit).
fn two_pairs_portable(c: &[[f32; 3]; 4], st: &mut [[f32; 2]; 4], bufs: [&mut [f32]; 4]) {
    let [l0, r0, l1, r1] = bufs;
    let n = l0.len();
    let (r0, l1, r1) = (&mut r0[..n], &mut l1[..n], &mut r1[..n]);
    for k in 0..n {
        let mut x = [l0[k], r0[k], l1[k], r1[k]];
        for ((x, [a1, a2, a3]), [s1, s2]) in x.iter_mut().zip(*c).zip(st.iter_mut()) {
            let v3 = *x - *s2;
            let v1 = a1 * *s1 + a2 * v3;
            let v2 = *s2 + a2 * *s1 + a3 * v3;
            *s1 = 2.0 * v1 - *s1;
            *s2 = 2.0 * v2 - *s2;
            *x = v2;
        }
        [l0[k], r0[k], l1[k], r1[k]] = x;
    }
}

/// The four recursions of [`LowPass::process_two_pairs`] as the four lanes of one
/// SSE vector. A recursion waits on its own previous output every sample (the car
/// engine's filtered layers are bound by that wait, not by arithmetic), so what counts
/// is the chain's length: `2·v − s` is one fused multiply-add here, exact like the
/// portable multiply-then-subtract (doubling rounds nothing, so the fused form's one
/// rounding is the subtraction's), which takes two cycles off each sample's chain.
/// Every other operation is the portable loop's, in its order: bit for bit the same.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    /// # Safety
    /// The CPU must run AVX2 and FMA; the four buffers have one length.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn two_pairs(
        c: &[[f32; 3]; 4],
        st: &mut [[f32; 2]; 4],
        bufs: [&mut [f32]; 4],
    ) {
        let [l0, r0, l1, r1] = bufs;
        let n = l0.len();
        let (r0, l1, r1) = (&mut r0[..n], &mut l1[..n], &mut r1[..n]);
        let lane = |f: &dyn Fn(usize) -> f32| _mm_setr_ps(f(0), f(1), f(2), f(3));
        let (a1, a2, a3) = (lane(&|i| c[i][0]), lane(&|i| c[i][1]), lane(&|i| c[i][2]));
        let mut s1 = lane(&|i| st[i][0]);
        let mut s2 = lane(&|i| st[i][1]);
        let two = _mm_set1_ps(2.0);
        for k in 0..n {
            let x = _mm_setr_ps(l0[k], r0[k], l1[k], r1[k]);
            let v3 = _mm_sub_ps(x, s2);
            let v1 = _mm_add_ps(_mm_mul_ps(a1, s1), _mm_mul_ps(a2, v3));
            let v2 = _mm_add_ps(_mm_add_ps(s2, _mm_mul_ps(a2, s1)), _mm_mul_ps(a3, v3));
            s1 = _mm_fmsub_ps(two, v1, s1);
            s2 = _mm_fmsub_ps(two, v2, s2);
            let mut y = [0.0f32; 4];
            _mm_storeu_ps(y.as_mut_ptr(), v2);
            [l0[k], r0[k], l1[k], r1[k]] = y;
        }
        let mut a = [0.0f32; 4];
        let mut b = [0.0f32; 4];
        _mm_storeu_ps(a.as_mut_ptr(), s1);
        _mm_storeu_ps(b.as_mut_ptr(), s2);
        for (i, s) in st.iter_mut().enumerate() {
            *s = [a[i], b[i]];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gain_at(kind: FilterKind, fc: f32, f: f32) -> f32 {
        let fs = 48_000.0;
        let mut lp = LowPass::new(kind, std::f32::consts::FRAC_1_SQRT_2);
        lp.set_cutoff(fc, fs);
        let mut buf: Vec<f32> = (0..48_000)
            .map(|n| (2.0 * PI * f * n as f32 / fs).sin())
            .collect();
        lp.process(&mut buf);
        let tail = &buf[24_000..];
        let rms = (tail.iter().map(|x| x * x).sum::<f32>() / tail.len() as f32).sqrt();
        rms * std::f32::consts::SQRT_2
    }

    #[test]
    fn both_kinds_pass_the_band_and_cut_above() {
        for kind in [FilterKind::OnePole, FilterKind::Biquad] {
            assert!(gain_at(kind, 2000.0, 100.0) > 0.99, "{kind:?} passband");
            let at_fc = gain_at(kind, 2000.0, 2000.0);
            assert!(
                (at_fc - std::f32::consts::FRAC_1_SQRT_2).abs() < 0.03,
                "{kind:?} -3 dB at fc: {at_fc}"
            );
        }
        assert!(
            gain_at(FilterKind::Biquad, 1000.0, 8000.0) < 0.02,
            "12 dB/oct: 3 octaves ≈ −36 dB"
        );
    }

    #[test]
    fn a_pair_filters_as_two_single_channels() {
        for kind in [FilterKind::OnePole, FilterKind::Biquad] {
            let mut one = [LowPass::new(kind, 0.7), LowPass::new(kind, 2.0)];
            one[0].set_cutoff(900.0, 48_000.0);
            one[1].set_cutoff(4000.0, 48_000.0);
            let mut pair = one;
            let x: Vec<f32> = (0..300)
                .map(|n| ((n * 7919) % 200) as f32 / 100.0 - 1.0)
                .collect();
            let (mut l, mut r) = (x.clone(), x.iter().rev().copied().collect::<Vec<_>>());
            let (mut l2, mut r2) = (l.clone(), r.clone());
            for chunk in 0..3 {
                let span = chunk * 100..(chunk + 1) * 100;
                one[0].process(&mut l[span.clone()]);
                one[1].process(&mut r[span.clone()]);
                LowPass::process_pair(&mut pair, &mut l2[span.clone()], &mut r2[span]);
            }
            let bits = |v: &[f32]| v.iter().map(|s| s.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&l), bits(&l2), "{kind:?} left");
            assert_eq!(bits(&r), bits(&r2), "{kind:?} right");
            // Two pairs at once: the same again.
            let mut two = [pair, pair];
            let (mut a, mut b, mut c, mut d) = (x.clone(), x.clone(), x.clone(), x.clone());
            b.reverse();
            d.reverse();
            let [p, q] = &mut two;
            LowPass::process_two_pairs(p, q, [&mut a, &mut b, &mut c, &mut d]);
            let mut again = pair;
            let (mut e, mut f) = (x.clone(), x.iter().rev().copied().collect::<Vec<_>>());
            LowPass::process_pair(&mut again, &mut e, &mut f);
            for (got, want) in [(&a, &e), (&b, &f), (&c, &e), (&d, &f)] {
                assert_eq!(bits(got), bits(want), "{kind:?} two pairs");
            }
            assert!(l.iter().zip(&x).any(|(a, b)| a != b), "the filter filtered");
        }
    }

    /// Four different filters over four different signals, in periods: two pairs at
    /// once (the x86 form with its fused `2·v − s` on CPUs that run it) give each
    /// filter's own `process` bits, lane by lane, so no lane takes another's
    /// coefficients, state or input.
    #[test]
    fn two_pairs_match_four_single_filters_bit_for_bit() {
        let cutoffs = [(300.0, 0.6), (1500.0, 0.707), (4200.0, 2.0), (9000.0, 5.0)];
        let mut single = cutoffs.map(|(fc, q)| {
            let mut f = LowPass::new(FilterKind::Biquad, q);
            f.set_cutoff(fc, 48_000.0);
            f
        });
        let mut a = [single[0], single[1]];
        let mut b = [single[2], single[3]];
        let signal = |i: usize| -> Vec<f32> {
            (0..640)
                .map(|n| (((n * (7919 + 104 * i)) % 211) as f32 / 105.0 - 1.0) * (1.0 + i as f32))
                .collect()
        };
        let mut want: Vec<Vec<f32>> = (0..4).map(signal).collect();
        let mut got = want.clone();
        for period in 0..10 {
            let span = period * 64..(period + 1) * 64;
            for (f, w) in single.iter_mut().zip(want.iter_mut()) {
                f.process(&mut w[span.clone()]);
            }
            let [g0, g1, g2, g3] = &mut got[..] else {
                unreachable!()
            };
            LowPass::process_two_pairs(
                &mut a,
                &mut b,
                [
                    &mut g0[span.clone()],
                    &mut g1[span.clone()],
                    &mut g2[span.clone()],
                    &mut g3[span],
                ],
            );
        }
        let bits = |v: &[f32]| v.iter().map(|s| s.to_bits()).collect::<Vec<_>>();
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert_eq!(bits(g), bits(w), "filter {i}");
        }
        assert!(
            want[0] != signal(0) && want[3] != signal(3),
            "the filters filtered"
        );
    }

    #[test]
    fn silent_tail_flushes_to_exact_zero() {
        let mut lp = LowPass::new(FilterKind::Biquad, 0.7);
        lp.set_cutoff(500.0, 48_000.0);
        let mut buf = vec![0.0; 64];
        buf[0] = 1.0;
        lp.process(&mut buf);
        let mut silence = vec![0.0; 48_000 * 4];
        lp.process(&mut silence);
        assert_eq!(lp.s, [0.0, 0.0]);
    }
}
