//! Banks: named sets of clips, one directory of WAV files each.

use std::path::{Path, PathBuf};

use super::{load_wav, Clip, WavError};

/// A directory of WAV files; a clip's name is its file stem.
///
/// Opening a bank reads no audio: clips are decoded only when a behaviour asks for
/// them, so a bank can hold far more than one scene uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Bank {
    dir: PathBuf,
}

impl Bank {
    /// A bank rooted at `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file a clip name resolves to (`name.wav`, or `name` if it already ends
    /// in `.wav`).
    pub fn path_of(&self, name: &str) -> PathBuf {
        if name.to_ascii_lowercase().ends_with(".wav") {
            self.dir.join(name)
        } else {
            self.dir.join(format!("{name}.wav"))
        }
    }

    /// Clip names present in the directory, sorted.
    ///
    /// # Errors
    /// The directory cannot be read.
    pub fn names(&self) -> std::io::Result<Vec<String>> {
        let mut names: Vec<String> = std::fs::read_dir(&self.dir)?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("wav")))
            .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
            .collect();
        names.sort();
        Ok(names)
    }

    /// Decode one clip at its own rate.
    ///
    /// # Errors
    /// [`WavError`] naming the file.
    pub fn load(&self, name: &str) -> Result<Clip, WavError> {
        load_wav(&self.path_of(name))
    }
}
