//! The bundle's bytes: writing them, and reading them back with every length,
//! count, offset and checksum checked before it is trusted.
//!
//! ```text
//! header, 64 bytes
//!   0  "AMAB"                      magic
//!   4  u8 byte order (0 little, 1 big), 3 zero bytes; every integer below uses it
//!   8  u32 version (FORMAT_VERSION)
//!  12  u32 header size (64)
//!  16  u64 index offset            (64)
//!  24  u64 index length
//!  32  u64 data offset             (a multiple of the alignment)
//!  40  u64 data length
//!  48  u64 input hash              (export inputs; equal ⇒ nothing to rewrite)
//!  56  u32 CRC-32 of the index
//!  60  u32 CRC-32 of bytes 0..60
//! index
//!   str platform; u32 rate; u64 budget; u64 reserved; u32 alignment
//!   u32 behaviours, each: str name; str path; str source; u32 n; n × u32 clip
//!   u32 clips, each: str key; u8 codec; u8 channels; u32 rate; u64 frames;
//!     u8 looped; u64 loop start; u64 loop end; u64 offset (in data); u64 length;
//!     u32 extra length + bytes; u32 CRC-32 of the clip's data; u32 source rate;
//!     u64 exact rate (f64 bits: a loop stretched to whole frames moves it a little)
//!   u32 scenes (version 2 on), each: str name; str path; str source;
//!     u32 n; n × u32 behaviour (one per emitter, in the scene file's order)
//! data: each clip's payload at its offset, zero padding between
//! ```
//! `str` is a u32 byte length and UTF-8.
//!
//! Version 2 added the scene section (`export SCENE`); version 1 bundles, which
//! end at the clip table, are still read (as holding no scene).

use super::checksum::crc32;
use super::{BundleError, BundlePlatform, BundledBehavior, BundledClip, BundledScene, Contents};
use crate::clip::LoopPoints;
use crate::codec::Codec;
use crate::platform::ByteOrder;

/// Magic bytes at the start of every bundle.
pub const MAGIC: [u8; 4] = *b"AMAB";
/// The version this build writes (and the newest it reads).
pub const FORMAT_VERSION: u32 = 2;
/// The oldest version this build reads (1: no scene section).
pub const OLDEST_VERSION: u32 = 1;
const HEADER: usize = 64;

/// Most behaviours one bundle may hold.
pub const MAX_BEHAVIOURS: usize = 4096;
/// Most scenes one bundle may hold.
pub const MAX_SCENES: usize = 4096;
/// Most emitters of one bundled scene (a scene file allows fewer).
pub const MAX_SCENE_EMITTERS: usize = 65_536;
/// Most clips one bundle may hold.
pub const MAX_CLIPS: usize = 65_536;
/// Longest string (a behaviour's source) in bytes.
pub const MAX_STRING: usize = 1 << 20;
/// Most bytes of codec extra data per clip.
pub const MAX_EXTRA: usize = 4096;
/// Largest bundle file read: 1 GiB.
pub const MAX_BUNDLE_BYTES: u64 = 1 << 30;

fn codec_id(c: Codec) -> u8 {
    match c {
        Codec::Pcm16 => 0,
        Codec::Ima => 1,
        Codec::XboxAdpcm => 2,
        Codec::PsAdpcm => 3,
        Codec::DspAdpcm => 4,
    }
}

fn codec_of(id: u8) -> Option<Codec> {
    Some(match id {
        0 => Codec::Pcm16,
        1 => Codec::Ima,
        2 => Codec::XboxAdpcm,
        3 => Codec::PsAdpcm,
        4 => Codec::DspAdpcm,
        _ => return None,
    })
}

struct Writer {
    out: Vec<u8>,
    big: bool,
}

impl Writer {
    fn u8(&mut self, v: u8) {
        self.out.push(v);
    }
    fn u32(&mut self, v: u32) {
        let b = if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        self.out.extend_from_slice(&b);
    }
    fn u64(&mut self, v: u64) {
        let b = if self.big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        self.out.extend_from_slice(&b);
    }
    fn bytes(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.out.extend_from_slice(b);
    }
}

