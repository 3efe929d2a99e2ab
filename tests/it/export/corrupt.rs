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
        e.contains("version 7; this animaudio reads versions 1 to 2 — export it again"),
        "{e}"
    );
}

/// A version 1 bundle (the same index without the scene table, which version 2
/// added) still opens, holding the same behaviours and clips and no scene.
#[test]
fn a_version_1_bundle_still_opens() {
    let dir = TempDir::new("bundle-version-1");
    let bytes = bundle_bytes(&dir);
    let l = layout(&bytes);
    let v2 = Bundle::from_bytes(&bytes, std::path::Path::new("b")).unwrap();
    // The scene table of a bundle without scenes is its count alone: 4 zero bytes
    // at the end of the index, which become padding.
    assert_eq!(l.scenes_at, l.index_end - 4);
    let mut v1 = l.with32(&bytes, 8, 1);
    let index_len = l.index_len - 4;
    v1 = Layout { index_len, ..l }.with64(&v1, 24, index_len as u64);
    let old = Bundle::from_bytes(&v1, std::path::Path::new("b")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(old.behaviours(), v2.behaviours());
    assert_eq!(old.clips(), v2.clips());
    assert!(old.scenes().is_empty());
    // Read as version 2, the same bytes lack the scene table.
    let short = Layout {
        index_len,
        ..layout(&bytes)
    }
    .with64(&bytes, 24, index_len as u64);
    let e = refuse(&short);
    assert!(e.contains("the scene table needs 4 more bytes"), "{e}");
}

#[test]
fn a_wav_is_not_a_bundle() {
    let e = refuse(b"RIFF\x24\0\0\0WAVEfmt ");
    assert!(e.contains("not an animaudio bundle"), "{e}");
}

/// Where one clip's table entry keeps each field, as byte positions in the file.
struct ClipAt {
    key: String,
    codec: usize,
    channels: usize,
    rate: usize,
    frames: usize,
    looped: usize,
    loop_start: usize,
    loop_end: usize,
    offset: usize,
    length: usize,
    crc: usize,
    exact_rate: usize,
}

/// Where the index keeps the fields the reader checks, found by walking it as the
/// format's documentation lays it out (`src/bundle/format.rs`): the test's own
/// reading, so a reader that skips or misreads a field is noticed.
struct Layout {
    big: bool,
    index_len: usize,
    platform_rate: usize,
    alignment: usize,
    /// Per behaviour: its name and the positions of its clip references.
    behaviours: Vec<(String, Vec<usize>)>,
    clip_count: usize,
    clips: Vec<ClipAt>,
    /// Start of the scene table (version 2): its count.
    scenes_at: usize,
    /// End of the scene table (the index's last byte + 1).
    index_end: usize,
}

fn layout(b: &[u8]) -> Layout {
    let big = b[4] == 1;
    let u32_at = |at: usize| {
        let w: [u8; 4] = b[at..at + 4].try_into().unwrap();
        if big {
            u32::from_be_bytes(w)
        } else {
            u32::from_le_bytes(w)
        }
    } as usize;
    let index_len = {
        let w: [u8; 8] = b[24..32].try_into().unwrap();
        if big {
            u64::from_be_bytes(w)
        } else {
            u64::from_le_bytes(w)
        }
    } as usize;
    let mut at = 64;
    let skip = |n: usize, at: &mut usize| {
        let here = *at;
        *at += n;
        here
    };
    let string = |at: &mut usize| {
        let n = u32_at(*at);
        let s = String::from_utf8(b[*at + 4..*at + 4 + n].to_vec()).unwrap();
        *at += 4 + n;
        s
    };
    string(&mut at);
    let platform_rate = skip(4, &mut at);
    skip(16, &mut at);
    let alignment = skip(4, &mut at);
    let nb = u32_at(skip(4, &mut at));
    let mut behaviours = Vec::new();
    for _ in 0..nb {
        let name = string(&mut at);
        string(&mut at);
        string(&mut at);
        let n = u32_at(skip(4, &mut at));
        behaviours.push((name, (0..n).map(|_| skip(4, &mut at)).collect()));
    }
    let clip_count = u32_at(skip(4, &mut at));
    let mut clips = Vec::new();
    for _ in 0..clip_count {
        let key = string(&mut at);
        let codec = skip(1, &mut at);
        let channels = skip(1, &mut at);
        let rate = skip(4, &mut at);
        let frames = skip(8, &mut at);
        let looped = skip(1, &mut at);
        let loop_start = skip(8, &mut at);
        let loop_end = skip(8, &mut at);
        let offset = skip(8, &mut at);
        let length = skip(8, &mut at);
        let extra = u32_at(at);
        skip(4 + extra, &mut at);
        let crc = skip(4, &mut at);
        skip(4, &mut at);
        let exact_rate = skip(8, &mut at);
        clips.push(ClipAt {
            key,
            codec,
            channels,
            rate,
            frames,
            looped,
            loop_start,
            loop_end,
            offset,
            length,
            crc,
            exact_rate,
        });
    }
    let scenes_at = at;
    let ns = u32_at(skip(4, &mut at));
    for _ in 0..ns {
        string(&mut at);
        string(&mut at);
        string(&mut at);
        let n = u32_at(skip(4, &mut at));
        skip(4 * n, &mut at);
    }
    assert_eq!(at, 64 + index_len, "the test's walk of the index");
    Layout {
        big,
        index_len,
        platform_rate,
        alignment,
        behaviours,
        clip_count,
        clips,
        scenes_at,
        index_end: at,
    }
}

impl Layout {
    fn read32(&self, b: &[u8], at: usize) -> u32 {
        let w: [u8; 4] = b[at..at + 4].try_into().unwrap();
        if self.big {
            u32::from_be_bytes(w)
        } else {
            u32::from_le_bytes(w)
        }
    }
    fn read64(&self, b: &[u8], at: usize) -> u64 {
        let w: [u8; 8] = b[at..at + 8].try_into().unwrap();
        if self.big {
            u64::from_be_bytes(w)
        } else {
            u64::from_le_bytes(w)
        }
    }
    /// `b` with the u32 at `at` replaced by `v`, checksums made valid again.
    fn with32(&self, b: &[u8], at: usize, v: u32) -> Vec<u8> {
        let mut m = b.to_vec();
        let w = if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        m[at..at + 4].copy_from_slice(&w);
        super::fuzz::reseal(&mut m, self.index_len, self.big);
        m
    }
    fn with64(&self, b: &[u8], at: usize, v: u64) -> Vec<u8> {
        let mut m = b.to_vec();
        let w = if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        m[at..at + 8].copy_from_slice(&w);
        super::fuzz::reseal(&mut m, self.index_len, self.big);
        m
    }
    fn with8(&self, b: &[u8], at: usize, v: u8) -> Vec<u8> {
        let mut m = b.to_vec();
        m[at] = v;
        super::fuzz::reseal(&mut m, self.index_len, self.big);
        m
    }
}

fn opens(bytes: &[u8]) -> bool {
    Bundle::from_bytes(bytes, std::path::Path::new("b")).is_ok()
}

#[test]
fn an_exact_rate_outside_an_octave_of_its_rate_is_refused_naming_the_clip() {
    let dir = TempDir::new("bundle-exact-rate");
    let bytes = bundle_bytes(&dir);
    let l = layout(&bytes);
    let clip = &l.clips[0];
    let rate = f64::from(l.read32(&bytes, clip.rate));
    for exact in [
        2.01 * rate,
        0.49 * rate,
        0.0,
        -rate,
        f64::NAN,
        f64::INFINITY,
        1e300,
    ] {
        let e = refuse(&l.with64(&bytes, clip.exact_rate, exact.to_bits()));
        assert!(
            e.contains(&format!("clip {:?}: exact rate", clip.key))
                && e.contains("is not within an octave"),
            "exact rate {exact}: {e}"
        );
    }
    // A loop stretched onto a codec's frame grid moves the rate a little; anything
    // within the octave still opens.
    for exact in [1.99 * rate, 0.51 * rate, 1.012 * rate] {
        let m = l.with64(&bytes, clip.exact_rate, exact.to_bits());
        assert!(opens(&m), "exact rate {exact} should open");
    }
}

/// Each field of a clip's table entry that the reader checks, changed behind valid
/// checksums: the message names the clip and what is wrong with that field.
#[test]
fn a_clip_field_out_of_range_is_refused_naming_the_clip_and_the_field() {
    let dir = TempDir::new("bundle-clip-fields");
    let bytes = bundle_bytes(&dir);
    let l = layout(&bytes);
    let b = Bundle::from_bytes(&bytes, std::path::Path::new("b")).unwrap();
    let looped = b
        .clips()
        .iter()
        .position(|c| c.loop_points.is_some())
        .expect("the fixture crossfader's layers are looped");
    let one_shot = b
        .clips()
        .iter()
        .position(|c| c.loop_points.is_none())
        .expect("the fixture burst's particles play once");
    let c = &l.clips[looped];
    let info = &b.clips()[looped];
    let frames = info.frames as u64;
    let max = animaudio::codec::MAX_FRAMES as u64;
    let cases: Vec<(&str, Vec<u8>, String)> = vec![
        (
            "codec",
            l.with8(&bytes, c.codec, 5),
            "codec 5 is not one this version knows".into(),
        ),
        (
            "no channels",
            l.with8(&bytes, c.channels, 0),
            "0 channels; a clip has 1 or 2".into(),
        ),
        (
            "three channels",
            l.with8(&bytes, c.channels, 3),
            "3 channels; a clip has 1 or 2".into(),
        ),
        (
            "rate low",
            l.with32(&bytes, c.rate, 7_999),
            "rate 7999 Hz is out of range".into(),
        ),
        (
            "rate high",
            l.with32(&bytes, c.rate, 192_001),
            "rate 192001 Hz is out of range".into(),
        ),
        (
            "no frames",
            l.with64(&bytes, c.frames, 0),
            format!("0 frames; a clip has 1..={max}"),
        ),
        (
            "too many frames",
            l.with64(&bytes, c.frames, max + 1),
            format!("{} frames; a clip has 1..={max}", max + 1),
        ),
        (
            "loop flag",
            l.with8(&bytes, c.looped, 2),
            "loop flag 2 is neither 0 nor 1".into(),
        ),
        (
            "empty loop",
            l.with64(&bytes, c.loop_end, info.loop_points.unwrap().start as u64),
            "is not inside its".into(),
        ),
        (
            "loop starting at its end",
            l.with64(&bytes, c.loop_start, info.loop_points.unwrap().end as u64),
            "is not inside its".into(),
        ),
        (
            "loop past the end",
            l.with64(&bytes, c.loop_end, frames + 1),
            format!("is not inside its {frames} frames"),
        ),
        (
            "data past the end",
            l.with64(&bytes, c.offset, u64::MAX - 1),
            "runs past the data section".into(),
        ),
        (
            "length one byte short",
            l.with64(&bytes, c.length, info.length - 1),
            format!("the table says {}", info.length - 1),
        ),
        (
            "misaligned",
            l.with64(&bytes, c.offset, info.offset + 2),
            "is not aligned to 4 bytes".into(),
        ),
    ];
    for (what, m, expected) in cases {
        let e = refuse(&m);
        assert!(
            e.contains(&format!("clip {:?}: ", info.key)) && e.contains(&expected),
            "{what}: expected …{expected}…, got {e}"
        );
    }
    // The longest clip allowed is not refused for its frame count: the message is
    // about what is really wrong (the payload is too short for that many frames).
    let e = refuse(&l.with64(&bytes, c.frames, max));
    assert!(
        e.contains("needs") && !e.contains("frames; a clip has"),
        "{max} frames: {e}"
    );
    // A wrong CRC-32 in the table (the payload intact) names the clip too.
    let crc = l.read32(&bytes, c.crc);
    let e = refuse(&l.with32(&bytes, c.crc, crc ^ 1));
    assert!(
        e.contains(&format!("clip {:?} is corrupt", info.key)),
        "{e}"
    );
    // The edges themselves are valid: a loop ending on the last frame, one frame
    // long, and a one-shot marked unlooped.
    let ls = info.loop_points.unwrap().start as u64;
    let m = l.with64(&bytes, c.loop_end, frames);
    assert!(opens(&m), "a loop ending on the last frame");
    let m = l.with64(&bytes, c.loop_end, ls + 1);
    assert!(opens(&m), "a loop one frame long");
    assert_eq!(l.read32(&bytes, l.clips[one_shot].looped) & 0xFF, 0);
}

/// The platform and behaviour fields behind valid checksums.
#[test]
fn platform_and_behaviour_fields_out_of_range_are_refused() {
    let dir = TempDir::new("bundle-index-fields");
    let bytes = bundle_bytes(&dir);
    let l = layout(&bytes);
    let e = refuse(&l.with32(&bytes, l.platform_rate, 7_999));
    assert!(e.contains("platform rate 7999 Hz is out of range"), "{e}");
    for a in [3, 0, 8192] {
        let e = refuse(&l.with32(&bytes, l.alignment, a));
        assert!(
            e.contains(&format!("alignment {a} is not a power of two up to 4096")),
            "{e}"
        );
    }
    // A larger power of two that the clips are not aligned to.
    let e = refuse(&l.with32(&bytes, l.alignment, 4096));
    assert!(e.contains("is not aligned to 4096 bytes"), "{e}");
    let (name, refs) = l
        .behaviours
        .iter()
        .find(|(_, r)| !r.is_empty())
        .expect("a behaviour using clips");
    let n = l.clip_count as u32;
    let e = refuse(&l.with32(&bytes, refs[0], n));
    assert!(
        e.contains(&format!(
            "behaviour {name:?} uses clip {n}, but the table has {n}"
        )),
        "{e}"
    );
    // The last clip is a valid reference.
    assert!(opens(&l.with32(&bytes, refs[0], n - 1)));
}

/// The header's fields and the zero padding: every byte is accounted for.
#[test]
fn header_fields_and_padding_are_checked() {
    let dir = TempDir::new("bundle-header-fields");
    let bytes = bundle_bytes(&dir);
    let l = layout(&bytes);
    let header_crc = |m: &mut Vec<u8>| super::fuzz::reseal(m, l.index_len, l.big);
    let mut m = bytes.clone();
    m[4] = 2;
    header_crc(&mut m);
    let e = refuse(&m);
    assert!(
        e.contains("byte order 2 is neither 0 (little) nor 1 (big)"),
        "{e}"
    );
    for i in 5..8 {
        let mut m = bytes.clone();
        m[i] = 1;
        header_crc(&mut m);
        let e = refuse(&m);
        assert!(
            e.contains("bytes 5..8 of the header are not zero"),
            "byte {i}: {e}"
        );
    }
    let e = refuse(&l.with32(&bytes, 12, 65));
    assert!(e.contains("header size 65 and index offset 64"), "{e}");
    let e = refuse(&l.with64(&bytes, 16, 65));
    assert!(e.contains("header size 64 and index offset 65"), "{e}");
    // Data offset before the index's end, and data running past the file.
    let data_offset = l.read64(&bytes, 32);
    let data_len = l.read64(&bytes, 40);
    let e = refuse(&l.with64(&bytes, 32, l.index_end as u64 - 4));
    assert!(e.contains("truncated: the header places the index"), "{e}");
    let e = refuse(&l.with64(&bytes, 40, data_len + 1));
    assert!(e.contains("but the file has"), "{e}");
    let e = refuse(&l.with64(&bytes, 24, u64::MAX - 10));
    assert!(e.contains("truncated: the header places the index"), "{e}");
    assert_eq!(data_offset + data_len, bytes.len() as u64);
}

/// A big-endian bundle (GameCube: DSP-ADPCM, 32-byte alignment) walks the same way,
/// and every byte of padding, before the data and between clips, must be zero.
#[test]
fn padding_anywhere_must_be_zero() {
    let dir = TempDir::new("bundle-padding");
    let behaviours = fixture_behaviours(&dir);
    export_to(&dir, &behaviours, &Platform::builtin("gamecube").unwrap());
    let bytes = std::fs::read(dir.path("out/animaudio.bundle")).unwrap();
    let l = layout(&bytes);
    assert!(l.big);
    let b = Bundle::from_bytes(&bytes, std::path::Path::new("b")).unwrap();
    let data_offset = l.read64(&bytes, 32) as usize;
    let data_len = l.read64(&bytes, 40);
    assert!(
        data_offset > l.index_end,
        "the fixture leaves padding after the index"
    );
    for at in [l.index_end, data_offset - 1] {
        let mut m = bytes.clone();
        m[at] = 1;
        let e = refuse(&m);
        assert!(
            e.contains("the padding before the data is not zero"),
            "byte {at}: {e}"
        );
    }
    let mut spans: Vec<(u64, u64)> = b
        .clips()
        .iter()
        .map(|c| (c.offset, c.offset + c.length))
        .collect();
    spans.sort_unstable();
    let mut gaps = Vec::new();
    let mut at = 0;
    for (start, end) in spans.into_iter().chain([(data_len, data_len)]) {
        if start > at {
            gaps.push((at, start));
        }
        at = at.max(end);
    }
    assert!(gaps.len() >= 2, "the fixture's clips leave gaps: {gaps:?}");
    for (from, to) in gaps {
        for i in [from, to - 1] {
            let mut m = bytes.clone();
            m[data_offset + i as usize] = 0x80;
            let e = refuse(&m);
            assert!(
                e.contains(&format!(
                    "the padding at data bytes {from}..{to} is not zero"
                )),
                "data byte {i}: {e}"
            );
        }
    }
}
