//! Bundles: the one self-contained file a game loads for one platform — its
//! behaviours (their sources, compiled at open for the platform's rate), every clip
//! they use, encoded in the platform's codecs, and checksums over all of it.
//!
//! [`Bundle::open`] validates everything before anything is trusted (magic,
//! version, byte order, every length, count, offset and checksum; a clip's codec,
//! frames, loop and extra data) and never panics; [`Bundle::program`] compiles one
//! of its behaviours into the same [`Program`] a bank gives, so rendering and the
//! [`Engine`](crate::Engine) work unchanged; its clips stay encoded (the payload
//! shared with the bundle) and are decoded in the audio path as they play, without
//! allocating ([`ClipDecoding`]). The format is described in
//! `format.rs`; bundles are written by `export` (atomically).
//!
//! ```no_run
//! use animaudio::bundle::Bundle;
//! use animaudio::Quality;
//!
//! let bundle = Bundle::open("build/ps2/animaudio.bundle")?;
//! let car = bundle.program("car_engine", Quality::Game)?;
//! let mut voice = car.instance(1);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod checksum;
mod format;
mod store;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub(crate) use checksum::{crc32, ContentHash};
pub(crate) use format::{read_input_hash, write};
pub use format::{
    FORMAT_VERSION, MAGIC, MAX_BEHAVIOURS, MAX_BUNDLE_BYTES, MAX_CLIPS, MAX_EXTRA, MAX_SCENES,
    MAX_SCENE_EMITTERS, MAX_STRING, OLDEST_VERSION,
};

use crate::behavior::{Behavior, BehaviorError};
use crate::clip::LoopPoints;
use crate::codec::Codec;
use crate::platform::ByteOrder;
use crate::program::{CompileOptions, Program};
use crate::Quality;

/// How a program compiled from a bundle holds its clips.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum ClipDecoding {
    /// Encoded, as in the bundle (the payload is shared, not copied), decoded in
    /// the audio path as they play, at the ratio of their rate to the output rate.
    /// Memory: about the payload bytes.
    #[default]
    Streaming,
    /// Decoded to f32 at compile time and played at the same rate ratio: the same
    /// output as [`Streaming`](Self::Streaming) bit for bit, without the decoding
    /// cost on the audio thread, at four bytes per sample.
    UpFront,
    /// Decoded, then resampled to the output rate at compile time, like a bank's
    /// clips (what compiling from a bundle did before streaming; slow to compile
    /// when the bundle's clips were exported at a lower rate).
    UpFrontResampled,
}

/// File name of the bundle `export` writes into a platform's folder.
pub const BUNDLE_FILE: &str = "animaudio.bundle";

/// What a bundle records of the platform it was exported for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BundlePlatform {
    /// Profile name.
    pub name: String,
    /// Mix rate in Hz, which the behaviours are compiled for.
    pub rate: u32,
    /// Sound memory in bytes.
    pub budget_bytes: u64,
    /// Bytes of it the game keeps.
    pub reserved_bytes: u64,
    /// Clip alignment in bytes.
    pub alignment: u32,
    /// Byte order of the file.
    pub byte_order: ByteOrder,
}

/// One behaviour in a bundle.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BundledBehavior {
    /// Its name.
    pub name: String,
    /// The file it was exported from (diagnostics name it).
    pub path: String,
    /// Its TOML source.
    pub source: String,
    /// Indices of the clips it uses in the clip table.
    pub clips: Vec<u32>,
}

/// One scene in a bundle (`export SCENE`): its file, and which of the bundle's
/// behaviours each emitter plays. `scene::CompiledScene::from_bundle` compiles it
/// against the bundle's programs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BundledScene {
    /// Its name.
    pub name: String,
    /// The file it was exported from (diagnostics name it).
    pub path: String,
    /// Its TOML source.
    pub source: String,
    /// Per emitter, in the file's order: the index of its behaviour in
    /// [`Bundle::behaviours`].
    pub behaviours: Vec<u32>,
}

