//! Quality and speed of the interpolation tiers.
//!
//! For each tier and playback ratio: the SNR of a pitch-shifted 1 kHz sine (48 kHz) against
//! the exact sine at `ratio` kHz, and the time per output frame of `mix_pan` (stereo, in
//! 64-frame calls over a long source) for the scalar reference and for the SIMD kernels
//! this CPU runs. Times are medians of several repetitions; the machine is shared, so
//! compare figures within one run only.
//!
//! ```text
//! cargo run --release -p animaudio-tools --bin bench_interp [-- --quick] [--tier cubic] [--block 64]
//! ```

use std::hint::black_box;
use std::time::Instant;

use animaudio::interp::{Interpolation, Interpolator, Slope, Span, FRAC_BITS, FRAC_ONE, PAD};

const SAMPLE_RATE: f64 = 48_000.0;
const TONE_HZ: f64 = 1_000.0;
/// Frames per `mix_pan` call (default; `--block N` overrides).
const BLOCK: usize = 64;
/// Largest accepted `--block`.
const MAX_BLOCK: usize = 4096;
const RATIOS: [f64; 5] = [0.5, 0.99, 1.01, 1.5, 2.0];
const TIERS: [(Interpolation, &str); 4] = [
    (Interpolation::Nearest, "nearest"),
    (Interpolation::Linear, "linear"),
    (Interpolation::Cubic, "cubic"),
    (Interpolation::Sinc, "sinc"),
];

struct Config {
    /// Source length in samples (excluding guards).
    source_len: usize,
    /// Timed repetitions per measurement (the median is reported).
    reps: usize,
    /// Fraction of the source played per sinc repetition (it is ~20× slower).
    sinc_share: f64,
}

fn fixed(ratio: f64) -> u32 {
    (ratio * f64::from(FRAC_ONE)).round() as u32
}

fn sine_source(len: usize) -> Vec<f32> {
    let w = std::f64::consts::TAU * TONE_HZ / SAMPLE_RATE;
    (0..len + 2 * PAD)
        .map(|n| (w * n as f64).sin() as f32)
        .collect()
}

/// Frames a source of `len` playable samples yields at `step`.
fn frames_for(len: usize, step: u32) -> usize {
    ((len as u64 - 4) * u64::from(FRAC_ONE) / u64::from(step)) as usize
}

fn span_at(pos: u64, step: u32) -> Span {
    Span {
        start: (pos >> FRAC_BITS) as usize,
        frac: (pos & u64::from(FRAC_ONE - 1)) as u32,
        step,
    }
}

/// Renders `frames` frames mono into one buffer, in `BLOCK`-frame calls.
fn render(it: &Interpolator, src: &[f32], step: u32, frames: usize) -> Vec<f32> {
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
fn snr_db(got: &[f32], step: u32) -> f64 {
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
fn time_pan(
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
        let t0 = Instant::now();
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
        times.push(t0.elapsed().as_secs_f64() * 1e9 / frames as f64);
    }
    times.remove(0); // warm-up
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    // `--tier NAME` restricts the run to one tier.
    let only = args
        .iter()
        .position(|a| a == "--tier")
        .and_then(|i| args.get(i + 1).cloned());
    let block = args
        .iter()
        .position(|a| a == "--block")
        .and_then(|i| args.get(i + 1))
        .and_then(|b| b.parse::<usize>().ok())
        .unwrap_or(BLOCK)
        .clamp(1, MAX_BLOCK);
    let cfg = if quick {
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
    };
    let src = sine_source(cfg.source_len);

    let backends: Vec<String> = TIERS
        .iter()
        .map(|&(k, name)| format!("{name}={}", Interpolator::new(k).backend()))
        .collect();
    println!(
        "animaudio interpolation benchmark{}",
        if quick { " (--quick)" } else { "" }
    );
    println!(
        "  {TONE_HZ} Hz sine at {SAMPLE_RATE} Hz, source {} samples ({:.1} s), mix_pan stereo \
         in {block}-frame calls into 64-byte-aligned buffers",
        cfg.source_len,
        cfg.source_len as f64 / SAMPLE_RATE
    );
    println!(
        "  default kernels (Interpolator::new): {}",
        backends.join(", ")
    );
    println!(
        "  times: median of {} reps, ns per output frame (one voice, both channels); sinc \
         over {:.0}% of the source",
        cfg.reps,
        cfg.sinc_share * 100.0
    );
    println!("  M vf/s: million voice-frames per second with the default kernels");
    println!(
        "  SNR: against the exact sine at ratio x {TONE_HZ} Hz, {BLOCK} frames skipped at \
         each end; '-' where the shifted tone would pass 0.45 fs"
    );
    println!("  identical: every SIMD family's output equals the scalar reference bit for bit");
    println!();
    println!(
        "{:<8} {:>5} {:>7} {:>10} {:>8} {:>10} {:>8} {:>7} {:>9}",
        "tier",
        "ratio",
        "SNR dB",
        "scalar ns",
        "avx2 ns",
        "avx512 ns",
        "speedup",
        "M vf/s",
        "identical"
    );
    println!("{}", "-".repeat(82));
    for &(kind, name) in TIERS
        .iter()
        .filter(|(_, n)| only.as_deref().is_none_or(|o| o == *n))
    {
        let default = Interpolator::new(kind);
        let reference = Interpolator::reference(kind);
        let avx2 = Interpolator::with_backend(kind, "avx2");
        // For sinc the "avx512f" family runs the AVX2 kernel; don't time it twice.
        let avx512 =
            Interpolator::with_backend(kind, "avx512f").filter(|_| kind != Interpolation::Sinc);
        for ratio in RATIOS {
            let step = fixed(ratio);
            let all = frames_for(cfg.source_len, step);
            // SNR and the bit-identity check over a shorter stretch.
            let check = all.min(48_000);
            let want = render(&reference, &src, step, check);
            let identical = [avx2, avx512].iter().flatten().all(|it| {
                render(it, &src, step, check)
                    .iter()
                    .zip(&want)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            });
            let snr = if TONE_HZ * ratio < 0.45 * SAMPLE_RATE {
                format!("{:.1}", snr_db(&want, step))
            } else {
                "-".to_string()
            };
            let frames = if kind == Interpolation::Sinc {
                (all as f64 * cfg.sinc_share) as usize
            } else {
                all
            };
            let time = |it: &Interpolator| time_pan(it, &src, step, frames, cfg.reps, block);
            let t_ref = time(&reference);
            let t_avx2 = avx2.as_ref().map(time);
            let t_avx512 = avx512.as_ref().map(time);
            let t_default = match default.backend() {
                "avx512f" => t_avx512,
                "avx2" => t_avx2,
                _ => None,
            }
            .unwrap_or(t_ref);
            let show = |t: Option<f64>| t.map_or("-".to_string(), |t| format!("{t:.3}"));
            println!(
                "{:<8} {:>5.2} {:>7} {:>10.3} {:>8} {:>10} {:>7.1}x {:>7.0} {:>9}",
                name,
                ratio,
                snr,
                t_ref,
                show(t_avx2),
                show(t_avx512),
                t_ref / t_default,
                1e3 / t_default,
                if identical { "yes" } else { "NO" }
            );
        }
    }
}
