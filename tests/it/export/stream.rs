//! A program compiled from a bundle keeps its clips encoded and decodes them as
//! they play: it sounds bit for bit like the same payload decoded up front, on
//! every platform and algorithm, through long loops and random seeks, holds about
//! its payload bytes in memory instead of f32 frames, and survives corrupt payloads.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use animaudio::bundle::{Bundle, ClipDecoding};
use animaudio::platform::Platform;
use animaudio::{render_offline, Program, Quality, RenderOptions};

use super::super::{fixtures, util};
use super::fuzz::{crc32, reseal, word};
use super::{export_to, fixture_behaviours};
use util::Rng;

const PLATFORMS: [&str; 5] = ["pc", "ps2", "xbox", "gamecube", "mobile"];

fn exported(name: &str) -> (util::TempDir, Bundle) {
    let dir = util::TempDir::new(&format!("export-stream-{name}"));
    let behaviours = fixture_behaviours(&dir);
    export_to(&dir, &behaviours, &Platform::builtin(name).unwrap());
    let bundle = Bundle::open(dir.path("out/animaudio.bundle")).unwrap();
    (dir, bundle)
}

fn both(bundle: &Bundle, name: &str, quality: Quality, rate: f64) -> (Program, Program) {
    let streamed = bundle
        .program_with(name, quality, rate, ClipDecoding::Streaming)
        .unwrap();
    let decoded = bundle
        .program_with(name, quality, rate, ClipDecoding::UpFront)
        .unwrap();
    (streamed, decoded)
}

fn render(program: &Program, fixture: &str, seconds: f64, seed: u64) -> Vec<f32> {
    let (automation, triggers) = fixtures::scenario(fixture);
    let opts = RenderOptions {
        seconds,
        seed,
        automation,
        triggers,
    };
    render_offline(program, &opts, &mut |_, _| {}).unwrap()
}

/// The first sample where two renders differ, if any.
fn first_difference(a: &[f32], b: &[f32]) -> Option<usize> {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .position(|(x, y)| x.to_bits() != y.to_bits())
}

fn check_platform(name: &str) {
    let (_dir, bundle) = exported(name);
    let rate = f64::from(bundle.platform().rate);
    for (fixture, _) in fixtures::behaviours() {
        // The platform's rate, and another one: the clips then play at the ratio
        // of their rate to the output's, streamed or decoded alike.
        for (quality, out_rate) in [
            (Quality::Game, rate),
            (Quality::Reference, rate),
            (Quality::Draft, 44_100.0),
        ] {
            let (streamed, decoded) = both(&bundle, fixture, quality, out_rate);
            let a = render(&streamed, fixture, 1.5, 3);
            let b = render(&decoded, fixture, 1.5, 3);
            assert!(util::rms(&b) > 1e-3, "{name}/{fixture}: silent render");
            assert_eq!(
                first_difference(&a, &b),
                None,
                "{name}/{fixture} {quality:?} at {out_rate} Hz: the streamed render differs from the decoded one"
            );
        }
    }
}

#[test]
fn pc_streamed_renders_equal_decoded_renders() {
    check_platform("pc");
}

#[test]
fn ps2_streamed_renders_equal_decoded_renders() {
    check_platform("ps2");
}

#[test]
fn xbox_streamed_renders_equal_decoded_renders() {
    check_platform("xbox");
}

#[test]
fn gamecube_streamed_renders_equal_decoded_renders() {
    check_platform("gamecube");
}

#[test]
fn mobile_streamed_renders_equal_decoded_renders() {
    check_platform("mobile");
}

/// 20 s of the crossfader (loops of 0.1 s: 200 turns, layers restarted at the
/// drive's jumps) and of the flow (its bed's two plays hand over at random points
/// of its loop every few seconds, a seek each time), under several seeds.
#[test]
fn long_loops_and_random_seeks_stream_like_decoded() {
    for name in ["ps2", "gamecube", "mobile"] {
        let (_dir, bundle) = exported(name);
        let rate = f64::from(bundle.platform().rate);
        for fixture in ["crossfader", "flow"] {
            let (streamed, decoded) = both(&bundle, fixture, Quality::Game, rate);
            for seed in [1, 77] {
                let a = render(&streamed, fixture, 20.0, seed);
                let b = render(&decoded, fixture, 20.0, seed);
                assert_eq!(
                    first_difference(&a, &b),
                    None,
                    "{name}/{fixture} seed {seed}: 20 s streamed differ from decoded"
                );
            }
        }
    }
}

