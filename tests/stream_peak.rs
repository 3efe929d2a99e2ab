//! Offline render streams: ten minutes of the car engine go to a WAV file block by
//! block in a few megabytes, and the file is byte for byte what the render wrote
//! before it streamed. Its own binary: it installs the counting allocator, and its
//! peak count is process-wide.

mod alloc_guard;
#[path = "it/util.rs"]
mod util;

use std::time::Instant;

use animaudio::sink::{SampleFormat, WavFile};
use animaudio::{render, Behavior, CompileOptions, Program, Quality, RenderOptions};

const SECONDS: f64 = 600.0;
const RPM: &str = "rpm=0:900,60:7200,120:2500,200:6000,300:1200,420:6800,540:3000,600:5000";
const LOAD: &str = "load=0:1,90:0,180:1,270:0.3,360:1,480:0,600:0.6";

/// FNV-1a, 64-bit: a fingerprint of the file without a hashing dependency.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The same render by the code before streaming (`animaudio render
/// behaviors/car_engine.toml --seconds 600 --seed 7 --param RPM --param LOAD`,
/// which held the whole render in memory and encoded it at once), fingerprinted
/// with [`fnv1a`].
///
/// Re-taken for issue 12, which changed the car twice: the crossfader's `auto` law
/// became per band, and every bank went through a 20 Hz low cut when it was
/// regenerated (was 14_403_963_621_031_744_114). The output limiter, now the last
/// stage, is in the fingerprint too. The new value is the streamed render's own, so
/// it guards against drift, not against the streaming change itself. Re-taken
/// again when the per-band `auto` law became solved from FFT-measured spectra
/// (issue 12 item 8, ±1 dB; was 11_145_513_707_243_209_966).
const BEFORE_STREAMING: u64 = 14_090_241_548_240_378_010;

#[test]
fn ten_minutes_stream_to_a_wav_in_little_memory_and_the_same_bytes() {
    let root = env!("CARGO_MANIFEST_DIR");
    let behavior = Behavior::load(format!("{root}/behaviors/car_engine.toml")).unwrap();
    let options = CompileOptions {
        sample_rate: 48_000.0,
        quality: Quality::Game,
    };
    let program = Program::compile(&behavior, &options).unwrap();
    let opts = RenderOptions {
        seconds: SECONDS,
        seed: 7,
        automation: vec![
            program.parse_automation(RPM).unwrap(),
            program.parse_automation(LOAD).unwrap(),
        ],
        triggers: Vec::new(),
    };
    let dir = util::TempDir::new("stream-peak");
    let path = dir.path("car.wav");
    let started = Instant::now();
    let ((), peak) = alloc_guard::peak_bytes(|| {
        let mut sink = WavFile::create(&path, 2, 48_000, SampleFormat::Pcm16).unwrap();
        render(&program, &opts, &mut sink, &mut |_, _| {}).unwrap();
    });
    eprintln!(
        "{SECONDS} s rendered in {:.1} s, peak heap {:.2} MB",
        started.elapsed().as_secs_f64(),
        peak as f64 / 1e6
    );
    assert!(peak < 16_000_000, "peak heap {peak} bytes");
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes.len(), 44 + 600 * 48_000 * 2 * 2);
    assert_eq!(
        fnv1a(&bytes),
        BEFORE_STREAMING,
        "the streamed file differs from the render before streaming"
    );
}
