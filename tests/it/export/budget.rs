//! Budgets: an overflow fails the export naming the largest clips and what would
//! fit; a profile that may degrade lowers rates or channels and says so.

use std::path::Path;

use animaudio::bundle::Bundle;
use animaudio::export::{export, ExportError, ExportOptions};
use animaudio::platform::Platform;

use super::super::util::TempDir;
use super::{export_to, fixture_behaviours};

fn profile(extra: &str) -> Platform {
    let text = format!(
        "name = \"tiny\"\nrate = 48000\nchannels = 2\none_shot_codec = \"pcm16\"\n\
         loop_codec = \"pcm16\"\nbudget_bytes = 40000\nreserved_bytes = 8000\nalignment = 16\n{extra}"
    );
    Platform::parse(&text, Path::new("platforms/tiny.toml")).unwrap()
}

#[test]
fn an_overflow_lists_the_largest_clips_and_what_would_fit() {
    let dir = TempDir::new("export-overflow");
    let behaviours = fixture_behaviours(&dir);
    let err = export(
        &behaviours,
        &profile(""),
        &dir.path("out"),
        &ExportOptions::default(),
        &|_, _, _| {},
    )
    .unwrap_err();
    let ExportError::OverBudget(e) = &err else {
        panic!("expected an overflow, got {err}");
    };
    let msg = err.to_string();
    assert_eq!(e.usable, 32_000);
    assert!(e.needed > e.usable, "{msg}");
    // The bed (9600 frames, 19200 bytes as PCM16) is the largest clip.
    assert_eq!(e.largest[0].0, "bed@loop", "{msg}");
    assert_eq!(e.largest[0].2, 19_200, "{msg}");
    assert!(
        e.largest.windows(2).all(|w| w[0].2 >= w[1].2),
        "largest first: {msg}"
    );
    let (fit, bytes) = &e.would_fit;
    assert!(!fit.is_empty() && *bytes <= e.usable, "{msg}");
    assert!(msg.contains("tiny: the clips need"), "{msg}");
    assert!(msg.contains("would fit:"), "{msg}");
    assert!(
        !dir.path("out/animaudio.bundle").exists(),
        "a failed export writes no bundle"
    );
}

#[test]
fn a_degrading_profile_lowers_the_rate_and_says_so() {
    let dir = TempDir::new("export-degrade");
    let behaviours = fixture_behaviours(&dir);
    let p = profile("degrade = [\"rate\", \"mono\"]\nmin_rate = 8000\n");
    let report = export_to(&dir, &behaviours, &p);
    assert!(
        report.degraded.iter().any(|d| d.contains("rates lowered")),
        "{:?}",
        report.degraded
    );
    assert!(report.memory_bytes <= report.usable_bytes, "{report:?}");
    let bundle = Bundle::open(&report.bundle).unwrap();
    assert!(bundle.clips().iter().all(|c| c.rate < 48_000));
    assert!(bundle.memory_bytes() <= 32_000);
    // The program still runs at the platform's rate; only its clips are lower.
    let prog = bundle
        .program("crossfader", animaudio::Quality::Game)
        .unwrap();
    assert_eq!(prog.options().sample_rate, 48_000.0);
}

#[test]
fn a_bank_override_lowers_one_banks_rate_only_in_that_platform() {
    let dir = TempDir::new("export-override");
    let behaviours = fixture_behaviours(&dir);
    let bank = dir.0.file_name().unwrap().to_string_lossy().into_owned();
    let text = format!(
        "rate = 48000\nchannels = 2\none_shot_codec = \"pcm16\"\nloop_codec = \"pcm16\"\n\
         budget_bytes = 1000000\n[overrides.\"{bank}\"]\nrate = 16000\n[overrides.burst]\nrate = 48000\n"
    );
    let p = Platform::parse(&text, Path::new("platforms/pc-low.toml")).unwrap();
    export_to(&dir, &behaviours, &p);
    let bundle = Bundle::open(dir.path("out/animaudio.bundle")).unwrap();
    for b in bundle.behaviours() {
        let want = if b.name == "burst" { 48_000 } else { 16_000 };
        for &c in &b.clips {
            assert_eq!(bundle.clips()[c as usize].rate, want, "{}", b.name);
        }
    }
}

#[test]
fn the_reported_memory_is_the_bundles_padding_included() {
    // Sound memory holds each clip padded to the platform's alignment: the export's
    // report and the bundle agree on it, it is at least the payloads themselves, and
    // the padding is what a budget is checked against.
    let dir = TempDir::new("export-memory");
    let behaviours = fixture_behaviours(&dir);
    for alignment in [16u32, 2048] {
        let text = format!(
            "name = \"pad\"\nrate = 48000\nchannels = 2\none_shot_codec = \"pcm16\"\n\
             loop_codec = \"pcm16\"\nbudget_bytes = 4000000\nalignment = {alignment}\n"
        );
        let p = Platform::parse(&text, Path::new("platforms/pad.toml")).unwrap();
        let report = export_to(&dir, &behaviours, &p);
        let bundle = Bundle::open(&report.bundle).unwrap();
        let a = u64::from(alignment);
        let padded: u64 = bundle
            .clips()
            .iter()
            .map(|c| c.length.div_ceil(a) * a)
            .sum();
        let payloads: u64 = bundle.clips().iter().map(|c| c.length).sum();
        assert_eq!(
            report.memory_bytes, padded,
            "alignment {alignment}: {report:?}"
        );
        assert_eq!(bundle.memory_bytes(), padded, "alignment {alignment}");
        // The fixture's PCM16 clips are whole multiples of 16 bytes; at 2048 they pad.
        if alignment == 2048 {
            assert!(padded > payloads, "no clip needed padding");
        }
    }
}
