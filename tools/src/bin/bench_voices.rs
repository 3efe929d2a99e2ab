//! ClipReader throughput: N plain looped voices (rate ≠ 1, gain smoothing and panning
//! included, stereo out, 48 kHz) and one car-engine crossfader, per interpolation tier.
//!
//! `cargo run --release -p animaudio-tools --bin bench_voices [-- --quick] [--engine] [--tier cubic] [--voices 64] [--quality game] [--rates 1.2..1.4]`
//!
//! Prints voice-frames per second and how many such voices one core renders in real
//! time. Medians of several repetitions; the machine is shared, so compare figures
//! within one run.

use animaudio_tools::measure::thread_cpu;
use std::hint::black_box;
use std::path::Path;

use animaudio::clip::{load_wav, LoopPoints, PlaybackClip};
use animaudio::clip::{step_for, ClipReader};
use animaudio::interp::{
    Interpolation, Interpolator, PanVoice, Slope, Span, FRAC_BITS, FRAC_ONE, PAD,
};
use animaudio::{Behavior, CompileOptions, Program, Quality, CONTROL_FRAMES};

const RATE: f64 = 48_000.0;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds to render `periods` control periods of `voices`, one `render` call per
/// voice, the equal-power pan computed every period (the loop as first written).
fn time_voices(
    interp: &Interpolator,
    voices: &mut [(ClipReader, u32, f32)],
    periods: usize,
) -> f64 {
    let mut l = [0.0f32; CONTROL_FRAMES];
    let mut r = [0.0f32; CONTROL_FRAMES];
    let start = thread_cpu();
    for p in 0..periods {
        l.fill(0.0);
        r.fill(0.0);
        // A slowly moving gain: every voice ramps to a new target each period.
        let g = 0.5 + 0.25 * ((p % 64) as f32 / 64.0);
        for (v, step, pan) in voices.iter_mut() {
            let a = (*pan + 1.0) * std::f32::consts::FRAC_PI_4;
            v.render(interp, *step, [g * a.cos(), g * a.sin()], &mut l, &mut r);
        }
        black_box((&l, &r));
    }
    thread_cpu() - start
}

/// As [`time_voices`] with each voice's pan `[cos, sin]` computed once (as the
/// crossfader does), by `render` per voice or by one `ClipReader::render_many`.
fn time_voices_fixed_pan(
    interp: &Interpolator,
    readers: &mut [ClipReader],
    voices: &[(u32, [f32; 2])],
    periods: usize,
    many: bool,
) -> f64 {
    let mut l = [0.0f32; CONTROL_FRAMES];
    let mut r = [0.0f32; CONTROL_FRAMES];
    let start = thread_cpu();
    for p in 0..periods {
        l.fill(0.0);
        r.fill(0.0);
        let g = 0.5 + 0.25 * ((p % 64) as f32 / 64.0);
        if many {
            let voice = |i: usize| {
                let (step, [c, s]) = voices[i];
                (step, [g * c, g * s])
            };
            ClipReader::render_many(interp, readers, voice, &mut l, &mut r);
        } else {
            for (v, &(step, [c, s])) in readers.iter_mut().zip(voices) {
                v.render(interp, step, [g * c, g * s], &mut l, &mut r);
            }
        }
        black_box((&l, &r));
    }
    thread_cpu() - start
}

/// The kernels alone, for comparison with `render_many`: the same voices (position,
/// step, pan, gain ramp per period) as ready-made `PanVoice`s in batches of 16 straight
/// to `Interpolator::mix_pan_many`, positions advanced by the bench itself. What
/// `render_many` costs beyond this is its per-voice set-up (the reader's checks, wrap
/// and state), which is what issue 14 item 3 asks to cut.
fn time_kernel_only(
    interp: &Interpolator,
    src: &[f32],
    frames: usize,
    voices: &mut [(u64, u32, [f32; 2], [f32; 2])],
    periods: usize,
) -> f64 {
    let mut l = [0.0f32; CONTROL_FRAMES];
    let mut r = [0.0f32; CONTROL_FRAMES];
    let end = (frames as u64) << FRAC_BITS;
    let start = thread_cpu();
    for p in 0..periods {
        l.fill(0.0);
        r.fill(0.0);
        let g = 0.5 + 0.25 * ((p % 64) as f32 / 64.0);
        for chunk in voices.chunks_mut(16) {
            let mut batch = [PanVoice::SILENT; 16];
            for (b, (pos, step, pan, gain)) in batch.iter_mut().zip(chunk.iter_mut()) {
                let span_end = *pos + u64::from(*step) * CONTROL_FRAMES as u64;
                if span_end > end {
                    *pos = 0;
                }
                let to = [g * pan[0], g * pan[1]];
                let inv = 1.0 / CONTROL_FRAMES as f32;
                *b = PanVoice {
                    src,
                    span: Span {
                        start: PAD + (*pos >> FRAC_BITS) as usize,
                        frac: (*pos & u64::from(FRAC_ONE - 1)) as u32,
                        step: *step,
                    },
                    gains: [0, 1].map(|c| Slope {
                        start: gain[c],
                        step: (to[c] - gain[c]) * inv,
                    }),
                };
                *pos += u64::from(*step) * CONTROL_FRAMES as u64;
                *gain = to;
            }
            interp.mix_pan_many(&batch[..chunk.len()], &mut l, &mut r);
        }
        black_box((&l, &r));
    }
    thread_cpu() - start
}

