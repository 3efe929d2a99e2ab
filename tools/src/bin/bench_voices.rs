//! ClipReader throughput: N plain looped voices (rate ≠ 1, gain smoothing and panning
//! included, stereo out, 48 kHz) and one car-engine crossfader, per interpolation tier.
//!
//! `cargo run --release -p animaudio-tools --bin bench_voices [-- --quick] [--engine] [--tier cubic]`
//!
//! Prints voice-frames per second and how many such voices one core renders in real
//! time. Medians of several repetitions; the machine is shared, so compare figures
//! within one run.

use animaudio_tools::measure::thread_cpu;
use std::hint::black_box;
use std::path::Path;

use animaudio::clip::{load_wav, LoopPoints, PlaybackClip};
use animaudio::clip::{step_for, ClipReader};
use animaudio::interp::{Interpolation, Interpolator};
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
    println!("rates spread over 0.71..1.41 (never 1), per-period gain ramps, equal-power pan; median of {reps} runs of this thread's CPU time, one core\n");
    println!(
        "per voice: one render() per voice, pan cos/sin every period (the loop as first written);"
    );
    println!(
        "fixed pan: pan computed once per voice; render_many: the same in batched kernel calls"
    );
    println!(
        "(outputs held in registers across voices). All M voice-frames/s; one run, same voices.\n"
    );
    println!(
        "{:<8} {:>7} {:>10} {:>10} {:>12} {:>8} {:>10} {:>9}",
        "tier", "voices", "per voice", "fixed pan", "render_many", "ratio", "target", "voices RT"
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
    for &kind in kinds {
        let name = format!("{kind:?}").to_lowercase();
        if only.as_ref().is_some_and(|o| *o != name) {
            continue;
        }
        let interp = Interpolator::new(kind);
        for n in [1usize, 64, 256, 1024] {
            let make = || -> Vec<(ClipReader, u32, f32)> {
                (0..n)
                    .map(|i| {
                        let mut v = ClipReader::new(pc.clone());
                        v.seek_loop(i as f64 * 997.0);
                        let rate = 0.71 + 0.7 * ((i * 37) % 101) as f64 / 101.0;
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
            let periods = ((budget / (n * CONTROL_FRAMES) as f64).ceil() as usize).max(50);
            let frames = (n * periods * CONTROL_FRAMES) as f64;
            // Warm up each, then alternate the three so the machine's load hits all alike.
            time_voices(&interp, &mut voices, periods / 10 + 1);
            time_voices_fixed_pan(&interp, &mut readers, &fixed, periods / 10 + 1, true);
            let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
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
            }
            let (a, b, c) = (frames / median(a), frames / median(b), frames / median(c));
            println!(
                "{:<8} {:>7} {:>10.1} {:>10.1} {:>12.1} {:>7.2}x {:>10} {:>9.0}",
                format!("{kind:?}").to_lowercase(),
                n,
                a / 1e6,
                b / 1e6,
                c / 1e6,
                c / a,
                target(kind, n).map_or("-".to_string(), |t| format!(">= {t:.0}")),
                c / RATE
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
