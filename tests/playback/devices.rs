//! Devices other than the stereo float default, a failing device, and the
//! allocation guard on cpal's callback thread.
//!
//! ALSA reads its configuration once per process, so each device runs in a child
//! process of this binary with its own `XDG_CONFIG_HOME`: the parent test spawns
//! the binary again for one `child::…` test (ignored in a normal run: it only
//! means something inside its parent's environment) and asserts that it passed.
//! The devices are ALSA plugins over the `file` capture of docs/headless-audio.md:
//! `multi` with one binding is a mono device and with four a four-channel one;
//! `linear` to 16-bit makes a device that takes integers (cpal negotiates i32) and
//! writes 16-bit samples; a capture file of `/dev/full` makes every write fail
//! (ENOSPC, reported by ALSA as `snd_pcm_writei` EIO), as a device that has gone
//! does.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use super::{alloc_guard, fixtures, util};

use animaudio::engine::{Engine, EngineSettings, StartOptions};
use animaudio::playback::{Output, OutputSettings};
use animaudio::{render_offline, LimiterSettings, Program, Quality, RenderOptions};

/// The capture: ALSA's `file` plugin over `null`, raw samples to `$CPAL_CAPTURE`.
const CAPTURE: &str = r#"pcm.capture {
    type file
    slave.pcm "null"
    file { @func getenv vars [ CPAL_CAPTURE ] default "cpal-capture.raw" }
    format "raw"
}
"#;

/// The default device of each case, over [`CAPTURE`].
fn default_device(case: &str) -> String {
    let binding = |n: usize| {
        (0..n)
            .map(|c| format!("bindings.{c} {{ slave a; channel {c} }}\n"))
            .collect::<String>()
    };
    let body = match case {
        "stereo" | "full" => "pcm.!default { type plug; slave.pcm \"capture\" }\n".to_owned(),
        "mono" => format!(
            "pcm.!default {{ type multi; slaves.a {{ pcm \"capture\"; channels 1 }}\n{}}}\n",
            binding(1)
        ),
        "quad" => format!(
            "pcm.!default {{ type multi; slaves.a {{ pcm \"capture\"; channels 4 }}\n{}}}\n",
            binding(4)
        ),
        "int16" => {
            "pcm.!default { type linear; slave { pcm \"capture\"; format S16_LE } }\n".to_owned()
        }
        other => panic!("no device case {other}"),
    };
    format!("{CAPTURE}{body}")
}

