//! Reverb: an 8-line feedback delay network (Jot and Chaigne, "Digital delay
//! networks for designing artificial reverberators", AES 1991; Smith, *Physical
//! Audio Signal Processing*, "Feedback Delay Networks").
//!
//! - Eight delay lines of mutually prime lengths between about 31 and 74 ms.
//! - Mixing by the Householder reflection `A = I − (2/N)·11ᵀ`: lossless, and O(N)
//!   per sample (one sum) instead of a matrix product.
//! - Per-line absorption: the three-band split of `bands.rs`, with
//!   band gains chosen so that a pass through line `i` (length `mᵢ` samples) loses
//!   `10^(−3·mᵢ/(fs·T60_b))` in band `b`, which makes every mode in band `b` decay
//!   by 60 dB in `T60_b` seconds whatever the line. The band gains are solved so
//!   that the loss holds at the band centres ([`centres`]) despite the split's
//!   overlapping one-pole bands.
//! - Pre-delay on the input, and the wet signal taken from the lines with two
//!   orthogonal sign patterns for left and right (decorrelated stereo).
//!
//! The settings are the classic ones: a mid-band `rt60_s`, `bass_ratio` (low-band
//! RT60 over mid) and `damping` (the high band's RT60 is `rt60_s·(1 − damping)`).

use serde::{Deserialize, Serialize};

use super::bands::{self, Split};

/// The scene's `[effects.reverb]` table: the reverb bus emitters send to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct ReverbSettings {
    /// Reverberation time of the mid band (800 Hz–8 kHz), seconds (0.1..=20).
    pub rt60_s: f64,
    /// Low-band RT60 over mid-band RT60 (0.25..=4).
    pub bass_ratio: f64,
    /// High-frequency damping (0..=0.95): the high band's RT60 is `rt60_s·(1 − damping)`.
    pub damping: f64,
    /// Pre-delay before the reverberation starts, milliseconds (0..=500).
    pub predelay_ms: f64,
    /// Level of the reverb's return into the master bus, dB (−96..=12).
    pub wet_db: f64,
}

impl Default for ReverbSettings {
    fn default() -> Self {
        Self {
            rt60_s: 1.5,
            bass_ratio: 1.2,
            damping: 0.5,
            predelay_ms: 20.0,
            wet_db: 0.0,
        }
    }
}

impl ReverbSettings {
    pub(crate) fn problems(&self) -> Vec<(&'static str, String)> {
        let mut p = Vec::new();
        let mut range = |field, v: f64, lo: f64, hi: f64| {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                p.push((field, format!("{v} must be in {lo}..={hi}")));
            }
        };
        range("rt60_s", self.rt60_s, 0.1, 20.0);
        range("bass_ratio", self.bass_ratio, 0.25, 4.0);
        range("damping", self.damping, 0.0, 0.95);
        range("predelay_ms", self.predelay_ms, 0.0, 500.0);
        range("wet_db", self.wet_db, -96.0, 12.0);
        p
    }

    /// RT60 of the low, mid and high bands, seconds.
    pub fn rt60_bands(&self) -> [f64; 3] {
        [
            self.rt60_s * self.bass_ratio,
            self.rt60_s,
            self.rt60_s * (1.0 - self.damping),
        ]
    }
}

/// Frequencies at which each band's RT60 holds: 200 Hz, the geometric middle of
/// the mid band, and 16 kHz (at most 0.4 × the rate).
pub fn centres(rate: f64) -> [f64; 3] {
    [
        200.0,
        (bands::LOW_EDGE_HZ * bands::HIGH_EDGE_HZ).sqrt(),
        16_000f64.min(0.4 * rate),
    ]
}

const LINES: usize = 8;
/// Line lengths in milliseconds (made mutually prime in samples at build).
const LENGTHS_MS: [f64; LINES] = [31.3, 37.1, 41.9, 47.3, 53.1, 59.9, 67.1, 73.7];
const LEFT: [f32; LINES] = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0];
const RIGHT: [f32; LINES] = [1.0, 1.0, -1.0, -1.0, 1.0, 1.0, -1.0, -1.0];
const INPUT: [f32; LINES] = [1.0, -1.0, 1.0, 1.0, -1.0, 1.0, -1.0, -1.0];

/// The running reverb (one per scene, built only if some emitter sends to it).
#[derive(Debug, Clone)]
pub(crate) struct Reverb {
    lines: Vec<Vec<f32>>,
    pos: [usize; LINES],
    splits: [Split; LINES],
    gains: [[f32; 3]; LINES],
    pre: Vec<f32>,
    pre_pos: usize,
    wet: f32,
}

fn is_prime_to(n: usize, others: &[usize]) -> bool {
    let gcd = |mut a: usize, mut b: usize| {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    };
    others.iter().all(|&o| gcd(n, o) == 1)
}

