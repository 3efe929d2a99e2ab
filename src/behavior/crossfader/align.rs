//! Compile-time analysis of neighbouring crossfader layers: the offset that aligns
//! the upper layer with the lower one, and how correlated they then are.
//!
//! Both layers are played (linear interpolation is plenty for analysis) at the
//! midpoint between their keys, where the crossfade is deepest, so that their
//! fundamentals coincide. The upper layer's start is searched over ± half a loop:
//! first coarsely on box-filtered, decimated copies, then sample-exactly around the
//! best coarse lag.

use super::bands::{pair_spectra, PairSpectra};
use super::layer::LayerProgram;
use crate::clip::{step_for, ClipReader, CONTROL_FRAMES};
use crate::interp::{Interpolation, Interpolator, PAD};

/// What the search found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Alignment {
    /// Start offset for the upper layer, in frames of its loop.
    pub(crate) offset: f64,
    /// Normalised correlation at that offset.
    pub(crate) best: f64,
    /// Normalised correlation with no offset.
    pub(crate) at_zero: f64,
    /// The best lag, output frames.
    lag: isize,
    /// The layers' read rates at the midpoint.
    rates: (f64, f64),
}

/// Analysis length in output frames.
const N: usize = 8192;
/// Decimation of the coarse search.
const D: usize = 8;
/// Largest lag searched, in output frames.
const MAX_LAG: usize = 12_000;

/// Mono mix of a layer's loop, read periodically with linear interpolation.
fn reader(l: &LayerProgram) -> impl Fn(f64) -> f64 + '_ {
    // An encoded clip is decoded for the analysis (compile time only).
    let clip = l.clip.pcm();
    move |pos: f64| {
        let region = clip.looped.as_ref().unwrap_or(&clip.intro);
        let len = region.frames();
        let chans = &region.channels;
        let p = pos.rem_euclid(len as f64);
        let i = p.floor() as usize % len;
        let f = p - p.floor();
        let j = (i + 1) % len;
        let mut s = 0.0;
        for c in chans {
            let d = c.samples();
            s += f64::from(d[PAD + i]) * (1.0 - f) + f64::from(d[PAD + j]) * f;
        }
        s / chans.len() as f64
    }
}

