//! The synthesis tiers' measurements, shared by `bench_synth` and `report`: every patch
//! under `samples/synth/` rendered at each quality tier, its error against the
//! reference tier and its cost in ns per output sample.
//!
//! Two errors are measured. [`sample_error_db`] is the energy of the sample-by-sample
//! difference relative to the reference's; [`log_spectral_distance_db`] compares short-time
//! magnitude spectra and ignores phase, which is what fits self-oscillating and chaotic
//! models (a tier that drifts by a fraction of a cycle reads as "as loud as the signal"
//! sample by sample while sounding the same). [`metric_for`] says which one a model uses.

use std::path::{Path, PathBuf};
use std::time::Instant;

use animaudio::synth::{Patch, Rendered, SynthOptions};
use animaudio::Quality;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// The tiers, cheapest first.
pub const TIERS: [(Quality, &str); 3] = [
    (Quality::Draft, "draft"),
    (Quality::Game, "game"),
    (Quality::Reference, "reference"),
];

/// How a row's error is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// Energy of the sample-by-sample difference over the reference's energy (dB).
    Sample,
    /// Log-spectral distance: RMS over STFT frames and bins of the difference of the
    /// magnitudes in dB, both floored at the reference's peak − [`LSD_FLOOR_DB`] (dB).
    Spectral,
}

impl Metric {
    /// The name the report prints in its metric column.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Sample => "sample",
            Metric::Spectral => "LSD",
        }
    }
}

/// The metric a synthesis model's rows use, and why, in one line.
pub fn metric_for(model: &str) -> (Metric, &'static str) {
    match model {
        "bird" => (
            Metric::Spectral,
            "a swept oscillator: a tier's phase drifts by parts of a cycle, so sample error reads the drift, not the sound",
        ),
        "friction" => (
            Metric::Spectral,
            "stick–slip contact is chaotic: tiers diverge to different but equally valid slip sequences",
        ),
        "mass-spring" => (
            Metric::Spectral,
            "the joints stick and slip (creak) or snap: nonlinear and chaotic, like friction",
        ),
        "string" => (
            Metric::Spectral,
            "a self-sustained loop: a tuning difference of a fraction of a cent turns into phase drift over a long tone",
        ),
        "combustion" => (
            Metric::Sample,
            "firing pulses at a fixed rpm, whole cycles per loop, seeded per-cycle variation: every tier fires at the same instants, so sample error measures the exhaust's accuracy",
        ),
        "modal" => (
            Metric::Sample,
            "linear resonators struck at the same instants: tiers stay in phase and differ by mode count and precision, which sample error counts",
        ),
        "stochastic" => (
            Metric::Sample,
            "same seed, same impacts: a tier differs by the modes it drops and where on the grid it puts a hit, real changes sample error should count",
        ),
        "blast" => (
            Metric::Sample,
            "a seeded noise burst through filters: every tier renders the same burst in phase, so sample error measures the filters' accuracy",
        ),
        "wind" => (
            Metric::Sample,
            "seeded noise through swept filters: the same noise in every tier, so sample error measures the filters' accuracy",
        ),
        _ => (
            Metric::Sample,
            "a model not classified yet: sample error by default",
        ),
    }
}

/// Frames of the log-spectral distance's STFT (Hann window, hop of half a frame).
pub const LSD_FRAME: usize = 1024;
/// Magnitudes below the reference's peak by more than this are clamped to it.
pub const LSD_FLOOR_DB: f64 = 60.0;

/// The patches under `samples/synth/`, sorted by path.
pub fn patch_paths() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/synth");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("samples/synth")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    paths
}

/// One variation of `patch` at tier `q`, rendered `runs` times: the takes and the
/// median seconds per render.
pub fn render(patch: &Patch, q: Quality, runs: usize) -> (Vec<Rendered>, f64) {
    let opts = SynthOptions {
        variations: Some(1),
        seed: None,
        quality: Some(q),
        model_level: true,
    };
    let mut times = Vec::new();
    let mut out = Vec::new();
    for _ in 0..runs.max(1) {
        let t0 = Instant::now();
        out = patch.render(&opts).unwrap_or_else(|e| panic!("{e}"));
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    (out, times[times.len() / 2])
}

/// Output samples (frames of the first channel) over all takes.
pub fn samples(takes: &[Rendered]) -> usize {
    takes.iter().map(|t| t.clip.frames()).sum()
}

/// Energy of the difference relative to the reference's, in dB, over all takes
/// (shorter takes are padded with silence). −∞ when bit-identical.
pub fn sample_error_db(takes: &[Rendered], reference: &[Rendered]) -> f64 {
    let (mut err, mut energy) = (0.0f64, 0.0f64);
    for (t, r) in takes.iter().zip(reference) {
        let (a, b) = (&t.clip.channels[0], &r.clip.channels[0]);
        for i in 0..a.len().max(b.len()) {
            let x = f64::from(a.get(i).copied().unwrap_or(0.0));
            let y = f64::from(b.get(i).copied().unwrap_or(0.0));
            err += (x - y) * (x - y);
            energy += y * y;
        }
    }
    10.0 * (err / energy.max(1e-300)).log10()
}

/// Magnitudes in dB of the Hann-windowed frames of `x` (hop `LSD_FRAME / 2`, the last
/// frame padded with silence).
fn stft_db(x: &[f32], frames: usize) -> Vec<Vec<f64>> {
    let hop = LSD_FRAME / 2;
    let fft = FftPlanner::<f64>::new().plan_fft_forward(LSD_FRAME);
    let window: Vec<f64> = (0..LSD_FRAME)
        .map(|n| 0.5 - 0.5 * (std::f64::consts::TAU * n as f64 / LSD_FRAME as f64).cos())
        .collect();
    (0..frames)
        .map(|f| {
            let mut buf: Vec<Complex<f64>> = (0..LSD_FRAME)
                .map(|n| {
                    let v = x.get(f * hop + n).copied().unwrap_or(0.0);
                    Complex::new(f64::from(v) * window[n], 0.0)
                })
                .collect();
            fft.process(&mut buf);
            buf[..=LSD_FRAME / 2]
                .iter()
                .map(|c| 10.0 * c.norm_sqr().max(1e-30).log10())
                .collect()
        })
        .collect()
}

/// Log-spectral distance in dB over all takes: both spectra floored at the reference's
/// peak bin − [`LSD_FLOOR_DB`], RMS of their difference over the frames and bins where
/// either is above the floor. 0 when the magnitudes agree.
pub fn log_spectral_distance_db(takes: &[Rendered], reference: &[Rendered]) -> f64 {
    let (mut sum, mut count) = (0.0f64, 0usize);
    for (t, r) in takes.iter().zip(reference) {
        let (a, b) = (&t.clip.channels[0], &r.clip.channels[0]);
        let frames = a.len().max(b.len()).div_ceil(LSD_FRAME / 2);
        let (sa, sb) = (stft_db(a, frames), stft_db(b, frames));
        let peak = sb
            .iter()
            .flatten()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let floor = peak - LSD_FLOOR_DB;
        for (fa, fb) in sa.iter().zip(&sb) {
            for (&x, &y) in fa.iter().zip(fb) {
                if x > floor || y > floor {
                    sum += (x.max(floor) - y.max(floor)).powi(2);
                    count += 1;
                }
            }
        }
    }
    if count == 0 {
        0.0
    } else {
        (sum / count as f64).sqrt()
    }
}
