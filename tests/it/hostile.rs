//! Hostile input (issue 16): no panic, hang or memory bomb from any file or flag.
//! One regression test per defect found, named after what it guards; the saved
//! fuzz reproducers are run by `fuzz.rs`.

use std::path::Path;
use std::time::Instant;

use animaudio::clip::{read_wav, WavError};
use animaudio::sink::{SampleFormat, WavFile};
use animaudio::synth::Patch;
use animaudio::{Behavior, CompileOptions, Program, Sink};

use crate::util::{self, TempDir};

fn errors(source: &str, dir: &TempDir) -> String {
    let path = dir.path("b.toml");
    match Behavior::parse(source, &path) {
        Ok(b) => match Program::compile(&b, &CompileOptions::default()) {
            Ok(_) => String::new(),
            Err(e) => e.to_string(),
        },
        Err(e) => e.to_string(),
    }
}

fn click(dir: &TempDir, name: &str) {
    util::write_click(&dir.path(&format!("{name}.wav")), 0.5, 48_000);
}

const AXIS: &str = r#"
algorithm = "crossfader"
bank = "."
[parameters.rpm]
min = 500.0
max = 8000.0
default = 1000.0
[parameters.load]
min = 0.0
max = 1.0
default = 0.0
[crossfader]
drive = "rpm"
[crossfader.second_axis]
parameter = "load"
sets = { off = 0.0, on = 1.0 }
[[crossfader.layer]]
clip = "a"
key = 1000.0
set = "on"
"#;

#[test]
fn a_second_axis_set_without_layers_is_refused() {
    let dir = TempDir::new("hostile-axis");
    click(&dir, "a");
    let e = errors(AXIS, &dir);
    assert!(
        e.contains("crossfader.second_axis.sets.off") && e.contains("has no layers"),
        "{e}"
    );
}

fn flow(rate_curve: &str) -> String {
    format!(
        r#"
algorithm = "flow"
bank = "."
[parameters.x]
min = 0.0
max = 1.0
default = 0.5
[flow]
rate = {{ parameter = "x", curve = {rate_curve} }}
pool = {{ clips = ["a"] }}
"#
    )
}

#[test]
fn curves_that_would_overflow_are_refused() {
    let dir = TempDir::new("hostile-curve");
    click(&dir, "a");
    for to in ["[1e-320, 6.0]", "[1e-300, 6.0]", "[1.0, 1e300]"] {
        let e = errors(
            &flow(&format!(
                "{{ shape = \"exponential\", from = [0.0, 1.0], to = {to} }}"
            )),
            &dir,
        );
        assert!(
            e.contains("flow.rate.curve") && e.contains("outside the curve range"),
            "{to}: {e}"
        );
    }
    let burst = r#"
algorithm = "burst"
bank = "."
[burst]
trigger = "hit"
count = { shape = "exponential", from = [0.0, 1.0], to = [1e-320, 6.0] }
duration_ms = { from = [0.0, 1.0], to = [5.0, 40.0] }
pool = { clips = ["a"] }
"#;
    let e = errors(burst, &dir);
    assert!(e.contains("burst.count"), "{e}");
}

#[test]
fn the_flow_arrival_loop_ends_at_the_highest_valid_rate() {
    let dir = TempDir::new("hostile-rate");
    click(&dir, "a");
    let src = flow("{ shape = \"exponential\", from = [0.0, 1.0], to = [1e-12, 10000.0] }");
    let program = util::compile(
        &dir,
        "f",
        &src,
        &CompileOptions {
            sample_rate: 8_000.0,
            ..CompileOptions::default()
        },
    );
    let mut inst = program.instance(1);
    let x = program.param_id("x").unwrap();
    inst.jump_param(x, 1.0).unwrap();
    let mut out = vec![0.0; 2 * 8000];
    inst.process(&mut out);
    assert!(out.iter().all(|s| s.is_finite()));
}

fn pool_of(n: usize, choice: &str) -> String {
    let clips: Vec<String> = (0..n)
        .map(|i| format!("{{ clip = \"a\", weight = {}.0 }}", 1 + i % 7))
        .collect();
    format!(
        r#"
algorithm = "flow"
bank = "."
[flow]
rate = 2000.0
pool = {{ choice = "{choice}", clips = [{}] }}
"#,
        clips.join(", ")
    )
}

