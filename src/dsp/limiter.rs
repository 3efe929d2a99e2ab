//! The output limiter: the last stage of every render and of the `Renderer`.
//!
//! A lookahead, stereo-linked peak limiter whose ceiling is in dBTP: peaks are
//! detected on a 4× oversampled reconstruction of the signal (the true-peak idea of
//! ITU-R BS.1770-4, Annex 2), so the output stays under the ceiling between samples
//! too, where a DAC or a later resampler would otherwise clip.
//!
//! How the gain is found, per frame (all channels share one gain):
//!
//! 1. **Detect.** The frame's true peak `p` is the largest magnitude among its
//!    samples and the three interpolated points after them (at ¼, ½ and ¾ of a
//!    sample). The interpolator is a polyphase windowed-sinc designed here (see
//!    [`design_phases`]); phase 0 is the sample itself. The needed gain is
//!    `r = threshold / p` when `p` is over the threshold, else exactly 1.
//! 2. **Hold** the smallest `r` for `lookahead + 2·HOLD_MARGIN` frames (a running
//!    minimum), so the gain is down over the whole neighbourhood the interpolator
//!    reads, not only at the peak's own sample.
//! 3. **Release** towards the held value with a one-pole of time constant
//!    `release_ms` (a fall is taken at once; step 4 smooths it).
//! 4. **Attack**: a moving average over `lookahead` frames turns each fall into a
//!    linear ramp across the lookahead, so the gain never steps (no click) and
//!    reaches the needed value when the peak arrives at the output.
//!
//! The signal is delayed by [`Limiter::latency_frames`] to line up with its gain.
//! While no frame needs gain reduction the gain is exactly 1.0 and the output is the
//! input, delayed, bit for bit. Every step is per frame, so the output does not
//! depend on how the caller cuts the stream into blocks.
//!
//! Turned off (`enabled = false`) it passes the signal through with no delay and
//! only counts the samples that would clip ([`Limiter::clipped_samples`]).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// Oversampling factor of the true-peak detector (BS.1770-4 Annex 2 uses 4×).
const OVERSAMPLE: usize = 4;

/// Taps per polyphase branch of the interpolator (a 192-tap prototype at 4×). Fewer
/// under-read full-band material: with 16 or 32 taps the limited output of loud
/// noise measured 0.3–0.4 dB over the ceiling on a 64-tap meter, with 48 within
/// 0.02 dB. The cost is paid only while the input is loud (see `quiet`).
const TAPS: usize = 48;

/// Kaiser window shape of the interpolator's prototype: β = 6 gives about 60 dB
/// stop-band and a passband flat to well within 0.01 dB up to 20 kHz at 48 kHz.
const KAISER_BETA: f64 = 6.0;

/// Frames either side of a peak over which the held gain is kept down: the
/// interpolator reads `TAPS / 2` frames each side of the point it estimates.
const HOLD_MARGIN: usize = TAPS / 2;

/// Frames the detector lags its input: the interpolated points after frame `k` need
/// the input up to `k + TAPS / 2`.
const DETECT_DELAY: usize = TAPS / 2;

/// Release distance under which the gain snaps to the held value, so a released
/// limiter returns to exactly 1.0 (and bit-identical pass-through).
const SNAP: f64 = 1e-5;

/// The limiter's settings: a plain-data table (`[limiter]` in a file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct LimiterSettings {
    /// Ceiling in dBTP (decibels true peak relative to full scale), −60 ..= 0;
    /// default −1, which leaves room for lossy codecs and resamplers.
    pub ceiling_dbtp: f32,
    /// Lookahead in milliseconds, 0.5 ..= 20; default 2. The gain falls over this
    /// time before a peak (a linear ramp), so longer is smoother but adds latency.
    pub lookahead_ms: f32,
    /// Release time constant in milliseconds, 1 ..= 5000; default 80.
    pub release_ms: f32,
    /// Whether the limiter acts (default true). Off, the signal passes unchanged
    /// and undelayed, and the samples over full scale are counted.
    pub enabled: bool,
}