/// The bytes of a bundle holding `contents`, whose clip payloads are `payloads`
/// (in clip order; offsets are assigned here, aligned to the platform's alignment).
/// Each clip's `crc` must already be its payload's [`crc32`]: the exporter takes
/// them as each clip is encoded, on every core, rather than here one after another.
pub(crate) fn write(contents: &mut Contents, payloads: &[&[u8]]) -> Vec<u8> {
    let big = contents.platform.byte_order == ByteOrder::Big;
    let align = u64::from(contents.platform.alignment.max(1));
    let mut offset = 0u64;
    for (clip, p) in contents.clips.iter_mut().zip(payloads) {
        clip.offset = offset;
        clip.length = p.len() as u64;
        debug_assert_eq!(clip.crc, crc32(p), "{}: the payload's CRC", clip.key);
        offset = (offset + clip.length).div_ceil(align) * align;
    }
    let data_len = offset;
    let mut w = Writer {
        out: Vec::new(),
        big,
    };
    let p = &contents.platform;
    w.bytes(p.name.as_bytes());
    w.u32(p.rate);
    w.u64(p.budget_bytes);
    w.u64(p.reserved_bytes);
    w.u32(p.alignment);
    w.u32(contents.behaviours.len() as u32);
    for b in &contents.behaviours {
        w.bytes(b.name.as_bytes());
        w.bytes(b.path.as_bytes());
        w.bytes(b.source.as_bytes());
        w.u32(b.clips.len() as u32);
        for &c in &b.clips {
            w.u32(c);
        }
    }
    w.u32(contents.clips.len() as u32);
    for c in &contents.clips {
        w.bytes(c.key.as_bytes());
        w.u8(codec_id(c.codec));
        w.u8(c.channels as u8);
        w.u32(c.rate);
        w.u64(c.frames as u64);
        let lp = c.loop_points.unwrap_or(LoopPoints { start: 0, end: 0 });
        w.u8(u8::from(c.loop_points.is_some()));
        w.u64(lp.start as u64);
        w.u64(lp.end as u64);
        w.u64(c.offset);
        w.u64(c.length);
        w.bytes(&c.extra);
        w.u32(c.crc);
        w.u32(c.source_rate);
        w.u64(c.exact_rate.to_bits());
    }
    w.u32(contents.scenes.len() as u32);
    for sc in &contents.scenes {
        w.bytes(sc.name.as_bytes());
        w.bytes(sc.path.as_bytes());
        w.bytes(sc.source.as_bytes());
        w.u32(sc.behaviours.len() as u32);
        for &b in &sc.behaviours {
            w.u32(b);
        }
    }
    let index = w.out;
    let index_len = index.len() as u64;
    let data_offset = (HEADER as u64 + index_len).div_ceil(align) * align;
    let mut h = Writer {
        out: Vec::with_capacity((data_offset + data_len) as usize),
        big,
    };
    h.out.extend_from_slice(&MAGIC);
    h.out.extend_from_slice(&[u8::from(big), 0, 0, 0]);
    h.u32(FORMAT_VERSION);
    h.u32(HEADER as u32);
    h.u64(HEADER as u64);
    h.u64(index_len);
    h.u64(data_offset);
    h.u64(data_len);
    h.u64(contents.input_hash);
    h.u32(crc32(&index));
    let crc = crc32(&h.out);
    h.u32(crc);
    h.out.extend_from_slice(&index);
    h.out.resize(data_offset as usize, 0);
    for (clip, p) in contents.clips.iter().zip(payloads) {
        h.out.resize((data_offset + clip.offset) as usize, 0);
        h.out.extend_from_slice(p);
    }
    h.out.resize((data_offset + data_len) as usize, 0);
    h.out
}

/// Reads integers in the bundle's byte order, refusing to run past the end.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    big: bool,
    /// What is being read, for the truncation message.
    what: &'static str,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        match self.bytes.get(self.pos..self.pos.saturating_add(n)) {
            Some(s) if self.pos.checked_add(n).is_some() => {
                self.pos += n;
                Ok(s)
            }
            _ => Err(format!(
                "truncated: {} needs {n} more bytes at byte {} of {}",
                self.what,
                self.pos,
                self.bytes.len()
            )),
        }
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, String> {
        let b: [u8; 4] = self.take(4)?.try_into().expect("4 bytes");
        Ok(if self.big {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        })
    }
    fn u64(&mut self) -> Result<u64, String> {
        let b: [u8; 8] = self.take(8)?.try_into().expect("8 bytes");
        Ok(if self.big {
            u64::from_be_bytes(b)
        } else {
            u64::from_le_bytes(b)
        })
    }
    fn bytes(&mut self, max: usize, field: &str) -> Result<&'a [u8], String> {
        let n = self.u32()? as usize;
        if n > max {
            return Err(format!("{field} is {n} bytes long; at most {max} allowed"));
        }
        self.take(n)
    }
    fn str(&mut self, field: &str) -> Result<String, String> {
        let b = self.bytes(MAX_STRING, field)?;
        String::from_utf8(b.to_vec()).map_err(|_| format!("{field} is not UTF-8"))
    }
    fn count(&mut self, max: usize, field: &str) -> Result<usize, String> {
        let n = self.u32()? as usize;
        if n > max {
            return Err(format!("{n} {field}; a bundle holds at most {max}"));
        }
        Ok(n)
    }
}

