//! Behaviours: the files sound designers write under `behaviors/` — an algorithm,
//! its settings, its parameters and the bank its clips come from.
//!
//! Loading parses and validates a file; every problem found is reported at once, each
//! with the file, the line and the field it is about. Compiling (see
//! [`Program`](crate::Program)) then resolves clips.
//!
//! Each algorithm is a folder here — its settings (what the file says), its
//! compiled form and its running state — behind the traits of `algorithm.rs`; the
//! registry below lists them, one line each.

mod algorithm;
pub mod burst;
pub(crate) mod compile;
pub mod crossfader;
pub mod cycle;
pub mod flow;
pub mod particles;
mod validate;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::diagnostic::name_or_stem;
pub(crate) use crate::diagnostic::Report;
pub use crate::diagnostic::{Diagnostic, FieldPath, Seg};
pub(crate) use algorithm::{
    algorithms, AlgorithmSettings, CompiledAlgorithm, Described, Rng, RunningAlgorithm,
};
pub use burst::BurstSettings;
pub use crossfader::CrossfaderSettings;
pub use cycle::CycleSettings;
pub use flow::FlowSettings;

use crate::param::ParamSpec;

algorithms! {
    /// Persistent sounds: looped layers keyed on a parameter, crossfaded and pitch-tracked.
    crossfader => Crossfader(CrossfaderSettings),
    /// Non-repetitive one-shots: a trigger spawns particles over a time envelope.
    burst => Burst(BurstSettings),
    /// Soundscapes: particles arriving as a random process, over optional bed loops.
    flow => Flow(FlowSettings),
    /// Cyclical sounds: events at a rate or on triggers, with variation and sets.
    cycle => Cycle(CycleSettings),
}

impl fmt::Display for AlgorithmKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A loaded, validated behaviour: its settings plus where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Behavior {
    /// The file it was read from.
    pub path: PathBuf,
    /// Its name (the `name` field or the file stem).
    pub name: String,
    /// The parsed settings.
    pub file: BehaviorFile,
    /// The source text (kept so compile-time diagnostics can name lines).
    pub(crate) source: String,
}

/// Why a behaviour could not be loaded or compiled.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BehaviorError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file has problems; each diagnostic names file, line and field.
    #[error("{}", list(.0))]
    Invalid(Vec<Diagnostic>),
}

fn list(d: &[Diagnostic]) -> String {
    d.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\n")
}

impl BehaviorError {
    /// The diagnostics (one for a read error).
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        match self {
            BehaviorError::Read { path, source } => vec![Diagnostic {
                file: path.clone(),
                line: None,
                field: String::new(),
                message: source.to_string(),
                ..Diagnostic::default()
            }],
            BehaviorError::Invalid(d) => d.clone(),
        }
    }
}

impl Behavior {
    /// Read, parse and validate a behaviour file.
    ///
    /// # Errors
    /// [`BehaviorError::Read`] if the file cannot be read; [`BehaviorError::Invalid`]
    /// with every problem found otherwise.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, BehaviorError> {
        let path = path.as_ref();
        let source =
            crate::diagnostic::read_source(path).map_err(|source| BehaviorError::Read {
                path: path.to_owned(),
                source,
            })?;
        Self::parse(&source, path)
    }

    /// Parse and validate behaviour text; `path` names it in diagnostics and anchors
    /// the relative bank directory.
    ///
    /// # Errors
    /// [`BehaviorError::Invalid`] with every problem found.
    pub fn parse(source: &str, path: &Path) -> Result<Self, BehaviorError> {
        let mut report = Report::new(path, source);
        let Some(file) = report.parse::<BehaviorFile>() else {
            return Err(BehaviorError::Invalid(report.diagnostics));
        };
        file.validate(&mut report);
        let file = report.finish(file).map_err(BehaviorError::Invalid)?;
        let name = name_or_stem(file.name.as_ref(), path, "behaviour");
        Ok(Self {
            path: path.to_owned(),
            name,
            file,
            source: source.to_owned(),
        })
    }

    /// The bank directory, resolved against the behaviour file's directory.
    pub fn bank_dir(&self) -> PathBuf {
        self.path
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .join(&self.file.bank)
    }

    /// A diagnostics collector for compile-time problems in this file.
    pub(crate) fn report(&self) -> Report<'_> {
        Report::new(&self.path, &self.source)
    }
}

impl BehaviorFile {
    fn validate(&self, r: &mut Report<'_>) {
        for (name, p) in &self.parameters {
            validate::validate_param(name, p, &FieldPath::key("parameters").k(name), r);
        }
        let tables = self.tables();
        for (kind, table) in &tables {
            if table.is_some() && *kind != self.algorithm {
                r.error(
                    &FieldPath::key(kind.name()),
                    format!(
                        "[{kind}] settings in a behaviour whose algorithm is {}",
                        self.algorithm
                    ),
                );
            }
        }
        match self.settings() {
            Some(s) => s.validate(&self.parameters, &FieldPath::key(self.algorithm.name()), r),
            None => r.error(
                &FieldPath::key("algorithm"),
                format!("algorithm = \"{0}\" needs a [{0}] table", self.algorithm),
            ),
        }
    }

    /// The chosen algorithm's settings (present once the file is validated).
    pub(crate) fn settings(&self) -> Option<&dyn AlgorithmSettings> {
        self.tables()
            .into_iter()
            .find(|(kind, _)| *kind == self.algorithm)
            .and_then(|(_, table)| table)
    }
}