impl Default for LimiterSettings {
    fn default() -> Self {
        Self {
            ceiling_dbtp: -1.0,
            lookahead_ms: 2.0,
            release_ms: 80.0,
            enabled: true,
        }
    }
}

/// A limiter setting outside its range: the field and what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct LimiterSettingsError {
    /// The field's name as a file spells it (`ceiling_dbtp`, …).
    pub field: &'static str,
    /// What is wrong, with the value and the accepted range.
    pub message: String,
}

impl LimiterSettings {
    /// Accepted ceilings, dBTP.
    pub const CEILING_DBTP: std::ops::RangeInclusive<f32> = -60.0..=0.0;
    /// Accepted lookahead times, ms.
    pub const LOOKAHEAD_MS: std::ops::RangeInclusive<f32> = 0.5..=20.0;
    /// Accepted release times, ms.
    pub const RELEASE_MS: std::ops::RangeInclusive<f32> = 1.0..=5000.0;

    /// Check every number is finite and in range.
    ///
    /// # Errors
    /// [`LimiterSettingsError`] naming the first field that is not.
    pub fn validate(&self) -> Result<(), LimiterSettingsError> {
        let check = |field: &'static str, v: f32, range: std::ops::RangeInclusive<f32>| {
            if v.is_finite() && range.contains(&v) {
                Ok(())
            } else {
                Err(LimiterSettingsError {
                    field,
                    message: format!("{v} is outside {} ..= {}", range.start(), range.end()),
                })
            }
        };
        check("ceiling_dbtp", self.ceiling_dbtp, Self::CEILING_DBTP)?;
        check("lookahead_ms", self.lookahead_ms, Self::LOOKAHEAD_MS)?;
        check("release_ms", self.release_ms, Self::RELEASE_MS)
    }
}

/// The running limiter over interleaved frames of a fixed channel count.
///
/// Built once on the game thread ([`new`](Self::new) allocates every buffer);
/// [`process`](Self::process) and [`flush`](Self::flush) are real-time safe.
#[derive(Debug, Clone)]
pub struct Limiter {
    enabled: bool,
    channels: usize,
    /// Linear threshold: the ceiling.
    threshold: f32,
    /// A frame whose samples are all at most this cannot have an interpolated point
    /// over the threshold (`threshold / Σ|h|` of the worst phase), so the detector
    /// skips the interpolation while the input is this quiet.
    quiet: f32,
    /// Interpolator branches for the points ¼, ½ and ¾ after a sample; taps are in
    /// history order (oldest first).
    phases: [[f32; TAPS]; OVERSAMPLE - 1],
    /// Per channel, the last `TAPS` inputs, stored twice (`2·TAPS`) so the window
    /// is always one contiguous slice.
    history: Vec<f32>,
    hist_pos: usize,
    /// Frames since the last one louder than `quiet` (saturates).
    since_loud: usize,
    /// The signal delay line, `latency` frames (one when disabled, unused).
    delay: Vec<f32>,
    delay_pos: usize,
    latency: usize,
    /// Running minimum of the needed gain over `hold` frames: a monotonic queue of
    /// (frame, gain) with gains rising front to back. Gains of exactly 1 are not
    /// stored (an empty queue means 1).
    hold_frames: u64,
    queue: Vec<(u64, f32)>,
    q_head: usize,
    q_len: usize,
    /// The detector's frame counter.
    frame: u64,
    /// f64: near 1 a step of `release_coef · (1 − g)` is under f32's resolution,
    /// and an f32 release would stall short of 1.
    release_coef: f64,
    released: f64,
    /// Moving average of `released` over `lookahead` frames: a ring, its sum, and how
    /// many entries are under 1 (none: the gain is exactly 1).
    avg: Vec<f32>,
    avg_pos: usize,
    avg_sum: f64,
    avg_below: usize,
    clipped: u64,
}

