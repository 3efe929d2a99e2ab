//! Bundles through the C interface, as a game loads them: opened from a file or
//! from bytes it read itself, listed, and played through ordinary program and
//! instance handles, bit for bit like the Rust engine playing the same bundle; a
//! damaged, truncated or wrong-version bundle is refused with its own code and a
//! message naming it and what is wrong; bundle handles are checked like the others;
//! clips decoded up front play the same; a closed bundle's programs play on.

use animaudio::bundle::Bundle;
use animaudio::capi::*;
use animaudio::platform::Platform;
use animaudio::Quality;

use super::ffi::{last_error, settings, Pair};
use super::identity::{c_render, rust_render};
use crate::export::{export_to, fixture_behaviours};
use crate::util::TempDir;

/// The fixture behaviours exported for `platform`: the folder and the bundle path.
fn exported(tag: &str, platform: &str) -> (TempDir, String) {
    let dir = TempDir::new(tag);
    let behaviours = fixture_behaviours(&dir);
    export_to(&dir, &behaviours, &Platform::builtin(platform).unwrap());
    let path = dir.path("out/animaudio.bundle");
    let path = path.to_str().unwrap().to_owned();
    (dir, path)
}

fn first_difference(a: &[f32], b: &[f32]) -> Option<usize> {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .position(|(x, y)| x.to_bits() != y.to_bits())
}

#[test]
fn a_bundle_plays_through_c_as_through_rust() {
    // PS2: PS-ADPCM clips at 48 kHz, decoded in the audio path; GameCube: DSP-ADPCM
    // at 32 kHz played at the ratio to the engine's 48 kHz.
    for platform in ["ps2", "gamecube"] {
        let (_dir, path) = exported(&format!("capi-bundle-{platform}"), platform);
        let bundle = Bundle::open(&path).unwrap();
        let expected: Vec<String> = bundle.behaviours().iter().map(|b| b.name.clone()).collect();
        assert!(expected.len() >= 4, "{expected:?}");

        let bytes = std::fs::read(&path).unwrap();
        // Each behaviour on fresh engines: the script's frames count from 0.
        for name in &expected {
            let rust = rust_render(bundle.program_at(name, Quality::Game, 48_000.0).unwrap());
            assert!(rust.iter().any(|&s| s != 0.0), "{platform} {name}: silent");

            let pair = Pair::new(&settings());
            let from_file = pair
                .open_bundle_file(&path)
                .unwrap_or_else(|_| panic!("{}", last_error()));
            assert_eq!(pair.bundle_names(from_file).unwrap(), expected);
            let program = pair
                .load_bundle_behavior(from_file, name)
                .unwrap_or_else(|_| panic!("{}", last_error()));
            let c = c_render(&pair, program);
            assert_eq!(
                first_difference(&rust, &c),
                None,
                "{platform} {name}: C from the file vs Rust, first differing sample"
            );

            let memory = Pair::new(&settings());
            let copy = bytes.clone();
            let from_memory = memory
                .open_bundle_memory(&copy, "sfx/game.bundle")
                .unwrap_or_else(|_| panic!("{}", last_error()));
            drop(copy); // copied by the engine: the game may free its buffer
            assert_eq!(memory.bundle_names(from_memory).unwrap(), expected);
            let program = memory
                .load_bundle_behavior(from_memory, name)
                .unwrap_or_else(|_| panic!("{}", last_error()));
            let c = c_render(&memory, program);
            assert_eq!(
                first_difference(&rust, &c),
                None,
                "{platform} {name}: C from memory vs Rust, first differing sample"
            );
        }
    }
}

/// Open `bytes` through C as `game/sfx.bundle`: the code and the message.
fn refused(pair: &Pair, bytes: &[u8]) -> (AnimaudioStatus, String) {
    let s = pair
        .open_bundle_memory(bytes, "game/sfx.bundle")
        .expect_err("a damaged bundle opened");
    let m = last_error();
    assert!(m.starts_with("game/sfx.bundle: "), "{m}");
    (s, m)
}

