//! Scenes: what a game level asks for — a listener, the emitters placed in the
//! world (each a behaviour), and the effects the level uses. Only those are built:
//! an effect no emitter lists adds no work per sample, and an emitter out of
//! earshot (beyond the distance model's maximum, or below −80 dB at the listener)
//! goes virtual — its instance keeps time, skipped cheaply, and resumes in place.
//!
//! The way through follows the rest of the crate:
//!
//! 1. [`Scene::load`] parses and validates `scenes/*.toml`; every problem is a
//!    [`Diagnostic`] `file:line: field: message`.
//! 2. [`Scene::compile`] compiles each behaviour once, resolves parameters and
//!    triggers, and decides which stages each emitter's chain holds: a
//!    [`CompiledScene`] (immutable; `describe` says what will be built and what it
//!    costs).
//! 3. [`CompiledScene::start`] builds a [`RunningScene`] (allocates; game thread),
//!    whose `process` is real-time safe. Offline, [`render`] streams it into a
//!    [`Sink`](crate::Sink); in a game, `Engine::play_scene` hands it to the
//!    renderer and [`SceneCommand`]s steer it through the command ring.
//!
//! Per emitter the chain is: behaviour instance → Doppler (variable-rate reader)
//! → distance and occlusion gains → air absorption → occlusion low-pass → pan
//! (mono point source to stereo; an emitter without `pan` keeps its stereo, as a
//! bed such as rain around the listener) → master, with a send to the reverb.
//! Each stage is in its own file: [`distance`], [`air`], [`occlusion`],
//! [`doppler`], [`pan`], [`reverb`].
//!
//! ```no_run
//! use animaudio::scene::{Scene, SceneRenderOptions};
//! use animaudio::CompileOptions;
//!
//! let scene = Scene::load("scenes/street.toml")?.compile(&CompileOptions::default())?;
//! print!("{}", scene.describe());
//! let mut out: Vec<f32> = Vec::new();
//! animaudio::scene::render(&scene, &SceneRenderOptions::seconds(12.0), &mut out, &mut |_, _| {})?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod air;
mod bands;
mod compile;
pub mod distance;
pub mod doppler;
mod file;
pub mod occlusion;
mod offline;
pub mod pan;
pub mod reverb;
mod running;
mod space;

use std::path::{Path, PathBuf};

use crate::diagnostic::{name_or_stem, Diagnostic, Report};

pub use compile::{CompiledScene, EmitterId};
pub use file::{
    BindFile, BindSource, EffectKind, EffectsFile, EmitterFile, ListenerFile, MasterFile,
    OcclusionSettings, PanLaw, PanSettings, SceneFile, TriggerFile, MAX_EMITTERS, MAX_PATH_KEYS,
    MAX_PER_EMITTER, MAX_SPEED, MAX_TIME_S, MAX_VOICES,
};
pub use offline::{render, EmitterPath, SceneRenderOptions};
pub use running::{RunningScene, SceneCommand, SceneStats};
pub use space::{Listener, Motion, Vec3};

/// A loaded, validated scene file.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The file it was read from.
    pub path: PathBuf,
    /// Its name (the `name` field or the file stem).
    pub name: String,
    /// What it says.
    pub file: SceneFile,
    pub(crate) source: String,
}

/// Why a scene could not be loaded, compiled or rendered.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Problems in the scene file or its behaviours; each names file, line and field.
    #[error("{}", list(.0))]
    Invalid(Vec<Diagnostic>),
    /// An option of the render was refused (an unknown emitter or parameter).
    #[error("{0}")]
    Option(String),
    /// The sink refused.
    #[error(transparent)]
    Sink(#[from] crate::SinkError),
    /// A scene asked of a bundle that it does not hold, or does not match.
    #[error(transparent)]
    Bundle(#[from] crate::bundle::BundleFileError),
}

fn list(d: &[Diagnostic]) -> String {
    d.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}

impl SceneError {
    /// The diagnostics (empty for an option or sink error).
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        match self {
            SceneError::Read { path, source } => vec![Diagnostic {
                file: path.clone(),
                message: source.to_string(),
                ..Diagnostic::default()
            }],
            SceneError::Invalid(d) => d.clone(),
            _ => Vec::new(),
        }
    }
}

impl Scene {
    /// Read, parse and validate a scene file.
    ///
    /// # Errors
    /// [`SceneError::Read`] if it cannot be read; [`SceneError::Invalid`] with
    /// every problem found otherwise.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let source = crate::diagnostic::read_source(path).map_err(|source| SceneError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&source, path)
    }

    /// Parse and validate scene text; `path` names it in diagnostics and anchors
    /// the emitters' behaviour paths.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] with every problem found.
    pub fn parse(source: &str, path: &Path) -> Result<Self, SceneError> {
        let mut report = Report::new(path, source);
        let Some(file) = report.parse::<SceneFile>() else {
            return Err(SceneError::Invalid(report.diagnostics));
        };
        file.validate(&mut report);
        let file = report.finish(file).map_err(SceneError::Invalid)?;
        let name = name_or_stem(file.name.as_ref(), path, "scene");
        Ok(Self {
            path: path.to_owned(),
            name,
            file,
            source: source.to_owned(),
        })
    }

    /// Whether `file` looks like a scene (a TOML file with `[[emitter]]`,
    /// `[listener]` or `[effects]` and no `algorithm`).
    pub fn is_scene_file(file: &Path) -> bool {
        crate::diagnostic::read_source(file)
            .ok()
            .and_then(|s| s.parse::<toml::Table>().ok())
            .is_some_and(|t| {
                !t.contains_key("algorithm")
                    && (t.contains_key("emitter")
                        || t.contains_key("listener")
                        || t.contains_key("effects"))
            })
    }

    pub(crate) fn report(&self) -> Report<'_> {
        Report::new(&self.path, &self.source)
    }
}