#[test]
fn large_pools_compile_in_linear_time_and_oversized_ones_are_refused() {
    let dir = TempDir::new("hostile-pool");
    click(&dir, "a");
    let t = Instant::now();
    let program = util::compile(
        &dir,
        "p",
        &pool_of(1024, "no-repeat"),
        &CompileOptions::default(),
    );
    let mut inst = program.instance(3);
    let mut out = vec![0.0; 2 * 48_000];
    inst.process(&mut out);
    // The old table took about half a second for 1000 clips in a release build
    // and much more in a debug one; the factored one is linear.
    assert!(t.elapsed().as_secs_f64() < 20.0);
    let e = errors(&pool_of(1025, "shuffle"), &dir);
    assert!(
        e.contains("flow.pool.clips") && e.contains("at most 1024"),
        "{e}"
    );
}

#[test]
fn a_pool_with_too_many_scale_entries_is_refused() {
    let dir = TempDir::new("hostile-scale");
    click(&dir, "a");
    let scale = |n: usize| {
        let entries: Vec<String> = (0..n)
            .map(|_| {
                "[[flow.pool.scale]]\ntarget = \"gain\"\nparameter = \"x\"\n\
                 curve = { shape = \"linear\", from = [0.0, 1.0], to = [0.0, -6.0] }\n"
                    .to_owned()
            })
            .collect();
        format!(
            "algorithm = \"flow\"\nbank = \".\"\n[parameters.x]\nmin = 0.0\nmax = 1.0\n\
             default = 0.0\n[flow]\nrate = 20.0\n[flow.pool]\nclips = [\"a\"]\n{}",
            entries.join("")
        )
    };
    // A negative control: the bound itself compiles.
    assert_eq!(errors(&scale(64), &dir), "");
    let e = errors(&scale(65), &dir);
    assert!(
        e.contains("flow.pool.scale") && e.contains("at most 64"),
        "{e}"
    );
}

/// A canonical 16-bit mono header declaring `rate`, with `frames` frames of silence.
fn wav_bytes(rate: u32, frames: u32) -> Vec<u8> {
    let data = frames * 2;
    let mut b = b"RIFF".to_vec();
    b.extend_from_slice(&(36 + data).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt \x10\0\0\0\x01\0\x01\0");
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&(rate * 2).to_le_bytes());
    b.extend_from_slice(&[2, 0, 16, 0]);
    b.extend_from_slice(b"data");
    b.extend_from_slice(&data.to_le_bytes());
    b.resize(b.len() + data as usize, 0);
    b
}

#[test]
fn wav_rates_outside_1_to_768_khz_are_refused() {
    for rate in [2, 999, 768_001] {
        let e = read_wav(&wav_bytes(rate, 20_000), Path::new("x.wav")).unwrap_err();
        assert!(matches!(e, WavError::Unsupported { .. }), "{rate}: {e}");
        assert!(e.to_string().contains("sample rate"), "{e}");
    }
    assert!(read_wav(&wav_bytes(1000, 10), Path::new("x.wav")).is_ok());
    assert!(read_wav(&wav_bytes(768_000, 10), Path::new("x.wav")).is_ok());
}

#[test]
fn a_clip_too_long_once_converted_is_refused_before_it_is_allocated() {
    let dir = TempDir::new("hostile-long");
    // 1 kHz, 600,000 frames: 28.8 M at 48 kHz is fine, at 384 kHz (230 M) not.
    std::fs::write(dir.path("a.wav"), wav_bytes(1000, 600_000)).unwrap();
    let src = r#"
algorithm = "burst"
bank = "."
[burst]
trigger = "hit"
count = { from = [0.0, 1.0], to = [1.0, 2.0] }
duration_ms = { from = [0.0, 1.0], to = [5.0, 40.0] }
pool = { clips = ["a"] }
"#;
    let path = dir.path("b.toml");
    let b = Behavior::parse(src, &path).unwrap();
    let e = Program::compile(
        &b,
        &CompileOptions {
            sample_rate: 384_000.0,
            ..CompileOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("burst.pool.clips[0]") && e.contains("too long"),
        "{e}"
    );
}

#[cfg(unix)]
#[test]
fn clips_that_are_devices_or_fifos_are_refused() {
    let dir = TempDir::new("hostile-dev");
    std::os::unix::fs::symlink("/dev/zero", dir.path("a.wav")).unwrap();
    let fifo = dir.path("b.wav");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    for (name, present) in [("a", true), ("b", made.is_ok_and(|s| s.success()))] {
        if !present {
            continue;
        }
        let e = animaudio::Bank::new(&dir.0).load(name).unwrap_err();
        assert!(matches!(e, WavError::NotAFile { .. }), "{name}: {e}");
    }
}

/// What `f` returns, or a failure if it has not returned in 30 s (a read that
/// blocks on a FIFO would otherwise hang the whole test run).
fn within_30_s<T: Send + 'static>(what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || tx.send(f()));
    rx.recv_timeout(std::time::Duration::from_secs(30))
        .unwrap_or_else(|_| panic!("{what}: still reading after 30 s"))
}

