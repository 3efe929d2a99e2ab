//! Particle algorithms: × real time of each demo behaviour rendered offline, and the
//! cost of a flow at 200 particles/s under a 64-particle cap against 64 plain voices.
//!
//! `cargo run --release -p animaudio-tools --bin bench_particles [-- --quick] [ROOT]`
//!
//! ROOT (default: the repository) holds `behaviors/` and `samples/`; a demo whose
//! bank is missing is skipped with a message. The best of several repetitions, one
//! core; the machine is shared, so compare figures within one run.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;

use animaudio::clip::{step_for, ClipReader};
use animaudio::clip::{LoopPoints, PlaybackClip};
use animaudio::interp::Interpolator;
use animaudio::{Behavior, CompileOptions, Instance, Program, Quality, CONTROL_FRAMES};

const RATE: f64 = 48_000.0;
const BLOCK: usize = 256;

/// The fastest of several runs: on a shared machine the slower ones measure the
/// other tenants, not the code.
fn best(v: Vec<f64>) -> f64 {
    v.into_iter().fold(f64::INFINITY, f64::min)
}

/// What a demo does while it is measured, block by block.
type Scenario = fn(&Program, &mut Instance, u64);

fn param(p: &Program, inst: &mut Instance, name: &str, v: f64) {
    if let Ok(id) = p.param_id(name) {
        inst.set_param(id, v).expect("finite");
    }
}

fn trigger(p: &Program, inst: &mut Instance, name: &str, frame: u64, intensity: f64) {
    let id = p.trigger_id(name).expect("trigger");
    inst.trigger_at(id, frame, intensity).expect("queue");
}

/// Whether `[frame, frame + BLOCK)` holds time `t` seconds of a `period` s cycle.
fn at(frame: u64, period: f64, t: f64) -> Option<u64> {
    let p = (period * RATE) as u64;
    let want = frame / p * p + (t * RATE) as u64;
    (want >= frame && want < frame + BLOCK as u64).then_some(want)
}

const DEMOS: &[(&str, &str, Scenario)] = &[
    (
        "explosion",
        "a hit every 2 s, intensity 1 then 0.5; distance 0.3",
        |p, inst, f| {
            param(p, inst, "distance", 0.3);
            if let Some(t) = at(f, 4.0, 0.1) {
                trigger(p, inst, "hit", t, 1.0);
            }
            if let Some(t) = at(f, 4.0, 2.1) {
                trigger(p, inst, "hit", t, 0.5);
            }
        },
    ),
    (
        "glass_shatter",
        "a hit every 1.5 s, intensity 0.9",
        |p, inst, f| {
            if let Some(t) = at(f, 1.5, 0.05) {
                trigger(p, inst, "hit", t, 0.9);
            }
        },
    ),
    (
        "rain",
        "intensity 0.2 / 0.6 / 1.0 (downpour, ~300 drops/s), 10 s each",
        |p, inst, f| {
            let v = [0.2, 0.6, 1.0][((f as f64 / RATE / 10.0) as usize) % 3];
            param(p, inst, "intensity", v);
        },
    ),
    ("forest", "activity 0.8, wind 0.6", |p, inst, _| {
        param(p, inst, "activity", 0.8);
        param(p, inst, "wind", 0.6);
    }),
    (
        "footsteps",
        "running (3 m/s), surface changing every 2 s",
        |p, inst, f| {
            param(p, inst, "speed", 3.0);
            param(
                p,
                inst,
                "surface",
                ((f as f64 / RATE / 2.0) as u64 % 4) as f64,
            );
        },
    ),
    (
        "machine_gun",
        "fire held 2 s, released 1 s, at 900 rounds/min",
        |p, inst, f| {
            param(p, inst, "rpm", 900.0);
            if let Some(t) = at(f, 3.0, 0.0) {
                trigger(p, inst, "fire", t, 1.0);
            }
            if let Some(t) = at(f, 3.0, 2.0) {
                trigger(p, inst, "fire", t, 0.0);
            }
        },
    ),
];

