//! Every input the fuzzer (`tools/src/bin/fuzz.rs`) ever failed on, saved under
//! `tests/fuzz/`, run through the same pipeline: each must now end in a result or
//! a clean error, never a panic.

use std::path::Path;

#[allow(dead_code)]
#[path = "../../tools/src/fuzz_case.rs"]
mod fuzz_case;

#[test]
fn saved_fuzz_reproducers_no_longer_fail() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("tests/fuzz");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .map(|r| r.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    files.sort();
    let work = crate::util::TempDir::new("fuzz-repro");
    for f in files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let bytes = std::fs::read(&f).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        if name.starts_with("behaviour-") {
            // As the fuzzer ran it: beside the committed behaviours, real banks.
            fuzz_case::behaviour(&text, &root.join("behaviors/fuzz.toml"), 0);
        } else if name.starts_with("patch-") {
            fuzz_case::patch(&text, &root.join("samples/synth/fuzz.toml"));
        } else if name.starts_with("wav-") {
            fuzz_case::wav(&bytes, &work.0, 0);
        } else if name.starts_with("scene-") {
            // Beside the committed behaviours and their real banks.
            fuzz_case::scene(&text, &root.join("scenes/fuzz.toml"), 0);
        } else if name.starts_with("platform-") {
            // Exporting the fixture crossfader and burst (short clips), not the
            // fuzzer's demo behaviours over its mirror bank: the profile is the input.
            let dir = work.path(&format!("platform-{name}"));
            std::fs::create_dir_all(&dir).unwrap();
            let behaviours = fixture_behaviours(&dir);
            fuzz_case::platform(
                &text,
                &root.join("platforms/fuzz.toml"),
                &behaviours,
                &dir.join("out"),
                0,
            );
        } else if name.starts_with("bundle-") {
            fuzz_case::bundle(&bytes, Path::new("fuzz.bundle"), 0);
        }
    }
}

/// The fixture crossfader and burst, and their clips, written into `dir`.
fn fixture_behaviours(dir: &Path) -> Vec<std::path::PathBuf> {
    for (i, name) in ["p0", "p1", "p2", "p3"].iter().enumerate() {
        crate::util::write_mono(
            &dir.join(format!("{name}.wav")),
            &crate::util::noise(150 + 40 * i, i as u64, 0.3),
            48_000,
        );
    }
    crate::util::write_mono(
        &dir.join("low.wav"),
        &crate::util::sine_loop(240, 2, 0.3),
        48_000,
    );
    crate::util::write_mono(
        &dir.join("high.wav"),
        &crate::util::sine_loop(240, 6, 0.2),
        48_000,
    );
    crate::fixtures::behaviours()
        .into_iter()
        .filter(|(n, _)| *n == "crossfader" || *n == "burst")
        .map(|(n, toml)| {
            let p = dir.join(format!("{n}.toml"));
            std::fs::write(&p, toml).unwrap();
            p
        })
        .collect()
}