/// Every text input (behaviour, patch, scene, platform profile) and a bundle, given
/// as a device or a FIFO, is refused at once, naming the file: a scene's
/// `behaviour = "/dev/zero"` was read until memory ran out, a FIFO blocked forever.
/// A text file past the 16 MiB limit is refused too.
#[cfg(unix)]
#[test]
fn inputs_that_are_devices_or_fifos_or_huge_are_refused_at_once() {
    use animaudio::bundle::Bundle;
    use animaudio::platform::Platform;
    use animaudio::scene::Scene;
    let dir = TempDir::new("hostile-inputs");
    let fifo = dir.path("fifo.toml");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let huge = dir.path("huge.toml");
    std::fs::write(&huge, "# padding\n".repeat(1_700_000)).unwrap();
    let scene = dir.path("scene.toml");
    std::fs::write(
        &scene,
        "[[emitter]]\nname = \"z\"\nbehaviour = \"/dev/zero\"\nposition = [0.0, 0.0, 0.0]\n",
    )
    .unwrap();
    for path in [Path::new("/dev/zero"), &fifo, &huge] {
        let shown = path.display().to_string();
        let says = if path == huge {
            "larger than the 16 MiB"
        } else {
            "not a regular file"
        };
        let p = path.to_owned();
        let errors: Vec<String> = within_30_s(&shown, move || {
            vec![
                Behavior::load(&p).unwrap_err().to_string(),
                Patch::load(&p).unwrap_err().to_string(),
                Scene::load(&p).unwrap_err().to_string(),
                Platform::load(&p).unwrap_err().to_string(),
                Bundle::open(&p).map(drop).unwrap_err().to_string(),
            ]
        });
        for (kind, e) in ["behaviour", "patch", "scene", "platform", "bundle"]
            .iter()
            .zip(&errors)
        {
            assert!(e.contains(&shown), "{kind} {shown}: names the file: {e}");
            // A bundle over 16 MiB is fine in itself: this one is not a bundle.
            if !(path == huge && *kind == "bundle") {
                assert!(e.contains(says), "{kind} {shown}: {e}");
            }
        }
    }
    // The scene itself is fine; the behaviour it names is the device.
    let e = within_30_s("scene", move || {
        let s = Scene::load(&scene).unwrap();
        s.compile(&CompileOptions::default())
            .map(drop)
            .unwrap_err()
            .to_string()
    });
    assert!(
        e.contains("/dev/zero") && e.contains("not a regular file"),
        "{e}"
    );
}