/// One clip in a bundle's table.
#[derive(Debug, Clone, PartialEq)]
pub struct BundledClip {
    /// Its name and use: `name` (one-shot), `name@loop`, `name@A..B`.
    pub key: String,
    /// Codec of its payload.
    pub codec: Codec,
    /// Channels (1 or 2).
    pub channels: u16,
    /// Rate in Hz.
    pub rate: u32,
    /// Frames of one pass.
    pub frames: usize,
    /// Loop, in frames of the payload.
    pub loop_points: Option<LoopPoints>,
    /// Offset of its payload in the data section (aligned).
    pub offset: u64,
    /// Payload length in bytes.
    pub length: u64,
    /// The codec's extra data (`CodecExtra::to_bytes`).
    pub extra: Vec<u8>,
    /// CRC-32 of the payload.
    pub crc: u32,
    /// Rate of the source clip in Hz (before export resampled it).
    pub source_rate: u32,
    /// The payload's exact rate in Hz: `rate`, unless a loop was stretched to a whole
    /// number of frames (or codec frames), which moves it by a fraction of a hertz.
    pub exact_rate: f64,
}

impl BundledClip {
    /// Bytes it occupies in sound memory: its payload padded to `alignment`.
    pub fn memory_bytes(&self, alignment: u32) -> u64 {
        self.length.div_ceil(u64::from(alignment.max(1))) * u64::from(alignment.max(1))
    }
}

/// What a bundle holds, apart from the payload bytes.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Contents {
    pub(crate) platform: BundlePlatform,
    pub(crate) behaviours: Vec<BundledBehavior>,
    pub(crate) clips: Vec<BundledClip>,
    /// Scenes (version 2 on; none in a version 1 bundle).
    pub(crate) scenes: Vec<BundledScene>,
    /// Hash of the export inputs.
    pub(crate) input_hash: u64,
}

/// Why a bundle could not be opened or one of its behaviours compiled. Shown with
/// the bundle's path: `build/ps2/animaudio.bundle: truncated: …`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BundleError {
    /// The file could not be read.
    #[error("cannot read it: {0}")]
    Io(#[source] std::io::Error),
    /// It does not start with the bundle magic.
    #[error("not an animaudio bundle (it does not start with \"AMAB\")")]
    NotABundle,
    /// A format version this build does not read.
    #[error(
        "bundle format version {found}; this animaudio reads versions {OLDEST_VERSION} to {supported} — export it again"
    )]
    Version {
        /// Version in the file.
        found: u32,
        /// Newest version this build reads ([`OLDEST_VERSION`] is the oldest).
        supported: u32,
    },
    /// A stored checksum does not match the bytes.
    #[error("{what} is corrupt: its CRC-32 is {computed:08x}, the bundle says {stored:08x}")]
    Checksum {
        /// Which part.
        what: String,
        /// Checksum in the file.
        stored: u32,
        /// Checksum of the bytes.
        computed: u32,
    },
    /// Truncated, or a field out of range.
    #[error("{0}")]
    Corrupt(String),
    /// Larger than [`MAX_BUNDLE_BYTES`].
    #[error("{0} bytes; a bundle may have at most {MAX_BUNDLE_BYTES}")]
    TooLarge(u64),
    /// No scene of that name.
    #[error("no scene {name:?} in the bundle (it holds {known})")]
    UnknownScene {
        /// The name asked for.
        name: String,
        /// What it holds ("no scene" when none).
        known: String,
    },
    /// No behaviour of that name.
    #[error("no behaviour {name:?} in the bundle (it holds {known})")]
    UnknownBehaviour {
        /// The name asked for.
        name: String,
        /// What it holds.
        known: String,
    },
    /// A behaviour did not compile.
    #[error("{0}")]
    Behaviour(#[source] BehaviorError),
}

/// [`BundleError`] with the bundle's path in front.
#[derive(Debug, thiserror::Error)]
#[error("{}: {error}", path.display())]
pub struct BundleFileError {
    /// The bundle.
    pub path: PathBuf,
    /// What is wrong.
    #[source]
    pub error: BundleError,
}

/// An opened bundle: validated, its payloads in memory, still encoded.
#[derive(Debug, Clone)]
pub struct Bundle {
    path: PathBuf,
    contents: Contents,
    /// The data section.
    data: Arc<[u8]>,
}

