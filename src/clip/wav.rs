//! WAV decoding into clips.
//!
//! A small, bounds-checked RIFF chunk walker plus sample decoders. We do not use
//! `hound` for reading because we also need the `smpl` chunk (loop points), which
//! hound does not expose, and because we want every malformed input to come back as
//! a [`WavError`] naming the file rather than as a panic.
//!
//! References for the layouts below:
//! - RIFF and `fmt `/`data`: Microsoft/IBM, *Multimedia Programming Interface and
//!   Data Specifications 1.0* (1991), "Waveform Audio File Format".
//! - `WAVE_FORMAT_EXTENSIBLE` and the `KSDATAFORMAT_SUBTYPE_*` GUIDs: Microsoft,
//!   *Multiple Channel Audio Data and WAVE Files* (`mmreg.h`, `ksmedia.h`).
//! - `smpl`: Microsoft, *New Multimedia Data Types and Data Techniques*, rev. 3.0
//!   (1994), "Sampler Chunk".
//!
//! Accepted: integer PCM of 8 (unsigned), 16, 24 and 32 bits, IEEE float of 32 and
//! 64 bits (samples within ±16), mono or stereo, 1 kHz to 768 kHz, plain or extensible
//! headers, in regular files of at most 256 MiB.
//! Integers are scaled by `1 / 2^(bits-1)`, so full-scale negative is exactly -1.0.

use std::path::{Path, PathBuf};

use dasp_sample::{Sample, I24};

use super::{Clip, LoopPoints};

/// Why a WAV file could not be loaded. Every variant names the file, and its
/// message starts with the path: `samples/x.wav: truncated data chunk (...)`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WavError {
    /// The file does not exist.
    #[error("{}: file not found", path.display())]
    NotFound {
        /// The file.
        path: PathBuf,
    },
    /// The file exists but could not be read.
    #[error("{}: could not read file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The bytes are not a RIFF/WAVE file at all (including an empty file).
    #[error("{}: not a WAV file (no RIFF/WAVE header)", path.display())]
    NotWav {
        /// The file.
        path: PathBuf,
    },
    /// A RIFF/WAVE file whose structure is broken: truncated, inconsistent
    /// header fields, an impossible loop, ...
    #[error("{}: {reason}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong, e.g. "truncated data chunk (expected 9600 bytes, found 1200)".
        reason: String,
    },
    /// A well-formed WAV file in an encoding or layout the engine does not load.
    #[error("{}: unsupported {what}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// The feature, e.g. "format tag 0x0011 (IMA ADPCM)" or "6 channels".
        what: String,
    },
    /// The path is not a regular file (a directory, device, FIFO or socket).
    #[error("{}: not a regular file", path.display())]
    NotAFile {
        /// The file.
        path: PathBuf,
    },
    /// The file, or the clip it decodes or converts to, is larger than the engine
    /// loads.
    #[error("{}: too large: {what}", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What is too large, with the limit.
        what: String,
    },
    /// The clip name leads outside the bank (`..`, an absolute path).
    #[error("{}: outside the bank (clip names are paths inside the bank; set clips_outside_bank = true to allow others)", path.display())]
    OutsideBank {
        /// The file the name resolves to.
        path: PathBuf,
    },
    /// A valid WAV file with no sample frames.
    #[error("{}: no audio (zero frames)", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// Load a WAV file into a clip at its own sample rate. The clip is named after the
