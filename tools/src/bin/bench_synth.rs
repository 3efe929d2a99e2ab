//! What accuracy costs in time, per synthesis model: every patch under
//! `samples/synth/` rendered at each quality tier, its error against the reference
//! tier (in dB of the reference's energy; lower is better, −∞ is bit-identical) and
//! its cost in ns per output sample (median of several runs, one core).
//!
//! Usage: `cargo run --release -p animaudio-tools --bin bench_synth [-- --quick] [PATCH_NAME...]`

use std::path::Path;
use std::time::Instant;

use animaudio::synth::{Patch, Rendered, SynthOptions};
use animaudio::Quality;

const TIERS: [(Quality, &str); 3] = [
    (Quality::Draft, "draft"),
    (Quality::Game, "game"),
    (Quality::Reference, "reference"),
];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let only: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let runs = if quick { 1 } else { 5 };
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/synth");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("samples/synth")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    println!(
        "Synthesis tiers: error vs the reference tier, cost per output sample (median of {runs})."
    );
    println!(
        "{:<20} {:<12} {:<10} {:>12} {:>12} {:>10}",
        "patch", "model", "tier", "error dB", "ns/sample", "× RT"
    );
    for path in paths {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        if !only.is_empty() && !only.iter().any(|o| **o == name) {
            continue;
        }
        let patch = match Patch::load(&path) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        let render = |q| {
            let opts = SynthOptions {
                variations: Some(1),
                seed: None,
                quality: Some(q),
                model_level: true,
            };
            let mut times = Vec::new();
            let mut out = Vec::new();
            for _ in 0..runs {
                let t0 = Instant::now();
                out = patch.render(&opts).unwrap_or_else(|e| panic!("{e}"));
                times.push(t0.elapsed().as_secs_f64());
            }
            times.sort_by(f64::total_cmp);
            (out, times[times.len() / 2])
        };
        let (reference, _) = render(Quality::Reference);
        for (q, tier) in TIERS {
            let (takes, secs) = render(q);
            let samples: usize = takes.iter().map(|t| t.clip.frames()).sum();
            let ns = secs * 1e9 / samples.max(1) as f64;
            let rate = f64::from(patch.file.sample_rate);
            println!(
                "{:<20} {:<12} {:<10} {:>12} {:>12.1} {:>10.0}",
                name,
                patch.file.model.to_string(),
                tier,
                format_db(error_db(&takes, &reference)),
                ns,
                1e9 / (ns * rate)
            );
        }
    }
}

/// Energy of the difference relative to the reference's, in dB, over all takes
/// (shorter takes are padded with silence).
fn error_db(takes: &[Rendered], reference: &[Rendered]) -> f64 {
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

fn format_db(db: f64) -> String {
    if db == f64::NEG_INFINITY {
        "exact".to_owned()
    } else {
        format!("{db:.1}")
    }
}
