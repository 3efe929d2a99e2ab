//! Load-time sample-rate conversion with a Kaiser-windowed sinc.
//!
//! This runs once per clip when a bank is loaded, so it favours quality over
//! speed: a linear-phase low-pass with ≥ 100 dB stop-band (designed for 115 dB),
//! pass-band flat to 0.45 × the lower of the two rates and stop-band from 0.5 ×
//! the lower rate (its Nyquist), so downsampling does not alias. The filter is
//! tabulated once per call as a polyphase bank ([`PHASES`] phases per sample of the
//! lower rate, linear interpolation between neighbouring phases) and accumulated in
//! f64.
//!
//! Design: the continuous-time reconstruction of the bandlimited source is sampled at
//! the new positions (J. O. Smith, *Digital Audio Resampling Home Page*,
//! "bandlimited interpolation"); the filter length and β follow Kaiser's formulas
//! (Oppenheim & Schafer, *Discrete-Time Signal Processing*, 3rd ed., §7.6.1).
//!
//! Looped clips stay seamless: see [`resample`].

use super::{Clip, LoopPoints};
use std::sync::{Arc, Mutex};

use crate::dsp::window::{kaiser_beta, sinc, Kaiser};

/// Stop-band attenuation the filter is designed for, in dB (the requirement is 100;
/// the margin covers Kaiser's approximate formulas and the table interpolation).
const STOP_BAND_DB: f64 = 115.0;
/// Pass-band edge as a fraction of the lower rate.
const PASS_EDGE: f64 = 0.45;
/// Stop-band edge as a fraction of the lower rate (its Nyquist).
const STOP_EDGE: f64 = 0.5;
/// Filter phases tabulated per sample of the lower rate (per zero crossing).
/// 512 already puts the interpolation error below the f32 output (measured SNR of a
/// 1 kHz tone: 135.6 dB at 512 phases, 135.7 dB at 2048).
const PHASES: usize = 512;

/// The low-pass for one conversion, tabulated as a polyphase bank: for `phases + 1`
/// evenly spaced fractional positions `frac = p / phases` in `[0, 1]`, the `taps`
/// weights of the source samples around the position. Weights for a position in
/// between are linearly interpolated between the two neighbouring rows, which reads
/// two contiguous rows (cache- and SIMD-friendly) instead of scattered table points.
///
/// Rows are spaced `1 / PHASES` of a sample of the *lower* rate apart, whatever the
/// ratio, so the interpolation error is the same for up- and downsampling and the
/// table is always about `PHASES · 2 · half` entries.
struct Filter {
    /// Row `p`, tap `t` is the weight of source index `index − reach + 1 + t` for a
    /// position `index + p / phases`. Rows are stored one after the other.
    rows: Vec<f64>,
    /// Rows per source sample (the last row, `frac = 1`, is one extra).
    phases: usize,
    /// Taps read on each side of a position.
    reach: i64,
}

impl Filter {
    /// Design the filter for a conversion producing `ratio` output frames per input frame.
    fn new(ratio: f64) -> Self {
        let transition = STOP_EDGE - PASS_EDGE;
        // Kaiser: taps − 1 = (A − 7.95) / (2.285 · Δω), with Δω = 2π · transition in
        // radians per sample of the lower rate.
        let length = (STOP_BAND_DB - 7.95) / (2.285 * 2.0 * std::f64::consts::PI * transition);
        // Half-length in samples of the lower rate.
        let half = (length * 0.5).ceil();
        let window = Kaiser::new(kaiser_beta(STOP_BAND_DB));
        // Cut-off (−6 dB) in cycles per sample of the lower rate, mid-transition.
        let cutoff = 0.5 * (PASS_EDGE + STOP_EDGE);
        // Source samples are `scale` samples of the lower rate long.
        let scale = ratio.min(1.0);
        let reach = (half / scale).ceil() as i64;
        let phases = ((PHASES as f64 * scale).ceil() as usize).max(1);
        let taps = 2 * reach as usize;
        // DC gain 1: the continuous kernel integrates to 1 / (2·cutoff·scale).
        let gain = 2.0 * cutoff * scale;
        let mut rows = Vec::with_capacity((phases + 1) * taps);
        for p in 0..=phases {
            let frac = p as f64 / phases as f64;
            for t in 0..taps {
                // Distance from the position to the tap, in samples of the lower rate.
                let u = ((reach - 1 - t as i64) as f64 + frac) * scale;
                rows.push(gain * sinc(2.0 * cutoff * u) * window.at(u / half));
            }
        }
        Filter {
            rows,
            phases,
            reach,
        }
    }

