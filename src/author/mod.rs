//! Authoring behaviours and patches from the command line, as a library: new files
//! from a folder of clips ([`new_behavior`], [`new_patch`]), edits that keep a file's
//! comments and layout ([`Edit`], [`edit_source`]), the JSON Schemas editors
//! check files against (`schema`, feature `schema`), and live reload: a [`Watch`]
//! on a behaviour and its clips, and [`crossfade_to`] to swap a new version in.
//!
//! Everything works on text and [`toml_edit`] documents: an edit changes the value it
//! names and nothing else, so a file is byte-identical but for that value. An edit
//! that would make the file invalid is refused with the validation's diagnostics,
//! and files are written atomically ([`write_atomic`]).
//!
//! ```no_run
//! use animaudio::author::{edit_source, Edit, FileKind};
//! use std::path::Path;
//!
//! let path = Path::new("behaviors/car_engine.toml");
//! let before = std::fs::read_to_string(path)?;
//! let edit = Edit::parse(&["set", "crossfader.law", "equal-gain"])?;
//! let after = edit_source(&before, path, FileKind::Behaviour, &[edit])?;
//! animaudio::author::write_atomic(path, &after)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod diff;
mod edit;
mod names;
mod new;
#[cfg(feature = "schema")]
pub mod schema;
mod watch;

use std::io::Write as _;
use std::path::{Path, PathBuf};

pub use diff::unified_diff;
pub use edit::{edit_source, Edit, FileKind, EDIT_USAGE};
pub use new::{new_behavior, new_patch, NewBehavior};
pub use watch::{crossfade_to, Watch};

use crate::behavior::{Behavior, Diagnostic};
use crate::program::{CompileOptions, Program};
use crate::synth::Patch;

/// Why a file could not be created or edited.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AuthorError {
    /// A file or folder could not be read or written.
    #[error("{}: cannot read or write it", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The result would be invalid: the file is left as it was.
    #[error("{}", list(.0))]
    Invalid(Vec<Diagnostic>),
    /// The edit itself cannot be carried out (no such field, a malformed value).
    #[error("{0}")]
    Edit(String),
    /// `new` would overwrite a file.
    #[error("{}: already exists (choose another name, or pass --force)", .0.display())]
    Exists(PathBuf),
}

fn list(d: &[Diagnostic]) -> String {
    d.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}

impl AuthorError {
    fn io(path: &Path, source: std::io::Error) -> Self {
        AuthorError::Io {
            path: path.to_owned(),
            source,
        }
    }
}

/// Check behaviour or patch text as if it were the file at `path`: parse, validate
/// and (for a behaviour) compile, so that missing clips are caught too.
///
/// # Errors
/// [`AuthorError::Invalid`] with every problem found.
pub fn check(source: &str, path: &Path, kind: FileKind) -> Result<(), AuthorError> {
    let diagnostics = match kind {
        FileKind::Behaviour => Behavior::parse(source, path)
            .and_then(|b| Program::compile(&b, &CompileOptions::default()).map(|_| ()))
            .map_err(|e| e.diagnostics()),
        FileKind::Patch => Patch::parse(source, path)
            .map(|_| ())
            .map_err(|e| e.diagnostics()),
    };
    diagnostics.map_err(AuthorError::Invalid)
}

/// Write `text` to `path` atomically: to a temporary file in the same folder, then
/// renamed over the target, so a reader sees the old file or the new one, never half.
///
/// # Errors
/// [`AuthorError::Io`] naming the file.
pub fn write_atomic(path: &Path, text: &str) -> Result<(), AuthorError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(AuthorError::io(path, e));
    }
    Ok(())
}

/// Write a new file, refusing to overwrite one unless `force`.
///
/// # Errors
/// [`AuthorError::Exists`], or [`AuthorError::Io`] naming the file.
pub fn write_new(path: &Path, text: &str, force: bool) -> Result<(), AuthorError> {
    if path.exists() && !force {
        return Err(AuthorError::Exists(path.to_owned()));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| AuthorError::io(dir, e))?;
    }
    write_atomic(path, text)
}
