//! WAV decoding into clips. (Stub: being written.)

use std::path::{Path, PathBuf};

use super::Clip;

/// Why a WAV file could not be loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WavError {
    /// The file does not exist.
    #[error("{path}: file not found")]
    NotFound {
        /// The file.
        path: PathBuf,
    },
}

/// Load a WAV file into a clip at its own sample rate.
///
/// # Errors
/// See [`WavError`].
pub fn load_wav(path: &Path) -> Result<Clip, WavError> {
    Err(WavError::NotFound {
        path: path.to_owned(),
    })
}

/// Decode WAV bytes (`path` names them in errors).
///
/// # Errors
/// See [`WavError`].
pub fn read_wav(_bytes: &[u8], path: &Path) -> Result<Clip, WavError> {
    Err(WavError::NotFound {
        path: path.to_owned(),
    })
}
