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
    /// Whether clip names must stay inside `dir`.
    confined: bool,
}

impl Bank {
    /// A bank rooted at `dir`. Clip names are paths inside it (`debris/debris_01`);
    /// a name with `..`, a root or a drive is refused by [`load`](Self::load).
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self {
            dir: dir.into(),
            confined: true,
        }
    }

    /// A bank rooted at `dir` whose clip names may lead anywhere (a behaviour's
    /// `clips_outside_bank = true`).
    pub fn unconfined(dir: impl Into<PathBuf>) -> Self {
        Self {
            dir: dir.into(),
            confined: false,
        }
    }

    /// Whether a clip name stays inside the bank: relative, with no `..` (checked
    /// on the name as written; a symbolic link inside the bank is followed).
    pub fn is_inside(name: &str) -> bool {
        use std::path::Component;
        !name.contains('\\')
            && Path::new(name)
                .components()
                .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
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
        if self.confined && !Self::is_inside(name) {
            return Err(WavError::OutsideBank {
                path: self.path_of(name),
            });
        }
        load_wav(&self.path_of(name))
    }
}