#[test]
fn synth_variations_are_range_checked() {
    let out = TempDir::new("hostile-var");
    let o = out.path("x.wav");
    let r = util::animaudio(&[
        "synth",
        "samples/synth/pluck.toml",
        "-o",
        o.to_str().unwrap(),
        "--variations",
        "1000000",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success());
    assert!(
        err.contains("variations") && err.contains("1..=999"),
        "{err}"
    );
    assert!(std::fs::read_dir(&out.0).unwrap().next().is_none());
}

#[test]
fn a_patch_take_longer_than_the_frame_limit_is_refused() {
    let src = std::fs::read_to_string("samples/synth/pluck.toml").unwrap();
    let src = format!("{}\n", src)
        .replace("\nseconds =", "\n#seconds =")
        .replace("\nsample_rate =", "\n#sample_rate =")
        .replacen("\n[", "\nseconds = 600.0\nsample_rate = 384000\n\n[", 1);
    let e = Patch::parse(&src, Path::new("p.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("seconds") && e.contains("frames a take"), "{e}");
}

#[test]
fn crossfader_layer_counts_are_bounded_and_refused_fast() {
    let dir = TempDir::new("hostile-layers");
    let mut src = String::from(
        "algorithm = \"crossfader\"\nbank = \".\"\n[parameters.rpm]\nmin = 1.0\nmax = 9.0\ndefault = 1.0\n[crossfader]\ndrive = \"rpm\"\n",
    );
    for i in 0..20_000 {
        src += &format!("[[crossfader.layer]]\nclip = \"a\"\nkey = {}.0\n", i + 1);
    }
    let t = Instant::now();
    let e = errors(&src, &dir);
    assert!(
        e.contains("crossfader.layer") && e.contains("at most 256"),
        "{e}"
    );
    assert!(t.elapsed().as_secs_f64() < 30.0);
}

#[test]
fn float_samples_far_beyond_full_scale_are_refused() {
    let dir = TempDir::new("hostile-float");
    util::write_mono(&dir.path("a.wav"), &[0.5, 1e30, 0.0], 48_000);
    let e = animaudio::Bank::new(&dir.0)
        .load("a")
        .unwrap_err()
        .to_string();
    assert!(e.contains("beyond ±16"), "{e}");
    // Headroom within +24 dBFS loads.
    util::write_mono(&dir.path("b.wav"), &[0.5, 8.0, 0.0], 48_000);
    assert!(animaudio::Bank::new(&dir.0).load("b").is_ok());
}

#[test]
fn ranges_with_extra_elements_are_refused() {
    let dir = TempDir::new("hostile-range");
    click(&dir, "a");
    for pool in [
        r#"{ clips = ["a"], pan = [-0.2, -0.05, 99.0, "junk"] }"#,
        r#"{ clips = ["a"], pan = [-0.2, -0.05, 99.0] }"#,
        r#"{ clips = ["a"], gain_db = [-1.0] }"#,
    ] {
        let e = errors(
            &format!("algorithm = \"flow\"\nbank = \".\"\n[flow]\nrate = 1.0\npool = {pool}\n"),
            &dir,
        );
        assert!(e.contains("flow.pool"), "{pool}: {e}");
    }
    // (Inside the untagged `rate`, serde reports only that no form matched.)
    let e = errors(&flow("{ from = [0.0, 1.0, 2.0], to = [1.0, 2.0] }"), &dir);
    assert!(e.contains("flow.rate"), "{e}");
    let e = errors(
        "algorithm = \"burst\"\nbank = \".\"\n[burst]\ntrigger = \"t\"\ncount = { from = [0.0, 1.0, 5.0], to = [1.0, 2.0] }\nduration_ms = { from = [0.0, 1.0], to = [5.0, 40.0] }\npool = { clips = [\"a\"] }\n",
        &dir,
    );
    assert!(
        e.contains("burst.count") && e.contains("exactly two"),
        "{e}"
    );
}

#[test]
fn clip_names_are_confined_to_the_bank_unless_the_behaviour_opts_out() {
    let dir = TempDir::new("hostile-bank");
    std::fs::create_dir_all(dir.path("bank")).unwrap();
    click(&dir, "outside");
    let src = |name: &str, opt: bool| {
        format!(
            "algorithm = \"flow\"\nbank = \"bank\"\n{}[flow]\nrate = 1.0\npool = {{ clips = [{name:?}] }}\n",
            if opt { "clips_outside_bank = true\n" } else { "" }
        )
    };
    let abs = dir.path("outside").display().to_string();
    for name in ["../outside", abs.as_str(), "../../etc/passwd"] {
        let e = errors(&src(name, false), &dir);
        assert!(e.contains("outside the bank"), "{name}: {e}");
    }
    assert_eq!(errors(&src("../outside", true), &dir), "");
}

#[test]
fn a_roll_without_peak_db_warns_of_clipping() {
    let dir = TempDir::new("hostile-roll");
    let src = std::fs::read_to_string("samples/synth/roll.toml")
        .unwrap()
        .replace("peak_db = -3.0", "")
        .replace("variations = 2", "variations = 1")
        .replace("seconds = 1.5", "seconds = 0.3");
    let patch = dir.path("roll.toml");
    std::fs::write(&patch, src).unwrap();
    let o = dir.path("r.wav");
    let r = util::animaudio(&["synth", patch.to_str().unwrap(), "-o", o.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("warning") && err.contains("clipped"), "{err}");
}

#[test]
fn duplicate_rpms_are_refused() {
    let src = std::fs::read_to_string("samples/synth/car_engine.toml")
        .unwrap()
        .replace(
            "rpms = [1000, 2000, 3000, 4000, 5000, 6000, 7000]",
            "rpms = [1000, 1000]",
        );
    let e = Patch::parse(&src, Path::new("e.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("rpms[1]") && e.contains("repeats"), "{e}");
}

#[test]
fn renders_shorter_than_one_frame_are_refused_and_leave_the_target() {
    let dir = TempDir::new("hostile-short");
    let o = dir.path("x.wav");
    std::fs::write(&o, b"keep").unwrap();
    let r = util::animaudio(&[
        "render",
        "behaviors/rain.toml",
        "-o",
        o.to_str().unwrap(),
        "--seconds",
        "1e-9",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("one frame"), "{err}");
    assert_eq!(std::fs::read(&o).unwrap(), b"keep");
}

#[test]
fn a_non_finite_sample_reaching_the_wav_sink_is_an_error() {
    let dir = TempDir::new("hostile-nan");
    let o = dir.path("x.wav");
    let mut sink = WavFile::create(&o, 2, 48_000, SampleFormat::Pcm16).unwrap();
    let e = sink.write(&[0.0, f32::NAN]).unwrap_err().to_string();
    assert!(e.contains("non-finite") && e.contains("x.wav"), "{e}");
    drop(sink);
    assert!(!o.exists());
}

#[test]
fn io_errors_name_the_output_once() {
    let r = util::animaudio(&[
        "render",
        "behaviors/rain.toml",
        "-o",
        "/nonexistent-dir/x.wav",
        "--seconds",
        "0.1",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("/nonexistent-dir/x.wav"), "{err}");
    assert!(!err.contains(".tmp"), "{err}");
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}

#[test]
fn an_output_naming_a_directory_is_refused_clearly() {
    let dir = TempDir::new("hostile-dir");
    for o in [format!("{}/", dir.0.display()), dir.0.display().to_string()] {
        let r = util::animaudio(&[
            "render",
            "behaviors/rain.toml",
            "-o",
            &o,
            "--seconds",
            "0.1",
        ]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains("directory") && !err.contains("Not a directory"),
            "{err}"
        );
    }
}

#[test]
fn negative_seconds_get_the_real_message() {
    let r = util::animaudio(&[
        "render",
        "behaviors/rain.toml",
        "-o",
        "/tmp/x.wav",
        "--seconds",
        "-1",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("--seconds -1") && err.contains("positive"),
        "{err}"
    );
}

#[test]
fn one_bad_field_is_reported_once_not_under_every_varied_key() {
    let src = std::fs::read_to_string("samples/synth/gun_tail.toml")
        .unwrap()
        .replace("echoes = 5", "echoes = 1e9");
    let e = Patch::parse(&src, Path::new("g.toml")).unwrap_err();
    let d = e.diagnostics();
    assert_eq!(d.len(), 1, "{d:#?}");
    assert!(d[0].field.ends_with("echoes"), "{d:#?}");
}

#[test]
fn temporaries_left_by_a_killed_render_are_removed_by_the_next() {
    let dir = TempDir::new("hostile-tmp");
    let o = dir.path("out.wav");
    // A PID no process has (above the kernel's pid_max).
    let stale = dir.path(".out.wav.tmp4999999");
    std::fs::write(&stale, vec![0u8; 1000]).unwrap();
    let mut sink = WavFile::create(&o, 2, 48_000, SampleFormat::Pcm16).unwrap();
    sink.write(&[0.0; 64]).unwrap();
    sink.finish().unwrap();
    if Path::new("/proc/self").exists() {
        assert!(!stale.exists());
    }
    assert!(o.exists());
}

#[cfg(unix)]
#[test]
fn non_regular_targets_are_refused_not_replaced() {
    let dir = TempDir::new("hostile-target");
    std::fs::write(dir.path("real.wav"), b"keep").unwrap();
    let link = dir.path("link.wav");
    std::os::unix::fs::symlink(dir.path("real.wav"), &link).unwrap();
    let fifo = dir.path("fifo.wav");
    let fifo_made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    let mut targets = vec![link.clone(), "/dev/null".into()];
    if fifo_made {
        targets.push(fifo.clone());
    }
    for t in &targets {
        let e = WavFile::create(t, 2, 48_000, SampleFormat::Pcm16).unwrap_err();
        assert!(e.to_string().contains("refusing"), "{}: {e}", t.display());
    }
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read(dir.path("real.wav")).unwrap(), b"keep");
}