impl Limiter {
    /// A limiter for `channels` interleaved channels at `sample_rate`. Allocates its
    /// buffers (call it off the audio thread). Settings are used as given; check them
    /// with [`LimiterSettings::validate`] first (out-of-range numbers are clamped).
    pub fn new(sample_rate: f64, channels: usize, settings: &LimiterSettings) -> Self {
        let channels = channels.max(1);
        let rate = if sample_rate.is_finite() && sample_rate > 0.0 {
            sample_rate
        } else {
            48_000.0
        };
        let clamp = |v: f32, r: std::ops::RangeInclusive<f32>| {
            if v.is_finite() {
                v.clamp(*r.start(), *r.end())
            } else {
                *r.start()
            }
        };
        let ceiling = clamp(settings.ceiling_dbtp, LimiterSettings::CEILING_DBTP);
        let lookahead_ms = clamp(settings.lookahead_ms, LimiterSettings::LOOKAHEAD_MS);
        let release_ms = clamp(settings.release_ms, LimiterSettings::RELEASE_MS);
        let lookahead = ((f64::from(lookahead_ms) * rate / 1000.0).round() as usize).max(1);
        let hold = lookahead + 2 * HOLD_MARGIN;
        // Frame k's gain is the average over k-lookahead+1 ..= k of the held minimum,
        // which covers every peak within k-hold+1 ..= k-lookahead+1; centring the
        // output sample in that span puts it HOLD_MARGIN frames after the earliest.
        let latency = if settings.enabled {
            DETECT_DELAY + lookahead - 1 + HOLD_MARGIN
        } else {
            0
        };
        let threshold = 10f32.powf(ceiling / 20.0);
        let phases = design_phases();
        let worst = phases
            .iter()
            .map(|p| p.iter().map(|h| f64::from(h.abs())).sum::<f64>())
            .fold(1.0f64, f64::max);
        // 1e-4 of slack covers the f32 rounding of a 16-tap dot product many times.
        let quiet = (f64::from(threshold) / (worst * 1.0001)) as f32;
        let release_coef = 1.0 - (-1000.0 / (f64::from(release_ms) * rate)).exp();
        Self {
            enabled: settings.enabled,
            channels,
            threshold,
            quiet,
            phases,
            history: vec![0.0; channels * 2 * TAPS],
            hist_pos: 0,
            since_loud: TAPS,
            delay: vec![0.0; channels * latency.max(1)],
            delay_pos: 0,
            latency,
            hold_frames: hold as u64,
            queue: vec![(0, 1.0); hold + 1],
            q_head: 0,
            q_len: 0,
            frame: 0,
            release_coef,
            released: 1.0,
            avg: vec![1.0; lookahead],
            avg_pos: 0,
            avg_sum: lookahead as f64,
            avg_below: 0,
            clipped: 0,
        }
    }

    /// Frames by which the output lags the input (0 when disabled).
    pub fn latency_frames(&self) -> usize {
        self.latency
    }

    /// Whether the limiter acts (else it only counts clipped samples).
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Output samples so far whose magnitude was over 1.0 (full scale), which a
    /// fixed-point file or device would clip. With the limiter on and a ceiling of
    /// at most 0 dBTP this stays 0.
    pub fn clipped_samples(&self) -> u64 {
        self.clipped
    }

    /// Limit `interleaved` in place: whole frames of `channels` samples (a trailing
    /// partial frame is left as it is). Real-time safe: no allocation, lock or
    /// system call; any block size, and the output does not depend on block sizes.
    pub fn process(&mut self, interleaved: &mut [f32]) {
        let ch = self.channels;
        let whole = interleaved.len() / ch * ch;
        let frames = &mut interleaved[..whole];
        if !self.enabled {
            self.clipped += frames.iter().filter(|x| x.abs() > 1.0).count() as u64;
            return;
        }
        for frame in frames.chunks_exact_mut(ch) {
            self.frame_in_out(frame);
        }
    }

    /// Push `frames` frames of silence through and write what comes out to `out`
    /// (`frames × channels` samples): the tail still in the delay line. An offline
    /// render drops the first [`latency_frames`](Self::latency_frames) frames it
    /// gets and ends with a flush of that many, so its output is not shifted.
    /// Real-time safe.
    pub fn flush(&mut self, out: &mut [f32]) {
        out.fill(0.0);
        self.process(out);
    }