#[test]
fn damaged_bundles_are_refused_by_code_naming_the_bundle_and_the_fault() {
    let (dir, path) = exported("capi-bundle-damaged", "pc");
    let bytes = std::fs::read(&path).unwrap();
    let bundle = Bundle::open(&path).unwrap();
    let pair = Pair::new(&settings());
    pair.open_bundle_memory(&bytes, "game/sfx.bundle").unwrap();

    for cut in [2, 40, 64, 300, bytes.len() / 2, bytes.len() - 1] {
        let (s, m) = refused(&pair, &bytes[..cut]);
        assert_eq!(s, ANIMAUDIO_ERROR_INVALID_BUNDLE, "cut at {cut}: {m}");
        let expected = if cut < 4 {
            "not an animaudio bundle"
        } else {
            "truncated"
        };
        assert!(m.contains(expected), "cut at {cut}: {m}");
    }

    // A bit flipped in the last clip's payload: the clip is named.
    let last = bundle.clips().last().unwrap();
    let data_start = bytes.len()
        - bundle
            .clips()
            .iter()
            .map(|c| c.memory_bytes(4))
            .sum::<u64>() as usize;
    let mut flipped = bytes.clone();
    flipped[data_start + last.offset as usize + 3] ^= 0x04;
    let (s, m) = refused(&pair, &flipped);
    assert_eq!(s, ANIMAUDIO_ERROR_INVALID_BUNDLE, "{m}");
    assert!(
        m.contains(&format!("clip {:?} is corrupt", last.key)) && m.contains("CRC-32"),
        "{m}"
    );

    // Another format version (pc bundles are little-endian): its own code.
    let mut newer = bytes.clone();
    newer[8..12].copy_from_slice(&(animaudio::bundle::FORMAT_VERSION + 1).to_le_bytes());
    let (s, m) = refused(&pair, &newer);
    assert_eq!(s, ANIMAUDIO_ERROR_BUNDLE_VERSION, "{m}");
    assert!(m.contains("export it again"), "{m}");

    let (s, m) = refused(&pair, b"RIFF\x24\0\0\0WAVEfmt ");
    assert_eq!(s, ANIMAUDIO_ERROR_INVALID_BUNDLE, "{m}");
    assert!(m.contains("not an animaudio bundle"), "{m}");

    // From a file: the message names the file.
    let bad = dir.path("bad.bundle");
    std::fs::write(&bad, &flipped).unwrap();
    let bad = bad.to_str().unwrap();
    assert_eq!(
        pair.open_bundle_file(bad),
        Err(ANIMAUDIO_ERROR_INVALID_BUNDLE)
    );
    let m = last_error();
    assert!(
        m.starts_with(&format!("{bad}: ")) && m.contains("CRC-32"),
        "{m}"
    );
    let missing = dir.path("missing.bundle");
    let missing = missing.to_str().unwrap();
    assert_eq!(pair.open_bundle_file(missing), Err(ANIMAUDIO_ERROR_IO));
    assert!(
        last_error().starts_with(&format!("{missing}: cannot read it")),
        "{}",
        last_error()
    );

    // The refusals left the engine working: the good bundle still opens and plays.
    let b = pair.open_bundle_file(&path).unwrap();
    let names = pair.bundle_names(b).unwrap();
    let p = pair.load_bundle_behavior(b, &names[0]).unwrap();
    assert!(c_render(&pair, p).iter().any(|&s| s != 0.0));
}

#[test]
fn bundle_calls_refuse_bad_handles_names_indices_and_pointers() {
    let (_dir, path) = exported("capi-bundle-handles", "pc");
    let pair = Pair::new(&settings());
    let b = pair.open_bundle_file(&path).unwrap();
    let names = pair.bundle_names(b).unwrap();

    assert_eq!(
        pair.load_bundle_behavior(b, "no_such_sound"),
        Err(ANIMAUDIO_ERROR_UNKNOWN_NAME)
    );
    let m = last_error();
    assert!(
        m.contains("no behaviour \"no_such_sound\"")
            && names.iter().all(|n| m.contains(n.as_str())),
        "the message lists what the bundle holds: {m}"
    );

    // A zeroed handle, and another engine's.
    assert_eq!(
        pair.bundle_names(AnimaudioBundle::default()),
        Err(ANIMAUDIO_ERROR_STALE_HANDLE)
    );
    assert!(
        last_error().contains("bundle handle is stale"),
        "{}",
        last_error()
    );
    let other = Pair::new(&settings());
    assert_eq!(other.bundle_names(b), Err(ANIMAUDIO_ERROR_STALE_HANDLE));
    assert_eq!(
        other.load_bundle_behavior(b, &names[0]),
        Err(ANIMAUDIO_ERROR_STALE_HANDLE)
    );

    // SAFETY: a live engine; each pointer is valid or null (refused).
    unsafe {
        let (mut p, mut len) = (std::ptr::null(), 0usize);
        let s = animaudio_bundle_behavior_name(pair.engine, b, names.len(), &mut p, &mut len);
        assert_eq!(s, ANIMAUDIO_ERROR_LENGTH);
        assert!(p.is_null(), "nothing is written on failure");
        assert!(last_error().contains("out of range"), "{}", last_error());
        let s = animaudio_bundle_behavior_name(pair.engine, b, 0, std::ptr::null_mut(), &mut len);
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        let s = animaudio_bundle_behavior_count(pair.engine, b, std::ptr::null_mut());
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        let mut h = AnimaudioBundle::default();
        let s = animaudio_open_bundle_memory(
            pair.engine,
            std::ptr::null(),
            10,
            std::ptr::null(),
            0,
            &mut h,
        );
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        let s = animaudio_open_bundle_file(pair.engine, c"x".as_ptr(), 1, std::ptr::null_mut());
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        let s = animaudio_open_bundle_memory(
            std::ptr::null_mut(),
            [0u8].as_ptr(),
            1,
            std::ptr::null(),
            0,
            &mut h,
        );
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        // No name: messages say "<memory>".
        let s = animaudio_open_bundle_memory(
            pair.engine,
            b"AMAB".as_ptr(),
            4,
            std::ptr::null(),
            0,
            &mut h,
        );
        assert_eq!(s, ANIMAUDIO_ERROR_INVALID_BUNDLE);
        assert!(
            last_error().starts_with("<memory>: truncated"),
            "{}",
            last_error()
        );
        let mut prog = AnimaudioProgram::default();
        let s = animaudio_load_bundle_behavior(pair.engine, b, std::ptr::null(), 3, 0, &mut prog);
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        let n = &names[0];
        let s = animaudio_load_bundle_behavior(
            pair.engine,
            b,
            n.as_ptr().cast(),
            n.len(),
            0,
            std::ptr::null_mut(),
        );
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
    }
    // A program from a bundle answers like any other: parameters, unknown names.
    let p = pair.load_bundle_behavior(b, &names[0]).unwrap();
    assert!(pair.param(p, "x").is_ok());
    assert_eq!(pair.param(p, "nope"), Err(ANIMAUDIO_ERROR_UNKNOWN_NAME));
}

