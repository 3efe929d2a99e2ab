//! Integrated loudness after ITU-R BS.1770-4 (EBU R 128): K-weighting, 400 ms
//! blocks overlapping by 75 %, an absolute gate at −70 LUFS and a relative gate
//! 10 LU below the loudness of the blocks above it.
//!
//! Offline only (it allocates a list of block powers): `inspect`, patch
//! normalisation, the listening tool and the tests share this one meter.
//!
//! ```
//! use animaudio::LoudnessMeter;
//! // A 997 Hz sine at full scale in one channel reads −3.01 LUFS (BS.1770-4, §2.1).
//! let rate = 48_000.0;
//! let tone: Vec<f32> = (0..48_000)
//!     .map(|i| (std::f64::consts::TAU * 997.0 * i as f64 / rate).sin() as f32)
//!     .collect();
//! let lufs = LoudnessMeter::integrated(&[&tone], rate).unwrap();
//! assert!((lufs + 3.01).abs() < 0.05);
//! ```

use std::f64::consts::PI;

/// Block length of the gated measurement, seconds (BS.1770-4, Annex 2).
const BLOCK_S: f64 = 0.4;
/// Blocks start every quarter block (75 % overlap).
const STEPS_PER_BLOCK: usize = 4;
/// Blocks quieter than this are never counted, LUFS.
const ABSOLUTE_GATE: f64 = -70.0;
/// Blocks more than this below the absolute-gated loudness are not counted, LU.
const RELATIVE_GATE: f64 = -10.0;
/// The offset that makes a full-scale 997 Hz sine in one channel read −3.01 LUFS.
const OFFSET: f64 = -0.691;

/// Loudness in LUFS of a block's weighted mean square.
fn lufs(z: f64) -> f64 {
    OFFSET + 10.0 * z.log10()
}

/// A biquad in direct form I, f64 (the weighting must not add noise to quiet clips).
#[derive(Debug, Clone, Copy)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    x: [f64; 2],
    y: [f64; 2],
}

impl Biquad {
    fn new(b: [f64; 3], a: [f64; 2]) -> Self {
        Self {
            b,
            a,
            x: [0.0; 2],
            y: [0.0; 2],
        }
    }

    fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.b[1] * self.x[0] + self.b[2] * self.x[1]
            - self.a[0] * self.y[0]
            - self.a[1] * self.y[1];
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }
}

/// The two stages of the K-weighting filter at `rate`: the head's high shelf
/// (+4 dB above about 1.7 kHz) and the RLB high-pass (about 38 Hz). BS.1770-4
/// tabulates them at 48 kHz only; the analogue prototypes below (centre
/// frequency, Q and shelf gain fitted to that table) are bilinear-transformed with
/// pre-warping, so that every rate gets the same curve. At 48 kHz they reproduce
/// the table's coefficients to 1e-8 (a test says so).
fn k_weighting(rate: f64) -> [Biquad; 2] {
    // Stage 1: high shelf.
    let (f0, gain_db, q) = (
        1_681.974_450_955_533,
        3.999_843_853_973_347,
        0.707_175_236_955_419_6,
    );
    let k = (PI * f0 / rate).tan();
    let vh = 10f64.powf(gain_db / 20.0);
    let vb = vh.powf(0.499_666_774_154_541_6);
    let a0 = 1.0 + k / q + k * k;
    let shelf = Biquad::new(
        [
            (vh + vb * k / q + k * k) / a0,
            2.0 * (k * k - vh) / a0,
            (vh - vb * k / q + k * k) / a0,
        ],
        [2.0 * (k * k - 1.0) / a0, (1.0 - k / q + k * k) / a0],
    );
    // Stage 2: second-order high-pass (the table's numerator is exactly 1, −2, 1).
    let (f0, q) = (38.135_470_876_024_44, 0.500_327_037_323_877_3);
    let k = (PI * f0 / rate).tan();
    let a0 = 1.0 + k / q + k * k;
    let high_pass = Biquad::new(
        [1.0, -2.0, 1.0],
        [2.0 * (k * k - 1.0) / a0, (1.0 - k / q + k * k) / a0],
    );
    [shelf, high_pass]
}

/// Channel weight G: 1 for left, right and centre (and mono); 1.41 for the
/// surrounds of a 5-channel layout (BS.1770-4, Table 3). Channel 3 of a 5.1 file
/// is the LFE, which is not measured.
fn channel_weight(index: usize, channels: usize) -> f64 {
    match (channels, index) {
        (6, 3) => 0.0,
        (5, 3 | 4) | (6, 4 | 5) => 1.41,
        _ => 1.0,
    }
}

