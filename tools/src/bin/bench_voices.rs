//! ClipReader throughput: N plain looped voices (rate ≠ 1, gain smoothing and panning
//! included, stereo out, 48 kHz) and one car-engine crossfader, per interpolation tier.
//!
//! `cargo run --release -p animaudio-tools --bin bench_voices [-- --quick]`
//!
//! Prints voice-frames per second and how many such voices one core renders in real
//! time. Medians of several repetitions; the machine is shared, so compare figures
//! within one run.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use animaudio::clip::{load_wav, LoopPoints, PlaybackClip};
use animaudio::clip::{step_for, ClipReader};
use animaudio::interp::{Interpolation, Interpolator};
use animaudio::{Behavior, CompileOptions, Program, Quality, CONTROL_FRAMES};

const RATE: f64 = 48_000.0;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds to render `periods` control periods of `voices`.
fn time_voices(
    interp: &Interpolator,
    voices: &mut [(ClipReader, u32, f32)],
    periods: usize,
) -> f64 {
    let mut l = [0.0f32; CONTROL_FRAMES];
    let mut r = [0.0f32; CONTROL_FRAMES];
    let start = Instant::now();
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
    start.elapsed().as_secs_f64()
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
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
    println!("rates spread over 0.71..1.41 (never 1), per-period gain ramps, equal-power pan; median of {reps} runs, one core\n");
    println!(
        "{:<8} {:>7} {:>16} {:>18}",
        "tier", "voices", "M voice-frames/s", "voices in real time"
    );
    for kind in [
        Interpolation::Nearest,
        Interpolation::Linear,
        Interpolation::Cubic,
        Interpolation::Sinc,
    ] {
        let interp = Interpolator::new(kind);
        for n in [1usize, 64, 256, 1024] {
            let mut voices: Vec<(ClipReader, u32, f32)> = (0..n)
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
                .collect();
            let periods = ((budget / (n * CONTROL_FRAMES) as f64).ceil() as usize).max(50);
            time_voices(&interp, &mut voices, periods / 10 + 1); // warm up
            let secs = median(
                (0..reps)
                    .map(|_| time_voices(&interp, &mut voices, periods))
                    .collect(),
            );
            let vfps = (n * periods * CONTROL_FRAMES) as f64 / secs;
            println!(
                "{:<8} {:>7} {:>16.1} {:>18.0}",
                format!("{kind:?}").to_lowercase(),
                n,
                vfps / 1e6,
                vfps / RATE
            );
        }
    }

    println!("\none car_engine crossfader instance (14 layers, 2–4 audible), rpm sweeping, load toggling");
    println!(
        "{:<10} {:>14} {:>16}",
        "quality", "× real time", "instances/core"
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
        let mut inst = program.instance(1);
        let mut block = vec![0.0f32; 2 * 256];
        let blocks = if quick { 400 } else { 4000 };
        let secs = median(
            (0..reps)
                .map(|_| {
                    let t = Instant::now();
                    for b in 0..blocks {
                        inst.set_param(rpm, 800.0 + (b % 200) as f64 * 31.0)
                            .expect("finite");
                        inst.set_param(load, if (b / 100) % 2 == 0 { 1.0 } else { 0.0 })
                            .expect("finite");
                        inst.process(&mut block);
                        black_box(&block);
                    }
                    t.elapsed().as_secs_f64()
                })
                .collect(),
        );
        let x = (blocks * 256) as f64 / RATE / secs;
        println!(
            "{:<10} {:>14.0} {:>16.0}",
            format!("{quality:?}").to_lowercase(),
            x,
            x
        );
    }
}
