//! Writing WAV files atomically: into a temporary file beside the target, then
//! renamed over it, so an interrupted render never leaves a half-written file under
//! the target's name.

use std::fs::File;
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Sample encoding of a written WAV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SampleFormat {
    /// 16-bit PCM, rounded to nearest, clipped at full scale.
    #[default]
    Pcm16,
    /// 32-bit IEEE float, exactly the rendered values.
    Float32,
}

/// Why a WAV could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SinkError {
    /// Creating, writing or renaming the file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file being written.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The WAV encoder refused.
    #[error("{}: {source}", path.display())]
    Encode {
        /// The file being written.
        path: PathBuf,
        /// The encoder's error.
        #[source]
        source: hound::Error,
    },
}

fn tmp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "out.wav".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

/// Write interleaved `samples` with `channels` channels at `sample_rate` Hz to `path`, atomically.
///
/// # Errors
/// [`SinkError`] naming the file; the target is untouched and the temporary removed.
pub fn write_wav(
    path: &Path,
    samples: &[f32],
    channels: u16,
    sample_rate: u32,
    format: SampleFormat,
) -> Result<(), SinkError> {
    let tmp = tmp_path(path);
    let result = write_to(&tmp, samples, channels, sample_rate, format).and_then(|()| {
        std::fs::rename(&tmp, path).map_err(|source| SinkError::Io {
            path: path.to_owned(),
            source,
        })
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn write_to(
    tmp: &Path,
    samples: &[f32],
    channels: u16,
    sample_rate: u32,
    format: SampleFormat,
) -> Result<(), SinkError> {
    let bytes =
        encode_wav(samples, channels, sample_rate, format).map_err(|source| SinkError::Encode {
            path: tmp.to_owned(),
            source,
        })?;
    let io = |source| SinkError::Io {
        path: tmp.to_owned(),
        source,
    };
    let mut file = File::create(tmp).map_err(io)?;
    file.write_all(&bytes).map_err(io)?;
    // Make the data durable before the rename makes it visible.
    file.sync_all().map_err(io)
}

/// The bytes of a WAV file holding interleaved `samples`, exactly as
/// [`write_wav`] writes them (so a file on disk can be compared with a render).
/// Non-finite samples are written as 0.
///
/// # Errors
/// The encoder refuses (e.g. more samples than a WAV can hold).
pub fn encode_wav(
    samples: &[f32],
    channels: u16,
    sample_rate: u32,
    format: SampleFormat,
) -> Result<Vec<u8>, hound::Error> {
    let (bits, sample_format) = match format {
        SampleFormat::Pcm16 => (16, hound::SampleFormat::Int),
        SampleFormat::Float32 => (32, hound::SampleFormat::Float),
    };
    let spec = hound::WavSpec {
        channels,
        sample_rate,
        bits_per_sample: bits,
        sample_format,
    };
    let mut cursor = Cursor::new(Vec::with_capacity(
        44 + samples.len() * usize::from(bits / 8),
    ));
    let mut w = hound::WavWriter::new(&mut cursor, spec)?;
    match format {
        SampleFormat::Pcm16 => {
            let mut w16 = w.get_i16_writer(samples.len() as u32);
            for &s in samples {
                let s = if s.is_finite() { s } else { 0.0 };
                w16.write_sample((s * 32768.0).round().clamp(-32768.0, 32767.0) as i16);
            }
            w16.flush()?;
        }
        SampleFormat::Float32 => {
            for &s in samples {
                w.write_sample(if s.is_finite() { s } else { 0.0 })?;
            }
        }
    }
    w.finalize()?;
    Ok(cursor.into_inner())
}
