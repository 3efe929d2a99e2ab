//! A truncated, corrupted or wrong-version bundle is refused with a message naming
//! the bundle and what is wrong.

use animaudio::bundle::Bundle;
use animaudio::platform::Platform;

use super::super::util::TempDir;
use super::{export_to, fixture_behaviours};

fn bundle_bytes(dir: &TempDir) -> Vec<u8> {
    let behaviours = fixture_behaviours(dir);
    export_to(dir, &behaviours, &Platform::builtin("pc").unwrap());
    std::fs::read(dir.path("out/animaudio.bundle")).unwrap()
}

fn refuse(bytes: &[u8]) -> String {
    let path = std::path::Path::new("build/pc/animaudio.bundle");
    let e = Bundle::from_bytes(bytes, path).unwrap_err().to_string();
    assert!(e.starts_with("build/pc/animaudio.bundle: "), "{e}");
    e
}

#[test]
fn truncated_bundles_say_so() {
    let dir = TempDir::new("bundle-truncated");
    let bytes = bundle_bytes(&dir);
    assert!(Bundle::from_bytes(&bytes, std::path::Path::new("b")).is_ok());
    for cut in [0, 3, 30, 64, 200, bytes.len() / 2, bytes.len() - 1] {
        let e = refuse(&bytes[..cut]);
        let expected = if cut < 4 {
            "not an animaudio bundle"
        } else {
            "truncated"
        };
        assert!(e.contains(expected), "cut at {cut}: {e}");
    }
}

#[test]
fn a_flipped_bit_in_a_clip_names_the_clip() {
    let dir = TempDir::new("bundle-flip");
    let mut bytes = bundle_bytes(&dir);
    let b = Bundle::from_bytes(&bytes, std::path::Path::new("b")).unwrap();
    // The last clip's payload ends at the end of the file (less padding).
    let last = b.clips().last().unwrap().clone();
    let data_start =
        bytes.len() - b.clips().iter().map(|c| c.memory_bytes(4)).sum::<u64>() as usize;
    bytes[data_start + last.offset as usize + 5] ^= 0x10;
    let e = refuse(&bytes);
    assert!(
        e.contains(&format!("clip {:?} is corrupt", last.key)) && e.contains("CRC-32"),
        "{e}"
    );
}

#[test]
fn a_flipped_bit_in_the_manifest_or_header_is_caught() {
    let dir = TempDir::new("bundle-flip-index");
    let bytes = bundle_bytes(&dir);
    let mut m = bytes.clone();
    m[100] ^= 1;
    let e = refuse(&m);
    assert!(e.contains("the manifest and clip table is corrupt"), "{e}");
    let mut h = bytes.clone();
    h[40] ^= 1;
    let e = refuse(&h);
    assert!(e.contains("the header is corrupt"), "{e}");
}

#[test]
fn a_newer_version_asks_for_a_new_export() {
    let dir = TempDir::new("bundle-version");
    let mut bytes = bundle_bytes(&dir);
    bytes[8..12].copy_from_slice(&7u32.to_le_bytes()); // pc bundles are little-endian
    let e = refuse(&bytes);
    assert!(
        e.contains("version 7; this animaudio reads version 1 — export it again"),
        "{e}"
    );
}

#[test]
fn a_wav_is_not_a_bundle() {
    let e = refuse(b"RIFF\x24\0\0\0WAVEfmt ");
    assert!(e.contains("not an animaudio bundle"), "{e}");
}
