//! What issue 12's two master-quality stages cost: the output limiter (per stereo
//! frame, quiet and loud input) and the crossfader's per-band `auto` law (one
//! car_engine instance with it, and with `law = "equal-power"`, whose per-period
//! work is that of the broadband `auto` law before the bands: the difference is
//! the band equaliser).
//!
//! `cargo run --release -p animaudio-tools --bin bench_master [-- --quick]`
//!
//! Medians of several repetitions in thread CPU time; the machine is shared, so compare figures within
//! one run.

use animaudio::{Behavior, CompileOptions, Limiter, LimiterSettings, Program, Quality};
use animaudio_tools::measure::thread_cpu;
use std::hint::black_box;
use std::path::Path;

const RATE: f64 = 48_000.0;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// × real time of `f` rendering `frames` frames, median of `reps`, in this
/// thread's CPU time (the machine is shared: wall time counts other jobs).
fn real_time(reps: usize, frames: usize, mut f: impl FnMut()) -> f64 {
    let secs = median(
        (0..reps)
            .map(|_| {
                let t = thread_cpu();
                f();
                thread_cpu() - t
            })
            .collect(),
    );
    frames as f64 / RATE / secs
}

fn car(root: &Path, law: &str) -> Program {
    let path = root.join("behaviors/car_engine.toml");
    let text = std::fs::read_to_string(&path).expect("car_engine");
    let text = text
        .replace("law = \"auto\"", &format!("law = \"{law}\""))
        .replace(
            "bank = \"../samples/car_engine\"",
            &format!("bank = \"{}\"", root.join("samples/car_engine").display()),
        );
    let tmp = std::env::temp_dir().join(format!("bench_master_car_{law}.toml"));
    std::fs::write(&tmp, text).expect("temp behaviour");
    let b = Behavior::load(&tmp).expect("car_engine");
    std::fs::remove_file(&tmp).ok();
    Program::compile(
        &b,
        &CompileOptions {
            sample_rate: RATE,
            quality: Quality::Game,
        },
    )
    .expect("compile")
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let reps = if quick { 3 } else { 7 };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");

    println!("output limiter, stereo, 48 kHz, blocks of 256 frames");
    println!("{:<34} {:>14}", "input", "× real time");
    let frames = if quick { 96_000 } else { 960_000 };
    let mut x = 0x2545_F491_4F6C_DD1Du64;
    let mut noise = |amp: f32| -> Vec<f32> {
        (0..2 * frames)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                amp * ((x >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0)
            })
            .collect()
    };
    for (name, input, enabled) in [
        ("quiet (-20 dBFS noise)", noise(0.1), true),
        ("loud (+6 dBFS noise, limiting)", noise(2.0), true),
        ("off (counting clipped samples)", noise(2.0), false),
    ] {
        let settings = LimiterSettings {
            enabled,
            ..LimiterSettings::default()
        };
        let mut lim = Limiter::new(RATE, 2, &settings);
        let mut buf = input.clone();
        let rt = real_time(reps, frames, || {
            buf.copy_from_slice(&input);
            for block in buf.chunks_mut(512) {
                lim.process(block);
            }
            black_box(&buf);
        });
        println!("{name:<34} {rt:>14.0}");
    }

    println!(
        "\none car_engine instance (game quality), rpm sweeping, load toggling, blocks of 256"
    );
    println!("{:<34} {:>14}", "law", "× real time");
    let blocks = if quick { 400 } else { 4000 };
    let mut results = Vec::new();
    for law in ["equal-power", "auto"] {
        let program = car(&root, law);
        let rpm = program.param_id("rpm").expect("rpm");
        let load = program.param_id("load").expect("load");
        let mut inst = program.instance(1);
        let mut block = vec![0.0f32; 2 * 256];
        let rt = real_time(reps, blocks * 256, || {
            for b in 0..blocks {
                inst.set_param(rpm, 800.0 + (b % 200) as f64 * 31.0)
                    .expect("finite");
                inst.set_param(load, if (b / 100) % 2 == 0 { 1.0 } else { 0.0 })
                    .expect("finite");
                inst.process(&mut block);
                black_box(&block);
            }
        });
        let name = if law == "auto" {
            "auto, per band (this change)"
        } else {
            "equal-power (= broadband auto cost)"
        };
        println!("{name:<34} {rt:>14.0}");
        results.push(rt);
    }
    println!(
        "per-band auto costs {:.2}× the broadband law's time",
        results[0] / results[1]
    );
}