/// `frames` output frames of a layer's loop from `start` (frames of the loop) at
/// `rate`, mono, read as playback reads it.
fn played(
    interp: &Interpolator,
    l: &LayerProgram,
    start: f64,
    rate: f64,
    frames: usize,
) -> Vec<f64> {
    let mut reader = ClipReader::new(l.clip.clone());
    reader.seek_loop(start.rem_euclid(l.loop_frames));
    // Full gain from the first frame (the reader ramps towards a new gain).
    reader.set_gain([1.0, 1.0]);
    let step = step_for(rate);
    let (mut left, mut right) = ([0.0f32; CONTROL_FRAMES], [0.0f32; CONTROL_FRAMES]);
    let mut out = Vec::with_capacity(frames);
    while out.len() < frames {
        left.fill(0.0);
        right.fill(0.0);
        reader.render(interp, step, [1.0, 1.0], &mut left, &mut right);
        out.extend(left.iter().zip(&right).map(|(a, b)| f64::from(a + b)));
    }
    out.truncate(frames);
    out
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Search the pair, played at the midpoint of their keys, for the upper layer's
/// best start against the lower layer as it starts (its own `offset`).
pub(crate) fn search(lo: &LayerProgram, hi: &LayerProgram, pitch_follow: bool) -> Alignment {
    let mid = 0.5 * (lo.key + hi.key);
    let (r_lo, r_hi) = if pitch_follow {
        (mid / lo.key * lo.rate_scale, mid / hi.key * hi.rate_scale)
    } else {
        (lo.rate_scale, hi.rate_scale)
    };
    let out_len = |l: &LayerProgram, r: f64| (l.loop_frames / r) as usize;
    let max_lag = (out_len(lo, r_lo).min(out_len(hi, r_hi)) / 2).min(MAX_LAG);
    let (read_lo, read_hi) = (reader(lo), reader(hi));
    let a: Vec<f64> = (0..N)
        .map(|n| read_lo(lo.offset + n as f64 * r_lo))
        .collect();
    // b[k] is the upper layer at output frame k − max_lag.
    let b: Vec<f64> = (0..N + 2 * max_lag)
        .map(|k| read_hi((k as f64 - max_lag as f64) * r_hi))
        .collect();
    let ea = dot(&a, &a);
    let corr = |lag: isize| -> f64 {
        let s = (lag + max_lag as isize) as usize;
        let w = &b[s..s + N];
        let den = (ea * dot(w, w)).sqrt();
        if den > 0.0 {
            dot(&a, w) / den
        } else {
            0.0
        }
    };
    let decimate =
        |x: &[f64]| -> Vec<f64> { x.chunks_exact(D).map(|c| c.iter().sum::<f64>()).collect() };
    let (ad, bd) = (decimate(&a), decimate(&b));
    let (nd, lag_d) = (ad.len(), (max_lag / D) as isize);
    let ead = dot(&ad, &ad);
    // The coarse correlations, lags in chunks on every core (each lag's figure is
    // the same whichever thread computes it), then the best in lag order.
    let coarse_at = |s: usize| -> Option<f64> {
        let w = bd.get(s..s + nd)?;
        let den = (ead * dot(w, w)).sqrt();
        Some(if den > 0.0 { dot(&ad, w) / den } else { 0.0 })
    };
    const CHUNK: usize = 128;
    let lags = 2 * lag_d as usize + 1;
    let chunks: Vec<usize> = (0..lags).step_by(CHUNK).collect();
    let coarse_c = crate::parallel::par_map(chunks, |from| {
        (from..(from + CHUNK).min(lags))
            .map(coarse_at)
            .collect::<Vec<_>>()
    });
    let mut coarse = (0isize, f64::NEG_INFINITY);
    for (s, c) in coarse_c.into_iter().flatten().enumerate() {
        let Some(c) = c else { continue };
        if c > coarse.1 {
            coarse = (s as isize - lag_d, c);
        }
    }
    let centre = coarse.0 * D as isize;
    let mut best = (0isize, corr(0));
    let at_zero = best.1;
    for lag in (centre - D as isize)..=(centre + D as isize) {
        if lag.unsigned_abs() > max_lag {
            continue;
        }
        let c = corr(lag);
        if c > best.1 {
            best = (lag, c);
        }
    }
    Alignment {
        offset: (best.0 as f64 * r_hi).rem_euclid(hi.loop_frames),
        best: best.1,
        at_zero,
        lag: best.0,
        rates: (r_lo, r_hi),
    }
}

/// Both layers' spectra and their cross-spectrum as played at the midpoint (the
/// `auto` law's bands), through `interpolation`, with the upper layer at the best
/// lag if `align`, else at none. `lo.offset` is what it was for the search.
pub(crate) fn spectra(
    lo: &LayerProgram,
    hi: &LayerProgram,
    found: &Alignment,
    align: bool,
    sample_rate: f64,
    interpolation: Interpolation,
) -> PairSpectra {
    let (r_lo, r_hi) = found.rates;
    let out_len = |l: &LayerProgram, r: f64| (l.loop_frames / r) as usize;
    // Spectra over a whole turn of the longer loop (at most 4 s), not only the
    // search window: the noisy highs of a recording vary along the loop, and
    // playback goes through all of it.
    let turn = out_len(lo, r_lo)
        .max(out_len(hi, r_hi))
        .clamp(N, (4.0 * sample_rate) as usize);
    // Read through the program's own interpolator, as playback reads: a tier that
    // aliases (cubic, reading fast) decorrelates the highs it folds down, and
    // linear analysis would see its images as correlated highs.
    let interp = Interpolator::new(interpolation);
    let long_lo = played(&interp, lo, lo.offset, r_lo, turn);
    let lag = if align { found.lag } else { 0 };
    let long_hi = played(&interp, hi, lag as f64 * r_hi, r_hi, turn);
    pair_spectra(&long_lo, &long_hi, sample_rate)
}
