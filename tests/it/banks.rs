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