    /// Back to the state of a new limiter (silence in every buffer). Real-time safe.
    pub fn reset(&mut self) {
        self.history.fill(0.0);
        self.hist_pos = 0;
        self.since_loud = TAPS;
        self.delay.fill(0.0);
        self.delay_pos = 0;
        self.q_head = 0;
        self.q_len = 0;
        self.frame = 0;
        self.released = 1.0;
        self.avg.fill(1.0);
        self.avg_pos = 0;
        self.avg_sum = self.avg.len() as f64;
        self.avg_below = 0;
        self.clipped = 0;
    }

    /// One frame: detect, update the gain, swap the frame with the delayed one and
    /// apply the gain to it.
    fn frame_in_out(&mut self, frame: &mut [f32]) {
        let ch = self.channels;
        // 1. Detect the true peak of the frame DETECT_DELAY frames back.
        let mut loudest = 0.0f32;
        for (c, &x) in frame.iter().enumerate() {
            let base = c * 2 * TAPS;
            self.history[base + self.hist_pos] = x;
            self.history[base + self.hist_pos + TAPS] = x;
            loudest = loudest.max(x.abs());
        }
        self.hist_pos = (self.hist_pos + 1) % TAPS;
        self.since_loud = if loudest > self.quiet {
            0
        } else {
            (self.since_loud + 1).min(TAPS)
        };
        let need = if self.since_loud < TAPS {
            let peak = self.true_peak();
            if peak > self.threshold {
                self.threshold / peak
            } else {
                1.0
            }
        } else {
            1.0
        };
        // 2. Hold: running minimum over the last `hold` frames.
        let now = self.frame;
        self.frame += 1;
        let cap = self.queue.len();
        if self.q_len > 0 && self.queue[self.q_head].0 + self.hold_frames <= now {
            self.q_head = (self.q_head + 1) % cap;
            self.q_len -= 1;
        }
        if need < 1.0 {
            while self.q_len > 0 && self.queue[(self.q_head + self.q_len - 1) % cap].1 >= need {
                self.q_len -= 1;
            }
            self.queue[(self.q_head + self.q_len) % cap] = (now, need);
            self.q_len += 1;
        }
        let held = if self.q_len > 0 {
            self.queue[self.q_head].1
        } else {
            1.0
        };
        // 3. Release: falls at once, rises with the one-pole.
        let held = f64::from(held);
        if held <= self.released {
            self.released = held;
        } else {
            self.released += self.release_coef * (held - self.released);
            if held - self.released < SNAP {
                self.released = held;
            }
        }
        // 4. Attack: moving average over the lookahead.
        let old = self.avg[self.avg_pos];
        let new = self.released as f32;
        self.avg[self.avg_pos] = new;
        self.avg_pos = (self.avg_pos + 1) % self.avg.len();
        self.avg_below = self.avg_below + usize::from(new < 1.0) - usize::from(old < 1.0);
        let gain = if self.avg_below == 0 {
            // Re-anchor the running sum so rounding never accumulates.
            self.avg_sum = self.avg.len() as f64;
            1.0
        } else {
            self.avg_sum += f64::from(new) - f64::from(old);
            (self.avg_sum / self.avg.len() as f64).min(1.0) as f32
        };
        // The delayed frame out, this one in.
        let at = self.delay_pos * ch;
        for (c, x) in frame.iter_mut().enumerate() {
            let delayed = self.delay[at + c];
            self.delay[at + c] = *x;
            let y = delayed * gain;
            self.clipped += u64::from(y.abs() > 1.0);
            *x = y;
        }
        self.delay_pos = (self.delay_pos + 1) % self.latency;
    }

    /// The largest magnitude, over channels, of the sample DETECT_DELAY frames back
    /// and the three interpolated points after it.
    fn true_peak(&self) -> f32 {
        let mut peak = 0.0f32;
        for c in 0..self.channels {
            let base = c * 2 * TAPS + self.hist_pos;
            let window = &self.history[base..base + TAPS];
            // Oldest first: window[TAPS - 1 - DETECT_DELAY] is the sample itself.
            peak = peak.max(window[TAPS - 1 - DETECT_DELAY].abs());
            for phase in &self.phases {
                peak = peak.max(dot(window, phase).abs());
            }
        }
        peak
    }
}