#[test]
fn clips_decoded_up_front_play_the_same_and_a_closed_bundles_programs_play_on() {
    let (_dir, path) = exported("capi-bundle-close", "ps2");
    let bundle = Bundle::open(&path).unwrap();
    let names: Vec<String> = bundle.behaviours().iter().map(|b| b.name.clone()).collect();
    for name in &names {
        let rust = rust_render(bundle.program_at(name, Quality::Game, 48_000.0).unwrap());
        // Each on a fresh engine: the script's frames count from 0.
        for (how, decoding) in [
            ("streamed", ANIMAUDIO_DECODING_STREAMING),
            ("decoded up front", ANIMAUDIO_DECODING_UP_FRONT),
        ] {
            let pair = Pair::new(&settings());
            let b = pair.open_bundle_file(&path).unwrap();
            let program = pair
                .load_bundle_behavior_with(b, name, decoding)
                .unwrap_or_else(|_| panic!("{}", last_error()));
            assert_eq!(pair.close_bundle(b), Ok(()));
            // Closed: the handle is stale for every bundle call, closing included.
            assert_eq!(pair.bundle_names(b), Err(ANIMAUDIO_ERROR_STALE_HANDLE));
            assert_eq!(
                pair.load_bundle_behavior(b, name),
                Err(ANIMAUDIO_ERROR_STALE_HANDLE)
            );
            assert_eq!(pair.close_bundle(b), Err(ANIMAUDIO_ERROR_STALE_HANDLE));
            assert!(
                last_error().contains("bundle handle is stale"),
                "{}",
                last_error()
            );
            // The program loaded before plays on, as the Rust engine plays it.
            let c = c_render(&pair, program);
            assert_eq!(
                first_difference(&rust, &c),
                None,
                "{name} {how}, after the bundle was closed: first differing sample"
            );
            // The same file opened again is a new bundle with a handle of its own.
            let again = pair.open_bundle_file(&path).unwrap();
            assert_ne!(again, b);
            assert_eq!(pair.bundle_names(again).unwrap(), names);
        }
    }
    // A decoding that is not one of the values, and a zeroed handle.
    let pair = Pair::new(&settings());
    let b = pair.open_bundle_file(&path).unwrap();
    assert_eq!(
        pair.load_bundle_behavior_with(b, &names[0], 7),
        Err(ANIMAUDIO_ERROR_INVALID_ARGUMENT)
    );
    assert!(
        last_error().contains("decoding 7 is not one of the ANIMAUDIO_DECODING_ values"),
        "{}",
        last_error()
    );
    assert_eq!(
        pair.close_bundle(AnimaudioBundle::default()),
        Err(ANIMAUDIO_ERROR_STALE_HANDLE)
    );
    assert_eq!(pair.bundle_names(b).unwrap(), names, "b is still open");
}