    /// The filter for `ratio`, from a small cache of recent designs: a bank converted
    /// to a platform's rate uses one ratio for all its one-shots, and designing the
    /// table (~10⁵ windowed-sinc points) cost more than converting a short clip with
    /// it. Load-time only, so a lock is fine here.
    fn shared(ratio: f64) -> Arc<Filter> {
        /// Designs kept: a few ratios are in use at once (one per bank rate and
        /// target, and each looped clip's exact ratio).
        const KEPT: usize = 8;
        static RECENT: Mutex<Vec<(u64, Arc<Filter>)>> = Mutex::new(Vec::new());
        let key = ratio.to_bits();
        // A poisoned lock only means another thread panicked mid-update of a list of
        // finished designs: the list is still valid.
        let lookup = |recent: &mut Vec<(u64, Arc<Filter>)>| {
            let i = recent.iter().position(|(k, _)| *k == key)?;
            let hit = recent.remove(i);
            let filter = hit.1.clone();
            recent.push(hit);
            Some(filter)
        };
        if let Some(f) = lookup(&mut RECENT.lock().unwrap_or_else(|e| e.into_inner())) {
            return f;
        }
        // Designed outside the lock, so threads converting at other ratios don't wait.
        let filter = Arc::new(Filter::new(ratio));
        let mut recent = RECENT.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(f) = lookup(&mut recent) {
            return f;
        }
        if recent.len() == KEPT {
            recent.remove(0);
        }
        recent.push((key, filter.clone()));
        filter
    }

    /// Fill `weights` (length `2 · reach`) for a position `frac` (in `[0, 1)`) past a
    /// source index: `weights[t]` belongs to source index `index − reach + 1 + t`.
    #[inline(always)]
    fn weights(&self, frac: f64, weights: &mut [f64]) {
        let taps = weights.len();
        let x = frac * self.phases as f64;
        let p = (x as usize).min(self.phases - 1);
        let t = x - p as f64;
        let (a, b) = self.rows[p * taps..(p + 2) * taps].split_at(taps);
        for ((w, &a), &b) in weights.iter_mut().zip(a).zip(b) {
            *w = a + t * (b - a);
        }
    }
}

/// `Σ a[i]·b[i]` in f64 with four partial sums, so the additions do not wait on
/// each other.
#[inline(always)]
fn dot(samples: &[f32], weights: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut s4 = samples.chunks_exact(4);
    let mut w4 = weights.chunks_exact(4);
    for (s, w) in (&mut s4).zip(&mut w4) {
        for k in 0..4 {
            acc[k] += f64::from(s[k]) * w[k];
        }
    }
    let tail: f64 = s4
        .remainder()
        .iter()
        .zip(w4.remainder())
        .map(|(&s, &w)| f64::from(s) * w)
        .sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// One output frame: the source position is `index + frac`, `frac` in `[0, 1)`.
#[derive(Clone, Copy)]
struct Position {
    index: i64,
    frac: f64,
}

/// Source samples laid out so a filter can read any index in `lo..hi` directly.
struct Extended {
    channels: Vec<Vec<f32>>,
    /// Source index of `channels[c][0]`.
    lo: i64,
}

impl Extended {
    /// Build from `value(channel, index)` over the source indices `lo..hi`.
    fn build(n_ch: usize, lo: i64, hi: i64, value: impl Fn(usize, i64) -> f32) -> Self {
        let channels = (0..n_ch)
            .map(|c| (lo..hi).map(|i| value(c, i)).collect())
            .collect();
        Extended { channels, lo }
    }
}

/// Filter `src` at every position, appending one frame per position to `out`.
///
/// The caller built `src` to cover `index − reach + 1 ..= index + reach` for every
/// position; an index outside it reads as silence rather than panicking.
///
/// On an AVX2 CPU the same code is compiled for AVX2 (four f64 lanes where the
/// baseline has two): the same multiplies and adds in the same order — Rust never
/// fuses them — so the same bits, about twice as fast.
fn convolve(filter: &Filter, src: &Extended, positions: &[Position], out: &mut [Vec<f32>]) {
    #[cfg(target_arch = "x86_64")]
    if crate::dsp::simd::Isa::detect() >= crate::dsp::simd::Isa::Avx2 {
        // SAFETY: the CPU runs AVX2 (checked just above).
        unsafe { convolve_avx2(filter, src, positions, out) };
        return;
    }
    convolve_with(filter, src, positions, out);
}

/// [`convolve`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn convolve_avx2(
    filter: &Filter,
    src: &Extended,
    positions: &[Position],
    out: &mut [Vec<f32>],
) {
    convolve_with(filter, src, positions, out);
}

