//! Writing WAV files atomically: into a temporary file beside the target, then
//! renamed over it, so an interrupted render never leaves a half-written file under
//! the target's name and a failed one never touches an existing target.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::clip::{SampleFormat, WavEncoder};

use super::{Sink, SinkError};

/// A WAV file being written block by block. Samples stream into a temporary file
/// in the target's directory (`.NAME.tmpPID`); [`finish`](Sink::finish) patches the
/// RIFF and data sizes, syncs the data to disk and renames the file over the
/// target. Dropped unfinished (an error, a panic), it removes the temporary file;
/// killed outright, it leaves at most the temporary file, never a truncated target,
/// and the next sink created for the same target removes such leftovers (those
/// whose process is gone; on systems without `/proc`, they stay).
///
/// The target must be a regular file or not exist yet: a directory, a device, a
/// FIFO or a symbolic link is refused, not replaced (write to a link's target by
/// naming the target).
#[derive(Debug)]
pub struct WavFile {
    path: PathBuf,
    tmp: PathBuf,
    /// `None` once finished (or after a failed finish).
    encoder: Option<WavEncoder<BufWriter<File>>>,
}

/// The temporary file's name for `name` written by process `pid`.
fn tmp_name(name: &str, pid: u32) -> String {
    format!(".{name}.tmp{pid}")
}

fn tmp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "out.wav".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(tmp_name(&name, std::process::id()))
}

/// Remove temporaries of `path` left by processes that no longer run (a render
/// killed mid-write). Only where `/proc` tells which processes run.
fn remove_stale_temporaries(path: &Path) {
    let proc = Path::new("/proc/self");
    if !proc.exists() {
        return;
    }
    let Some(name) = path.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return;
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let prefix = tmp_name(&name, 0);
    let prefix = &prefix[..prefix.len() - 1];
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let file = e.file_name();
        let file = file.to_string_lossy();
        let Some(pid) = file
            .strip_prefix(prefix)
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        let regular = e.file_type().is_ok_and(|t| t.is_file());
        if regular && pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Refuse a target that is not a regular file (or absent), or that names a directory.
fn check_target(path: &Path) -> Result<(), SinkError> {
    let refuse = |what: &str| SinkError::Target {
        path: path.to_owned(),
        what: what.to_owned(),
    };
    let text = path.as_os_str().to_string_lossy();
    if text.is_empty() || text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) {
        return Err(refuse("names a directory, not a file"));
    }
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(refuse(
            "is a symbolic link: refusing to replace it (name its target instead)",
        )),
        Ok(m) if m.is_dir() => Err(refuse("is a directory")),
        Ok(m) if !m.is_file() => Err(refuse(
            "is not a regular file (a device, FIFO or socket): refusing to replace it",
        )),
        _ => Ok(()),
    }
}

impl WavFile {
    /// Start writing a WAV of `channels` interleaved channels at `sample_rate` Hz
    /// that will appear at `path` when finished.
    ///
    /// # Errors
    /// [`SinkError::Target`] when `path` is not a regular file (or absent);
    /// [`SinkError`] naming `path` when the temporary file cannot be created (e.g.
    /// the directory does not exist).
    pub fn create(
        path: &Path,
        channels: u16,
        sample_rate: u32,
        format: SampleFormat,
    ) -> Result<Self, SinkError> {
        check_target(path)?;
        remove_stale_temporaries(path);
        let tmp = tmp_path(path);
        let file = File::create(&tmp).map_err(|source| SinkError::Io {
            path: path.to_owned(),
            source,
        })?;
        // From here on, dropping `sink` on an error removes the temporary file.
        let mut sink = Self {
            path: path.to_owned(),
            tmp,
            encoder: None,
        };
        let encoder = WavEncoder::new(BufWriter::new(file), channels, sample_rate, format)
            .map_err(|e| sink.error(e))?;
        sink.encoder = Some(encoder);
        Ok(sink)
    }

    /// The file that appears when the sink is finished.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// hound reports I/O failures wrapped in its own error; unwrap them so the
    /// message is the operating system's. Errors name the target, not the
    /// temporary file the user never asked for.
    fn error(&self, e: hound::Error) -> SinkError {
        match e {
            hound::Error::IoError(source) => SinkError::Io {
                path: self.path.clone(),
                source,
            },
            source => SinkError::Encode {
                path: self.path.clone(),
                source,
            },
        }
    }

    fn complete(&mut self) -> Result<(), SinkError> {
        let Some(encoder) = self.encoder.take() else {
            return Err(SinkError::Finished);
        };
        let io = |source| SinkError::Io {
            path: self.path.clone(),
            source,
        };
        // Reopen for the sync: hound's finalize consumes the writer, and the
        // temporary file is ours alone.
        encoder.finish().map_err(|e| self.error(e))?;
        File::options()
            .write(true)
            .open(&self.tmp)
            .and_then(|f| f.sync_all())
            .map_err(io)?;
        // Durable before the rename makes it visible.
        std::fs::rename(&self.tmp, &self.path).map_err(|source| SinkError::Io {
            path: self.path.clone(),
            source,
        })
    }
}

impl Sink for WavFile {
    fn write(&mut self, interleaved: &[f32]) -> Result<(), SinkError> {
        let Some(encoder) = self.encoder.as_mut() else {
            return Err(SinkError::Finished);
        };
        match encoder.write(interleaved) {
            Ok(()) => Ok(()),
            Err(e) => Err(self.error(e)),
        }
    }

    fn finish(&mut self) -> Result<(), SinkError> {
        let result = self.complete();
        if result.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        result
    }
}

impl Drop for WavFile {
    fn drop(&mut self) {
        if self.encoder.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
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
    let mut sink = WavFile::create(path, channels, sample_rate, format)?;
    sink.write(samples)?;
    sink.finish()
}