/// A loudness meter: feed it one or more takes (each a set of planar channels at
/// the meter's rate), then read the integrated loudness of them all together.
/// Takes are filtered separately (no filter state carries from one to the next)
/// and gated together, so a clip's variations can be normalised as one.
#[derive(Debug, Clone)]
pub struct LoudnessMeter {
    rate: f64,
    /// The weighted mean square Σ Gᵢ·zᵢ of every complete block.
    blocks: Vec<f64>,
}

impl LoudnessMeter {
    /// A meter for audio at `rate` Hz.
    pub fn new(rate: f64) -> Self {
        Self {
            rate,
            blocks: Vec::new(),
        }
    }

    /// Measure one take: planar channels of equal length. A take shorter than one
    /// 400 ms block (a footstep, a drop) is measured as one block, padded with
    /// silence: what a meter reads as the one-shot goes by.
    pub fn add(&mut self, channels: &[&[f32]]) {
        let frames = channels.iter().map(|c| c.len()).min().unwrap_or(0);
        let step = (BLOCK_S * self.rate / STEPS_PER_BLOCK as f64).round() as usize;
        if step == 0 || frames == 0 {
            return;
        }
        // Weighted energy per quarter block, summed over channels (a short take:
        // one quarter holding all of it, then three silent ones).
        let (quarters, step) = if frames < STEPS_PER_BLOCK * step {
            (STEPS_PER_BLOCK, step)
        } else {
            (frames / step, step)
        };
        let mut energy = vec![0.0f64; quarters];
        for (index, c) in channels.iter().enumerate() {
            let g = channel_weight(index, channels.len());
            if g == 0.0 {
                continue;
            }
            let [mut s1, mut s2] = k_weighting(self.rate);
            for (q, e) in energy.iter_mut().enumerate() {
                let mut sum = 0.0;
                let span = (q * step).min(frames)..((q + 1) * step).min(frames);
                for &x in &c[span] {
                    let y = s2.step(s1.step(f64::from(x)));
                    sum += y * y;
                }
                *e += g * sum;
            }
        }
        let block_frames = (STEPS_PER_BLOCK * step) as f64;
        for first in 0..=quarters - STEPS_PER_BLOCK {
            let sum: f64 = energy[first..first + STEPS_PER_BLOCK].iter().sum();
            self.blocks.push(sum / block_frames);
        }
    }

    /// Integrated loudness in LUFS of everything added, gated; `None` when no
    /// complete block was added or every block is below the absolute gate
    /// (silence).
    pub fn loudness(&self) -> Option<f64> {
        let absolute = self.gated_mean(ABSOLUTE_GATE)?;
        let relative = lufs(absolute) + RELATIVE_GATE;
        self.gated_mean(relative.max(ABSOLUTE_GATE)).map(lufs)
    }

    /// Mean power of the blocks louder than `gate` LUFS.
    fn gated_mean(&self, gate: f64) -> Option<f64> {
        let (sum, n) = self
            .blocks
            .iter()
            .filter(|&&z| lufs(z) > gate)
            .fold((0.0, 0usize), |(s, n), z| (s + z, n + 1));
        (n > 0).then(|| sum / n as f64)
    }