/// One `Interpolator::mix_pan` per voice per call of `span` frames (no reader, no
/// batching): if the cost were in each call's set-up, longer calls would be much faster
/// per frame. Returns voice-frames per second over `budget` voice-frames.
fn time_span(
    interp: &Interpolator,
    src: &[f32],
    frames: usize,
    voices: &[(u64, u32, [f32; 2], [f32; 2])],
    span: usize,
    budget: f64,
) -> f64 {
    let mut l = vec![0.0f32; span];
    let mut r = vec![0.0f32; span];
    let mut pos: Vec<u64> = voices.iter().map(|v| v.0).collect();
    let calls = ((budget / (voices.len() * span) as f64).ceil() as usize).max(4);
    let end = (frames as u64) << FRAC_BITS;
    let start = thread_cpu();
    for c in 0..calls {
        let g = 0.5 + 0.25 * ((c % 64) as f32 / 64.0);
        for ((_, step, pan, _), p) in voices.iter().zip(pos.iter_mut()) {
            let advance = u64::from(*step) * span as u64;
            if *p + advance > end {
                *p = 0;
            }
            let d = 0.25 / 64.0 / span as f32;
            let slope = |c: usize| Slope {
                start: g * pan[c],
                step: d * pan[c],
            };
            let at = Span {
                start: PAD + (*p >> FRAC_BITS) as usize,
                frac: (*p & u64::from(FRAC_ONE - 1)) as u32,
                step: *step,
            };
            interp.mix_pan(src, at, slope(0), slope(1), &mut l, &mut r);
            *p += advance;
        }
        black_box((&l, &r));
    }
    (calls * voices.len() * span) as f64 / (thread_cpu() - start)
}