/// file stem, and takes its loop points from the first loop of a `smpl` chunk.
///
/// # Errors
/// [`WavError::NotFound`] if the file does not exist, [`WavError::Io`] if it cannot
/// be read, and otherwise whatever [`read_wav`] returns.
pub fn load_wav(path: &Path) -> Result<Clip, WavError> {
    let io = |source: std::io::Error| match source.kind() {
        std::io::ErrorKind::NotFound => WavError::NotFound {
            path: path.to_owned(),
        },
        _ => WavError::Io {
            path: path.to_owned(),
            source,
        },
    };
    // Only regular files (a symlink is followed to its target): a device such as
    // /dev/zero would be read until memory runs out, a FIFO would block forever.
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(WavError::NotAFile {
            path: path.to_owned(),
        });
    }
    if meta.len() > MAX_WAV_BYTES {
        return Err(WavError::TooLarge {
            path: path.to_owned(),
            what: format!("{} bytes (at most {MAX_WAV_BYTES})", meta.len()),
        });
    }
    let mut bytes = Vec::new();
    // Read at most one byte past the limit, in case the file grew since.
    std::io::Read::read_to_end(
        &mut std::io::Read::take(std::fs::File::open(path).map_err(io)?, MAX_WAV_BYTES + 1),
        &mut bytes,
    )
    .map_err(io)?;
    if bytes.len() as u64 > MAX_WAV_BYTES {
        return Err(WavError::TooLarge {
            path: path.to_owned(),
            what: format!("more than {MAX_WAV_BYTES} bytes"),
        });
    }
    read_wav(&bytes, path)
}

/// Largest WAV file the loader reads, in bytes (256 MiB).
pub const MAX_WAV_BYTES: u64 = 256 << 20;

/// Lowest sample rate a WAV may declare, in Hz.
pub const MIN_WAV_RATE: u32 = 1_000;

/// Highest sample rate a WAV may declare, in Hz.
pub const MAX_WAV_RATE: u32 = 768_000;

/// Largest magnitude of a float sample. Float WAVs may go past full scale (±1,
/// headroom that a later gain brings back), up to +24 dBFS; beyond that a file
/// is refused as corrupt.
pub const MAX_FLOAT_SAMPLE: f32 = 16.0;

/// Decode WAV bytes into a clip (`path` names the clip, via its stem, and the errors).
///
/// Never panics, whatever the bytes. Unknown chunks (`LIST`, `fact`, `cue `, ...)
/// are skipped. A data chunk that claims more bytes than the file holds is an error
/// rather than being decoded partially, so a half-copied file is noticed.
///
/// # Errors
/// - [`WavError::NotWav`]: no `RIFF`/`WAVE` header (garbage or an empty file).
/// - [`WavError::Malformed`]: truncated header or chunk, missing `fmt ` or `data`
///   chunk, header fields that contradict each other, a data size that is not a
///   whole number of frames, non-finite float samples, or a `smpl` loop outside the
///   audio.
/// - [`WavError::Unsupported`]: compressed encodings, more than 2 channels, or a
///   bit depth outside 8/16/24/32 (integer) and 32/64 (float).
/// - [`WavError::Empty`]: the data chunk holds no frames.
///
/// # Example
/// ```
/// use std::path::Path;
/// use animaudio::clip::{read_wav, WavError};
///
/// // A 44-byte canonical header (16-bit mono PCM at 44.1 kHz) and two frames.
/// let mut bytes = b"RIFF\x28\0\0\0WAVEfmt \x10\0\0\0".to_vec();
/// bytes.extend_from_slice(&[1, 0, 1, 0, 0x44, 0xAC, 0, 0, 0x88, 0x58, 1, 0, 2, 0, 16, 0]);
/// bytes.extend_from_slice(b"data\x04\0\0\0\x00\x40\x00\xC0");
/// let clip = read_wav(&bytes, Path::new("sfx/click.wav"))?;
/// assert_eq!(clip.name, "click");
/// assert_eq!(clip.sample_rate, 44_100.0);
/// assert_eq!(clip.channels, vec![vec![0.5, -0.5]]);
///
/// let err = read_wav(b"not a wav", Path::new("sfx/x.wav")).unwrap_err();
/// assert!(matches!(err, WavError::NotWav { .. }));
/// assert_eq!(err.to_string(), "sfx/x.wav: not a WAV file (no RIFF/WAVE header)");
/// # Ok::<(), WavError>(())
/// ```
pub fn read_wav(bytes: &[u8], path: &Path) -> Result<Clip, WavError> {
    let malformed = |reason: String| WavError::Malformed {
        path: path.to_owned(),
        reason,
    };
    let chunks = walk_chunks(bytes, path)?;
    let fmt_bytes = chunks
        .fmt
        .ok_or_else(|| malformed("no fmt chunk".to_owned()))?;
    let format = parse_fmt(fmt_bytes, path)?;
    let data = chunks
        .data
        .ok_or_else(|| malformed("no data chunk".to_owned()))?;
    let block_align = usize::from(format.block_align);
    if data.len() % block_align != 0 {
        return Err(malformed(format!(
            "data chunk size {} is not a whole number of {}-byte frames",
            data.len(),
            block_align
        )));
    }
    let frames = data.len() / block_align;
    if frames == 0 {
        return Err(WavError::Empty {
            path: path.to_owned(),
        });
    }
    let channels = decode_samples(data, &format, frames, path)?;
    let loop_points = match chunks.smpl {
        Some(smpl) => parse_smpl(smpl, frames, path)?,
        None => None,
    };
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(Clip {
        name,
        sample_rate: f64::from(format.sample_rate),
        channels,
        loop_points,
    })
}

