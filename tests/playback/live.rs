//! The live tests (feature `playback`); see `main.rs`.

use super::{fixtures, util};

use std::time::{Duration, Instant};

use animaudio::engine::{Engine, EngineSettings};
use animaudio::playback::{Output, OutputSettings};
use animaudio::{render_offline, Program, Quality, RenderOptions};

/// The tests set process-wide environment variables (ALSA reads them): one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

const ASOUNDRC: &str = r#"pcm.!default {
    type file
    slave.pcm "null"
    file { @func getenv vars [ CPAL_CAPTURE ] default "cpal-capture.raw" }
    format "raw"
}
"#;

/// Play `program` for `seconds` through the engine and cpal, with the scenario's
/// automation and triggers sent ahead, timestamped; return the capture.
fn play(program: &Program, seconds: f64, seed: u64, capture: &std::path::Path) -> Vec<f32> {
    let rate = program.options().sample_rate;
    let total = (seconds * rate).round() as u64;
    // The output limiter off: its lookahead delay would shift the capture against
    // the offline render this test compares with sample for sample.
    let (mut engine, renderer) = Engine::new(EngineSettings {
        max_instances: 4,
        max_voices: 4,
        command_capacity: 1 << 15,
        limiter: animaudio::LimiterSettings {
            enabled: false,
            ..animaudio::LimiterSettings::default()
        },
        ..EngineSettings::default()
    });
    // Every command up front, in time order: they carry their frames.
    let fixtures::Started {
        handle: h,
        params: autos,
        triggers: trig,
    } = fixtures::start(&mut engine, program, seconds, seed);
    let mut next = 0;
    for frame in (0..total).step_by(64) {
        while next < trig.len() && trig[next].0 < frame {
            let (at, id, i) = trig[next];
            engine.trigger_at(h, id, at, i).unwrap();
            next += 1;
        }
        for (p, a) in &autos {
            let v = a.value_at(frame as f64 / rate, seconds);
            engine.set_param_at(h, *p, v, 0.0, frame).unwrap();
        }
    }
    for &(at, id, i) in &trig[next..] {
        engine.trigger_at(h, id, at, i).unwrap();
    }

    std::env::set_var("CPAL_CAPTURE", capture);
    let output = Output::start(
        renderer,
        OutputSettings {
            buffer_frames: None,
            max_frames: Some(total),
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        output.describe().contains("2 channels"),
        "{}",
        output.describe()
    );
    let until = Instant::now() + Duration::from_secs(60);
    while !output.is_done() {
        assert!(
            Instant::now() < until,
            "the stream did not play {total} frames"
        );
        assert!(output.error().is_none(), "{:?}", output.error());
        std::thread::sleep(Duration::from_millis(2));
    }
    // The null sink is not paced: stop at once, or the capture grows without bound.
    drop(output);
    let bytes = std::fs::read(capture).expect("the capture");
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

#[test]
fn what_cpal_played_is_the_offline_render() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = util::TempDir::new("playback");
    std::fs::create_dir_all(dir.path("alsa")).unwrap();
    std::fs::write(dir.path("alsa/asoundrc"), ASOUNDRC).unwrap();
    std::env::set_var("XDG_CONFIG_HOME", &dir.0);
    for (name, program) in fixtures::programs(&dir, Quality::Game) {
        if name != "crossfader" && name != "cycle" {
            continue;
        }
        let (automation, triggers) = fixtures::scenario(name);
        let seconds = 1.5;
        let want = render_offline(
            &program,
            &RenderOptions {
                seconds,
                seed: 11,
                automation,
                triggers,
            },
            &mut |_, _| {},
        )
        .unwrap();
        let got = play(&program, seconds, 11, &dir.path(&format!("{name}.raw")));
        assert!(
            got.len() >= want.len(),
            "{name}: captured {} samples, want {}",
            got.len(),
            want.len()
        );
        let first = got[..want.len()]
            .iter()
            .zip(&want)
            .position(|(a, b)| a.to_bits() != b.to_bits());
        assert_eq!(
            first, None,
            "{name}: the capture differs from the offline render"
        );
        assert!(util::rms(&want) > 1e-3, "{name}: silent");
        assert!(
            got[want.len()..].iter().all(|&s| s == 0.0),
            "{name}: silence after the last frame"
        );
    }
}

#[test]
fn animaudio_play_takes_typed_commands_and_plays_them() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = util::TempDir::new("play-cli");
    std::fs::create_dir_all(dir.path("alsa")).unwrap();
    std::fs::write(dir.path("alsa/asoundrc"), ASOUNDRC).unwrap();
    let capture = dir.path("play.raw");
    let root = env!("CARGO_MANIFEST_DIR");
    let car = format!("{root}/behaviors/car_engine.toml");
    let mut child =
        super::animaudio_command(&["play", &car, "--param", "rpm=1500"], &dir.0, &capture)
            .spawn()
            .expect("run animaudio play");
    {
        use std::io::Write;
        let stdin = child.stdin.as_mut().unwrap();
        stdin
            .write_all(b"rpm 4000\nload 0 0.5\nnope 1\ngain -6\nshow\nquit\n")
            .unwrap();
    }
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("load=1 rpm=1500"), "{stdout}");
    assert!(stdout.contains("load=1 rpm=4000"), "{stdout}");
    assert!(
        stdout.contains("load=0 rpm=4000 | gain -6.0 dB"),
        "{stdout}"
    );
    assert!(stderr.contains("no parameter named \"nope\""), "{stderr}");
    let played = std::fs::metadata(&capture).map_or(0, |m| m.len());
    assert!(played > 0, "nothing was played");
}

