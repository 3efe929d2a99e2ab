//! WAV encoding: f32 samples to the bytes of a WAV file, all at once
//! ([`encode_wav`], how patches write their banks) or block by block
//! ([`WavEncoder`], how a render streams into a file). Both go through the same
//! per-sample conversion, so a streamed file and an encoded buffer are the same bytes.

use std::io::{Cursor, Seek, Write};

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

/// One f32 sample as 16-bit PCM (the encoder refuses non-finite ones before this;
/// they would map to 0): ×32768, rounded to nearest (ties
/// away from zero), clipped to `-32768..=32767`.
///
/// Not `dasp_sample`'s `f32 → i16`: that one truncates toward zero and assumes
/// `-1.0 <= s < 1.0`, so it would change about half of all samples by one step
/// and every committed bank and render hash with them.
fn pcm16(s: f32) -> i16 {
    let s = if s.is_finite() { s } else { 0.0 };
    (s * 32768.0).round().clamp(-32768.0, 32767.0) as i16
}

/// A WAV being written into `W` block by block: the header first (sizes left
/// open), samples as they come, the sizes patched by [`finish`](Self::finish).
pub struct WavEncoder<W: Write + Seek> {
    writer: hound::WavWriter<W>,
    format: SampleFormat,
    /// Data bytes that may still be written: the RIFF sizes are 32-bit, and hound
    /// counts in a `u32` that would overflow rather than refuse.
    room: u64,
}

impl<W: Write + Seek> std::fmt::Debug for WavEncoder<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WavEncoder")
            .field("spec", &self.writer.spec())
            .field("format", &self.format)
            .finish_non_exhaustive()
    }
}

impl<W: Write + Seek> WavEncoder<W> {
    /// Write the header of a WAV with `channels` interleaved channels at
    /// `sample_rate` Hz.
    ///
    /// # Errors
    /// Writing the header failed.
    pub fn new(
        writer: W,
        channels: u16,
        sample_rate: u32,
        format: SampleFormat,
    ) -> Result<Self, hound::Error> {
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
        Ok(Self {
            writer: hound::WavWriter::new(writer, spec)?,
            format,
            // Less the largest header hound writes (an extensible `fmt `), so the
            // RIFF size fits too.
            room: u64::from(u32::MAX) - 128,
        })
    }

    /// Append interleaved samples (any number; frames may span calls).
    ///
    /// # Errors
    /// Writing failed, the data would pass the 4 GiB a WAV can hold, or a sample is
    /// NaN or infinite (nothing of the block is written: a non-finite sample is a
    /// bug upstream, reported rather than hidden as silence).
    pub fn write(&mut self, samples: &[f32]) -> Result<(), hound::Error> {
        if samples.iter().any(|s| !s.is_finite()) {
            return Err(hound::Error::FormatError(
                "a non-finite sample (NaN or infinity) reached the WAV writer: a bug, please report it",
            ));
        }
        let width = match self.format {
            SampleFormat::Pcm16 => 2,
            SampleFormat::Float32 => 4,
        };
        let bytes = samples.len() as u64 * width;
        if bytes > self.room {
            return Err(hound::Error::FormatError(
                "too long for a WAV file (its sizes are 32-bit: at most 4 GiB of samples)",
            ));
        }
        self.room -= bytes;
        match self.format {
            SampleFormat::Pcm16 => {
                for &s in samples {
                    self.writer.write_sample(pcm16(s))?;
                }
            }
            SampleFormat::Float32 => {
                for &s in samples {
                    self.writer
                        .write_sample(if s.is_finite() { s } else { 0.0 })?;
                }
            }
        }
        Ok(())
    }

    /// Patch the header's sizes and flush. The writer is then done with.
    ///
    /// # Errors
    /// Writing failed, or the samples written are not a whole number of frames.
    pub fn finish(self) -> Result<(), hound::Error> {
        self.writer.finalize()
    }
}

/// The bytes of a WAV file holding interleaved `samples`, exactly as the WAV file
/// sink writes them (so a file on disk can be compared with a render).
///
/// # Errors
/// The encoder refuses (e.g. more samples than a WAV can hold).
pub fn encode_wav(
    samples: &[f32],
    channels: u16,
    sample_rate: u32,
    format: SampleFormat,
) -> Result<Vec<u8>, hound::Error> {
    let width = match format {
        SampleFormat::Pcm16 => 2,
        SampleFormat::Float32 => 4,
    };
    let mut cursor = Cursor::new(Vec::with_capacity(44 + samples.len() * width));
    let mut w = WavEncoder::new(&mut cursor, channels, sample_rate, format)?;
    w.write(samples)?;
    w.finish()?;
    Ok(cursor.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pcm16_rounds_to_nearest_and_clips() {
        assert_eq!(pcm16(0.5 / 32768.0), 1);
        assert_eq!(pcm16(-0.5 / 32768.0), -1);
        assert_eq!(pcm16(0.49 / 32768.0), 0);
        assert_eq!(pcm16(1.0), 32767);
        assert_eq!(pcm16(-1.0), -32768);
        assert_eq!(pcm16(-3.0), -32768);
        assert_eq!(pcm16(f32::NAN), 0);
        assert_eq!(pcm16(f32::INFINITY), 0);
    }

    #[test]
    fn a_wav_written_in_pieces_is_the_wav_written_at_once() {
        let samples: Vec<f32> = (0..3001).map(|i| (i as f32 * 0.013).sin() * 1.1).collect();
        for format in [SampleFormat::Pcm16, SampleFormat::Float32] {
            let whole = encode_wav(&samples, 1, 44_100, format).unwrap();
            let mut cursor = Cursor::new(Vec::new());
            let mut w = WavEncoder::new(&mut cursor, 1, 44_100, format).unwrap();
            for piece in samples.chunks(97) {
                w.write(piece).unwrap();
            }
            w.finish().unwrap();
            assert_eq!(cursor.into_inner(), whole, "{format:?}");
        }
    }
}

#[cfg(test)]
mod limit_tests {
    use std::io::Cursor;

    use super::*;

    /// A WAV's sizes are 32-bit: a render that would pass what the file can hold is
    /// refused with a clear error, counted in bytes of the chosen format (4 a float
    /// sample, 2 a 16-bit one), never written on into a header that wraps round. The
    /// room left is set low here to stand for a file already near 4 GiB.
    #[test]
    fn samples_past_the_room_a_wav_has_left_are_refused_to_the_byte() {
        for (format, width) in [(SampleFormat::Float32, 4), (SampleFormat::Pcm16, 2)] {
            let mut cursor = Cursor::new(Vec::new());
            let mut w = WavEncoder::new(&mut cursor, 1, 48_000, format).unwrap();
            w.room = 100;
            let fits = vec![0.25f32; 100 / width];
            w.write(&fits).unwrap();
            let err = w.write(&[0.25]).unwrap_err().to_string();
            assert!(err.contains("too long for a WAV file"), "{format:?}: {err}");
        }
    }
}