/// The chunks we care about, as slices of the file (each exactly its declared size).
#[derive(Default)]
struct Chunks<'a> {
    fmt: Option<&'a [u8]>,
    data: Option<&'a [u8]>,
    smpl: Option<&'a [u8]>,
}

/// Little-endian `u16` at `at`; callers have checked the bounds.
fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

/// Little-endian `u32` at `at`; callers have checked the bounds.
fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// Printable form of a chunk id for messages (`'LIST'`, or hex when not ASCII).
fn fourcc(id: &[u8]) -> String {
    if id.iter().all(|c| c.is_ascii_graphic() || *c == b' ') {
        format!("'{}'", String::from_utf8_lossy(id))
    } else {
        format!("0x{:02x}{:02x}{:02x}{:02x}", id[0], id[1], id[2], id[3])
    }
}

/// Walk the RIFF chunk list after the 12-byte `RIFF <size> WAVE` header.
///
/// Each chunk is `id[4] size:u32le payload[size]`, followed by one pad byte when
/// `size` is odd (RIFF spec, "Chunks"). Each chunk's size is checked against the
/// real end of the file.
fn walk_chunks<'a>(bytes: &'a [u8], path: &Path) -> Result<Chunks<'a>, WavError> {
    let malformed = |reason: String| WavError::Malformed {
        path: path.to_owned(),
        reason,
    };
    if bytes.len() < 12 {
        // A non-empty prefix of a RIFF header is a truncated WAV, anything else is not one.
        return if !bytes.is_empty() && b"RIFF".starts_with(&bytes[..bytes.len().min(4)]) {
            Err(malformed(format!(
                "truncated RIFF header ({} of 12 bytes)",
                bytes.len()
            )))
        } else {
            Err(WavError::NotWav {
                path: path.to_owned(),
            })
        };
    }
    match &bytes[0..4] {
        b"RIFF" => {}
        b"RIFX" => {
            return Err(WavError::Unsupported {
                what: "big-endian RIFX file".to_owned(),
                path: path.to_owned(),
            })
        }
        b"RF64" => {
            return Err(WavError::Unsupported {
                what: "RF64 (64-bit RIFF) file".to_owned(),
                path: path.to_owned(),
            })
        }
        _ => {
            return Err(WavError::NotWav {
                path: path.to_owned(),
            })
        }
    }
    if &bytes[8..12] != b"WAVE" {
        return Err(WavError::NotWav {
            path: path.to_owned(),
        });
    }
    // Where the RIFF form says it ends. Streaming writers leave this 0 or 0xFFFFFFFF,
    // and some tools append chunks without updating it, so the walk goes on to the
    // end of the file; past `riff_end` a chunk that does not fit is trailing junk and
    // ends the walk quietly instead of being an error.
    let riff_end = u64::from(u32_at(bytes, 4)) + 8;
    let mut chunks = Chunks::default();
    let mut at = 12usize;
    // Fewer than 8 bytes left cannot hold a chunk header: trailing junk.
    while bytes.len().saturating_sub(at) >= 8 {
        let id = &bytes[at..at + 4];
        let size = u32_at(bytes, at + 4) as usize;
        let body = at + 8;
        let available = bytes.len() - body;
        if size > available {
            if at as u64 >= riff_end {
                break;
            }
            return Err(malformed(if id == b"data" {
                format!("truncated data chunk (expected {size} bytes, found {available})")
            } else {
                format!(
                    "chunk {} at offset {at} claims {size} bytes but only {available} remain",
                    fourcc(id)
                )
            }));
        }
        let payload = &bytes[body..body + size];
        match id {
            b"fmt " => {
                chunks.fmt.get_or_insert(payload);
            }
            b"data" => {
                chunks.data.get_or_insert(payload);
            }
            b"smpl" => {
                chunks.smpl.get_or_insert(payload);
            }
            _ => {}
        }
        // Odd sizes are followed by a pad byte; a missing pad at the very end is tolerated.
        at = body + size + (size & 1);
    }
    Ok(chunks)
}

