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

use animaudio::interp::{Interpolation, Interpolator};
use animaudio_tools::measure::interp::{
    fixed, frames_for, measurable, render, sine_source, snr_db, time_pan, Config, BLOCK, MAX_BLOCK,
    RATIOS, SAMPLE_RATE, TIERS, TONE_HZ,
};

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
    let cfg = Config::new(quick);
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
            let snr = if measurable(ratio) {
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
