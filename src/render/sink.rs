//! The [`Sink`] trait: where an offline render's blocks go.
//!
//! It is declared here, beside the renderer that calls it, so that rendering does
//! not depend on the sinks built on it: a WAV file ([`crate::sink::WavFile`]) and
//! memory (`Vec<f32>`, below). Live output is not a `Sink`: a device pulls samples
//! on its own clock and interactive commands must reach the very next callback, so
//! `playback::Output` (feature `playback`) runs the engine's `Renderer` inside the
//! callback instead of being pushed blocks through a ring (which would add the
//! ring's length to the latency of every command).

use std::path::PathBuf;

/// Why a sink could not take or keep the audio.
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
    /// The target cannot be written as a file (a directory, a device, a FIFO, a
    /// symbolic link, a path ending in a separator).
    #[error("{}: {what}", path.display())]
    Target {
        /// The target.
        path: PathBuf,
        /// What it is.
        what: String,
    },
    /// The sink was written to after [`Sink::finish`].
    #[error("the sink is already finished")]
    Finished,
}

/// A destination for interleaved f32 audio, written block by block.
///
/// A render calls [`write`](Self::write) with consecutive blocks (any length, a
/// whole number of frames) and then [`finish`](Self::finish) once. A sink that is
/// dropped without `finish` discards what it was given where it can (a WAV file
/// sink leaves no file behind).
pub trait Sink {
    /// Take the next block of interleaved samples.
    ///
    /// # Errors
    /// [`SinkError`] when the destination refuses; the render stops there.
    fn write(&mut self, interleaved: &[f32]) -> Result<(), SinkError>;

    /// Everything has been written: make the output complete (for a file: sizes
    /// patched, data durable, the file visible under its name).
    ///
    /// # Errors
    /// [`SinkError`] when the output cannot be completed.
    fn finish(&mut self) -> Result<(), SinkError>;
}

/// The memory sink: samples are appended to the vector.
impl Sink for Vec<f32> {
    fn write(&mut self, interleaved: &[f32]) -> Result<(), SinkError> {
        self.extend_from_slice(interleaved);
        Ok(())
    }

    fn finish(&mut self) -> Result<(), SinkError> {
        Ok(())
    }
}