/// How samples are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    /// Integer PCM (8-bit unsigned, wider signed).
    Int,
    /// IEEE 754 float.
    Float,
}

/// The validated contents of a `fmt ` chunk.
#[derive(Debug)]
struct Format {
    encoding: Encoding,
    channels: u16,
    sample_rate: u32,
    block_align: u16,
    /// Container bits per sample (8, 16, 24, 32 or 64).
    bits: u16,
}

/// `WAVE_FORMAT_PCM` (mmreg.h).
const TAG_PCM: u16 = 0x0001;
/// `WAVE_FORMAT_IEEE_FLOAT` (mmreg.h).
const TAG_FLOAT: u16 = 0x0003;
/// `WAVE_FORMAT_EXTENSIBLE` (mmreg.h).
const TAG_EXTENSIBLE: u16 = 0xFFFE;
/// Bytes 2..16 of every `KSDATAFORMAT_SUBTYPE_*` GUID derived from a format tag
/// (`{tag-0000-0010-8000-00AA00389B71}`, ksmedia.h), as stored little-endian.
const GUID_TAIL: [u8; 14] = [
    0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80, 0x00, 0x00, 0xAA, 0x00, 0x38, 0x9B, 0x71,
];

/// A human name for the compressed formats people are most likely to feed us.
fn tag_name(tag: u16) -> &'static str {
    match tag {
        0x0002 => "MS ADPCM",
        0x0006 => "A-law",
        0x0007 => "mu-law",
        0x0011 => "IMA ADPCM",
        0x0031 => "GSM 6.10",
        0x0050 => "MPEG",
        0x0055 => "MPEG layer 3",
        0x00FF => "AAC",
        _ => "unknown",
    }
}