/// Seconds of wall time to render `seconds` of `program` under `scenario`.
fn time_instance(program: &Program, scenario: Scenario, seconds: f64) -> f64 {
    let mut inst = program.instance(1);
    let mut block = vec![0.0f32; 2 * BLOCK];
    let blocks = (seconds * RATE / BLOCK as f64) as u64;
    let t = Instant::now();
    for b in 0..blocks {
        scenario(program, &mut inst, b * BLOCK as u64);
        inst.process(&mut block);
        black_box(&block);
    }
    t.elapsed().as_secs_f64()
}

fn write_noise(path: &Path, frames: usize, seed: u64) {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: RATE as u32,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut w = hound::WavWriter::create(path, spec).expect("create wav");
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    for n in 0..frames {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let env = 1.0 - n as f32 / frames as f32;
        let s = ((x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) as f32;
        w.write_sample(0.3 * env * s).expect("write");
    }
    w.finalize().expect("finalize");
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let root = args.iter().find(|a| !a.starts_with("--")).map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join(".."),
        PathBuf::from,
    );
    let reps = if quick { 3 } else { 5 };
    let seconds = if quick { 10.0 } else { 30.0 };

    println!("animaudio particle algorithms — 48 kHz stereo, {BLOCK}-frame blocks, one core, best of {reps} runs");
    println!(
        "demo behaviours from {}, {seconds} s each\n",
        root.display()
    );
    println!(
        "{:<14} {:>9} {:>9} {:>9}  scenario",
        "behaviour", "draft ×RT", "game ×RT", "ref ×RT"
    );
    for &(name, what, scenario) in DEMOS {
        let path = root.join(format!("behaviors/{name}.toml"));
        let behavior = match Behavior::load(&path) {
            Ok(b) => b,
            Err(e) => {
                println!("{name:<14} skipped: {}", first_line(&e.to_string()));
                continue;
            }
        };
        let mut cols = Vec::new();
        let mut skipped = None;
        for quality in [Quality::Draft, Quality::Game, Quality::Reference] {
            let config = CompileOptions {
                sample_rate: RATE,
                quality,
            };
            match Program::compile(&behavior, &config) {
                Ok(p) => {
                    time_instance(&p, scenario, 1.0); // warm up
                    let secs = best(
                        (0..reps)
                            .map(|_| time_instance(&p, scenario, seconds))
                            .collect(),
                    );
                    cols.push(seconds / secs);
                }
                Err(e) => {
                    skipped = Some(e.to_string());
                    break;
                }
            }
        }
        match skipped {
            Some(e) => println!("{name:<14} skipped (bank missing?): {}", first_line(&e)),
            None => println!(
                "{name:<14} {:>9.0} {:>9.0} {:>9.0}  {what}",
                cols[0], cols[1], cols[2]
            ),
        }
    }

    // A flow at 200 particles/s of 0.5 s clips: ~100 would overlap, so the 64 cap
    // is full and stealing all the time; against 64 plain looped voices.
    let dir =
        std::env::temp_dir().join(format!("animaudio-bench-particles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for i in 0..8 {
        write_noise(&dir.join(format!("p{i}.wav")), 24_000, i + 1);
    }
    println!("\nflow at 200 particles/s, 8 clips of 0.5 s, cap 64 (full: stealing continuously), pitch ±3 st, pan ±1;");
    println!(
        "64 plain voices loop the same 8 clips at rates 0.84..1.19 with per-period gain ramps"
    );
    println!(
        "{:<10} {:>12} {:>13} {:>14} {:>12}  live / sounding at the end",
        "quality", "flow ×RT", "+1-pole ×RT", "64 voices ×RT", "flow/voices",
    );
    for quality in [Quality::Draft, Quality::Game, Quality::Reference] {
        let config = CompileOptions {
            sample_rate: RATE,
            quality,
        };
        // 64 plain voices: the same 8 clips looped, rates ≠ 1, per-period gain ramps.
        let clips: Vec<_> = (0..8)
            .map(|i| {
                let mut clip =
                    animaudio::clip::load_wav(&dir.join(format!("p{i}.wav"))).expect("fixture");
                clip.loop_points = Some(LoopPoints {
                    start: 0,
                    end: clip.frames(),
                });
                PlaybackClip::new(&clip, 0)
            })
            .collect();
        let interp = Interpolator::new(quality.interpolation());
        let mut voices: Vec<(ClipReader, u32, f32)> = (0..64)
            .map(|i| {
                let mut v = ClipReader::new(clips[i % 8].clone());
                v.seek_loop(i as f64 * 997.0);
                let rate = 0.84 + 0.35 * ((i * 37) % 101) as f64 / 101.0;
                (v, step_for(rate), ((i * 53) % 21) as f32 / 10.0 - 1.0)
            })
            .collect();
        let periods = (seconds * RATE) as usize / CONTROL_FRAMES;
        let time_voices = |voices: &mut [(ClipReader, u32, f32)]| {
            let mut l = [0.0f32; CONTROL_FRAMES];
            let mut r = [0.0f32; CONTROL_FRAMES];
            let t = Instant::now();
            for p in 0..periods {
                l.fill(0.0);
                r.fill(0.0);
                let g = 0.5 + 0.25 * ((p % 64) as f32 / 64.0);
                for (v, step, pan) in voices.iter_mut() {
                    let a = (*pan + 1.0) * std::f32::consts::FRAC_PI_4;
                    v.render(&interp, *step, [g * a.cos(), g * a.sin()], &mut l, &mut r);
                }
                black_box((&l, &r));
            }
            t.elapsed().as_secs_f64()
        };
        let mut figures = Vec::new();
        let mut counts = String::new();
        let mut plain = 0.0;
        for lowpass in ["", "lowpass_hz = [2000.0, 16000.0]\n"] {
            let toml = format!(
                "algorithm = \"flow\"\nbank = \".\"\n[flow]\nrate = 200.0\nmax_particles = 64\n\
                 [flow.pool]\nclips = [\"p0\", \"p1\", \"p2\", \"p3\", \"p4\", \"p5\", \"p6\", \"p7\"]\n\
                 gain_db = [-12.0, 0.0]\npitch_semitones = [-3.0, 3.0]\npan = [-1.0, 1.0]\n{lowpass}"
            );
            let path = dir.join("flow.toml");
            std::fs::write(&path, toml).expect("write behaviour");
            let b = Behavior::load(&path).expect("flow");
            let p = Program::compile(&b, &config).expect("compile");
            let scenario: Scenario = |_, _, _| {};
            time_instance(&p, scenario, 2.0);
            // Interleaved with the plain voices, so both see the same machine.
            let (mut flow_secs, mut voice_secs) = (Vec::new(), Vec::new());
            for _ in 0..reps {
                flow_secs.push(time_instance(&p, scenario, seconds));
                if lowpass.is_empty() {
                    voice_secs.push(time_voices(&mut voices));
                }
            }
            figures.push(seconds / best(flow_secs));
            if lowpass.is_empty() {
                plain = seconds / best(voice_secs);
            }
            if counts.is_empty() {
                let mut inst = p.instance(1);
                let mut block = vec![0.0f32; 2 * BLOCK];
                for _ in 0..(5.0 * RATE) as usize / BLOCK {
                    inst.process(&mut block);
                }
                let (started, stolen, dropped) = inst.particle_counts();
                counts = format!(
                    "{} / {} ({started} started, {stolen} stolen, {dropped} dropped in 5 s)",
                    inst.live_particles(),
                    inst.sounding_particles()
                );
            }
        }
        println!(
            "{:<10} {:>12.0} {:>13.0} {:>14.0} {:>12.2}  {counts}",
            format!("{quality:?}").to_lowercase(),
            figures[0],
            figures[1],
            plain,
            plain / figures[0]
        );
    }
    println!(
        "\nflow/voices = cost of the flow ÷ cost of 64 plain voices (≤ 1 means no more expensive)"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn first_line(s: &str) -> String {
    let n = s.lines().count();
    let first = s.lines().next().unwrap_or("").to_owned();
    if n > 1 {
        format!("{first} (+{} more)", n - 1)
    } else {
        first
    }
}
