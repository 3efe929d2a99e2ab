//! A three-band split shared by air absorption and the reverb's absorption: two
//! one-pole low-passes whose differences give low, mid and high bands that sum back
//! to the input exactly (so equal band gains are a plain gain, and the split adds no
//! colour of its own).
//!
//! The band edges are Steam Audio's (low below 800 Hz, mid to 8 kHz, high above:
//! Steam Audio API reference, `IPLAirAbsorptionModel` and `IPLMaterial`, three bands).

use std::f64::consts::PI;

/// Low/mid edge, Hz.
pub const LOW_EDGE_HZ: f64 = 800.0;
/// Mid/high edge, Hz.
pub const HIGH_EDGE_HZ: f64 = 8000.0;

/// One channel's split state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Split {
    a_low: f32,
    a_high: f32,
    s_low: f32,
    s_high: f32,
}

/// Coefficient of the one-pole low-pass `y += a·(x − y)` with its −3 dB point
/// near `fc` (impulse-invariant; edges are clamped below Nyquist).
pub(crate) fn one_pole(fc: f64, rate: f64) -> f64 {
    1.0 - (-2.0 * PI * fc.min(0.45 * rate) / rate).exp()
}

impl Split {
    pub(crate) fn new(rate: f64) -> Self {
        Self {
            a_low: one_pole(LOW_EDGE_HZ, rate) as f32,
            a_high: one_pole(HIGH_EDGE_HZ, rate) as f32,
            s_low: 0.0,
            s_high: 0.0,
        }
    }

    /// One sample through the split, weighted by the band gains `g`:
    /// `g[0]·low + g[1]·mid + g[2]·high`.
    #[inline]
    pub(crate) fn tick(&mut self, x: f32, g: [f32; 3]) -> f32 {
        self.s_low += self.a_low * (x - self.s_low);
        self.s_high += self.a_high * (x - self.s_high);
        let low = self.s_low;
        let mid = self.s_high - low;
        let high = x - self.s_high;
        g[0] * low + g[1] * mid + g[2] * high
    }

    /// Flush tiny state to zero (silent tails never reach denormals).
    pub(crate) fn flush(&mut self) {
        if self.s_low.abs() < 1e-20 {
            self.s_low = 0.0;
        }
        if self.s_high.abs() < 1e-20 {
            self.s_high = 0.0;
        }
    }

    pub(crate) fn reset(&mut self) {
        self.s_low = 0.0;
        self.s_high = 0.0;
    }
}

/// The complex responses `(low, mid, high)` of the split at `f` Hz, as (re, im).
pub(crate) fn responses(f: f64, rate: f64) -> [(f64, f64); 3] {
    let w = 2.0 * PI * f / rate;
    // One pole: a / (1 − (1 − a)·e^{−jw}).
    let lp = |a: f64| {
        let b = 1.0 - a;
        let (re, im) = (1.0 - b * w.cos(), b * w.sin());
        let d = re * re + im * im;
        (a * re / d, -a * im / d)
    };
    let l = lp(one_pole(LOW_EDGE_HZ, rate));
    let h8 = lp(one_pole(HIGH_EDGE_HZ, rate));
    [l, (h8.0 - l.0, h8.1 - l.1), (1.0 - h8.0, -h8.1)]
}

/// Band gains `k` for which the split's magnitude at the three `centres` is
/// `targets` (solved by Newton steps on the linearised response; the bands of a
/// one-pole split overlap, so plain gains would miss the targets by several per
/// cent where neighbouring bands differ).
pub(crate) fn gains_for(targets: [f64; 3], centres: [f64; 3], rate: f64) -> [f64; 3] {
    let resp: Vec<[(f64, f64); 3]> = centres.iter().map(|&f| responses(f, rate)).collect();
    let mag = |k: &[f64; 3], b: usize| {
        let (mut re, mut im) = (0.0, 0.0);
        for (j, r) in resp[b].iter().enumerate() {
            re += k[j] * r.0;
            im += k[j] * r.1;
        }
        (re * re + im * im).sqrt()
    };
    let a: [[f64; 3]; 3] = std::array::from_fn(|b| std::array::from_fn(|j| resp[b][j].0));
    let mut k = targets;
    for _ in 0..6 {
        let err: [f64; 3] = std::array::from_fn(|b| targets[b] - mag(&k, b));
        let Some(d) = solve3(a, err) else { break };
        for j in 0..3 {
            k[j] += d[j];
        }
    }
    k
}

/// Solve `a·x = b` (Cramer's rule); `None` when singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    if d.abs() < 1e-9 {
        return None;
    }
    Some(std::array::from_fn(|j| {
        let mut m = a;
        for i in 0..3 {
            m[i][j] = b[i];
        }
        det(m) / d
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_gains_give_back_the_input() {
        let mut s = Split::new(48_000.0);
        for n in 0..1000 {
            let x = ((n * 7919) % 200) as f32 / 100.0 - 1.0;
            let y = s.tick(x, [0.5; 3]);
            assert!((y - 0.5 * x).abs() < 1e-6);
        }
    }

    #[test]
    fn solved_gains_hit_the_targets_at_the_centres() {
        let centres = [200.0, 2500.0, 16_000.0];
        let targets = [0.99, 0.97, 0.9];
        let k = gains_for(targets, centres, 48_000.0);
        for (b, &f) in centres.iter().enumerate() {
            let r = responses(f, 48_000.0);
            let (re, im) = r
                .iter()
                .zip(k)
                .fold((0.0, 0.0), |(a, b), (r, k)| (a + k * r.0, b + k * r.1));
            assert!(
                ((re * re + im * im).sqrt() - targets[b]).abs() < 1e-6,
                "band {b}"
            );
        }
    }
}
