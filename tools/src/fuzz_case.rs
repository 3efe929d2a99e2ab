//! One fuzz case, end to end: what the `fuzz` tool runs on every mutated input
//! and what the reproducer test (`tests/it/fuzz.rs`, which includes this file)
//! runs on every saved one. Inputs are behaviours, patches and WAV files; each
//! goes through parse → validate → compile → render of a short block, and the
//! only acceptable outcomes are success or a clean error. A panic is a failure
//! (the caller catches it); a hang or a memory bomb would stop the process, which
//! the `fuzz` tool's watchdog and allocation limit turn into failures too.

use std::path::Path;

use animaudio::synth::SynthOptions;
use animaudio::{Behavior, CompileOptions, Patch, Program};

/// Frames rendered per case: 64 control periods.
pub const RENDER_FRAMES: usize = 4096;

/// Longest take a fuzzed patch renders (its `seconds` is cut to this): the case
/// is about the patch's numbers, not about its length.
pub const PATCH_SECONDS: f64 = 0.01;

/// What a case came to (either is fine; only panics, hangs and aborts are not).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Refused with an error.
    Refused,
    /// Accepted and rendered.
    Rendered,
}

/// Parse, validate, compile and render a behaviour given as text, as if read from
/// `path` (which anchors its bank).
pub fn behaviour(source: &str, path: &Path, seed: u64) -> Outcome {
    let Ok(b) = Behavior::parse(source, path) else {
        return Outcome::Refused;
    };
    // Mostly at the clips' own rate (designing a resampling filter, once per clip,
    // costs more than all the rest of a case); one case in 32 converts.
    let rate = match seed % 64 {
        0 => 44_100.0,
        1 => 8_000.0,
        _ => 48_000.0,
    };
    let opts = CompileOptions {
        sample_rate: rate,
        ..CompileOptions::default()
    };
    let Ok(program) = Program::compile(&b, &opts) else {
        return Outcome::Refused;
    };
    render(&program, seed);
    Outcome::Rendered
}

/// Render a short block of `program`, moving every parameter to its ends and
/// firing every trigger at full and zero intensity.
pub fn render(program: &Program, seed: u64) {
    let mut inst = program.instance(seed);
    let params: Vec<_> = program
        .params()
        .iter()
        .map(|(n, spec)| (program.param_id(n).expect("declared"), spec.min, spec.max))
        .collect();
    let triggers: Vec<_> = program
        .triggers()
        .iter()
        .map(|t| program.trigger_id(t).expect("declared"))
        .collect();
    let mut out = vec![0.0f32; 2 * 512];
    for block in 0..RENDER_FRAMES / 512 {
        for (k, &(id, lo, hi)) in params.iter().enumerate() {
            let v = match (block + k + seed as usize) % 4 {
                0 => lo,
                1 => hi,
                2 => 0.5 * (lo + hi),
                _ => lo + (hi - lo) * 0.9,
            };
            let _ = inst.set_param(id, v);
            if block == 0 {
                let _ = inst.jump_param(id, v);
            }
        }
        for &t in &triggers {
            let _ = inst.trigger(t, if block % 3 == 2 { 0.0 } else { 1.0 });
        }
        inst.process(&mut out);
    }
}

/// Parse and validate a patch given as text, then render it cut to
/// [`PATCH_SECONDS`] and one variation.
pub fn patch(source: &str, path: &Path) -> Outcome {
    let Ok(mut p) = Patch::parse(source, path) else {
        return Outcome::Refused;
    };
    p.file.seconds = p.file.seconds.min(PATCH_SECONDS);
    if let Some(x) = &mut p.file.loop_crossfade {
        *x = x.min(p.file.seconds / 2.0);
    }
    let opts = SynthOptions {
        variations: Some(1),
        ..SynthOptions::default()
    };
    match p.render(&opts) {
        Ok(_) => Outcome::Rendered,
        Err(_) => Outcome::Refused,
    }
}

/// Load WAV bytes as a clip of the bank at `bank` (written there as
/// `fuzz/case.wav`), then compile and render it as a particle and as a looped
/// layer.
pub fn wav(bytes: &[u8], bank: &Path, seed: u64) -> Outcome {
    let dir = bank.join("fuzz");
    let _ = std::fs::create_dir_all(&dir);
    if std::fs::write(dir.join("case.wav"), bytes).is_err() {
        return Outcome::Refused;
    }
    let behaviour_path = bank.join("fuzz.toml");
    let burst = r#"
algorithm = "burst"
bank = "."
[parameters.x]
min = 0.0
max = 1.0
default = 0.0
[burst]
trigger = "hit"
count = { from = [0.0, 1.0], to = [2.0, 8.0] }
duration_ms = { from = [0.0, 1.0], to = [5.0, 40.0] }
pool = { clips = ["fuzz/case"], pitch_semitones = [-12.0, 12.0] }
"#;
    let layer = r#"
algorithm = "crossfader"
bank = "."
[parameters.rpm]
min = 500.0
max = 8000.0
default = 1000.0
[crossfader]
drive = "rpm"
loop_crossfade_ms = 2.0
[[crossfader.layer]]
clip = "fuzz/case"
key = 1000.0
[[crossfader.layer]]
clip = "fuzz/case"
key = 4000.0
"#;
    let mut any = Outcome::Refused;
    for source in [burst, layer] {
        if behaviour(source, &behaviour_path, seed) == Outcome::Rendered {
            any = Outcome::Rendered;
        }
    }
    any
}

