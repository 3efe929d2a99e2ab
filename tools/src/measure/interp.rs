//! The interpolation tiers' measurements, shared by `bench_interp` and `report`: a
//! pitch-shifted 1 kHz sine (48 kHz) rendered through an [`Interpolator`], its SNR
//! against the exact shifted sine, and the median thread CPU time per output frame of
//! `mix_pan`.

use std::hint::black_box;

use super::thread_cpu;

use animaudio::interp::{Interpolation, Interpolator, Slope, Span, FRAC_BITS, FRAC_ONE, PAD};

pub const SAMPLE_RATE: f64 = 48_000.0;
pub const TONE_HZ: f64 = 1_000.0;
/// Frames per `mix_pan` call (default; `--block N` overrides).
pub const BLOCK: usize = 64;
/// Largest accepted `--block`.
pub const MAX_BLOCK: usize = 4096;
pub const RATIOS: [f64; 5] = [0.5, 0.99, 1.01, 1.5, 2.0];
pub const TIERS: [(Interpolation, &str); 4] = [
    (Interpolation::Nearest, "nearest"),
    (Interpolation::Linear, "linear"),
    (Interpolation::Cubic, "cubic"),
    (Interpolation::Sinc, "sinc"),
];

/// Source length and repetitions of a run.
pub struct Config {
    /// Source length in samples (excluding guards).
    pub source_len: usize,
    /// Timed repetitions per measurement (the median is reported).
    pub reps: usize,
    /// Fraction of the source played per sinc repetition (it is ~20× slower).
    pub sinc_share: f64,
}

impl Config {
    /// `--quick` (short source, few repetitions) or the full run.
    pub fn new(quick: bool) -> Self {
        if quick {
            Config {
                source_len: 96_000,
                reps: 5,
                sinc_share: 0.25,
            }
        } else {
            Config {
                source_len: 480_000,
                reps: 11,
                sinc_share: 0.2,
            }
        }
    }
}

/// Whether the tone shifted by `ratio` stays below 0.45 fs, where its SNR means something.
pub fn measurable(ratio: f64) -> bool {
    TONE_HZ * ratio < 0.45 * SAMPLE_RATE
}

/// One tier over every ratio: the worst SNR (dB) of the measurable ratios and the mean
/// ns per output frame of the default kernels (`Interpolator::new`).
pub fn tier_summary(kind: Interpolation, cfg: &Config, src: &[f32]) -> (f64, f64) {
    let it = Interpolator::new(kind);
    let (mut worst, mut ns) = (f64::INFINITY, 0.0);
    for ratio in RATIOS {
        let step = fixed(ratio);
        let all = frames_for(cfg.source_len, step);
        if measurable(ratio) {
            worst = worst.min(snr_db(&render(&it, src, step, all.min(48_000)), step));
        }
        let frames = if kind == Interpolation::Sinc {
            (all as f64 * cfg.sinc_share) as usize
        } else {
            all
        };
        ns += time_pan(&it, src, step, frames, cfg.reps, BLOCK);
    }
    (worst, ns / RATIOS.len() as f64)
}

/// The 16.16 fixed-point step of a playback ratio.
pub fn fixed(ratio: f64) -> u32 {
    (ratio * f64::from(FRAC_ONE)).round() as u32
}

/// The 1 kHz sine at 48 kHz, `len` samples plus the guards.
pub fn sine_source(len: usize) -> Vec<f32> {
    let w = std::f64::consts::TAU * TONE_HZ / SAMPLE_RATE;
    (0..len + 2 * PAD)
        .map(|n| (w * n as f64).sin() as f32)
        .collect()
}

/// Frames a source of `len` playable samples yields at `step`.
pub fn frames_for(len: usize, step: u32) -> usize {
    ((len as u64 - 4) * u64::from(FRAC_ONE) / u64::from(step)) as usize
}

pub fn span_at(pos: u64, step: u32) -> Span {
    Span {
        start: (pos >> FRAC_BITS) as usize,
        frac: (pos & u64::from(FRAC_ONE - 1)) as u32,
        step,
    }
}

/// Renders `frames` frames mono into one buffer, in `BLOCK`-frame calls.
pub fn render(it: &Interpolator, src: &[f32], step: u32, frames: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; frames];
    let mut pos = (PAD as u64) << FRAC_BITS;
    let unit = Slope {
        start: 1.0,
        step: 0.0,
    };
    for block in out.chunks_mut(BLOCK) {
        it.mix(src, span_at(pos, step), unit, block);
        pos += block.len() as u64 * u64::from(step);
    }
    out
}

/// SNR in dB of `got` against the exact shifted sine, skipping `BLOCK` frames at each end.
pub fn snr_db(got: &[f32], step: u32) -> f64 {
    let w = std::f64::consts::TAU * TONE_HZ / SAMPLE_RATE;
    let (mut sig, mut err) = (0.0f64, 0.0f64);
    for (k, &g) in got
        .iter()
        .enumerate()
        .skip(BLOCK)
        .take(got.len() - 2 * BLOCK)
    {
        let x =
            (((PAD as u64) << FRAC_BITS) + k as u64 * u64::from(step)) as f64 / f64::from(FRAC_ONE);
        let want = (w * x).sin();
        sig += want * want;
        err += (f64::from(g) - want).powi(2);
    }
    10.0 * (sig / err.max(1e-300)).log10()
}

/// A mix buffer on a cache-line boundary, as a mixer's block buffers would be.
#[repr(align(64))]
struct Aligned([f32; MAX_BLOCK]);

/// Median ns per output frame of `mix_pan` over `frames` frames in `BLOCK`-frame calls,
/// accumulating into one stereo block (as a mixer does).
pub fn time_pan(
    it: &Interpolator,
    src: &[f32],
    step: u32,
    frames: usize,
    reps: usize,
    block: usize,
) -> f64 {
    let mut l = Aligned([0.0f32; MAX_BLOCK]);
    let mut r = Aligned([0.0f32; MAX_BLOCK]);
    let (l, r) = (&mut l.0, &mut r.0);
    let gl = Slope {
        start: 0.7,
        step: -1e-4,
    };
    let gr = Slope {
        start: 0.3,
        step: 1e-4,
    };
    // One call may not advance more than `MAX_SPAN` samples: frac + n·step < 2^32.
    let block = block.min(((u32::MAX - FRAC_ONE) / step) as usize);
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps + 1 {
        // This thread's CPU time: the machine is shared, and wall time would count the
        // other tenants.
        let t0 = thread_cpu();
        let mut pos = (PAD as u64) << FRAC_BITS;
        let mut left = frames;
        while left > 0 {
            let span = span_at(pos, step);
            let n = left.min(block);
            it.mix_pan(black_box(src), span, gl, gr, &mut l[..n], &mut r[..n]);
            pos += n as u64 * u64::from(step);
            left -= n;
        }
        black_box((&mut *l, &mut *r));
        times.push((thread_cpu() - t0) * 1e9 / frames as f64);
    }
    times.remove(0); // warm-up
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}