/// [`convolve`]'s body, inlined into each build of it.
#[inline(always)]
fn convolve_with(filter: &Filter, src: &Extended, positions: &[Position], out: &mut [Vec<f32>]) {
    let taps = 2 * filter.reach as usize;
    let mut weights = vec![0.0f64; taps];
    for p in positions {
        filter.weights(p.frac, &mut weights);
        let first = p.index - filter.reach + 1 - src.lo;
        for (ch, o) in src.channels.iter().zip(out.iter_mut()) {
            let acc = match usize::try_from(first)
                .ok()
                .and_then(|f| ch.get(f..f + taps))
            {
                Some(window) => dot(window, &weights),
                None => 0.0,
            };
            o.push(acc as f32);
        }
    }
}

/// Round `a · b / c` to the nearest integer, exactly (`c > 0`).
fn mul_div_round(a: usize, b: usize, c: usize) -> usize {
    let (a, b, c) = (a as u128, b as u128, c as u128);
    ((a * b + c / 2) / c) as usize
}

/// Convert `clip` to `target_rate` Hz with a high-quality windowed-sinc filter.
///
/// If the rates already agree (within 1e-9 relative) the clip is returned unchanged.
///
/// **Clips without a loop** are converted at exactly `target_rate`; the result has
/// `round(frames · target / source)` frames, position 0 staying at time 0, and the
/// signal outside the clip taken as silence.
///
/// **Looped clips** are converted so that the loop stays seamless and a whole number
/// of frames long:
/// - the loop `[start, end)` of length `L` becomes `L' = max(1, round(L · target /
///   source))` frames, and the *whole* clip is converted with the exact ratio `ρ = L' /
///   L` instead of `target / source`. The returned `sample_rate` is therefore the
///   exact rate of the new content, `source · L' / L` (e.g. 47 980.8 Hz for a
///   1000-frame loop taken from 44.1 kHz to 48 kHz), so pitch computations downstream
///   stay exact;
/// - inside the loop the filter treats the loop as a periodic signal (its taps wrap
///   around inside the loop), so the new loop is periodic in whole frames and its
///   seam is as smooth as its interior;
/// - the intro `0..start` becomes `start' = round(start · ρ)` frames, placed so that
///   the frame before the new loop start is exactly `1/ρ` source frames before
///   `start`; its taps read the real source samples, which continue into the loop
///   (and around it, as looped playback would);
/// - frames after the loop end are **dropped**: looped playback never reaches them;
/// - the new loop points are `start'..start' + L'`.
///
/// Invalid loop points (empty or past the end; [`Clip`] forbids them) are treated as
/// no loop.
///
/// Cost: about `150 / min(1, ρ)` multiply-adds per output sample (0.2 s for 10 s of
/// stereo 44.1 → 48 kHz in a release build), so extreme downsampling ratios are slow.
///
/// # Example
/// ```
/// use animaudio::clip::{resample, Clip, LoopPoints};
///
/// let clip = Clip {
///     name: "hum".into(),
///     sample_rate: 44_100.0,
///     channels: vec![vec![0.0; 4410]],
///     loop_points: Some(LoopPoints { start: 100, end: 4410 }),
/// };
/// let out = resample(&clip, 48_000.0);
/// // round(4310 · 48000 / 44100) = 4691 frames of loop, after round(100 · 4691 / 4310).
/// assert_eq!(out.loop_points, Some(LoopPoints { start: 109, end: 109 + 4691 }));
/// assert_eq!(out.sample_rate, 44_100.0 * 4691.0 / 4310.0); // ≈ 47 998.6 Hz
/// ```
///
/// # Panics
/// If `target_rate` or the clip's `sample_rate` is not finite and positive: that is a
/// programming error, not a property of the audio.
pub fn resample(clip: &Clip, target_rate: f64) -> Clip {
    assert!(
        target_rate.is_finite() && target_rate > 0.0,
        "resample: target rate {target_rate} Hz is not finite and positive"
    );
    assert!(
        clip.sample_rate.is_finite() && clip.sample_rate > 0.0,
        "resample: clip '{}' has rate {} Hz",
        clip.name,
        clip.sample_rate
    );
    let frames = clip.frames();
    if (clip.sample_rate - target_rate).abs() < 1e-9 * target_rate || frames == 0 {
        return clip.clone();
    }
    let n_ch = clip.channels.len();
    let ratio = target_rate / clip.sample_rate;
    let loop_points = clip
        .loop_points
        .filter(|lp| lp.start < lp.end && lp.end <= frames);

    let Some(lp) = loop_points else {
        let filter = Filter::shared(ratio);
        let out_frames = ((frames as f64 * ratio).round() as usize).max(1);
        let step = clip.sample_rate / target_rate;
        let positions: Vec<Position> = (0..out_frames)
            .map(|j| {
                let x = j as f64 * step;
                let index = x.floor();
                Position {
                    index: index as i64,
                    frac: x - index,
                }
            })
            .collect();
        let pad = filter.reach + 2;
        let src = Extended::build(n_ch, -pad, frames as i64 + pad, |c, i| {
            usize::try_from(i)
                .ok()
                .and_then(|i| clip.channels[c].get(i).copied())
                .unwrap_or(0.0)
        });
        let mut channels: Vec<Vec<f32>> =
            (0..n_ch).map(|_| Vec::with_capacity(out_frames)).collect();
        convolve(&filter, &src, &positions, &mut channels);
        return Clip {
            name: clip.name.clone(),
            sample_rate: target_rate,
            channels,
            loop_points: None,
        };
    };

    let (start, len) = (lp.start, lp.len());
    let new_len = ((len as f64 * ratio).round() as usize).max(1);
    let new_start = mul_div_round(start, new_len, len);
    let exact_ratio = new_len as f64 / len as f64;
    let filter = Filter::shared(exact_ratio);
    // The first intro frame may sit up to half an output frame (1/(2ρ) source frames)
    // before source index 0.
    let pad = filter.reach + 2 + (1.0 / exact_ratio).ceil() as i64;
    let (start_i, len_i, new_len_i) = (start as i64, len as i64, new_len as i64);
    // Periodic continuation of the loop, for any source index.
    // (`get` only guards against a clip whose channels differ in length.)
    let sample = |c: usize, i: usize| clip.channels[c].get(i).copied().unwrap_or(0.0);
    let looped = |c: usize, i: i64| sample(c, start + (i - start_i).rem_euclid(len_i) as usize);
    // Output frame j sits at source position start + (j − start')·L / L', computed
    // from integers so that every loop frame gets exactly the same phase each period.
    let position = |j: i64| {
        let num = (j - new_start as i64) * len_i;
        let q = num.div_euclid(new_len_i);
        let r = num.rem_euclid(new_len_i);
        Position {
            index: start_i + q,
            frac: r as f64 / new_len as f64,
        }
    };
    let mut channels: Vec<Vec<f32>> = (0..n_ch)
        .map(|_| Vec::with_capacity(new_start + new_len))
        .collect();

    if new_start > 0 {
        // The intro reads the real samples: silence before 0, the intro, then the loop
        // repeating as playback would.
        let src = Extended::build(n_ch, -pad, start_i + pad, |c, i| {
            if i < 0 {
                0.0
            } else if i < start_i {
                sample(c, i as usize)
            } else {
                looped(c, i)
            }
        });
        let positions: Vec<Position> = (0..new_start as i64).map(position).collect();
        convolve(&filter, &src, &positions, &mut channels);
    }

    let src = Extended::build(n_ch, start_i - pad, start_i + len_i + pad, looped);
    let positions: Vec<Position> = (new_start as i64..(new_start + new_len) as i64)
        .map(position)
        .collect();
    convolve(&filter, &src, &positions, &mut channels);

    Clip {
        name: clip.name.clone(),
        sample_rate: clip.sample_rate * new_len as f64 / len as f64,
        channels,
        loop_points: Some(LoopPoints {
            start: new_start,
            end: new_start + new_len,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 build of the convolution gives the scalar build's bits.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_convolution_is_the_scalar_one() {
        if !crate::dsp::simd::Isa::Avx2.is_supported() {
            return;
        }
        let mut seed = 0x1234_5678_u32;
        let mut noise = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        for ratio in [48_000.0 / 44_100.0, 32_000.0 / 48_000.0, 0.37] {
            let filter = Filter::new(ratio);
            let n = 3000i64;
            let data: Vec<Vec<f32>> = (0..2).map(|_| (0..n).map(|_| noise()).collect()).collect();
            let pad = filter.reach + 2;
            let src = Extended::build(2, -pad, n + pad, |c, i| {
                usize::try_from(i)
                    .ok()
                    .and_then(|i| data[c].get(i).copied())
                    .unwrap_or(0.0)
            });
            let positions: Vec<Position> = (0..2000)
                .map(|j| {
                    let x = j as f64 / ratio;
                    Position {
                        index: x.floor() as i64,
                        frac: x - x.floor(),
                    }
                })
                .collect();
            let mut plain = vec![Vec::new(), Vec::new()];
            let mut fast = vec![Vec::new(), Vec::new()];
            convolve_with(&filter, &src, &positions, &mut plain);
            // SAFETY: checked above that the CPU runs AVX2.
            unsafe { convolve_avx2(&filter, &src, &positions, &mut fast) };
            for (a, b) in plain.iter().zip(&fast) {
                assert!(a.iter().any(|&x| x != 0.0));
                assert!(
                    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "ratio {ratio}"
                );
            }
        }
    }
}