impl Reverb {
    /// Build for `rate` Hz (allocates the lines; game thread).
    pub(crate) fn new(s: &ReverbSettings, rate: f64) -> Self {
        let mut lengths: Vec<usize> = Vec::with_capacity(LINES);
        for ms in LENGTHS_MS {
            let mut m = (ms * 1e-3 * rate).round().max(2.0) as usize;
            while !is_prime_to(m, &lengths) {
                m += 1;
            }
            lengths.push(m);
        }
        let t60 = s.rt60_bands();
        let centres = centres(rate);
        let gains = std::array::from_fn(|i| {
            let target =
                std::array::from_fn(|b| 10f64.powf(-3.0 * lengths[i] as f64 / (rate * t60[b])));
            bands::gains_for(target, centres, rate).map(|g| g as f32)
        });
        let pre = ((s.predelay_ms * 1e-3 * rate).round() as usize).max(1);
        Self {
            lines: lengths.iter().map(|&m| vec![0.0; m]).collect(),
            pos: [0; LINES],
            splits: [Split::new(rate); LINES],
            gains,
            pre: vec![0.0; pre],
            pre_pos: 0,
            // The eight lines add up incoherently: 1/√8 keeps the tail's power at
            // about that of the send.
            wet: (10f64.powf(s.wet_db / 20.0) / (LINES as f64).sqrt()) as f32,
        }
    }

    /// Run `input` (mono, the summed sends) through the reverb and add the wet
    /// stereo into interleaved `out`. Real-time safe.
    pub(crate) fn process(&mut self, input: &[f32], out: &mut [f32]) {
        let k = 2.0 / LINES as f32;
        for (x, o) in input.iter().zip(out.chunks_exact_mut(2)) {
            // Pre-delay (at least one sample).
            let xin = std::mem::replace(&mut self.pre[self.pre_pos], *x);
            self.pre_pos = if self.pre_pos + 1 == self.pre.len() {
                0
            } else {
                self.pre_pos + 1
            };
            let mut y = [0.0f32; LINES];
            let mut z = [0.0f32; LINES];
            let mut sum = 0.0f32;
            for i in 0..LINES {
                y[i] = self.lines[i][self.pos[i]];
                z[i] = self.splits[i].tick(y[i], self.gains[i]);
                sum += z[i];
            }
            let s = k * sum;
            let (mut l, mut r) = (0.0f32, 0.0f32);
            for i in 0..LINES {
                let line = &mut self.lines[i];
                line[self.pos[i]] = z[i] - s + INPUT[i] * xin;
                self.pos[i] = if self.pos[i] + 1 == line.len() {
                    0
                } else {
                    self.pos[i] + 1
                };
                l += LEFT[i] * y[i];
                r += RIGHT[i] * y[i];
            }
            o[0] += self.wet * l;
            o[1] += self.wet * r;
        }
        for s in &mut self.splits {
            s.flush();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RBJ band-pass (constant 0 dB peak) at `f`, quality `q`, over `x`.
    fn band_pass(x: &[f32], f: f64, q: f64, rate: f64) -> Vec<f64> {
        let w = 2.0 * std::f64::consts::PI * f / rate;
        let alpha = w.sin() / (2.0 * q);
        let a0 = 1.0 + alpha;
        let (b0, b2) = (alpha / a0, -alpha / a0);
        let (a1, a2) = (-2.0 * w.cos() / a0, (1.0 - alpha) / a0);
        let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
        x.iter()
            .map(|&s| {
                let s = f64::from(s);
                let y = b0 * s + b2 * x2 - a1 * y1 - a2 * y2;
                (x2, x1, y2, y1) = (x1, s, y1, y);
                y
            })
            .collect()
    }

    /// RT60 by Schroeder's backward integration, from the −5 dB to the −25 dB
    /// point of the energy decay curve (T20, extrapolated to 60 dB).
    fn rt60(y: &[f64], rate: f64) -> f64 {
        let mut edc = vec![0.0; y.len()];
        let mut acc = 0.0;
        for i in (0..y.len()).rev() {
            acc += y[i] * y[i];
            edc[i] = acc;
        }
        let db = |i: usize| 10.0 * (edc[i] / edc[0]).log10();
        let t5 = (0..y.len()).find(|&i| db(i) <= -5.0).unwrap();
        let t25 = (0..y.len()).find(|&i| db(i) <= -25.0).unwrap();
        // Least-squares slope of the curve between the two points.
        let pts: Vec<(f64, f64)> = (t5..=t25).map(|i| (i as f64 / rate, db(i))).collect();
        let n = pts.len() as f64;
        let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let (mx, my) = (sx / n, sy / n);
        let (num, den) = pts.iter().fold((0.0, 0.0), |a, p| {
            (a.0 + (p.0 - mx) * (p.1 - my), a.1 + (p.0 - mx).powi(2))
        });
        -60.0 / (num / den)
    }

    #[test]
    fn rt60_in_each_band_is_within_ten_percent_of_its_setting() {
        let rate = 48_000.0;
        let s = ReverbSettings {
            rt60_s: 0.8,
            bass_ratio: 1.5,
            damping: 0.5,
            predelay_ms: 0.0,
            wet_db: 0.0,
        };
        let mut rev = Reverb::new(&s, rate);
        let n = (1.6 * rate) as usize;
        let mut input = vec![0.0f32; n];
        input[0] = 1.0;
        let mut out = vec![0.0f32; 2 * n];
        rev.process(&input, &mut out);
        let left: Vec<f32> = out.iter().step_by(2).copied().collect();
        for (b, (&f, &want)) in centres(rate).iter().zip(&s.rt60_bands()).enumerate() {
            let got = rt60(&band_pass(&left, f, 2.0, rate), rate);
            println!("band {b}: {f:.0} Hz RT60 {got:.3} s (setting {want:.3} s)");
            assert!(
                (got / want - 1.0).abs() < 0.1,
                "band {b} at {f} Hz: {got} s, want {want} s"
            );
        }
    }
}
