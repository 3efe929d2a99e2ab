//! The CLI's promise about files (ARCHITECTURE.md, "Writes are atomic"): a render
//! that fails while writing leaves an existing target byte-identical and no
//! temporary file beside it, and a failed render never deletes what it did not
//! create.
//!
//! The write failure is real, not simulated: the render runs under a file-size
//! limit (`ulimit -f`, RLIMIT_FSIZE) with SIGXFSZ ignored, so the kernel refuses
//! the write that crosses the limit with EFBIG, as a full disk would refuse one
//! with ENOSPC. A sink that wrote in place instead of through a temporary file
//! would have truncated the target by then, and its cleanup would delete it.

use std::path::Path;
use std::process::{Command, Output};

use crate::util::TempDir;

const ENGINE: &str = "behaviors/car_engine.toml";

/// What the user had at the target before the render: not a WAV, so that no
/// render could ever produce it by accident.
const PRECIOUS: &[u8] = b"the user's own file, not to be touched by a failed render\n";

/// `animaudio render` with every file write limited to `limit_kib` KiB. `sh`'s
/// `trap '' XFSZ` makes the signal ignored, which `exec` keeps, so the over-limit
/// write returns EFBIG instead of killing the process.
fn render_limited(out: &Path, seconds: &str, limit_kib: u32) -> Output {
    // dash counts `ulimit -f` in 512-byte blocks, bash in 1024-byte ones: the
    // limit is `limit_kib` KiB under dash and twice that under bash, both far
    // below the renders that must fail and above those that must fit.
    let script = format!(
        "trap '' XFSZ; ulimit -f {} && exec \"$0\" \"$@\"",
        limit_kib * 2
    );
    Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_animaudio"))
        .args([
            "render",
            ENGINE,
            "-o",
            out.to_str().unwrap(),
            "--seconds",
            seconds,
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run sh")
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_write_failure_leaves_the_existing_target_byte_identical_and_no_temporary() {
    let dir = TempDir::new("cli-atomic");
    let out = dir.path("keep.wav");
    std::fs::write(&out, PRECIOUS).unwrap();
    // 2 s of 48 kHz stereo 16-bit is 384 000 bytes; the limit stops it at 64 KiB
    // at the latest, long after the temporary file was created.
    let r = render_limited(&out, "2", 64);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success(), "a failed write must fail the render");
    assert_eq!(
        r.status.code(),
        Some(1),
        "an error exit, not a signal: {err}"
    );
    assert!(
        err.contains("keep.wav"),
        "the message names the target: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !err.contains(".tmp"),
        "errors name the target, not the temporary: {err}"
    );
    assert_eq!(
        std::fs::read(&out).expect("the target still exists"),
        PRECIOUS,
        "the existing target is byte-identical"
    );
    assert_eq!(
        names(&dir.0),
        ["keep.wav"],
        "no temporary file left beside it"
    );
}

#[test]
fn the_same_limited_render_succeeds_when_it_fits() {
    // The negative control of the test above: the limit itself does not break a
    // render that stays under it (0.05 s is 9.6 kB), so the failure above is the
    // write crossing it, and the target is then replaced.
    let dir = TempDir::new("cli-atomic-fits");
    let out = dir.path("keep.wav");
    std::fs::write(&out, PRECIOUS).unwrap();
    let r = render_limited(&out, "0.05", 64);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let wav = hound::WavReader::open(&out).expect("the target is now the render");
    assert_eq!(wav.duration(), 2400);
    assert_eq!(names(&dir.0), ["keep.wav"]);
}

#[test]
fn a_failed_render_deletes_nothing_it_did_not_create() {
    let dir = TempDir::new("cli-atomic-neighbours");
    let out = dir.path("keep.wav");
    std::fs::write(&out, PRECIOUS).unwrap();
    // Files that look like this render's own temporaries but belong to a process
    // that is still running (this test's): a failed render must not remove them,
    // nor the other files of the directory.
    // Pid 1 (init) always runs, so `.keep.wav.tmp1` is some live process's.
    let alive = format!(".keep.wav.tmp{}", std::process::id());
    let neighbours = [
        alive.as_str(),
        ".keep.wav.tmp1",
        "other.wav",
        ".other.wav.tmp1",
    ];
    for n in neighbours {
        std::fs::write(dir.path(n), n.as_bytes()).unwrap();
    }
    // Named like the temporary of a process that is gone, but not a regular file:
    // a link to the user's file and a directory are not ours to remove.
    std::os::unix::fs::symlink(&out, dir.path(".keep.wav.tmp4999999")).unwrap();
    std::fs::create_dir(dir.path(".keep.wav.tmp4999998")).unwrap();
    let mut before = names(&dir.0);
    before.sort();

    // Fails before writing (a behaviour that does not exist) and while writing.
    let bad = crate::util::animaudio(&[
        "render",
        "behaviors/no_such_behaviour.toml",
        "-o",
        out.to_str().unwrap(),
        "--seconds",
        "0.1",
    ]);
    assert!(!bad.status.success());
    let limited = render_limited(&out, "2", 64);
    assert!(!limited.status.success());

    assert_eq!(
        names(&dir.0),
        before,
        "every file is still there, no new one"
    );
    assert_eq!(std::fs::read(&out).unwrap(), PRECIOUS);
    for n in neighbours {
        assert_eq!(std::fs::read(dir.path(n)).unwrap(), n.as_bytes(), "{n}");
    }
}

#[test]
fn a_relative_target_clears_the_temporaries_a_killed_render_left() {
    // `-o keep.wav` in the working directory: the directory to clean is `.`, not
    // an empty path. A temporary of a process that no longer runs (pid 4999999 is
    // above Linux's pid_max, so it cannot) is removed; the render lands.
    let dir = TempDir::new("cli-atomic-relative");
    let stale = dir.path(".keep.wav.tmp4999999");
    std::fs::write(&stale, vec![0u8; 1000]).unwrap();
    let behaviour = Path::new(env!("CARGO_MANIFEST_DIR")).join(ENGINE);
    let r = Command::new(env!("CARGO_BIN_EXE_animaudio"))
        .args([
            "render",
            behaviour.to_str().unwrap(),
            "-o",
            "keep.wav",
            "--seconds",
            "0.05",
        ])
        .current_dir(&dir.0)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(names(&dir.0), ["keep.wav"], "the stale temporary is gone");
}

#[test]
fn a_target_that_is_not_a_file_is_refused_saying_what_it_is() {
    let dir = TempDir::new("cli-atomic-refused");
    std::fs::write(dir.path("real.wav"), PRECIOUS).unwrap();
    std::os::unix::fs::symlink(dir.path("real.wav"), dir.path("link.wav")).unwrap();
    let render = |out: &Path| {
        let r = crate::util::animaudio(&[
            "render",
            ENGINE,
            "-o",
            out.to_str().unwrap(),
            "--seconds",
            "0.05",
        ]);
        assert!(!r.status.success(), "{} must be refused", out.display());
        String::from_utf8_lossy(&r.stderr).into_owned()
    };
    // A folder that does not exist yet, named with a trailing slash: refused before
    // anything is created (not a temporary beside it, not a folder).
    let folder = format!("{}/", dir.path("new").display());
    let err = render(Path::new(&folder));
    assert!(err.contains("names a directory, not a file"), "{err}");
    // An empty name too (the CLI refuses it as a missing value; the library must
    // not make a temporary for it in the working directory).
    let err = animaudio::sink::WavFile::create(
        Path::new(""),
        2,
        48_000,
        animaudio::sink::SampleFormat::Pcm16,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("names a directory, not a file"), "{err}");
    // A symbolic link is refused as one, and neither it nor its target changes.
    let err = render(&dir.path("link.wav"));
    assert!(err.contains("symbolic link"), "{err}");
    assert!(std::fs::symlink_metadata(dir.path("link.wav"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read(dir.path("real.wav")).unwrap(), PRECIOUS);
    assert_eq!(names(&dir.0), ["link.wav", "real.wav"], "nothing created");
}

#[test]
fn write_wav_replaces_the_target_with_exactly_the_samples_given() {
    let dir = TempDir::new("sink-write-wav");
    let out = dir.path("keep.wav");
    std::fs::write(&out, PRECIOUS).unwrap();
    let samples: Vec<f32> = (0..960).map(|i| (i as f32 * 0.01).sin() * 0.5).collect();
    animaudio::sink::write_wav(
        &out,
        &samples,
        2,
        48_000,
        animaudio::sink::SampleFormat::Float32,
    )
    .unwrap();
    let mut r = hound::WavReader::open(&out).expect("a WAV now");
    assert_eq!((r.spec().channels, r.spec().sample_rate), (2, 48_000));
    let back: Vec<f32> = r.samples::<f32>().map(Result::unwrap).collect();
    assert_eq!(back, samples, "float samples come back bit for bit");
    assert_eq!(names(&dir.0), ["keep.wav"]);
}

/// `-o` naming the input itself, or another of animaudio's inputs (a TOML file, a
/// bundle), is refused before anything is written: `render rain.toml -o rain.toml`
/// replaced the behaviour with audio. The same command into a WAV path works.
#[test]
fn an_output_over_the_input_or_another_toml_is_refused() {
    let dir = TempDir::new("cli-atomic-input");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(root.join(ENGINE)).unwrap().replace(
        "bank = \"../samples/car_engine\"",
        &format!(
            "bank = {:?}",
            root.join("samples/car_engine").to_str().unwrap()
        ),
    );
    let engine = dir.path("engine.toml");
    std::fs::write(&engine, &src).unwrap();
    let other = dir.path("other.toml");
    std::fs::write(&other, PRECIOUS).unwrap();
    std::fs::create_dir(dir.path("sub")).unwrap();
    let render = |out: &Path| {
        crate::util::animaudio(&[
            "render",
            engine.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--seconds",
            "0.05",
        ])
    };
    // The input by another spelling of its path, and another TOML file.
    let roundabout = dir.path("sub/../engine.toml");
    for (out, says) in [
        (&roundabout, "the output is the input file itself"),
        (
            &other,
            "exists and is a TOML file, not audio: not overwritten",
        ),
    ] {
        let r = render(out);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{err}");
        assert!(err.contains(says), "{err}");
    }
    assert_eq!(std::fs::read_to_string(&engine).unwrap(), src);
    assert_eq!(std::fs::read(&other).unwrap(), PRECIOUS);
    // A patch rendered over itself by `synth`.
    let patch = dir.path("wood.toml");
    std::fs::copy(root.join("samples/synth/step_wood.toml"), &patch).unwrap();
    let before = std::fs::read(&patch).unwrap();
    let p = patch.to_str().unwrap();
    let r = crate::util::animaudio(&["synth", p, "--variations", "1", "-o", p]);
    assert_eq!(r.status.code(), Some(1));
    assert_eq!(std::fs::read(&patch).unwrap(), before);
    // The negative control: a WAV path renders.
    let wav = dir.path("engine.wav");
    let r = render(&wav);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(hound::WavReader::open(&wav).is_ok());
    // And replaces the WAV that is there.
    assert!(render(&wav).status.success());
}