/// The header's fixed fields.
pub(crate) struct Header {
    pub(crate) input_hash: u64,
    pub(crate) version: u32,
}

/// Read only the header (for "is this bundle up to date?") of a file of `file_len`
/// bytes: `None` if it is not a valid header of the version this build writes.
pub(crate) fn read_input_hash(bytes: &[u8], file_len: u64) -> Option<u64> {
    header(bytes, file_len)
        .ok()
        .filter(|(h, ..)| h.version == FORMAT_VERSION)
        .map(|(h, ..)| h.input_hash)
}

type Spans = (Header, (usize, usize), (usize, usize), bool);

fn header(bytes: &[u8], file_len: u64) -> Result<Spans, BundleError> {
    let bad = |what: String| BundleError::Corrupt(what);
    if bytes.len() < 4 || bytes[..4] != MAGIC {
        return Err(BundleError::NotABundle);
    }
    if bytes.len() < HEADER {
        return Err(bad(format!(
            "truncated: the header needs {HEADER} bytes, the file has {}",
            bytes.len()
        )));
    }
    let big = match bytes[4] {
        0 => false,
        1 => true,
        b => {
            return Err(bad(format!(
                "byte order {b} is neither 0 (little) nor 1 (big)"
            )))
        }
    };
    if bytes[5..8] != [0, 0, 0] {
        return Err(bad("bytes 5..8 of the header are not zero".into()));
    }
    let mut r = Reader {
        bytes: &bytes[..HEADER],
        pos: 8,
        big,
        what: "the header",
    };
    let version = r.u32().map_err(bad)?;
    if !(OLDEST_VERSION..=FORMAT_VERSION).contains(&version) {
        return Err(BundleError::Version {
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let stored = {
        let b: [u8; 4] = bytes[60..64].try_into().expect("4 bytes");
        if big {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        }
    };
    let computed = crc32(&bytes[..60]);
    if stored != computed {
        return Err(BundleError::Checksum {
            what: "the header".into(),
            stored,
            computed,
        });
    }
    let size = r.u32().map_err(bad)?;
    let index_offset = r.u64().map_err(bad)?;
    let index_len = r.u64().map_err(bad)?;
    let data_offset = r.u64().map_err(bad)?;
    let data_len = r.u64().map_err(bad)?;
    let input_hash = r.u64().map_err(bad)?;
    if size as usize != HEADER || index_offset != HEADER as u64 {
        return Err(bad(format!(
            "header size {size} and index offset {index_offset}; this version has {HEADER}"
        )));
    }
    let index_end = index_offset.checked_add(index_len);
    let data_end = data_offset.checked_add(data_len);
    match (index_end, data_end) {
        (Some(ie), Some(de)) if ie <= data_offset && de <= file_len => {}
        _ => {
            return Err(bad(format!(
                "truncated: the header places the index at {index_offset}+{index_len} and the data at {data_offset}+{data_len}, but the file has {file_len} bytes"
            )))
        }
    }
    Ok((
        Header {
            input_hash,
            version,
        },
        (index_offset as usize, index_len as usize),
        (data_offset as usize, data_len as usize),
        big,
    ))
}

/// Parse and validate a whole bundle: the header and its checksum, the index and its
/// checksum, every count against its limit, every clip's codec, channels, rate,
/// frames, loop, extent and checksum, every behaviour's clip references.
pub(crate) fn read(bytes: &[u8]) -> Result<(Contents, std::ops::Range<usize>), BundleError> {
    let bad = BundleError::Corrupt;
    let (hdr, (io, il), (dof, dl), big) = header(bytes, bytes.len() as u64)?;
    let index = &bytes[io..io + il];
    let stored_crc = {
        let b: [u8; 4] = bytes[56..60].try_into().expect("4 bytes");
        if big {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        }
    };
    let computed = crc32(index);
    if stored_crc != computed {
        return Err(BundleError::Checksum {
            what: "the manifest and clip table".into(),
            stored: stored_crc,
            computed,
        });
    }
    let mut r = Reader {
        bytes: index,
        pos: 0,
        big,
        what: "the manifest",
    };
    let name = r.str("the platform name").map_err(bad)?;
    let rate = r.u32().map_err(bad)?;
    let budget_bytes = r.u64().map_err(bad)?;
    let reserved_bytes = r.u64().map_err(bad)?;
    let alignment = r.u32().map_err(bad)?;
    if !(crate::platform::MIN_RATE..=crate::platform::MAX_RATE).contains(&rate) {
        return Err(bad(format!("platform rate {rate} Hz is out of range")));
    }
    if !alignment.is_power_of_two() || alignment > crate::platform::MAX_ALIGNMENT {
        return Err(bad(format!(
            "alignment {alignment} is not a power of two up to {}",
            crate::platform::MAX_ALIGNMENT
        )));
    }
    let platform = BundlePlatform {
        name,
        rate,
        budget_bytes,
        reserved_bytes,
        alignment,
        byte_order: if big {
            ByteOrder::Big
        } else {
            ByteOrder::Little
        },
    };
    let nb = r.count(MAX_BEHAVIOURS, "behaviours").map_err(bad)?;
    let mut behaviours = Vec::new();
    for i in 0..nb {
        let name = r.str("a behaviour name").map_err(bad)?;
        let path = r.str("a behaviour path").map_err(bad)?;
        let source = r.str("a behaviour's source").map_err(bad)?;
        let n = r.count(MAX_CLIPS, "clips in a behaviour").map_err(bad)?;
        let mut clips = Vec::new();
        for _ in 0..n {
            clips.push(r.u32().map_err(bad)?);
        }
        if name.is_empty() {
            return Err(bad(format!("behaviour {i} has no name")));
        }
        behaviours.push(BundledBehavior {
            name,
            path,
            source,
            clips,
        });
    }
    r.what = "the clip table";
    let nc = r.count(MAX_CLIPS, "clips").map_err(bad)?;
    let mut clips = Vec::new();
    for _ in 0..nc {
        let key = r.str("a clip name").map_err(bad)?;
        let codec_byte = r.u8().map_err(bad)?;
        let channels = u16::from(r.u8().map_err(bad)?);
        let rate = r.u32().map_err(bad)?;
        let frames = r.u64().map_err(bad)?;
        let looped = r.u8().map_err(bad)?;
        let ls = r.u64().map_err(bad)?;
        let le = r.u64().map_err(bad)?;
        let offset = r.u64().map_err(bad)?;
        let length = r.u64().map_err(bad)?;
        let extra = r
            .bytes(MAX_EXTRA, "codec extra data")
            .map_err(bad)?
            .to_vec();
        let crc = r.u32().map_err(bad)?;
        let source_rate = r.u32().map_err(bad)?;
        let exact_rate = f64::from_bits(r.u64().map_err(bad)?);
        let clip_bad = |what: String| BundleError::Corrupt(format!("clip {key:?}: {what}"));
        let Some(codec) = codec_of(codec_byte) else {
            return Err(clip_bad(format!(
                "codec {codec_byte} is not one this version knows (0..=4)"
            )));
        };
        if !(1..=2).contains(&channels) {
            return Err(clip_bad(format!("{channels} channels; a clip has 1 or 2")));
        }
        if !(crate::platform::MIN_RATE..=crate::platform::MAX_RATE).contains(&rate) {
            return Err(clip_bad(format!("rate {rate} Hz is out of range")));
        }
        // The exporter stretches a loop onto the codec's frame grid (up to 28 frames
        // for PS-ADPCM), which moves the rate by up to grid/loop length: 1.2% for a
        // 1024-frame loop, so a 1% bound refused bundles the exporter had just
        // written (fuzz reproducer tests/fuzz/platform-1-113.toml). An octave either
        // way still keeps garbage (0, NaN, 1e300) out of the resampler.
        let r = f64::from(rate);
        if !(exact_rate.is_finite() && (0.5 * r..=2.0 * r).contains(&exact_rate)) {
            return Err(clip_bad(format!(
                "exact rate {exact_rate} Hz is not within an octave of its rate {rate} Hz"
            )));
        }
        if frames == 0 || frames > crate::codec::MAX_FRAMES as u64 {
            return Err(clip_bad(format!(
                "{frames} frames; a clip has 1..={}",
                crate::codec::MAX_FRAMES
            )));
        }
        let frames = frames as usize;
        let loop_points = match looped {
            0 => None,
            1 if ls < le && le <= frames as u64 => Some(LoopPoints {
                start: ls as usize,
                end: le as usize,
            }),
            1 => {
                return Err(clip_bad(format!(
                    "loop {ls}..{le} is not inside its {frames} frames"
                )))
            }
            b => return Err(clip_bad(format!("loop flag {b} is neither 0 nor 1"))),
        };
        let end = offset.checked_add(length);
        if end.is_none_or(|e| e > dl as u64) {
            return Err(clip_bad(format!(
                "its data at {offset}+{length} runs past the data section ({dl} bytes)"
            )));
        }
        if offset % u64::from(alignment) != 0 {
            return Err(clip_bad(format!(
                "its data at {offset} is not aligned to {alignment} bytes"
            )));
        }
        let needed = codec.payload_bytes(usize::from(channels), frames, loop_points.is_some());
        if needed as u64 != length {
            return Err(clip_bad(format!(
                "{codec} needs {needed} bytes for {frames} frames × {channels} channels, the table says {length}"
            )));
        }
        let data = &bytes[dof + offset as usize..dof + (offset + length) as usize];
        let computed = crc32(data);
        if computed != crc {
            return Err(BundleError::Checksum {
                what: format!("clip {key:?}"),
                stored: crc,
                computed,
            });
        }
        let decoder_extra = crate::codec::CodecExtra::from_bytes(codec, channels, &extra)
            .map_err(|e| clip_bad(e.to_string()))?;
        crate::codec::Decoder::new(codec, channels, frames, loop_points, &decoder_extra)
            .map_err(|e| clip_bad(e.to_string()))?;
        clips.push(BundledClip {
            key,
            codec,
            channels,
            rate,
            frames,
            loop_points,
            offset,
            length,
            extra,
            crc,
            source_rate,
            exact_rate,
        });
    }
    // Padding is zero: every byte of the file is accounted for, so no change to it
    // goes unnoticed.
    if bytes[io + il..dof].iter().any(|&b| b != 0) {
        return Err(bad("the padding before the data is not zero".into()));
    }
    let mut spans: Vec<(u64, u64)> = clips
        .iter()
        .map(|c| (c.offset, c.offset + c.length))
        .collect();
    spans.sort_unstable();
    let mut at = 0u64;
    for (start, end) in spans.into_iter().chain([(dl as u64, dl as u64)]) {
        if start > at
            && bytes[dof + at as usize..dof + start as usize]
                .iter()
                .any(|&b| b != 0)
        {
            return Err(bad(format!(
                "the padding at data bytes {at}..{start} is not zero"
            )));
        }
        at = at.max(end);
    }
    let mut scenes = Vec::new();
    if hdr.version >= 2 {
        r.what = "the scene table";
        let ns = r.count(MAX_SCENES, "scenes").map_err(bad)?;
        for i in 0..ns {
            let name = r.str("a scene name").map_err(bad)?;
            let path = r.str("a scene path").map_err(bad)?;
            let source = r.str("a scene's source").map_err(bad)?;
            let n = r
                .count(MAX_SCENE_EMITTERS, "emitters in a scene")
                .map_err(bad)?;
            let mut uses = Vec::new();
            for _ in 0..n {
                uses.push(r.u32().map_err(bad)?);
            }
            if name.is_empty() {
                return Err(bad(format!("scene {i} has no name")));
            }
            if let Some(&b) = uses.iter().find(|&&b| b as usize >= behaviours.len()) {
                return Err(bad(format!(
                    "scene {name:?} uses behaviour {b}, but the bundle has {}",
                    behaviours.len()
                )));
            }
            scenes.push(BundledScene {
                name,
                path,
                source,
                behaviours: uses,
            });
        }
    }
    if r.pos != index.len() {
        let last = if hdr.version >= 2 {
            "the scene table"
        } else {
            "the clip table"
        };
        return Err(bad(format!("{} bytes after {last}", index.len() - r.pos)));
    }
    for b in &behaviours {
        if let Some(&c) = b.clips.iter().find(|&&c| c as usize >= clips.len()) {
            return Err(bad(format!(
                "behaviour {:?} uses clip {c}, but the table has {}",
                b.name,
                clips.len()
            )));
        }
    }
    Ok((
        Contents {
            platform,
            behaviours,
            clips,
            scenes,
            input_hash: hdr.input_hash,
        },
        dof..dof + dl,
    ))
}
