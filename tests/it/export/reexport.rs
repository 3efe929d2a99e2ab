//! Re-exporting unchanged inputs rewrites nothing; a changed clip rewrites the
//! bundle.

use std::time::SystemTime;

use animaudio::export::{export, ExportOptions};
use animaudio::platform::Platform;

use super::super::util::{self, TempDir};
use super::fixture_behaviours;

fn mtime(p: &std::path::Path) -> SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

#[test]
fn unchanged_inputs_leave_the_bundle_and_loose_files_untouched() {
    let dir = TempDir::new("export-again");
    let behaviours = fixture_behaviours(&dir);
    let platform = Platform::builtin("mobile").unwrap();
    let out = dir.path("out");
    let opts = ExportOptions {
        loose: true,
        ..ExportOptions::default()
    };
    let first = export(&behaviours, &platform, &out, &opts, &|_, _, _| {}).unwrap();
    assert!(first.written);
    assert!(first.loose_written >= first.clips, "{first:?}");
    let bundle = out.join("animaudio.bundle");
    let loose = out
        .join("loose")
        .join(dir.0.file_name().unwrap())
        .join("p0.wav");
    let (bytes, t, lt) = (
        std::fs::read(&bundle).unwrap(),
        mtime(&bundle),
        mtime(&loose),
    );
    std::thread::sleep(std::time::Duration::from_millis(20));
    let again = export(&behaviours, &platform, &out, &opts, &|_, _, _| {}).unwrap();
    assert!(!again.written, "{again:?}");
    assert_eq!(again.loose_written, 0);
    assert_eq!(mtime(&bundle), t, "the bundle was rewritten");
    assert_eq!(mtime(&loose), lt, "a loose file was rewritten");
    assert_eq!(std::fs::read(&bundle).unwrap(), bytes);
    // One clip changes: the bundle is rewritten.
    util::write_mono(&dir.path("p0.wav"), &util::noise(3000, 77, 0.3), 48_000);
    let changed = export(&behaviours, &platform, &out, &opts, &|_, _, _| {}).unwrap();
    assert!(changed.written);
    assert_ne!(std::fs::read(&bundle).unwrap(), bytes);
    assert!(changed.loose_written >= 1);
}
