//! The thread count changes how fast an export is, never what it writes: bundles
//! and loose files from 1, 2 and 3 threads are byte for byte the same on every
//! platform. And the stages an export reports (its timeline) say what it did: an
//! up-to-date re-export on one thread hashes its inputs and encodes nothing.

use std::path::Path;
use std::sync::{Arc, Mutex};

use animaudio::export::{export, ExportOptions, Stage, Tracer};
use animaudio::platform::Platform;

use super::super::util::TempDir;
use super::fixture_behaviours;

/// Every file under `dir`, by path relative to it, with its bytes.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn one_two_and_three_threads_write_the_same_bytes_on_every_platform() {
    let dir = TempDir::new("export-threads");
    let behaviours = fixture_behaviours(&dir);
    for name in ["pc", "ps2", "xbox", "gamecube", "mobile"] {
        let platform = Platform::builtin(name).unwrap();
        let written: Vec<Vec<(String, Vec<u8>)>> = [1, 2, 3]
            .iter()
            .map(|&threads| {
                let out = dir.path(&format!("{name}-{threads}"));
                let opts = ExportOptions {
                    threads,
                    loose: true,
                    ..ExportOptions::default()
                };
                let r = export(&behaviours, &platform, &out, &opts, &|_, _, _| {})
                    .unwrap_or_else(|e| panic!("{name}, {threads} threads: {e}"));
                assert!(r.written && r.clips > 1, "{r:?}");
                files(&out)
            })
            .collect();
        assert!(written[0].len() > 1, "{name}: a bundle and loose files");
        for (threads, w) in [2, 3].iter().zip(&written[1..]) {
            assert_eq!(
                w.iter().map(|(p, _)| p).collect::<Vec<_>>(),
                written[0].iter().map(|(p, _)| p).collect::<Vec<_>>(),
                "{name}: the files of {threads} threads"
            );
            for ((path, a), (_, b)) in written[0].iter().zip(w) {
                assert!(a == b, "{name}: {path} differs with {threads} threads");
            }
        }
    }
}

/// Export with a tracer on `threads`: the report and the stages seen, in order
/// of their beginnings.
fn traced(
    behaviours: &[std::path::PathBuf],
    out: &Path,
    threads: usize,
) -> (animaudio::export::ExportReport, Vec<(Stage, String)>) {
    let seen = Arc::new(Mutex::new(Vec::new()));
    let s = seen.clone();
    let opts = ExportOptions {
        threads,
        trace: Some(Tracer(Arc::new(move |stage, what: &str, begins| {
            if begins {
                s.lock().unwrap().push((stage, what.to_owned()));
            }
        }))),
        ..ExportOptions::default()
    };
    let platform = Platform::builtin("mobile").unwrap();
    let r = export(behaviours, &platform, out, &opts, &|_, _, _| {}).unwrap();
    let seen = seen.lock().unwrap().clone();
    (r, seen)
}

#[test]
fn the_timeline_shows_every_clip_encoded_once_and_none_when_up_to_date() {
    let dir = TempDir::new("export-trace");
    let behaviours = fixture_behaviours(&dir);
    let out = dir.path("out");
    let count = |seen: &[(Stage, String)], stage| seen.iter().filter(|(s, _)| *s == stage).count();
    for threads in [2, 1] {
        let _ = std::fs::remove_dir_all(&out);
        let (first, seen) = traced(&behaviours, &out, threads);
        assert!(first.written);
        assert_eq!(count(&seen, Stage::Compile), behaviours.len(), "{seen:?}");
        assert_eq!(count(&seen, Stage::Encode), first.clips, "{seen:?}");
        let mut encoded: Vec<&String> = seen
            .iter()
            .filter(|(s, _)| *s == Stage::Encode)
            .map(|(_, w)| w)
            .collect();
        encoded.sort();
        encoded.dedup();
        assert_eq!(encoded.len(), first.clips, "each clip once: {seen:?}");
        for stage in [Stage::Hash, Stage::Assemble, Stage::Write] {
            assert_eq!(count(&seen, stage), 1, "{stage:?}: {seen:?}");
        }
    }
    // Up to date, on one thread: the hash comes first and finds it so, and not one
    // clip is encoded.
    let (again, seen) = traced(&behaviours, &out, 1);
    assert!(!again.written);
    assert_eq!(count(&seen, Stage::Hash), 1, "{seen:?}");
    assert_eq!(count(&seen, Stage::Encode), 0, "{seen:?}");
    assert_eq!(count(&seen, Stage::Write), 0, "{seen:?}");
}

#[test]
fn every_stage_that_begins_ends_on_its_thread() {
    // The timeline (`bench_export --trace`) draws each stage from its beginning to
    // its end: every beginning has its end, on the same thread, and the stages of
    // a thread nest (a clip's resample inside its behaviour's compile), or the
    // drawing has stages that never end and waits that are not there.
    let dir = TempDir::new("export-trace-ends");
    let behaviours = fixture_behaviours(&dir);
    let out = dir.path("out");
    type Event = (std::thread::ThreadId, Stage, String, bool);
    let events: Arc<Mutex<Vec<Event>>> = Arc::new(Mutex::new(Vec::new()));
    let e = events.clone();
    let opts = ExportOptions {
        threads: 2,
        trace: Some(Tracer(Arc::new(move |stage, what: &str, begins| {
            e.lock()
                .unwrap()
                .push((std::thread::current().id(), stage, what.to_owned(), begins));
        }))),
        ..ExportOptions::default()
    };
    let platform = Platform::builtin("mobile").unwrap();
    export(&behaviours, &platform, &out, &opts, &|_, _, _| {}).unwrap();
    let events = events.lock().unwrap().clone();
    let mut open: std::collections::HashMap<_, Vec<(Stage, String)>> = Default::default();
    for (thread, stage, what, begins) in &events {
        let stack = open.entry(*thread).or_default();
        if *begins {
            stack.push((*stage, what.clone()));
        } else {
            assert_eq!(
                stack.pop(),
                Some((*stage, what.clone())),
                "{stage:?} {what} ends on {thread:?} without being the stage open there"
            );
        }
    }
    let begun = events.iter().filter(|e| e.3).count();
    assert!(
        begun > behaviours.len(),
        "{begun} stages for {} behaviours",
        behaviours.len()
    );
    assert_eq!(
        events.len(),
        2 * begun,
        "each of the {begun} stages ends once"
    );
    for (thread, stack) in open {
        assert!(stack.is_empty(), "{thread:?}: never ended {stack:?}");
    }
}
