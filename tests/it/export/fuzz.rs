//! 10⁵ mutated bundles — truncated, bit-flipped, wrong version, wrong checksums,
//! huge counts and lengths, garbage fields behind valid checksums — are each refused
//! with an error naming the bundle, or (when the mutation left a valid bundle)
//! compile and render, its scene too; none panics.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use animaudio::bundle::Bundle;
use animaudio::export::{export, ExportOptions};
use animaudio::platform::Platform;
use animaudio::scene::CompiledScene;
use animaudio::{CompileOptions, Quality};

use super::super::{fixtures, util};
use util::Rng;

/// Cases run by the test (the count the export issue asks for).
const CASES: u64 = 100_000;

/// A scene over the two behaviours, so that the bundle carries a scene table.
const PAIR: &str = r#"
name = "pair"
[effects.distance]
[effects.pan]
[[emitter]]
name = "drone"
behaviour = "../crossfader.toml"
effects = ["distance", "pan"]
position = [2.0, 0.0, -3.0]
[[emitter]]
name = "hit"
behaviour = "../burst.toml"
effects = ["pan"]
position = [-1.0, 0.0, -1.0]
[[emitter.trigger]]
at_s = 0.0
"#;

/// A small bundle: the fixture crossfader and burst over clips a few hundred frames
/// long, as PCM16 and as DSP-ADPCM (which carries codec extra data), and a scene
/// playing both.
fn small_bundle(dir: &util::TempDir, platform: &str) -> Vec<u8> {
    for (i, name) in ["p0", "p1", "p2", "p3"].iter().enumerate() {
        util::write_mono(
            &dir.path(&format!("{name}.wav")),
            &util::noise(150 + 40 * i, i as u64, 0.3),
            48_000,
        );
    }
    util::write_mono(&dir.path("low.wav"), &util::sine_loop(240, 2, 0.3), 48_000);
    util::write_mono(&dir.path("high.wav"), &util::sine_loop(240, 6, 0.2), 48_000);
    let mut paths: Vec<_> = fixtures::behaviours()
        .into_iter()
        .filter(|(n, _)| *n == "crossfader" || *n == "burst")
        .map(|(n, toml)| {
            let p = dir.path(&format!("{n}.toml"));
            std::fs::write(&p, toml).unwrap();
            p
        })
        .collect();
    std::fs::create_dir_all(dir.path("scenes")).unwrap();
    paths.push(dir.path("scenes/pair.toml"));
    std::fs::write(&paths[2], PAIR).unwrap();
    let out = dir.path(platform);
    export(
        &paths,
        &Platform::builtin(platform).unwrap(),
        &out,
        &ExportOptions::default(),
        &|_, _, _| {},
    )
    .unwrap_or_else(|e| panic!("{e}"));
    std::fs::read(out.join("animaudio.bundle")).unwrap()
}

/// A u32 in the bundle's byte order (byte 4: 0 little, 1 big).
pub(super) fn word(v: u32, big: bool) -> [u8; 4] {
    if big {
        v.to_be_bytes()
    } else {
        v.to_le_bytes()
    }
}

/// Recompute the header and index checksums, so that a mutation of the index
/// reaches the field checks behind them.
pub(super) fn reseal(b: &mut [u8], index_len: usize, big: bool) {
    if b.len() < 64 + index_len {
        return;
    }
    let ic = crc32(&b[64..64 + index_len]);
    b[56..60].copy_from_slice(&word(ic, big));
    let hc = crc32(&b[..60]);
    b[60..64].copy_from_slice(&word(hc, big));
}