/// Parse and validate a `fmt ` chunk (`WAVEFORMATEX`, optionally `WAVEFORMATEXTENSIBLE`).
fn parse_fmt(fmt: &[u8], path: &Path) -> Result<Format, WavError> {
    let malformed = |reason: String| WavError::Malformed {
        path: path.to_owned(),
        reason,
    };
    let unsupported = |what: String| WavError::Unsupported {
        what,
        path: path.to_owned(),
    };
    if fmt.len() < 16 {
        return Err(malformed(format!(
            "fmt chunk too short ({} of at least 16 bytes)",
            fmt.len()
        )));
    }
    let mut tag = u16_at(fmt, 0);
    let channels = u16_at(fmt, 2);
    let sample_rate = u32_at(fmt, 4);
    // Bytes 8..12 are the average byte rate: informative only, often wrong, ignored.
    let block_align = u16_at(fmt, 12);
    let bits = u16_at(fmt, 14);

    if tag == TAG_EXTENSIBLE {
        // cbSize(2) wValidBitsPerSample(2) dwChannelMask(4) SubFormat(16) after byte 16.
        if fmt.len() < 40 {
            return Err(malformed(format!(
                "extensible fmt chunk too short ({} of 40 bytes)",
                fmt.len()
            )));
        }
        let valid_bits = u16_at(fmt, 18);
        let guid = &fmt[24..40];
        if guid[2..] != GUID_TAIL {
            return Err(unsupported(format!(
                "extensible sub-format GUID {}",
                guid.iter().map(|b| format!("{b:02x}")).collect::<String>()
            )));
        }
        // Valid bits below the container size are fine: the low bits are zero and
        // scaling by the container size gives the right value. More is impossible.
        if valid_bits > bits {
            return Err(malformed(format!(
                "{valid_bits} valid bits in a {bits}-bit container"
            )));
        }
        tag = u16_at(guid, 0);
    }

    let encoding = match tag {
        TAG_PCM => Encoding::Int,
        TAG_FLOAT => Encoding::Float,
        other => {
            return Err(unsupported(format!(
                "format tag 0x{other:04x} ({})",
                tag_name(other)
            )))
        }
    };
    if channels == 0 {
        return Err(malformed("zero channels".to_owned()));
    }
    if channels > 2 {
        return Err(unsupported(format!(
            "{channels} channels (only mono and stereo load)"
        )));
    }
    if sample_rate == 0 {
        return Err(malformed("zero sample rate".to_owned()));
    }
    if !(MIN_WAV_RATE..=MAX_WAV_RATE).contains(&sample_rate) {
        return Err(unsupported(format!(
            "sample rate {sample_rate} Hz (clips load at {MIN_WAV_RATE}..={MAX_WAV_RATE} Hz)"
        )));
    }
    if bits == 0 {
        return Err(malformed("zero bits per sample".to_owned()));
    }
    let bits_ok = match encoding {
        Encoding::Int => matches!(bits, 8 | 16 | 24 | 32),
        Encoding::Float => matches!(bits, 32 | 64),
    };
    if !bits_ok {
        return Err(unsupported(match encoding {
            Encoding::Int => format!("{bits}-bit integer PCM"),
            Encoding::Float => format!("{bits}-bit float"),
        }));
    }
    let expected_align = u32::from(channels) * u32::from(bits / 8);
    if u32::from(block_align) != expected_align {
        return Err(malformed(format!(
            "block align {block_align} inconsistent with {channels} channel(s) of {bits} bits \
             (expected {expected_align})"
        )));
    }
    Ok(Format {
        encoding,
        channels,
        sample_rate,
        block_align,
        bits,
    })
}

/// Decode interleaved little-endian frames into planar f32 channels.
///
/// `data.len()` is exactly `frames * block_align` (checked by the caller).
fn decode_samples(
    data: &[u8],
    format: &Format,
    frames: usize,
    path: &Path,
) -> Result<Vec<Vec<f32>>, WavError> {
    let n_ch = usize::from(format.channels);
    let width = usize::from(format.bits / 8);
    let mut channels: Vec<Vec<f32>> = (0..n_ch).map(|_| Vec::with_capacity(frames)).collect();
    for (i, sample) in data.chunks_exact(width).enumerate() {
        // dasp's integer → f32 conversions divide by 2^(bits-1), as this loader
        // always has; the tests below check them against the formulas they replaced.
        let value = match (format.encoding, width) {
            (Encoding::Int, 1) => sample[0].to_sample::<f32>(),
            (Encoding::Int, 2) => i16::from_le_bytes([sample[0], sample[1]]).to_sample::<f32>(),
            (Encoding::Int, 3) => {
                // Put the 24 bits at the top of an i32 and shift back down to sign-extend.
                let v = i32::from_le_bytes([0, sample[0], sample[1], sample[2]]) >> 8;
                I24::new_unchecked(v).to_sample::<f32>()
            }
            (Encoding::Int, _) => {
                i32::from_le_bytes([sample[0], sample[1], sample[2], sample[3]]).to_sample::<f32>()
            }
            (Encoding::Float, 4) => {
                f32::from_le_bytes([sample[0], sample[1], sample[2], sample[3]])
            }
            (Encoding::Float, _) => {
                let mut b = [0u8; 8];
                b.copy_from_slice(&sample[..8]);
                f64::from_le_bytes(b) as f32
            }
        };
        if !value.is_finite() {
            return Err(WavError::Malformed {
                path: path.to_owned(),
                reason: format!("non-finite float sample at frame {}", i / n_ch),
            });
        }
        if value.abs() > MAX_FLOAT_SAMPLE {
            return Err(WavError::Malformed {
                path: path.to_owned(),
                reason: format!(
                    "float sample {value:e} at frame {} is beyond ±{MAX_FLOAT_SAMPLE} (+24 dBFS)",
                    i / n_ch
                ),
            });
        }
        channels[i % n_ch].push(value);
    }
    Ok(channels)
}

