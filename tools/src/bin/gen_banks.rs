//! Regenerates every bank under `samples/` from its patch under `samples/synth/`.
//!
//! Usage: `cargo run --release -p animaudio-tools --bin gen_banks [-- --check] [PATCH_NAME...]`
//!
//! Without `--check` it writes each clip (16-bit WAV, atomically: a temporary file
//! renamed over the target). With `--check` it writes nothing and fails if any
//! committed WAV differs from what its patch renders — the same comparison the
//! `banks` test makes. Either way it lists WAVs in a bank directory that no patch
//! makes (stale files to delete by hand) and the size of `samples/`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use animaudio::synth::Patch;

/// Largest size of `samples/` in bytes.
const BUDGET: u64 = 16 * 1024 * 1024;

fn main() -> ExitCode {
    let mut check = false;
    let mut only = Vec::new();
    for a in std::env::args().skip(1) {
        match a.as_str() {
            "--check" => check = true,
            "-h" | "--help" => {
                println!("gen_banks [--check] [PATCH_NAME...]");
                return ExitCode::SUCCESS;
            }
            _ => only.push(a),
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let samples = root.join("samples");
    let patches = match patch_files(&samples.join("synth")) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {}: {e}", samples.join("synth").display());
            return ExitCode::FAILURE;
        }
    };
    let mut failed = false;
    let mut made = BTreeSet::new();
    let mut dirs = BTreeSet::new();
    for path in patches {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        if !only.is_empty() && !only.iter().any(|o| Some(o) == stem.as_ref()) {
            continue;
        }
        let t0 = Instant::now();
        let files = match Patch::load(&path).and_then(|p| p.bank_files()) {
            Ok(Some(f)) => f,
            Ok(None) => {
                println!("{}: no output directory, skipped", path.display());
                continue;
            }
            Err(e) => {
                eprintln!("{e}");
                failed = true;
                continue;
            }
        };
        let mut bytes = 0;
        let mut differ = 0;
        for (file, data) in &files {
            bytes += data.len();
            made.insert(file.canonicalize().unwrap_or_else(|_| file.clone()));
            if let Some(d) = file.parent() {
                dirs.insert(d.to_owned());
            }
            if check {
                if std::fs::read(file).ok().as_deref() != Some(data.as_slice()) {
                    eprintln!(
                        "{}: differs from its patch {}",
                        file.display(),
                        path.display()
                    );
                    differ += 1;
                }
            } else if let Err(e) = write_atomic(file, data) {
                eprintln!("error: {}: {e}", file.display());
                failed = true;
            }
        }
        failed |= differ > 0;
        println!(
            "{:<28} {:>3} clip(s) {:>9} bytes  {:>7.2} s{}",
            stem.unwrap_or_default(),
            files.len(),
            bytes,
            t0.elapsed().as_secs_f64(),
            if differ > 0 {
                format!("  {differ} DIFFER")
            } else {
                String::new()
            }
        );
    }
    for dir in &dirs {
        for wav in wavs(dir) {
            let canon = wav.canonicalize().unwrap_or_else(|_| wav.clone());
            if only.is_empty() && !made.contains(&canon) {
                println!("stale: {} is made by no patch", wav.display());
            }
        }
    }
    let size = dir_size(&samples);
    println!(
        "samples/: {:.2} MB of {:.0} MB",
        size as f64 / 1048576.0,
        BUDGET as f64 / 1048576.0
    );
    if size > BUDGET {
        eprintln!("error: samples/ is over its budget");
        failed = true;
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

fn patch_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

fn wavs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("wav")))
        .collect();
    v.sort();
    v
}

fn dir_size(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(Result::ok)
        .map(|e| match e.metadata() {
            Ok(m) if m.is_dir() => dir_size(&e.path()),
            Ok(m) => m.len(),
            Err(_) => 0,
        })
        .sum()
}

fn write_atomic(path: &Path, data: &[u8]) -> std::io::Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    let tmp = path.with_extension("wav.tmp");
    std::fs::write(&tmp, data)?;
    std::fs::rename(&tmp, path)
}