/// The issue-14 target for a tier's voice throughput, in M voice-frames/s, if any.
fn target(kind: Interpolation, voices: usize) -> Option<f64> {
    match kind {
        Interpolation::Cubic if voices >= 64 => Some(1800.0),
        Interpolation::Sinc if voices >= 64 => Some(200.0),
        _ => None,
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    // `--engine`: only the car_engine instance (for profiling it).
    let engine_only = std::env::args().any(|a| a == "--engine");
    // `--tier NAME`: only that interpolation tier's rows (for profiling one kernel).
    let args: Vec<String> = std::env::args().collect();
    let only = args
        .iter()
        .position(|a| a == "--tier")
        .and_then(|i| args.get(i + 1).cloned());
    // `--quality NAME`: only that tier's car_engine row (for profiling one tier).
    let only_quality = args
        .iter()
        .position(|a| a == "--quality")
        .and_then(|i| args.get(i + 1).cloned());
    // `--voices N`: only the rows for N voices (for profiling one batch size).
    let only_voices: Option<usize> = args
        .iter()
        .position(|a| a == "--voices")
        .and_then(|i| args.get(i + 1)?.parse().ok());
    // `--rates LO..HI` (or one rate `R`): spread the voices' rates over LO..HI instead of
    // 0.71..1.41 — e.g. all above 1 in one sinc band, or all below 1 — to see what the
    // spread costs (how many kernel tables the voices touch at once).
    let (rate_lo, rate_hi) = args
        .iter()
        .position(|a| a == "--rates")
        .and_then(|i| args.get(i + 1))
        .map(|r| {
            let parse = |x: &str| x.parse::<f64>().expect("--rates LO..HI or --rates R");
            match r.split_once("..") {
                Some((lo, hi)) => (parse(lo), parse(hi)),
                None => (parse(r), parse(r)),
            }
        })
        .unwrap_or((0.71, 1.41));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut clip =
        load_wav(&root.join("samples/car_engine/engine_on_3000.wav")).expect("demo bank");
    clip.loop_points = Some(LoopPoints {
        start: 0,
        end: clip.frames(),
    });
    let pc = PlaybackClip::new(&clip, 0);
    let reps = if quick { 3 } else { 7 };
    let budget = if quick { 2e6 } else { 2e7 }; // voice-frames per repetition

    println!("animaudio voice throughput — 48 kHz, stereo out, {CONTROL_FRAMES}-frame periods, mono looped 0.96 s clip");
    println!("rates spread over {rate_lo}..{rate_hi} (never 1), per-period gain ramps, equal-power pan; median of {reps} runs of this thread's CPU time, one core\n");
    println!(
        "per voice: one render() per voice, pan cos/sin every period (the loop as first written);"
    );
    println!(
        "fixed pan: pan computed once per voice; render_many: the same in batched kernel calls"
    );
    println!("(outputs held in registers across voices); kernel: mix_pan_many alone on ready-made");
    println!("voices (no reader set-up). All M voice-frames/s; one run, same voices.\n");
    println!(
        "{:<8} {:>7} {:>10} {:>10} {:>12} {:>8} {:>10} {:>9} {:>8}",
        "tier",
        "voices",
        "per voice",
        "fixed pan",
        "render_many",
        "ratio",
        "target",
        "voices RT",
        "kernel"
    );
    let kinds: &[Interpolation] = if engine_only {
        &[]
    } else {
        &[
            Interpolation::Nearest,
            Interpolation::Linear,
            Interpolation::Cubic,
            Interpolation::Sinc,
        ]
    };
    // Per tier: mix_pan voice-frames/s at 64, 256 and 512 frames per call.
    let mut span_rows: Vec<(Interpolation, Vec<f64>)> = Vec::new();
    for &kind in kinds {
        let name = format!("{kind:?}").to_lowercase();
        if only.as_ref().is_some_and(|o| *o != name) {
            continue;
        }
        let interp = Interpolator::new(kind);
        for n in [1usize, 16, 64, 256, 1024] {
            if only_voices.is_some_and(|v| v != n) {
                continue;
            }
            let make = || -> Vec<(ClipReader, u32, f32)> {
                (0..n)
                    .map(|i| {
                        let mut v = ClipReader::new(pc.clone());
                        v.seek_loop(i as f64 * 997.0);
                        let rate = rate_lo + (rate_hi - rate_lo) * ((i * 37) % 101) as f64 / 101.0;
                        let rate = if (rate - 1.0).abs() < 1e-3 {
                            1.013
                        } else {
                            rate
                        };
                        (v, step_for(rate), ((i * 53) % 21) as f32 / 10.0 - 1.0)
                    })
                    .collect()
            };
            let mut voices = make();
            let fixed: Vec<(u32, [f32; 2])> = voices
                .iter()
                .map(|&(_, step, pan)| {
                    let a = (pan + 1.0) * std::f32::consts::FRAC_PI_4;
                    (step, [a.cos(), a.sin()])
                })
                .collect();
            let mut readers: Vec<ClipReader> = make().into_iter().map(|v| v.0).collect();
            let looped = pc.looped.as_ref().expect("a looped clip");
            let src = looped.channels[0].samples();
            let mut bare: Vec<(u64, u32, [f32; 2], [f32; 2])> = readers
                .iter()
                .zip(&fixed)
                .map(|(r, &(step, pan))| {
                    let pos = (r.position() * f64::from(FRAC_ONE)).round() as u64;
                    (pos, step, pan, [0.0; 2])
                })
                .collect();
            let periods = ((budget / (n * CONTROL_FRAMES) as f64).ceil() as usize).max(50);
            let frames = (n * periods * CONTROL_FRAMES) as f64;
            // Warm up each, then alternate the three so the machine's load hits all alike.
            time_voices(&interp, &mut voices, periods / 10 + 1);
            time_voices_fixed_pan(&interp, &mut readers, &fixed, periods / 10 + 1, true);
            time_kernel_only(&interp, src, looped.frames(), &mut bare, periods / 10 + 1);
            let (mut a, mut b, mut c, mut d) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for _ in 0..reps {
                a.push(time_voices(&interp, &mut voices, periods));
                b.push(time_voices_fixed_pan(
                    &interp,
                    &mut readers,
                    &fixed,
                    periods,
                    false,
                ));
                c.push(time_voices_fixed_pan(
                    &interp,
                    &mut readers,
                    &fixed,
                    periods,
                    true,
                ));
                d.push(time_kernel_only(
                    &interp,
                    src,
                    looped.frames(),
                    &mut bare,
                    periods,
                ));
            }
            let (a, b, c) = (frames / median(a), frames / median(b), frames / median(c));
            let d = frames / median(d);
            if n == 1024 {
                // Alternated, medians, as above: 64 / 256 / 512 frames per call (512 at
                // rate 1.41 reads 722 samples; 1,024 would pass `MAX_SPAN` and be skipped).
                let spans = [64usize, 256, 512];
                let mut t: Vec<Vec<f64>> = vec![Vec::new(); spans.len()];
                for _ in 0..reps {
                    for (ts, &len) in t.iter_mut().zip(&spans) {
                        ts.push(time_span(&interp, src, looped.frames(), &bare, len, budget));
                    }
                }
                span_rows.push((kind, t.into_iter().map(median).collect::<Vec<_>>()));
            }
            println!(
                "{:<8} {:>7} {:>10.1} {:>10.1} {:>12.1} {:>7.2}x {:>10} {:>9.0} {:>8.1}",
                format!("{kind:?}").to_lowercase(),
                n,
                a / 1e6,
                b / 1e6,
                c / 1e6,
                c / a,
                target(kind, n).map_or("-".to_string(), |t| format!(">= {t:.0}")),
                c / RATE,
                d / 1e6
            );
        }
    }

    if !span_rows.is_empty() {
        println!("\none mix_pan per voice per call, 1024 voices (no reader, no batching), M voice-frames/s");
        println!(
            "{:<8} {:>10} {:>10} {:>10}",
            "tier", "64 fr", "256 fr", "512 fr"
        );
        for (kind, v) in &span_rows {
            println!(
                "{:<8} {:>10.1} {:>10.1} {:>10.1}",
                format!("{kind:?}").to_lowercase(),
                v[0] / 1e6,
                v[1] / 1e6,
                v[2] / 1e6
            );
        }
    }
    if only.is_some() {
        return;
    }
    println!("\none car_engine crossfader instance (14 layers, 2–4 audible), rpm sweeping, load toggling");
    println!(
        "{:<10} {:>14} {:>16} {:>10}",
        "quality", "× real time", "instances/core", "target"
    );
    let behavior = Behavior::load(root.join("behaviors/car_engine.toml")).expect("car_engine");
    for quality in [Quality::Draft, Quality::Game, Quality::Reference] {
        if only_quality
            .as_deref()
            .is_some_and(|q| q != format!("{quality:?}").to_lowercase())
        {
            continue;
        }
        let program = Program::compile(
            &behavior,
            &CompileOptions {
                sample_rate: RATE,
                quality,
            },
        )
        .expect("compile");
        let rpm = program.param_id("rpm").expect("rpm");
        let load = program.param_id("load").expect("load");
        let mut block = vec![0.0f32; 2 * 256];
        let blocks = if quick { 400 } else { 4000 };
        // `exact`: the same changes with `set_param_at`, 100 frames into each block
        // (so inside a period: every change splits a smoothing tick), against
        // `set_param` (applied from the next period boundary), alternated per repetition.
        let mut run = |exact: bool| {
            let mut inst = program.instance(1);
            let t = thread_cpu();
            for b in 0..blocks {
                let (r, l) = (
                    800.0 + (b % 200) as f64 * 31.0,
                    if (b / 100) % 2 == 0 { 1.0 } else { 0.0 },
                );
                if exact {
                    let at = inst.frames_rendered() + 100;
                    inst.set_param_at(rpm, at, r).expect("finite");
                    inst.set_param_at(load, at, l).expect("finite");
                } else {
                    inst.set_param(rpm, r).expect("finite");
                    inst.set_param(load, l).expect("finite");
                }
                inst.process(&mut block);
                black_box(&block);
            }
            thread_cpu() - t
        };
        run(false);
        let (mut plain, mut exact) = (Vec::new(), Vec::new());
        for _ in 0..reps {
            plain.push(run(false));
            exact.push(run(true));
        }
        let audio = (blocks * 256) as f64 / RATE;
        let (x, xe) = (audio / median(plain), audio / median(exact));
        println!(
            "{:<10} {:>14.0} {:>16.0} {:>10}",
            format!("{quality:?}").to_lowercase(),
            x,
            x,
            if quality == Quality::Game {
                ">= 1500"
            } else {
                "-"
            }
        );
        if quality == Quality::Game {
            println!(
                "{:<10} {:>14.0} {:>16} {:>10}   (set_param_at mid-period: {:+.1} % time)",
                "  exact",
                xe,
                "",
                "< +5 %",
                100.0 * (x / xe - 1.0)
            );
        }
    }
}