impl Bundle {
    /// Read and validate a bundle file.
    ///
    /// # Errors
    /// [`BundleFileError`] naming the bundle and what is wrong with it.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, BundleFileError> {
        let path = path.as_ref();
        let err = |error| BundleFileError {
            path: path.to_owned(),
            error,
        };
        let meta = std::fs::metadata(path).map_err(|e| err(BundleError::Io(e)))?;
        // A device reports length 0 and reads forever; a FIFO blocks.
        if !meta.is_file() && !meta.is_dir() {
            return Err(err(BundleError::Io(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "not a regular file (a device, FIFO or socket)",
            ))));
        }
        let len = meta.len();
        if len > MAX_BUNDLE_BYTES {
            return Err(err(BundleError::TooLarge(len)));
        }
        let bytes = std::fs::read(path).map_err(|e| err(BundleError::Io(e)))?;
        Self::from_bytes(&bytes, path)
    }

    /// Validate bundle bytes; `path` names them in errors and in diagnostics.
    ///
    /// # Errors
    /// [`BundleFileError`] naming `path` and what is wrong.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, BundleFileError> {
        let err = |error| BundleFileError {
            path: path.to_owned(),
            error,
        };
        // Bytes from memory (a game's own loader, the C interface) are bounded as a
        // file is.
        if bytes.len() as u64 > MAX_BUNDLE_BYTES {
            return Err(err(BundleError::TooLarge(bytes.len() as u64)));
        }
        let (contents, data) = format::read(bytes).map_err(err)?;
        Ok(Self {
            path: path.to_owned(),
            contents,
            data: bytes[data].into(),
        })
    }

    /// Whether the bundle at `path` was exported from inputs hashing to `hash` (read
    /// from its header only; any problem means no).
    pub(crate) fn is_up_to_date(path: &Path, hash: u64) -> bool {
        use std::io::Read as _;
        let mut head = [0u8; 64];
        let Ok(mut f) = std::fs::File::open(path) else {
            return false;
        };
        let len = f.metadata().map_or(0, |m| m.len());
        f.read_exact(&mut head).is_ok() && read_input_hash(&head, len) == Some(hash)
    }

    /// The file it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The platform it was exported for.
    pub fn platform(&self) -> &BundlePlatform {
        &self.contents.platform
    }

    /// Its behaviours.
    pub fn behaviours(&self) -> &[BundledBehavior] {
        &self.contents.behaviours
    }

    /// Its scenes (none unless a scene was exported).
    pub fn scenes(&self) -> &[BundledScene] {
        &self.contents.scenes
    }

    /// The scene `name`.
    ///
    /// # Errors
    /// [`BundleError::UnknownScene`] listing the scenes it holds.
    pub fn scene(&self, name: &str) -> Result<&BundledScene, BundleFileError> {
        self.contents
            .scenes
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| BundleFileError {
                path: self.path.clone(),
                error: BundleError::UnknownScene {
                    name: name.to_owned(),
                    known: if self.contents.scenes.is_empty() {
                        "no scene".to_owned()
                    } else {
                        self.contents
                            .scenes
                            .iter()
                            .map(|s| s.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    },
                },
            })
    }

    /// Its clip table.
    pub fn clips(&self) -> &[BundledClip] {
        &self.contents.clips
    }

    /// A clip's payload.
    pub fn payload(&self, clip: &BundledClip) -> &[u8] {
        &self.data[clip.offset as usize..(clip.offset + clip.length) as usize]
    }

    /// Bytes of sound memory its clips use, padding included.
    pub fn memory_bytes(&self) -> u64 {
        let a = self.contents.platform.alignment;
        self.contents.clips.iter().map(|c| c.memory_bytes(a)).sum()
    }

    /// Compile behaviour `name` for the bundle's rate at `quality`, its clips kept
    /// encoded and decoded as they play ([`ClipDecoding::Streaming`]).
    ///
    /// # Errors
    /// [`BundleError::UnknownBehaviour`], or [`BundleError::Behaviour`] when its
    /// source does not validate or compile (diagnostics name the exported file).
    pub fn program(&self, name: &str, quality: Quality) -> Result<Program, BundleFileError> {
        self.program_at(name, quality, f64::from(self.contents.platform.rate))
    }

    /// [`program`](Self::program) at another output rate (the clips play at the
    /// ratio of their rate to it).
    ///
    /// # Errors
    /// As [`program`](Self::program).
    pub fn program_at(
        &self,
        name: &str,
        quality: Quality,
        sample_rate: f64,
    ) -> Result<Program, BundleFileError> {
        self.program_with(name, quality, sample_rate, ClipDecoding::Streaming)
    }

    /// [`program_at`](Self::program_at) with the clips held as `decoding` says.
    ///
    /// # Errors
    /// As [`program`](Self::program).
    pub fn program_with(
        &self,
        name: &str,
        quality: Quality,
        sample_rate: f64,
        decoding: ClipDecoding,
    ) -> Result<Program, BundleFileError> {
        let err = |error| BundleFileError {
            path: self.path.clone(),
            error,
        };
        let Some(b) = self.contents.behaviours.iter().find(|b| b.name == name) else {
            return Err(err(BundleError::UnknownBehaviour {
                name: name.to_owned(),
                known: self
                    .contents
                    .behaviours
                    .iter()
                    .map(|b| b.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            }));
        };
        let behavior = Behavior::parse(&b.source, Path::new(&b.path))
            .map_err(|e| err(BundleError::Behaviour(e)))?;
        let options = CompileOptions {
            sample_rate,
            quality,
        };
        // Keys are unique within one behaviour (two behaviours may hold clips of
        // the same name from different banks, or exported at different rates).
        let index: BTreeMap<String, usize> = b
            .clips
            .iter()
            .map(|&i| (self.contents.clips[i as usize].key.clone(), i as usize))
            .collect();
        let source = Arc::new(store::BundleClips {
            path: self.path.clone(),
            clips: self.contents.clips.clone().into(),
            data: self.data.clone(),
            index,
            decoding,
        });
        Program::compile_from(&behavior, &options, source)
            .map_err(|e| err(BundleError::Behaviour(e)))
    }

    /// A listing for people: the platform, its budget, and per behaviour its clips,
    /// the platform memory they use and what a program compiled from them holds on
    /// the host (compiles every behaviour, streamed, at game quality).
    pub fn describe(&self) -> String {
        use std::fmt::Write as _;
        let p = &self.contents.platform;
        let used = self.memory_bytes();
        let usable = p.budget_bytes.saturating_sub(p.reserved_bytes);
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}: animaudio bundle v{FORMAT_VERSION}, platform {} ({} Hz, {:?}-endian, {}-byte alignment)",
            self.path.display(),
            p.name,
            p.rate,
            p.byte_order,
            p.alignment
        );
        let _ = writeln!(
            s,
            "  budget       {used} of {usable} bytes ({:.1}%; {} budget, {} reserved)",
            100.0 * used as f64 / usable.max(1) as f64,
            p.budget_bytes,
            p.reserved_bytes
        );
        let _ = writeln!(
            s,
            "  {} behaviours, {} clips; host memory: what a program compiled from the bundle \
             holds (payload decoded as it plays + seek tables)",
            self.contents.behaviours.len(),
            self.contents.clips.len()
        );
        for sc in &self.contents.scenes {
            let uses: Vec<&str> = sc
                .behaviours
                .iter()
                .map(|&b| self.contents.behaviours[b as usize].name.as_str())
                .collect();
            let _ = writeln!(
                s,
                "  scene     {:<20} {} emitters: {}  ← {}",
                sc.name,
                uses.len(),
                uses.join(", "),
                sc.path
            );
        }
        for b in &self.contents.behaviours {
            let mine: u64 = b
                .clips
                .iter()
                .map(|&c| self.contents.clips[c as usize].memory_bytes(p.alignment))
                .sum();
            // Measured, not estimated: a compile is what a game would hold (a loop
            // with a seam crossfade is laid out as f32, say).
            let host = match self.program(&b.name, Quality::Game) {
                Ok(prog) => format!("host {} bytes", prog.clip_memory_bytes()),
                Err(e) => format!("does not compile: {e}"),
            };
            let _ = writeln!(
                s,
                "  behaviour {:<20} {:>9} bytes ({:.1}% of the budget), {host}, {} clips  ← {}",
                b.name,
                mine,
                100.0 * mine as f64 / usable.max(1) as f64,
                b.clips.len(),
                b.path
            );
            for &c in &b.clips {
                let c = &self.contents.clips[c as usize];
                let lp = c
                    .loop_points
                    .map_or_else(String::new, |l| format!(", loop {}..{}", l.start, l.end));
                let _ = writeln!(
                    s,
                    "    {:<34} {:<10} {} ch {:>6} Hz {:>8} frames {:>8} bytes{lp}",
                    c.key,
                    c.codec.name(),
                    c.channels,
                    c.rate,
                    c.frames,
                    c.length
                );
            }
        }
        s
    }
}

/// Write `bytes` to `path` atomically: into a temporary file beside it, synced, then
/// renamed over it, so a reader sees the old file or the new one, never half of one.
///
/// # Errors
/// The folder cannot be written.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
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
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