/// Run `child::{case}` in a fresh process with the device of `case`.
fn in_child(case: &str) {
    let dir = util::TempDir::new(&format!("device-{case}"));
    std::fs::create_dir_all(dir.path("alsa")).unwrap();
    std::fs::write(dir.path("alsa/asoundrc"), default_device(case)).unwrap();
    let capture = if case == "full" {
        Path::new("/dev/full").to_owned()
    } else {
        dir.path("capture.raw")
    };
    let out = Command::new(std::env::current_exe().unwrap())
        .args([
            &format!("devices::child::{case}"),
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("XDG_CONFIG_HOME", &dir.0)
        .env("CPAL_CAPTURE", &capture)
        .env("ANIMAUDIO_DEVICE_CHILD", case)
        .output()
        .expect("run the child");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(out.status.success(), "{case}: {text}");
    assert!(
        text.contains("1 passed"),
        "{case}: the child ran nothing: {text}"
    );
}

#[test]
fn a_mono_device_gets_the_mix_of_both_channels() {
    in_child("mono");
}

#[test]
fn a_four_channel_device_gets_left_right_and_silence() {
    in_child("quad");
}

#[test]
fn an_integer_device_gets_the_render_to_its_resolution() {
    in_child("int16");
}

#[test]
fn a_failing_device_is_reported_not_hung_on() {
    in_child("full");
}

#[test]
fn the_callback_thread_never_allocates() {
    in_child("stereo");
}

#[test]
fn animaudio_play_ends_with_a_message_and_an_error_when_the_device_fails() {
    let dir = util::TempDir::new("device-play-full");
    std::fs::create_dir_all(dir.path("alsa")).unwrap();
    std::fs::write(dir.path("alsa/asoundrc"), default_device("full")).unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    // stdin stays open and silent: only the fault can end it.
    let car = format!("{root}/behaviors/car_engine.toml");
    let mut child = super::animaudio_command(&["play", &car], &dir.0, "/dev/full")
        .spawn()
        .expect("run animaudio play");
    let until = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > until {
            let _ = child.kill();
            panic!("play did not end on a failing device");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !status.success(),
        "a failed device must fail play: {stderr}"
    );
    assert_eq!(
        status.code(),
        Some(1),
        "an error exit, not a signal: {stderr}"
    );
    assert!(
        stderr.contains("error: the audio device failed"),
        "the message says what happened: {stderr}"
    );
    assert!(stderr.contains("I/O error"), "and why: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// `animaudio play` plays what `animaudio render` writes for the same behaviour,
/// seed, parameter value and limiter ceiling, and for the same scene and ceiling:
/// the capture holds the render, bit for bit, from where the output limiter's
/// lookahead (which `render` drops) ends. Rain at intensity 0.9 (the drops are the
/// seed's) and the street scene, both under a ceiling of −12 dBTP (the limiter
/// acts), so a seed, a parameter or a limiter setting that `play` failed to pass on
/// would give other samples.
#[test]
fn animaudio_play_plays_what_render_writes() {
    let root = env!("CARGO_MANIFEST_DIR");
    let rain = format!("{root}/behaviors/rain.toml");
    let street = format!("{root}/scenes/street.toml");
    let cases: [(&str, &[&str]); 2] = [
        (
            &rain,
            &[
                "--seed",
                "3",
                "--param",
                "intensity=0.9",
                "--ceiling",
                "-12",
            ],
        ),
        (&street, &["--ceiling", "-12"]),
    ];
    for (file, same) in cases {
        let dir = util::TempDir::new("device-play-render");
        std::fs::create_dir_all(dir.path("alsa")).unwrap();
        std::fs::write(dir.path("alsa/asoundrc"), default_device("stereo")).unwrap();
        let wav = dir.path("render.wav");
        let mut args = vec![
            "render",
            file,
            "-o",
            wav.to_str().unwrap(),
            "--seconds",
            "1",
        ];
        args.extend(["--format", "float32"]);
        args.extend(same);
        let o = util::animaudio(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let rendered: Vec<f32> = hound::WavReader::open(&wav)
            .unwrap()
            .into_samples::<f32>()
            .map(Result::unwrap)
            .collect();
        let capture = dir.path("capture.raw");
        // stdin stays open: `--seconds` ends it.
        let mut child =
            super::animaudio_command(&["play", file, "--seconds", "0.5"], &dir.0, &capture)
                .args(same)
                .spawn()
                .expect("run animaudio play");
        let until = Instant::now() + Duration::from_secs(60);
        while child.try_wait().unwrap().is_none() {
            if Instant::now() > until {
                let _ = child.kill();
                panic!("{file}: play did not end after --seconds");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let played: Vec<f32> = std::fs::read(&capture)
            .unwrap()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        // A quarter of a second compared (how much the capture holds depends on how
        // fast the sink takes samples), within the first 4096 frames of lag.
        let n = 2 * 12_000;
        assert!(
            played.len() >= n + 2 * 4096,
            "{file}: captured {} samples",
            played.len()
        );
        assert!(rendered[..n].iter().any(|&s| s != 0.0), "{file}: silent");
        let lag = (0..4096).find(|&l| played[2 * l..2 * l + n] == rendered[..n]);
        println!("{file}: render and play agree from frame {lag:?} of the capture");
        assert!(lag.is_some(), "{file}: play did not play what render wrote");
    }
}

/// The children: one device each, run by the tests above in their own process.
mod child {
    use super::*;

    /// The crossfader fixture through the engine and cpal for `frames` frames
    /// (0: until stopped by `wait`), and what the offline render of the same gives.
    struct Played {
        output: Output,
        _engine: Engine,
        want: Vec<f32>,
        frames: u64,
    }

    fn program(dir: &util::TempDir) -> Program {
        fixtures::programs(dir, Quality::Game)
            .into_iter()
            .find(|(n, _)| *n == "crossfader")
            .unwrap()
            .1
    }

    fn start(program: &Program, frames: u64) -> Played {
        let rate = program.options().sample_rate;
        // The output limiter off: its lookahead delay would shift the capture against
        // the offline render these tests compare with sample for sample.
        let (mut engine, renderer) = Engine::new(EngineSettings {
            max_instances: 4,
            max_voices: 4,
            limiter: LimiterSettings {
                enabled: false,
                ..LimiterSettings::default()
            },
            ..EngineSettings::default()
        });
        let id = engine.load(program.clone(), 0).unwrap();
        engine
            .start(
                id,
                StartOptions {
                    seed: Some(5),
                    ..StartOptions::default()
                },
            )
            .unwrap();
        let want = render_offline(
            program,
            &RenderOptions {
                seconds: frames as f64 / rate,
                seed: 5,
                automation: vec![],
                triggers: vec![],
            },
            &mut |_, _| {},
        )
        .unwrap();
        assert!(util::rms(&want) > 1e-3, "the render is silent");
        let output = Output::start(
            renderer,
            OutputSettings {
                buffer_frames: None,
                max_frames: Some(frames),
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
        Played {
            output,
            _engine: engine,
            want,
            frames,
        }
    }

    /// Wait until the output has rendered everything, then stop it and read the
    /// capture. Stream errors are printed, not fatal here: cpal reports the
    /// unpaced null device's xruns through the same callback.
    fn finish(p: Played) -> (Vec<u8>, String) {
        let until = Instant::now() + Duration::from_secs(60);
        while !p.output.is_done() {
            assert!(Instant::now() < until, "did not play {} frames", p.frames);
            std::thread::sleep(Duration::from_millis(2));
        }
        let describe = p.output.describe();
        if let Some(e) = p.output.error() {
            println!("stream reported: {e}");
        }
        drop(p.output);
        let bytes = std::fs::read(std::env::var_os("CPAL_CAPTURE").unwrap()).unwrap();
        (bytes, describe)
    }

    /// Frames compared on the `multi` devices. The plugin over the unpaced null
    /// device underruns after about 16 000 frames here and drops what it held (cpal
    /// reports the xrun, which `Output` counts as a glitch and plays on): the frames
    /// before it show the channel mapping, bit for bit.
    const CHECKED: usize = 8192;

    fn f32s(bytes: &[u8]) -> Vec<f32> {
        bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect()
    }

    fn is_child(case: &str) -> bool {
        std::env::var("ANIMAUDIO_DEVICE_CHILD").is_ok_and(|c| c == case)
    }

    #[test]
    #[ignore = "run by devices::a_mono_device_gets_the_mix_of_both_channels"]
    fn mono() {
        assert!(is_child("mono"), "run by its parent test");
        let dir = util::TempDir::new("child-mono");
        let p = start(&program(&dir), 24_000);
        let want = p.want.clone();
        let (bytes, describe) = finish(p);
        assert!(describe.contains("1 channels, f32"), "{describe}");
        let got = f32s(&bytes);
        println!("mono captured {} frames of {}", got.len(), want.len() / 2);
        assert!(got.len() >= CHECKED, "captured {}", got.len());
        // What the callback promises a mono device: the mean of left and right,
        // computed in f32 exactly as here.
        let first = want[..2 * CHECKED]
            .chunks_exact(2)
            .zip(&got)
            .position(|(lr, m)| (0.5 * (lr[0] + lr[1])).to_bits() != m.to_bits());
        println!("mono first mismatch {first:?}");
        assert_eq!(first, None, "the mono capture is not (L + R) / 2");
    }

    #[test]
    #[ignore = "run by devices::a_four_channel_device_gets_left_right_and_silence"]
    fn quad() {
        assert!(is_child("quad"), "run by its parent test");
        let dir = util::TempDir::new("child-quad");
        let p = start(&program(&dir), 24_000);
        let want = p.want.clone();
        let (bytes, describe) = finish(p);
        assert!(describe.contains("4 channels, f32"), "{describe}");
        let got = f32s(&bytes);
        println!(
            "quad captured {} frames of {}",
            got.len() / 4,
            want.len() / 2
        );
        assert!(got.len() >= 4 * CHECKED, "captured {}", got.len() / 4);
        let first = want[..2 * CHECKED]
            .chunks_exact(2)
            .zip(got.chunks_exact(4))
            .position(|(lr, o)| {
                o[0].to_bits() != lr[0].to_bits()
                    || o[1].to_bits() != lr[1].to_bits()
                    || o[2] != 0.0
                    || o[3] != 0.0
            });
        println!("quad first mismatch {first:?}");
        assert_eq!(
            first, None,
            "channels 1 and 2 are left and right, 3 and 4 silent"
        );
    }

    #[test]
    #[ignore = "run by devices::an_integer_device_gets_the_render_to_its_resolution"]
    fn int16() {
        assert!(is_child("int16"), "run by its parent test");
        let dir = util::TempDir::new("child-int16");
        let p = start(&program(&dir), 24_000);
        let want = p.want.clone();
        let (bytes, describe) = finish(p);
        assert!(describe.contains("2 channels, i32"), "{describe}");
        let got: Vec<f64> = bytes
            .chunks_exact(2)
            .map(|b| f64::from(i16::from_le_bytes([b[0], b[1]])) / 32768.0)
            .collect();
        assert!(got.len() >= want.len(), "captured {}", got.len());
        // f32 to i32 (cpal) and i32 to 16 bits (ALSA) each round or truncate: at
        // most two steps of 2^-15 from the render, far below any audible change.
        let worst = want
            .iter()
            .zip(&got)
            .map(|(w, g)| (f64::from(*w) - g).abs())
            .fold(0.0, f64::max);
        println!("int16 device: worst error {:.2} LSB", worst * 32768.0);
        assert!(
            worst <= 2.0 / 32768.0,
            "{:.2} LSB from the render",
            worst * 32768.0
        );
    }

    #[test]
    #[ignore = "run by devices::a_failing_device_is_reported_not_hung_on"]
    fn full() {
        assert!(is_child("full"), "run by its parent test");
        let dir = util::TempDir::new("child-full");
        let p = start(&program(&dir), 48_000 * 600);
        let until = Instant::now() + Duration::from_secs(30);
        let message = loop {
            if let Some(e) = p.output.error() {
                break e;
            }
            assert!(
                Instant::now() < until,
                "the failing device was never reported"
            );
            std::thread::sleep(Duration::from_millis(5));
        };
        println!("reported: {message}");
        assert!(message.contains("I/O error"), "{message}");
        assert!(!p.output.is_done());
    }

    #[test]
    #[ignore = "run by devices::the_callback_thread_never_allocates"]
    fn stereo() {
        assert!(is_child("stereo"), "run by its parent test");
        let dir = util::TempDir::new("child-stereo");
        let p = start(&program(&dir), 48_000 * 600);
        // Past the stream's start (cpal's worker sets up its buffers), then every
        // allocation on any thread but this one is counted while the callback
        // renders another two seconds of audio.
        let wait_for = |frames: u64| {
            let until = Instant::now() + Duration::from_secs(60);
            while p.output.frames_played() < frames {
                assert!(
                    Instant::now() < until,
                    "stuck at {}",
                    p.output.frames_played()
                );
                assert!(p.output.error().is_none(), "{:?}", p.output.error());
                std::thread::sleep(Duration::from_millis(1));
            }
        };
        wait_for(48_000);
        let from = p.output.frames_played();
        let n = alloc_guard::allocations_elsewhere(|| wait_for(from + 96_000));
        let played = p.output.frames_played() - from;
        println!("callback thread: {n} allocator calls over {played} frames");
        assert!(played >= 96_000);
        assert_eq!(n, 0, "the cpal callback thread allocated");
    }
}