#[test]
fn animaudio_play_reloads_the_behaviour_when_it_changes() {
    use std::io::{BufRead, Write};
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = util::TempDir::new("play-reload");
    std::fs::create_dir_all(dir.path("alsa")).unwrap();
    std::fs::write(dir.path("alsa/asoundrc"), ASOUNDRC).unwrap();
    // A one-layer sine crossfader: cheap to render, quick to recompile.
    util::write_mono(
        &dir.path("tone.wav"),
        &util::sine_loop(4800, 100, 0.5),
        48_000,
    );
    let behaviour = dir.path("tone.toml");
    let text = |gain: &str| {
        format!(
            "algorithm = \"crossfader\"\nbank = \".\"\n[parameters.rpm]\nmin = 500.0\nmax = 2000.0\n\
             default = 1000.0\n[crossfader]\ndrive = \"rpm\"\ngain_db = {gain}\n[[crossfader.layer]]\n\
             clip = \"tone\"\nkey = 1000.0\n"
        )
    };
    std::fs::write(&behaviour, text("0.0")).unwrap();
    let args = ["play", behaviour.to_str().unwrap(), "--buffer", "4096"];
    let mut child = super::animaudio_command(&args, &dir.0, dir.path("play.raw"))
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("run animaudio play");
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send(line);
        }
    });
    let mut seen = String::new();
    let mut wait_for = |what: &str| {
        let until = Instant::now() + Duration::from_secs(30);
        while !seen.contains(what) {
            let left = until.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left) {
                Ok(l) => seen += &(l + "\n"),
                Err(_) => panic!("no {what:?} in:\n{seen}"),
            }
        }
    };
    let touch = |secs: u64| {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(&behaviour)
            .unwrap();
        f.set_modified(std::time::SystemTime::now() + Duration::from_secs(secs))
            .unwrap();
    };
    wait_for("playing");
    std::fs::write(&behaviour, text("-6.0")).unwrap();
    touch(10);
    wait_for("reloaded");
    std::fs::write(
        &behaviour,
        text("-6.0").replace("drive = \"rpm\"", "drive = \"rmp\""),
    )
    .unwrap();
    touch(20);
    wait_for("the old version plays on");
    assert!(seen.contains("did you mean `rpm`?"), "{seen}");
    child.stdin.as_mut().unwrap().write_all(b"quit\n").unwrap();
    let status = child.wait().unwrap();
    assert!(status.success(), "{seen}");
}