/// `Σ a·b` over `TAPS` values with eight running sums, which the compiler keeps in
/// one vector register; the order is fixed, so the result is the same everywhere.
fn dot(a: &[f32], b: &[f32; TAPS]) -> f32 {
    let mut acc = [0.0f32; 8];
    for (x, h) in a.chunks_exact(8).zip(b.chunks_exact(8)) {
        for i in 0..8 {
            acc[i] += x[i] * h[i];
        }
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

/// The 4× interpolator's branches for the points ¼, ½ and ¾ of a sample after the
/// sample `DETECT_DELAY` frames back, in history order (oldest first).
///
/// Our own design, not BS.1770-4's published 48-tap table: a Kaiser-windowed sinc
/// (cut-off at the original Nyquist, the ideal reconstruction) of `TAPS` taps per
/// branch, each branch normalised to unit gain at DC so a constant signal
/// interpolates to itself. Branch 0 (the sample itself) is exact and not stored.
fn design_phases() -> [[f32; TAPS]; OVERSAMPLE - 1] {
    let half = TAPS as f64 / 2.0;
    let mut phases = [[0.0f32; TAPS]; OVERSAMPLE - 1];
    for (p, branch) in phases.iter_mut().enumerate() {
        let frac = (p + 1) as f64 / OVERSAMPLE as f64;
        let mut taps = [0.0f64; TAPS];
        for (i, tap) in taps.iter_mut().enumerate() {
            // Tap i (oldest first) holds the sample at TAPS-1-i frames back; the
            // point is DETECT_DELAY - frac frames back.
            let t = (TAPS - 1 - i) as f64 - (DETECT_DELAY as f64 - frac);
            let sinc = if t == 0.0 {
                1.0
            } else {
                (PI * t).sin() / (PI * t)
            };
            let u = t / half;
            let window = if u.abs() < 1.0 {
                bessel_i0(KAISER_BETA * (1.0 - u * u).sqrt()) / bessel_i0(KAISER_BETA)
            } else {
                0.0
            };
            *tap = sinc * window;
        }
        let dc: f64 = taps.iter().sum();
        for (b, t) in branch.iter_mut().zip(taps) {
            *b = (t / dc) as f32;
        }
    }
    phases
}

/// The modified Bessel function of the first kind, order 0 (the Kaiser window's
/// kernel), by its power series Σ ((x/2)^k / k!)², summed until terms vanish.
fn bessel_i0(x: f64) -> f64 {
    let q = x * x / 4.0;
    let mut term = 1.0;
    let mut sum = 1.0;
    for k in 1..64 {
        term *= q / (k * k) as f64;
        sum += term;
        if term < sum * 1e-17 {
            break;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn branches_interpolate_a_slow_sine_and_keep_dc() {
        // A 1 kHz sine at 48 kHz: each branch must land on the sine at its point.
        let phases = design_phases();
        let w = 2.0 * PI * 1000.0 / 48_000.0;
        for (p, branch) in phases.iter().enumerate() {
            let frac = (p + 1) as f64 / 4.0;
            let y: f64 = branch
                .iter()
                .enumerate()
                .map(|(i, h)| f64::from(*h) * (w * i as f64).sin())
                .sum();
            let at = (TAPS - 1 - DETECT_DELAY) as f64 + frac;
            assert!((y - (w * at).sin()).abs() < 1e-3, "branch {p}: {y}");
            let dc: f32 = branch.iter().sum();
            assert!((dc - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn bessel_i0_matches_known_values() {
        // I0(1) = 1.2660658777520082, I0(6) = 67.23440697647798 (Abramowitz & Stegun 9.8).
        assert!((bessel_i0(1.0) - 1.266_065_877_752_008_2).abs() < 1e-12);
        assert!((bessel_i0(6.0) - 67.234_406_976_477_98).abs() < 1e-9);
    }
}
