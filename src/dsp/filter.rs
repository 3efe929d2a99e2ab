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

    pub(crate) fn reset(&mut self) {
        self.s = [0.0; 2];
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