/// Frames of a scene rendered per case: a few control periods, stereo.
pub const SCENE_FRAMES: usize = 2048;

/// Parse, validate, compile and render a scene given as text, as if read from
/// `path` (which anchors its emitters' behaviours). A refusal must name a file in
/// every diagnostic.
pub fn scene(source: &str, path: &Path, seed: u64) -> Outcome {
    use animaudio::scene::Scene;
    let refused = |e: &animaudio::scene::SceneError| {
        for d in e.diagnostics() {
            assert!(
                !d.file.as_os_str().is_empty(),
                "a scene diagnostic names no file: {d}"
            );
        }
        Outcome::Refused
    };
    let scene = match Scene::parse(source, path) {
        Ok(s) => s,
        Err(e) => return refused(&e),
    };
    let compiled = match scene.compile(&CompileOptions::default()) {
        Ok(c) => c,
        Err(e) => return refused(&e),
    };
    let mut running = compiled.start();
    let mut out = vec![0.0f32; 2 * 512];
    for _ in 0..SCENE_FRAMES / 512 {
        running.process(&mut out);
        assert!(
            out.iter().all(|s| s.is_finite()),
            "a scene rendered a non-finite sample (seed {seed})"
        );
    }
    Outcome::Rendered
}

/// A valid fuzzed profile is exported with one case in this many.
pub const EXPORT_EVERY: u64 = 64;

/// Parse and validate a platform profile given as text, as if read from `path`;
/// when it is valid, ask it for clip targets and (one case in [`EXPORT_EVERY`])
/// export `behaviours` with it into `out`, then open the bundle it wrote and
/// render what it holds. A refusal
/// must name the profile.
pub fn platform(
    source: &str,
    path: &Path,
    behaviours: &[std::path::PathBuf],
    out: &Path,
    seed: u64,
) -> Outcome {
    use animaudio::platform::{Platform, PlatformError};
    let p = match Platform::parse(source, path) {
        Ok(p) => p,
        Err(PlatformError::Invalid(d)) => {
            for d in d {
                assert_eq!(d.file, path, "a profile diagnostic names another file: {d}");
            }
            return Outcome::Refused;
        }
        Err(e) => panic!("parse gave a non-validation error: {e}"),
    };
    let _ = p.usable_bytes();
    for (behaviour, bank, looped) in [
        ("rain", "rain", true),
        ("machine_gun", "gun", false),
        ("", "", true),
    ] {
        let _ = p.target(behaviour, bank, looped);
    }
    // Exporting is the slow part (compile, resample, encode): one case in
    // `EXPORT_EVERY`; a replayed reproducer (seed 0) always exports.
    if !seed.is_multiple_of(EXPORT_EVERY) {
        return Outcome::Rendered;
    }
    let opts = animaudio::export::ExportOptions {
        threads: 1,
        ..animaudio::export::ExportOptions::default()
    };
    if animaudio::export::export(behaviours, &p, out, &opts, &|_, _, _| {}).is_err() {
        return Outcome::Refused;
    }
    let file = out.join("animaudio.bundle");
    let Ok(bytes) = std::fs::read(&file) else {
        panic!("export succeeded and wrote no bundle");
    };
    if let Err(e) = animaudio::bundle::Bundle::from_bytes(&bytes, &file) {
        panic!("a bundle just exported does not open: {e}");
    }
    bundle(&bytes, &file, seed)
}

/// Open bundle bytes as if read from `path`; when they open, compile every
/// behaviour they hold and render a short block of each. A refusal must start
/// with the bundle's path.
pub fn bundle(bytes: &[u8], path: &Path, seed: u64) -> Outcome {
    use animaudio::bundle::Bundle;
    let b = match Bundle::from_bytes(bytes, path) {
        Ok(b) => b,
        Err(e) => {
            let msg = e.to_string();
            let name = format!("{}: ", path.display());
            assert!(
                msg.starts_with(&name),
                "a bundle error names no bundle: {msg}"
            );
            return Outcome::Refused;
        }
    };
    let _ = b.describe();
    let _ = b.memory_bytes();
    for beh in b.behaviours() {
        if let Ok(p) = b.program(&beh.name, animaudio::Quality::Draft) {
            render(&p, seed);
        }
    }
    // Scenes (format version 2): compiled against the bundle's programs, run a
    // little; a refusal names a file in every diagnostic.
    let options = CompileOptions {
        sample_rate: f64::from(b.platform().rate),
        quality: animaudio::Quality::Draft,
    };
    for sc in b.scenes() {
        match animaudio::scene::CompiledScene::from_bundle(&b, &sc.name, &options) {
            Ok(compiled) => {
                let mut running = compiled.start();
                let mut out = vec![0.0f32; 2 * 512];
                for _ in 0..SCENE_FRAMES / 512 {
                    running.process(&mut out);
                    assert!(
                        out.iter().all(|s| s.is_finite()),
                        "a bundled scene rendered a non-finite sample (seed {seed})"
                    );
                }
            }
            Err(e) => {
                for d in e.diagnostics() {
                    assert!(
                        !d.file.as_os_str().is_empty(),
                        "a bundled scene's diagnostic names no file: {d}"
                    );
                }
            }
        }
    }
    Outcome::Rendered
}
