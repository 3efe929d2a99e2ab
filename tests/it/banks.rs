//! The committed banks are exactly what their patches render, so the samples never
//! drift from their recipes. After changing a model or a patch, regenerate with
//! `cargo run --release -p animaudio-tools --bin gen_banks`.

use std::path::Path;

use animaudio::synth::Patch;

use crate::util::patches;

/// Every WAV a patch makes equals the committed file, byte for byte.
#[test]
fn committed_banks_match_their_patches() {
    let problems: Vec<String> = std::thread::scope(|s| {
        let jobs: Vec<_> = patches()
            .into_iter()
            .map(|path| {
                s.spawn(move || {
                    let mut problems = Vec::new();
                    match Patch::load(&path).and_then(|p| p.bank_files()) {
                        Err(e) => problems.push(e.to_string()),
                        Ok(None) => {}
                        Ok(Some(files)) => {
                            for (file, data) in files {
                                match std::fs::read(&file) {
                                    Ok(d) if d == data => {}
                                    Ok(_) => problems.push(format!(
                                        "{} differs from what {} renders",
                                        file.display(),
                                        path.display()
                                    )),
                                    Err(e) => problems.push(format!("{}: {e}", file.display())),
                                }
                            }
                        }
                    }
                    problems
                })
            })
            .collect();
        jobs.into_iter()
            .flat_map(|j| j.join().expect("no panic"))
            .collect()
    });
    assert!(
        problems.is_empty(),
        "banks drifted from their patches (regenerate with gen_banks):\n{}",
        problems.join("\n")
    );
}

/// Every patch parses and names a bank directory.
#[test]
fn every_patch_has_a_bank() {
    let all = patches();
    assert!(!all.is_empty());
    for p in all {
        let patch = Patch::load(&p).unwrap_or_else(|e| panic!("{e}"));
        assert!(patch.output_dir().is_some(), "{}: no output", p.display());
    }
}

/// `samples/` stays under 16 MB.
#[test]
fn samples_fit_the_budget() {
    fn size(dir: &Path) -> u64 {
        std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .filter_map(Result::ok)
            .map(|e| match e.metadata() {
                Ok(m) if m.is_dir() => size(&e.path()),
                Ok(m) => m.len(),
                Err(_) => 0,
            })
            .sum()
    }
    let bytes = size(&Path::new(env!("CARGO_MANIFEST_DIR")).join("samples"));
    assert!(bytes < 16 * 1024 * 1024, "samples/ holds {bytes} bytes");
}

/// The bank generator runs a variation's jobs on any thread in any order: the
/// engine's loop set (one job per take) gives the same takes run backwards on
/// threads of their own as rendered in order.
#[test]
fn planned_jobs_give_the_same_takes_in_any_order() {
    use animaudio::synth::{SynthOptions, TakeJob};
    use animaudio::Quality;

    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let patch = Patch::load(root.join("samples/synth/car_engine.toml")).unwrap();
    let opts = SynthOptions {
        quality: Some(Quality::Draft),
        ..SynthOptions::default()
    };
    let (jobs, finish) = patch.plan_variation(&opts, 0).unwrap();
    assert!(jobs.len() > 1, "the loop set is one job per take");
    let n = jobs.len();
    let mut results: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = jobs
            .into_iter()
            .rev()
            .map(|job| s.spawn(move || TakeJob::run(job)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    results.reverse();
    let parallel = finish.rendered(results).unwrap();
    let serial = patch.render(&opts).unwrap();
    assert_eq!(parallel.len(), n);
    assert_eq!(serial.len(), n, "car_engine is one variation");
    for (a, b) in parallel.iter().zip(&serial) {
        assert_eq!(a.stem, b.stem);
        assert!(a.clip == b.clip, "{}: the samples differ", a.stem);
    }
}
