//! What accuracy costs in time, per synthesis model: every patch under
//! `samples/synth/` rendered at each quality tier, its error against the reference
//! tier (in dB of the reference's energy; lower is better, −∞ is bit-identical) and
//! its cost in ns per output sample (median of several runs, one core).
//!
//! Usage: `cargo run --release -p animaudio-tools --bin bench_synth [-- --quick] [PATCH_NAME...]`

use animaudio::synth::Patch;
use animaudio::Quality;
use animaudio_tools::measure::synth::{patch_paths, render, sample_error_db, samples, TIERS};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let only: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let runs = if quick { 1 } else { 5 };
    let paths = patch_paths();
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
        let (reference, _) = render(&patch, Quality::Reference, runs);
        for (q, tier) in TIERS {
            let (takes, secs) = render(&patch, q, runs);
            let ns = secs * 1e9 / samples(&takes).max(1) as f64;
            let rate = f64::from(patch.file.sample_rate);
            println!(
                "{:<20} {:<12} {:<10} {:>12} {:>12.1} {:>10.0}",
                name,
                patch.file.model.to_string(),
                tier,
                format_db(sample_error_db(&takes, &reference)),
                ns,
                1e9 / (ns * rate)
            );
        }
    }
}

fn format_db(db: f64) -> String {
    if db == f64::NEG_INFINITY {
        "exact".to_owned()
    } else {
        format!("{db:.1}")
    }
}
