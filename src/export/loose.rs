//! `--loose`: every clip also as a standalone file in its platform's own format,
//! for the platform's tools and for checking with other decoders:
//! `loose/<bank>/<clip>.vag|.dsp|.wav`. `.vag` and `.dsp` are mono formats, so a
//! stereo clip becomes two files, `<clip>.L.vag` and `<clip>.R.vag`. A file is
//! written only when its bytes change.

use std::path::{Path, PathBuf};

use super::{loose_extension, Item};
use crate::bundle::{write_atomic, Bundle};
use crate::codec::{container, Codec, CodecExtra, Encoded};

type Failure = (PathBuf, std::io::Error);

/// A file name for a bundle key: `name`, `name.loop`, `name.loop-A-B`.
fn stem(key: &str) -> String {
    match key.split_once('@') {
        None => key.to_owned(),
        Some((name, "loop")) => format!("{name}.loop"),
        Some((name, range)) => format!("{name}.loop-{}", range.replace("..", "-")),
    }
}

/// The mono halves of a stereo PS-ADPCM (frames interleaved, 16 bytes each) or
/// DSP-ADPCM (channels one after the other) payload; anything else as it is.
fn split(enc: &Encoded) -> Vec<(Option<&'static str>, Encoded)> {
    let stereo = enc.channels == 2;
    match enc.codec {
        Codec::PsAdpcm if stereo => ["L", "R"]
            .iter()
            .enumerate()
            .map(|(c, side)| {
                let data = enc
                    .data
                    .chunks(16)
                    .skip(c)
                    .step_by(2)
                    .flatten()
                    .copied()
                    .collect();
                (Some(*side), mono(enc, data, CodecExtra::default()))
            })
            .collect(),
        Codec::DspAdpcm if stereo => {
            let half = enc.data.len() / 2;
            ["L", "R"]
                .iter()
                .enumerate()
                .map(|(c, side)| {
                    let extra = CodecExtra {
                        dsp: enc.extra.dsp.get(c).copied().into_iter().collect(),
                    };
                    let data = enc.data[c * half..(c + 1) * half].to_vec();
                    (Some(*side), mono(enc, data, extra))
                })
                .collect()
        }
        _ => vec![(None, enc.clone())],
    }
}

fn mono(enc: &Encoded, data: Vec<u8>, extra: CodecExtra) -> Encoded {
    Encoded {
        channels: 1,
        data,
        extra,
        ..enc.clone()
    }
}

/// Write `enc` as `dir/loose/<bank>/<stem>.<ext>` unless the file already holds
/// those bytes. Returns the files written.
fn write_one(it: &Item, enc: &Encoded, dir: &Path) -> Result<usize, Failure> {
    let mut written = 0;
    for (side, part) in split(enc) {
        let ext = loose_extension(part.codec);
        let name = match side {
            Some(s) => format!("{}.{s}.{ext}", stem(&it.key)),
            None => format!("{}.{ext}", stem(&it.key)),
        };
        let path = dir.join("loose").join(&it.bank).join(name);
        let bytes = match part.codec {
            Codec::PsAdpcm => container::write_vag(&part),
            Codec::DspAdpcm => container::write_dsp(&part),
            Codec::Pcm16 | Codec::Ima | Codec::XboxAdpcm => container::write_wav(&part),
        }
        .map_err(|e| (path.clone(), std::io::Error::other(e.to_string())))?;
        if std::fs::read(&path).is_ok_and(|old| old == bytes) {
            continue;
        }
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| (parent.to_owned(), e))?;
        }
        write_atomic(&path, &bytes).map_err(|e| (path.clone(), e))?;
        written += 1;
    }
    Ok(written)
}

/// Every clip of a fresh export.
pub(super) fn write_all(
    items: &[Item],
    encoded: &[&Encoded],
    dir: &Path,
) -> Result<usize, Failure> {
    let mut n = 0;
    for (it, enc) in items.iter().zip(encoded) {
        n += write_one(it, enc, dir)?;
    }
    Ok(n)
}

/// Every clip of an up-to-date bundle (same inputs, so the same clips in the same
/// order as `items`).
pub(super) fn from_bundle(b: &Bundle, items: &[Item], dir: &Path) -> Result<usize, Failure> {
    let mut n = 0;
    for (it, c) in items.iter().zip(b.clips()) {
        let extra = CodecExtra::from_bytes(c.codec, c.channels, &c.extra)
            .map_err(|e| (b.path().to_owned(), std::io::Error::other(e.to_string())))?;
        let enc = Encoded {
            codec: c.codec,
            channels: c.channels,
            rate: c.rate,
            frames: c.frames,
            loop_points: c.loop_points,
            data: b.payload(c).to_vec(),
            extra,
        };
        n += write_one(it, &enc, dir)?;
    }
    Ok(n)
}