/// CRC-32 (IEEE), bit by bit: the test's own, independent of the library's table.
pub(super) fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &x in bytes {
        c ^= u32::from(x);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

fn mutate(rng: &mut Rng, base: &[u8], index_len: usize) -> (usize, Vec<u8>) {
    let big = base[4] == 1;
    let mut b = base.to_vec();
    let index = 64..64 + index_len;
    let kind = rng.below(8);
    match kind {
        // Truncated anywhere.
        0 => b.truncate(rng.below(base.len())),
        // A few bits flipped anywhere.
        1 => {
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
        }
        // Bits flipped in the manifest or clip table, checksums made valid again.
        2 => {
            for _ in 0..1 + rng.below(4) {
                let i = index.start + rng.below(index_len);
                b[i] ^= 1 << rng.below(8);
            }
            reseal(&mut b, index_len, big);
        }
        // A huge or odd count, length or offset behind valid checksums.
        3 => {
            let i = index.start + rng.below(index_len - 4);
            let v: u32 = [u32::MAX, 0x7FFF_FFFF, 0x0001_0000, 0x0000_1001, 0, 1, 3][rng.below(7)];
            b[i..i + 4].copy_from_slice(&word(v, big));
            if rng.below(2) == 0 {
                b[i + 4..i + 8.min(index_len - (i - index.start))].fill(0xFF);
            }
            reseal(&mut b, index_len, big);
        }
        // Another version.
        4 => {
            let v = (rng.next() as u32) | 2;
            b[8..12].copy_from_slice(&word(v, big));
        }
        // Wrong checksums.
        5 => {
            let at = [56, 60][rng.below(2)];
            b[at] ^= 1 + rng.below(255) as u8;
        }
        // Header fields (sizes, offsets, byte order) changed, header checksum valid.
        6 => {
            let i = 4 + rng.below(52);
            b[i] = rng.next() as u8;
            let hc = crc32(&b[..60]);
            b[60..64].copy_from_slice(&word(hc, big));
        }
        // Payload bytes changed.
        _ => {
            let i = 64 + index_len + rng.below(base.len() - 64 - index_len);
            b[i] = b[i].wrapping_add(1 + rng.below(255) as u8);
        }
    }
    (kind, b)
}

#[test]
fn mutated_bundles_are_refused_by_name_and_never_panic() {
    let dir = util::TempDir::new("bundle-fuzz");
    let bases = [small_bundle(&dir, "pc"), small_bundle(&dir, "gamecube")];
    let path = Path::new("fuzz/animaudio.bundle");
    for base in &bases {
        let b = Bundle::from_bytes(base, path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(b.scenes().len(), 1, "the seed bundles carry the scene");
    }
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut refused, mut opened, mut compiled) = (0u64, 0u64, 0u64);
    let mut by_kind = [0u64; 8];
    let mut valid_by_kind = [0u64; 8];
    for case in 0..CASES {
        let base = &bases[(case % 2) as usize];
        let len: [u8; 8] = base[24..32].try_into().unwrap();
        let index_len = if base[4] == 1 {
            u64::from_be_bytes(len)
        } else {
            u64::from_le_bytes(len)
        } as usize;
        let (kind, bytes) = mutate(&mut rng, base, index_len);
        by_kind[kind] += 1;
        let result = catch_unwind(AssertUnwindSafe(|| {
            match Bundle::from_bytes(&bytes, path) {
                Err(e) => {
                    let msg = e.to_string();
                    assert!(
                        msg.starts_with("fuzz/animaudio.bundle: "),
                        "case {case}: {msg}"
                    );
                    (false, false)
                }
                // Compiling is the slow part in a debug build: every eighth valid case.
                Ok(_) if opened % 8 != 0 => (true, false),
                Ok(b) => {
                    let mut any = false;
                    for beh in b.behaviours() {
                        if let Ok(p) = b.program(&beh.name, Quality::Draft) {
                            let mut inst = p.instance(1);
                            let mut out = vec![0.0f32; 2 * 256];
                            inst.process(&mut out);
                            assert!(out.iter().all(|s| s.is_finite()), "case {case}");
                            any = true;
                        }
                    }
                    let options = CompileOptions {
                        sample_rate: f64::from(b.platform().rate),
                        quality: Quality::Draft,
                    };
                    for sc in b.scenes() {
                        match CompiledScene::from_bundle(&b, &sc.name, &options) {
                            Ok(compiled) => {
                                let mut running = compiled.start();
                                let mut out = vec![0.0f32; 2 * 256];
                                running.process(&mut out);
                                assert!(out.iter().all(|s| s.is_finite()), "case {case}");
                            }
                            Err(e) => {
                                for d in e.diagnostics() {
                                    assert!(!d.file.as_os_str().is_empty(), "case {case}: {d}");
                                }
                            }
                        }
                    }
                    (true, any)
                }
            }
        }));
        match result {
            Ok((false, _)) => refused += 1,
            Ok((true, c)) => {
                opened += 1;
                valid_by_kind[kind] += 1;
                compiled += u64::from(c);
            }
            Err(_) => {
                let saved =
                    std::env::temp_dir().join(format!("animaudio-bundle-fuzz-{case}.bundle"));
                std::fs::write(&saved, &bytes).unwrap();
                panic!(
                    "case {case} (mutation {kind}) panicked; input saved to {}",
                    saved.display()
                );
            }
        }
    }
    println!(
        "bundle fuzz: {CASES} cases (by mutation {by_kind:?}): {refused} refused, {opened} still valid (by mutation {valid_by_kind:?}; {compiled} compiled and rendered)"
    );
    assert_eq!(refused + opened, CASES);
    // Every mutation not resealed behind valid checksums is caught (truncation,
    // flipped bits, version, checksums, payload bytes: every byte is covered by a
    // checksum or must be zero padding).
    for kind in [0, 1, 4, 5, 7] {
        assert_eq!(valid_by_kind[kind], 0, "mutation {kind} went unnoticed");
    }
    // Resealed mutations reach the field checks, which refuse most of them (the rest
    // changed a behaviour's source or a name into something still valid).
    for kind in [2, 3, 6] {
        assert!(
            valid_by_kind[kind] < by_kind[kind] / 2,
            "mutation {kind}: {valid_by_kind:?}"
        );
    }
}
