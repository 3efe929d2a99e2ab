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
        }
    }
}
