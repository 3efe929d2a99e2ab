//! Loose files: `.vag` (PS-ADPCM), `.dsp` (DSP-ADPCM) and WAV (PCM16, IMA 0x0011,
//! Xbox 0x0069), written and read back. Skeleton: writers and readers follow.

use super::{CodecError, Encoded};

/// A `.vag` file (mono PS-ADPCM).
///
/// # Errors
/// The clip is not mono PS-ADPCM.
pub fn write_vag(_enc: &Encoded) -> Result<Vec<u8>, CodecError> {
    todo!()
}

/// A `.dsp` file (mono DSP-ADPCM).
///
/// # Errors
/// The clip is not mono DSP-ADPCM.
pub fn write_dsp(_enc: &Encoded) -> Result<Vec<u8>, CodecError> {
    todo!()
}

/// A WAV file: PCM16, IMA (0x0011) or Xbox (0x0069), chosen by the codec.
///
/// # Errors
/// The codec has no WAV form.
pub fn write_wav(_enc: &Encoded) -> Result<Vec<u8>, CodecError> {
    todo!()
}

/// Reads a `.vag` file.
///
/// # Errors
/// Truncated or corrupt input.
pub fn read_vag(_bytes: &[u8]) -> Result<Encoded, CodecError> {
    todo!()
}

/// Reads a `.dsp` file.
///
/// # Errors
/// Truncated or corrupt input.
pub fn read_dsp(_bytes: &[u8]) -> Result<Encoded, CodecError> {
    todo!()
}

/// Reads a WAV file holding PCM16, IMA (0x0011) or Xbox (0x0069).
///
/// # Errors
/// Truncated or corrupt input, or another format.
pub fn read_wav_adpcm(_bytes: &[u8]) -> Result<Encoded, CodecError> {
    todo!()
}
