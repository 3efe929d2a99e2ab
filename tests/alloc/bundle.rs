//! Rendering from a bundle never allocates: its programs play through the same
//! audio path as a bank's, and the engine's renderer mixes them without allocating.
//! Exporting one holds no more heap than a few copies of its clips and its file.

use crate::alloc_guard::allocations;

use animaudio::bundle::Bundle;
use animaudio::export::{export, ExportOptions};
use animaudio::platform::Platform;
use animaudio::Quality;

use crate::{fixtures, util};

#[test]
fn rendering_from_a_bundle_never_allocates() {
    let dir = util::TempDir::new("alloc-bundle");
    let paths = fixtures::write_behaviours(&dir);
    for platform in ["pc", "ps2", "mobile"] {
        let out = dir.path(platform);
        export(
            &paths,
            &Platform::builtin(platform).unwrap(),
            &out,
            &ExportOptions::default(),
            &|_, _, _| {},
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let bundle = Bundle::open(out.join("animaudio.bundle")).unwrap();
        for b in bundle.behaviours() {
            let program = bundle.program(&b.name, Quality::Game).unwrap();
            let x = program.param_id("x").unwrap();
            let mut inst = program.instance(5);
            let triggers: Vec<_> = program.triggers().to_vec();
            let ids: Vec<_> = triggers
                .iter()
                .map(|t| program.trigger_id(t).unwrap())
                .collect();
            let mut block = vec![0.0f32; 2 * 256];
            let n = allocations(|| {
                for i in 0..300 {
                    inst.set_param(x, f64::from(i % 100) / 99.0).unwrap();
                    if i % 40 == 0 {
                        for &t in &ids {
                            let _ = inst.trigger(t, 1.0);
                        }
                    }
                    let frames = [1, 7, 64, 256][i as usize % 4];
                    inst.process(&mut block[..2 * frames]);
                }
            });
            assert_eq!(
                n, 0,
                "{platform}/{}: rendering from the bundle allocated {n} times",
                b.name
            );
        }
    }
}

/// What the bundle export of the fixture behaviours holds at its peak, measured in
/// a child process of its own ([`child_export_peak`]): the count is process-wide,
/// and the other tests of this binary run beside this one and allocate too.
#[test]
fn exporting_a_bundle_holds_about_its_inputs_and_its_file() {
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "bundle::child_export_peak",
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("ANIMAUDIO_EXPORT_PEAK_CHILD", "1")
        .output()
        .expect("run the child");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(out.status.success(), "{text}");
    assert!(text.contains("1 passed"), "the child ran nothing: {text}");
}

/// The export's heap peak is bounded by what it works on. The fixture clips are
/// 37 200 mono frames at 48 kHz: 149 kB as `f32`, and the bundle of every
/// behaviour is a few hundred kB at most (asserted). Everything the export holds
/// at once — the decoded and resampled clips, their encodings, the index and the
/// file's bytes — is a few copies of that, so 16 MiB is a generous ceiling that a
/// caller can rely on; a buffer sized from the wrong arithmetic (the bundle's data
/// offset times its data length, hundreds of MB here) breaks it. PC (4-byte
/// alignment), PS2 (64) and GameCube (32, big-endian).
#[test]
#[ignore = "run by bundle::exporting_a_bundle_holds_about_its_inputs_and_its_file"]
fn child_export_peak() {
    assert!(
        std::env::var_os("ANIMAUDIO_EXPORT_PEAK_CHILD").is_some(),
        "run by its parent test"
    );
    let dir = util::TempDir::new("alloc-export-peak");
    let paths = fixtures::write_behaviours(&dir);
    for platform in ["pc", "ps2", "gamecube"] {
        let out = dir.path(platform);
        let profile = Platform::builtin(platform).unwrap();
        let (report, peak) = crate::alloc_guard::peak_bytes(|| {
            export(
                &paths,
                &profile,
                &out,
                &ExportOptions::default(),
                &|_, _, _| {},
            )
        });
        let report = report.unwrap_or_else(|e| panic!("{e}"));
        let file = std::fs::metadata(&report.bundle).unwrap().len();
        println!("{platform}: bundle {file} bytes, export peak heap {peak} bytes");
        assert!(
            file < 1 << 20,
            "{platform}: the fixture bundle is {file} bytes"
        );
        assert!(
            peak < 16 << 20,
            "{platform}: exporting a {file}-byte bundle held {peak} bytes of heap at once"
        );
    }
}
