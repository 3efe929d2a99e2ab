//! The `animaudio` binary end to end: exit codes, messages and files.

use std::path::Path;

use crate::util::{animaudio, TempDir};

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

const ENGINE: &str = "behaviors/car_engine.toml";

#[test]
fn render_writes_the_requested_wav_deterministically() {
    let dir = TempDir::new("cli-render");
    let (a, b, c) = (dir.path("a.wav"), dir.path("b.wav"), dir.path("c.wav"));
    let args = |out: &Path, seed: &str| -> Vec<String> {
        [
            ENGINE,
            "-o",
            out.to_str().unwrap(),
            "--seconds",
            "1.5",
            "--seed",
            seed,
            "--param",
            "rpm=800..7000",
            "--param",
            "load=0:1,1:0",
        ]
        .iter()
        .map(ToString::to_string)
        .collect()
    };
    for (out, seed) in [(&a, "1"), (&b, "1"), (&c, "2")] {
        let mut v = vec!["render".to_string()];
        v.extend(args(out, seed));
        let o = animaudio(&v.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", text(&o.stderr));
        assert!(o.stderr.is_empty(), "quiet when piped: {}", text(&o.stderr));
    }
    let (ba, bb, bc) = (
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        std::fs::read(&c).unwrap(),
    );
    assert_eq!(ba, bb, "same arguments, byte-identical file");
    assert_ne!(ba, bc, "another seed differs");
    let r = hound::WavReader::open(&a).unwrap();
    assert_eq!(
        (
            r.spec().channels,
            r.spec().sample_rate,
            r.spec().bits_per_sample
        ),
        (2, 48_000, 16)
    );
    assert_eq!(r.duration(), 72_000);
    let leftovers: Vec<_> = std::fs::read_dir(&dir.0)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
        .collect();
    assert!(leftovers.is_empty(), "no temporary files left behind");
}

#[test]
fn render_float_at_another_rate_and_quality() {
    let dir = TempDir::new("cli-float");
    let out = dir.path("f.wav");
    let o = animaudio(&[
        "render",
        ENGINE,
        "-o",
        out.to_str().unwrap(),
        "--seconds",
        "0.5",
        "--rate",
        "44100",
        "--format",
        "float32",
        "--quality",
        "reference",
        "--param",
        "rpm=3000",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let r = hound::WavReader::open(&out).unwrap();
    assert_eq!(
        (
            r.spec().sample_rate,
            r.spec().bits_per_sample,
            r.spec().sample_format
        ),
        (44_100, 32, hound::SampleFormat::Float)
    );
    assert_eq!(r.duration(), 22_050);
}

#[test]
fn render_warns_when_what_it_wrote_is_silent() {
    let dir = TempDir::new("cli-silent");
    let out = dir.path("boom.wav");
    let boom = |extra: &[&str]| {
        let mut v = vec![
            "render",
            "behaviors/explosion.toml",
            "-o",
            out.to_str().unwrap(),
            "--seconds",
            "1",
        ];
        v.extend_from_slice(extra);
        let o = animaudio(&v);
        assert!(
            o.status.success(),
            "a warning, not a failure: {}",
            text(&o.stderr)
        );
        let peak = hound::WavReader::open(&out)
            .unwrap()
            .samples::<i16>()
            .map(|s| s.unwrap().unsigned_abs())
            .max()
            .unwrap();
        (text(&o.stderr), peak)
    };
    // A burst sounds only when triggered: without --trigger the file is silent, and
    // the warning says why and how to fire one.
    let (err, peak) = boom(&[]);
    assert_eq!(peak, 0);
    assert!(
        err.contains("behaviors/explosion.toml: the render is silent")
            && err.contains(
                "no --trigger was given (its triggers: hit; for example --trigger hit@0.1)"
            ),
        "{err}"
    );
    // A trigger past the end never fires: said for that trigger, and the silence.
    let (err, peak) = boom(&["--trigger", "1.5"]);
    assert_eq!(peak, 0);
    assert!(
        err.contains("--trigger 1.5: at or after the end of the render (1 s)")
            && err.contains("the render is silent (peak below -100 dBFS)"),
        "{err}"
    );
    // Triggered inside the render: it sounds, and nothing is said.
    let (err, peak) = boom(&["--trigger", "0.1"]);
    assert!(peak > 1000, "peak {peak}");
    assert!(err.is_empty(), "{err}");
}

#[test]
fn render_refuses_bad_arguments_with_a_clear_message() {
    let dir = TempDir::new("cli-bad");
    let out = dir.path("x.wav");
    let o = out.to_str().unwrap();
    for (args, expect) in [
        (
            vec!["render", ENGINE, "-o", o, "--param", "rpm=nan"],
            "not a finite number",
        ),
        (
            vec!["render", ENGINE, "-o", o, "--param", "speed=3"],
            "no parameter named \"speed\"",
        ),
        (
            vec!["render", ENGINE, "-o", o, "--param", "rpm"],
            "expected NAME=V",
        ),
        (vec!["render", ENGINE, "-o", o, "--seconds=0"], "--seconds"),
        (vec!["render", "behaviors/nope.toml", "-o", o], "nope.toml"),
        (
            vec![
                "render",
                ENGINE,
                "-o",
                "/nonexistent-dir/x.wav",
                "--seconds",
                "0.1",
            ],
            "/nonexistent-dir",
        ),
    ] {
        let r = animaudio(&args);
        assert!(!r.status.success(), "{args:?} should fail");
        let err = text(&r.stderr);
        assert!(err.contains(expect), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(!out.exists(), "nothing written on failure");
}

#[test]
fn validate_accepts_good_files_and_lists_every_error_with_line_and_field() {
    let good = animaudio(&["validate", ENGINE]);
    assert!(good.status.success(), "{}", text(&good.stderr));
    assert!(text(&good.stdout).contains("ok"));

    let dir = TempDir::new("cli-validate");
    let bad = dir.path("bad.toml");
    std::fs::write(
        &bad,
        "# a broken behaviour\nalgorithm = \"crossfader\"\nbank = \".\"\n[parameters.rpm]\nmin = 1000.0\nmax = 500.0\ndefault = 0.0\n\
         [crossfader]\ndrive = \"speed\"\n[[crossfader.layer]]\nclip = \"missing\"\nkey = nan\n[[crossfader.layer]]\nclip = \"other\"\nkey = -5.0\n",
    )
    .unwrap();
    let r = animaudio(&["validate", bad.to_str().unwrap(), ENGINE]);
    assert!(!r.status.success());
    let err = text(&r.stderr);
    for want in [
        "bad.toml:6: parameters.rpm.max",
        "bad.toml:9: crossfader.drive: no parameter named \"speed\"",
        "bad.toml:12: crossfader.layer[0].key: NaN is not a finite number",
        "bad.toml:15: crossfader.layer[1].key: keys must be > 0",
        "1 of 2 file(s) have errors",
    ] {
        assert!(err.contains(want), "missing {want:?} in:\n{err}");
    }

    // Syntax errors and wrong field names are located too.
    let typo = dir.path("typo.toml");
    std::fs::write(&typo, "algorithm = \"crossfader\"\nbank = \".\"\n\n[crossfader]\ndrive = \"x\"\nlaww = \"auto\"\n").unwrap();
    let err = text(&animaudio(&["validate", typo.to_str().unwrap()]).stderr);
    assert!(err.contains("typo.toml:6") && err.contains("laww"), "{err}");

    // Clips that are missing or corrupt are found by validate, naming the layer.
    std::fs::write(dir.path("junk.wav"), b"this is not a wav file").unwrap();
    let clips = dir.path("clips.toml");
    std::fs::write(
        &clips,
        "algorithm = \"crossfader\"\nbank = \".\"\n[parameters.x]\nmin = 0.0\nmax = 1.0\ndefault = 0.0\n[crossfader]\ndrive = \"x\"\npitch_follow = false\n\
         [[crossfader.layer]]\nclip = \"junk\"\nkey = 0.0\n[[crossfader.layer]]\nclip = \"gone\"\nkey = 1.0\n",
    )
    .unwrap();
    let err = text(&animaudio(&["validate", clips.to_str().unwrap()]).stderr);
    assert!(
        err.contains("clips.toml:11: crossfader.layer[0].clip") && err.contains("junk.wav"),
        "{err}"
    );
    assert!(
        err.contains("clips.toml:14: crossfader.layer[1].clip") && err.contains("gone.wav"),
        "{err}"
    );
}

#[test]
fn inspect_describes_wavs_and_behaviours() {
    let o = animaudio(&["inspect", "samples/car_engine/engine_on_3000.wav"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    for want in [
        "Int 16-bit",
        "channels     1",
        "48000 Hz",
        "46080 frames",
        "peak",
        "RMS",
    ] {
        assert!(s.contains(want), "missing {want:?} in {s}");
    }
    let o = animaudio(&["inspect", ENGINE]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    for want in [
        "rpm",
        "load",
        "set on",
        "set off",
        "engine_on_7000",
        "samples/car_engine/engine_off_1000.wav",
        "measured ρ",
    ] {
        assert!(s.contains(want), "missing {want:?} in {s}");
    }
    let o = animaudio(&["inspect", "samples/nothing.wav"]);
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("nothing.wav"));
}

mod atomic;
mod author;
mod play;

/// Output piped into a reader that stops early (`animaudio schema scene | head`):
/// the process ends as a Unix filter does, killed by SIGPIPE or done, with nothing on
/// stderr. It used to panic ("failed printing to stdout: Broken pipe", exit 101).
#[cfg(unix)]
#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::{Command, Stdio};
    for args in [
        &["schema", "scene"][..],
        &["inspect", "behaviors/car_engine.toml"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_animaudio"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The reader is gone before the first byte is written.
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = text(&o.stderr);
        assert!(err.is_empty(), "{args:?}: {err}");
        assert!(
            // 13: SIGPIPE on Linux and the BSDs.
            o.status.signal() == Some(13) || o.status.success(),
            "{args:?}: {:?}",
            o.status
        );
    }
}