/// Read the first sample loop of a `smpl` chunk, if it has one.
///
/// Layout: nine `u32` header fields (manufacturer, product, sample period, MIDI
/// unity note, pitch fraction, SMPTE format, SMPTE offset, number of loops, sampler
/// data size), then 24-byte loops: identifier, type, start, end, fraction, play
/// count. `start` and `end` are sample frames and `end` is *inclusive*. The loop
/// type (forward, ping-pong, backward) is ignored: the engine loops forward.
fn parse_smpl(smpl: &[u8], frames: usize, path: &Path) -> Result<Option<LoopPoints>, WavError> {
    let malformed = |reason: String| WavError::Malformed {
        path: path.to_owned(),
        reason,
    };
    if smpl.len() < 36 {
        return Err(malformed(format!(
            "smpl chunk too short ({} of at least 36 bytes)",
            smpl.len()
        )));
    }
    let loops = u32_at(smpl, 28);
    if loops == 0 {
        return Ok(None);
    }
    if smpl.len() < 36 + 24 {
        return Err(malformed(format!(
            "smpl loop truncated (chunk has {} bytes, a loop needs 60)",
            smpl.len()
        )));
    }
    let start = u64::from(u32_at(smpl, 36 + 8));
    let end_inclusive = u64::from(u32_at(smpl, 36 + 12));
    let end = end_inclusive + 1;
    if end <= start {
        return Err(malformed(format!(
            "smpl loop {start}..={end_inclusive} ends before it starts"
        )));
    }
    if end > frames as u64 {
        return Err(malformed(format!(
            "smpl loop {start}..={end_inclusive} ends past the last frame ({frames} frames)"
        )));
    }
    Ok(Some(LoopPoints {
        start: start as usize,
        end: end as usize,
    }))
}

#[cfg(test)]
mod tests {
    //! dasp's conversions against the ones this loader had before it used dasp:
    //! decoded clips feed every render, so one ulp would change output.
    use dasp_sample::{Sample, I24};

    fn same(a: f32, b: f32) -> bool {
        a.to_bits() == b.to_bits()
    }

    #[test]
    fn eight_sixteen_and_twenty_four_bits_are_bit_identical_for_every_value() {
        for s in 0..=u8::MAX {
            assert!(
                same(s.to_sample::<f32>(), (f32::from(s) - 128.0) / 128.0),
                "{s}"
            );
        }
        for s in i16::MIN..=i16::MAX {
            assert!(same(s.to_sample::<f32>(), f32::from(s) / 32_768.0), "{s}");
        }
        for v in -(1 << 23)..(1 << 23) {
            let got = I24::new_unchecked(v).to_sample::<f32>();
            assert!(same(got, v as f32 / 8_388_608.0), "{v}");
        }
    }

    #[test]
    fn thirty_two_bits_round_once_like_the_exact_f64_quotient() {
        // dasp rounds `v as f32` then scales by 2^-31 (exact); the old formula
        // scaled exactly in f64 then rounded once. Scaling by a power of two
        // commutes with rounding when nothing is subnormal, so they agree. Checked
        // where rounding decides: around every halfway point between neighbouring
        // f32s, in each binade above 2^24 (strided), with both signs, plus the ends.
        let old = |v: i32| (f64::from(v) / 2_147_483_648.0) as f32;
        let check = |v: i32| assert!(same(v.to_sample::<f32>(), old(v)), "{v}");
        for shift in 1..=7u32 {
            let (lo, hi) = (1i64 << (23 + shift), 1i64 << (24 + shift));
            let step = 1i64 << shift;
            let mut base = lo;
            while base < hi {
                for d in [-1, 0, 1] {
                    let v = (base + step / 2 + d) as i32;
                    check(v);
                    check(-v);
                }
                base += step * 997;
            }
        }
        for v in [
            i32::MIN,
            i32::MIN + 1,
            -1,
            0,
            1,
            (1 << 24) + 1,
            i32::MAX - 1,
            i32::MAX,
        ] {
            check(v);
        }
        for v in (-(1 << 20)..(1 << 20)).map(|k: i32| k.wrapping_mul(2_047)) {
            check(v);
        }
    }
}
