//! A render from the bundle matches the render from source within the codec's
//! measured SNR, on every built-in platform.

use animaudio::bundle::Bundle;
use animaudio::clip::{load_wav, resample};
use animaudio::codec::{decode_all, CodecExtra, Encoded};
use animaudio::platform::Platform;
use animaudio::{render_offline, Behavior, CompileOptions, Program, Quality, RenderOptions};

use super::super::{fixtures, util};
use super::{export_to, fixture_behaviours};

/// SNR in dB of `x` against `reference`.
pub(super) fn snr(x: &[f32], reference: &[f32]) -> f64 {
    -util::error_db(x, reference)
}

/// The worst SNR of any clip in the bundle: its decoded payload against its
/// source resampled to the same rate (what the codec alone costs).
pub(super) fn worst_clip_snr(bundle: &Bundle, bank: &std::path::Path) -> f64 {
    let mut worst = f64::INFINITY;
    for c in bundle.clips() {
        let name = c.key.split('@').next().unwrap();
        let src = load_wav(&bank.join(format!("{name}.wav"))).unwrap();
        let src = resample(&src, f64::from(c.rate));
        let enc = Encoded {
            codec: c.codec,
            channels: c.channels,
            rate: c.rate,
            frames: c.frames,
            loop_points: c.loop_points,
            data: bundle.payload(c).to_vec(),
            extra: CodecExtra::from_bytes(c.codec, c.channels, &c.extra).unwrap(),
        };
        let dec = decode_all(&enc);
        // A codec that stretches a loop onto its frame grid no longer lines up
        // sample by sample with the source: those clips are judged by the render.
        if dec[0].len() != src.frames() {
            continue;
        }
        worst = worst.min(snr(&dec[0], &src.channels[0]));
    }
    worst
}

fn check_platform(name: &str) {
    let dir = util::TempDir::new(&format!("export-snr-{name}"));
    let behaviours = fixture_behaviours(&dir);
    let platform = Platform::builtin(name).unwrap();
    export_to(&dir, &behaviours, &platform);
    let bundle = Bundle::open(dir.path("out/animaudio.bundle")).unwrap();
    let codec_snr = worst_clip_snr(&bundle, &dir.0);
    let rate = f64::from(platform.rate);
    let mut report = Vec::new();
    for (path, (fixture, _)) in behaviours.iter().zip(fixtures::behaviours()) {
        let (automation, triggers) = fixtures::scenario(fixture);
        let opts = RenderOptions {
            seconds: 1.5,
            seed: 3,
            automation,
            triggers,
        };
        let source = Program::compile(
            &Behavior::load(path).unwrap(),
            &CompileOptions {
                sample_rate: rate,
                quality: Quality::Game,
            },
        )
        .unwrap();
        let from_bundle = bundle.program(fixture, Quality::Game).unwrap();
        assert_eq!(from_bundle.options().sample_rate, rate);
        let a = render_offline(&source, &opts, &mut |_, _| {}).unwrap();
        let b = render_offline(&from_bundle, &opts, &mut |_, _| {}).unwrap();
        assert_eq!(a.len(), b.len());
        assert!(
            util::rms(&a) > 1e-3,
            "{name}/{fixture}: the source render is silent"
        );
        let s = snr(&b, &a);
        report.push(format!("{fixture} {s:.1} dB"));
        assert!(
            s >= codec_snr.min(90.0) - 3.0,
            "{name}/{fixture}: render from the bundle has {s:.1} dB SNR against the source render; its clips' codec SNR is {codec_snr:.1} dB"
        );
    }
    println!(
        "{name}: codec SNR ≥ {codec_snr:.1} dB; renders: {}",
        report.join(", ")
    );
}

#[test]
fn pc_bundle_renders_like_the_source() {
    check_platform("pc");
}

#[test]
fn ps2_bundle_renders_like_the_source() {
    check_platform("ps2");
}

#[test]
fn xbox_bundle_renders_like_the_source() {
    check_platform("xbox");
}

#[test]
fn gamecube_bundle_renders_like_the_source() {
    check_platform("gamecube");
}

#[test]
fn mobile_bundle_renders_like_the_source() {
    check_platform("mobile");
}