/// A program from a bundle holds its payload (plus a seek table of under 3 %),
/// not f32 frames: four bytes a sample, eight times a 4-bit codec's payload.
#[test]
fn a_streamed_program_holds_its_payload_not_pcm() {
    for name in PLATFORMS {
        let (_dir, bundle) = exported(name);
        let rate = f64::from(bundle.platform().rate);
        let (mut held, mut payload, mut pcm) = (0u64, 0u64, 0u64);
        for b in bundle.behaviours() {
            let (streamed, decoded) = both(&bundle, &b.name, Quality::Game, rate);
            let mine: u64 = b
                .clips
                .iter()
                .map(|&i| bundle.clips()[i as usize].length)
                .sum();
            let s = streamed.clip_memory_bytes();
            assert!(
                s >= mine && s as f64 <= mine as f64 * 1.03 + 64.0,
                "{name}/{}: holds {s} bytes for {mine} bytes of payload",
                b.name
            );
            held += s;
            payload += mine;
            pcm += decoded.clip_memory_bytes();
        }
        // PCM16 (pc) is half of f32; every ADPCM about an eighth.
        let bound = if name == "pc" { 0.6 } else { 0.35 };
        assert!(
            (held as f64) < bound * pcm as f64,
            "{name}: streamed programs hold {held} bytes, decoded ones {pcm}"
        );
        println!(
            "{name}: payload {payload} bytes; streamed programs hold {held} bytes, decoded up front {pcm} bytes ({:.1}×)",
            pcm as f64 / held as f64
        );
    }
}

/// Where the bundle keeps clip `i`'s CRC in its index: the one place its four
/// bytes (in the bundle's byte order) occur there.
fn crc_at(bytes: &[u8], index: std::ops::Range<usize>, crc: u32, big: bool) -> Option<usize> {
    let want = word(crc, big);
    let hits: Vec<usize> = (index.start..index.end - 3)
        .filter(|&i| bytes[i..i + 4] == want)
        .collect();
    (hits.len() == 1).then(|| hits[0])
}

fn u64_at(b: &[u8], at: usize, big: bool) -> u64 {
    let x: [u8; 8] = b[at..at + 8].try_into().unwrap();
    if big {
        u64::from_be_bytes(x)
    } else {
        u64::from_le_bytes(x)
    }
}

/// Payload bytes garbled behind valid checksums (the clip's CRC, the index's
/// and the header's recomputed) open, compile and render through the streaming
/// decoder without a panic.
#[test]
fn corrupt_payloads_behind_valid_checksums_stream_without_panic() {
    let mut rng = Rng(0x5EED_0FDE_C0DE);
    let mut rendered = 0;
    for name in PLATFORMS {
        let (dir, bundle) = exported(name);
        let base = std::fs::read(dir.path("out/animaudio.bundle")).unwrap();
        let big = base[4] == 1;
        let index_len = u64_at(&base, 24, big) as usize;
        let data_at = u64_at(&base, 32, big) as usize;
        for case in 0..40 {
            let mut b = base.clone();
            let index = rng.below(bundle.clips().len());
            let clip = &bundle.clips()[index];
            let Some(crc_pos) = crc_at(&b, 64..64 + index_len, clip.crc, big) else {
                continue;
            };
            let start = data_at + clip.offset as usize;
            let len = clip.length as usize;
            for _ in 0..1 + rng.below(64) {
                let i = start + rng.below(len);
                b[i] = match case % 3 {
                    0 => rng.next() as u8,
                    1 => 0xFF,
                    _ => b[i] ^ 0x88,
                };
            }
            let crc = crc32(&b[start..start + len]);
            b[crc_pos..crc_pos + 4].copy_from_slice(&word(crc, big));
            reseal(&mut b, index_len, big);
            let result = catch_unwind(AssertUnwindSafe(|| {
                let opened = Bundle::from_bytes(&b, Path::new("fuzz.bundle"))
                    .unwrap_or_else(|e| panic!("{name} case {case}: refused: {e}"));
                let mut n = 0;
                // Only the behaviours that play the damaged clip can meet it.
                let users = opened
                    .behaviours()
                    .iter()
                    .filter(|b| b.clips.contains(&(index as u32)));
                for beh in users {
                    for quality in [Quality::Game, Quality::Reference] {
                        let Ok(p) = opened.program(&beh.name, quality) else {
                            continue;
                        };
                        let out = render(&p, &beh.name, 0.5, case);
                        assert!(out.iter().all(|s| s.is_finite()));
                        n += 1;
                    }
                }
                n
            }));
            match result {
                Ok(n) => rendered += n,
                Err(_) => panic!("{name} case {case}: panicked on a corrupt payload"),
            }
        }
    }
    assert!(rendered > 100, "only {rendered} renders ran");
}