    /// Integrated loudness of one take (see [`LoudnessMeter::loudness`]).
    pub fn integrated(channels: &[&[f32]], rate: f64) -> Option<f64> {
        let mut m = Self::new(rate);
        m.add(channels);
        m.loudness()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(hz: f64, amp: f64, seconds: f64, rate: f64) -> Vec<f32> {
        (0..(seconds * rate) as usize)
            .map(|i| (amp * (2.0 * PI * hz * i as f64 / rate).sin()) as f32)
            .collect()
    }

    /// The 48 kHz coefficients tabulated in BS.1770-4 (Tables 1 and 2).
    #[test]
    fn weighting_matches_the_tabulated_coefficients() {
        let [s, h] = k_weighting(48_000.0);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-8;
        assert!(close(s.b[0], 1.535_124_859_586_97), "{:?}", s.b);
        assert!(close(s.b[1], -2.691_696_189_406_38), "{:?}", s.b);
        assert!(close(s.b[2], 1.198_392_810_852_85), "{:?}", s.b);
        assert!(close(s.a[0], -1.690_659_293_182_41), "{:?}", s.a);
        assert!(close(s.a[1], 0.732_480_774_215_85), "{:?}", s.a);
        assert!(close(h.a[0], -1.990_047_454_833_98), "{:?}", h.a);
        assert!(close(h.a[1], 0.990_072_250_366_21), "{:?}", h.a);
    }

    /// EBU Tech 3341 case 1: a 1 kHz sine at −23 dBFS in both channels of a stereo
    /// file reads −23.0 LUFS (±0.1), at 44.1 and 48 kHz alike.
    #[test]
    fn stereo_tone_at_minus_23_reads_minus_23() {
        for rate in [44_100.0, 48_000.0] {
            let x = sine(1000.0, 10f64.powf(-23.0 / 20.0), 20.0, rate);
            let l = LoudnessMeter::integrated(&[&x, &x], rate).unwrap();
            assert!((l + 23.0).abs() < 0.1, "{rate} Hz: {l}");
        }
    }

    /// EBU Tech 3341 case 3: −36, −23 and −36 dBFS for 10, 60 and 10 s read
    /// −23.0 LUFS: the relative gate drops the quiet parts.
    #[test]
    fn relative_gate_ignores_the_quiet_parts() {
        let rate = 48_000.0;
        let mut x = sine(1000.0, 10f64.powf(-36.0 / 20.0), 10.0, rate);
        x.extend(sine(1000.0, 10f64.powf(-23.0 / 20.0), 60.0, rate));
        x.extend(sine(1000.0, 10f64.powf(-36.0 / 20.0), 10.0, rate));
        let l = LoudnessMeter::integrated(&[&x, &x], rate).unwrap();
        assert!((l + 23.0).abs() < 0.1, "{l}");
    }

    /// Low frequencies count for less: 20 Hz reads about 13 dB under 1 kHz
    /// (the RLB high-pass), 10 kHz about 3.3 dB over (the shelf's 4 dB, of which
    /// 1 kHz already has some 0.7).
    #[test]
    fn weighting_follows_the_k_curve() {
        let rate = 48_000.0;
        let at = |hz: f64| {
            let x = sine(hz, 0.5, 5.0, rate);
            LoudnessMeter::integrated(&[&x], rate).unwrap()
        };
        let k1 = at(1000.0);
        let low = at(20.0) - k1;
        let high = at(10_000.0) - k1;
        assert!((-15.0..-11.0).contains(&low), "20 Hz: {low:+.2} LU");
        assert!((3.0..3.8).contains(&high), "10 kHz: {high:+.2} LU");
    }

    /// Silence has no loudness; a clip shorter than a block reads as that block
    /// padded with silence (0.1 s of a tone: 6 dB under 0.4 s of it).
    #[test]
    fn silence_has_none_and_short_clips_are_padded() {
        let rate = 48_000.0;
        assert_eq!(LoudnessMeter::integrated(&[&vec![0.0; 48_000]], rate), None);
        let l = |s: f64| LoudnessMeter::integrated(&[&sine(1000.0, 0.5, s, rate)], rate).unwrap();
        let d = l(0.4) - l(0.1);
        assert!((d - 6.02).abs() < 0.1, "{d}");
    }

    /// A 5.1 take: channel 3 is the LFE, which BS.1770-4 leaves out, and the
    /// surrounds weigh 1.41 (+1.49 dB): channels 4 and 5 of six, 3 and 4 of five.
    #[test]
    fn the_lfe_is_not_measured_and_the_surrounds_weigh_more() {
        let rate = 48_000.0;
        let x = sine(1000.0, 0.25, 2.0, rate);
        let z = vec![0.0f32; x.len()];
        let at = |n: usize, ch: usize| {
            let mut chans: Vec<&[f32]> = vec![&z; n];
            chans[ch] = &x;
            LoudnessMeter::integrated(&chans, rate)
        };
        let front = at(6, 0).unwrap();
        assert_eq!(at(6, 3), None, "the LFE alone is silence to the meter");
        let plus = 10.0 * 1.41f64.log10();
        for (n, ch) in [(6, 4), (6, 5), (5, 3), (5, 4)] {
            let d = at(n, ch).unwrap() - front;
            assert!(
                (d - plus).abs() < 0.01,
                "{n} channels, channel {ch}: {d:+.3} LU"
            );
        }
        for (n, ch) in [(6, 1), (6, 2), (5, 2), (2, 1)] {
            let d = at(n, ch).unwrap() - front;
            assert!(d.abs() < 0.01, "{n} channels, channel {ch}: {d:+.3} LU");
        }
    }

    /// A take exactly one 400 ms block long reads what the steady tone reads: the
    /// blocks are BS.1770-4's length, so it fills one without padding.
    #[test]
    fn a_take_of_one_block_reads_the_steady_level() {
        let rate = 48_000.0;
        let l = |s: f64| LoudnessMeter::integrated(&[&sine(1000.0, 0.5, s, rate)], rate).unwrap();
        let d = l(0.4) - l(5.0);
        assert!(d.abs() < 0.1, "{d:+.3} LU");
    }
}
