//! Behaviours: the files sound designers write under `behaviors/` — an algorithm,
//! its settings, its parameters and the bank its clips come from.
//!
//! Loading parses and validates a file; every problem found is reported at once, each
//! with the file, the line and the field it is about. Compiling (see
//! [`Program`](crate::Program)) then resolves clips.

mod align;
pub mod burst;
pub mod crossfader;
pub mod cycle;
pub mod flow;
pub mod particles;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub(crate) use crate::diagnostic::Report;
pub use crate::diagnostic::{Diagnostic, FieldPath, Seg};
pub use burst::BurstSettings;
pub use crossfader::CrossfaderSettings;
pub use cycle::CycleSettings;
pub use flow::FlowSettings;

use crate::param::ParamSpec;

/// The four algorithms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AlgorithmKind {
    /// Persistent sounds: looped layers keyed on a parameter, crossfaded and pitch-tracked.
    Crossfader,
    /// Non-repetitive one-shots: a trigger spawns particles over a time envelope.
    Burst,
    /// Soundscapes: particles arriving as a random process, over optional bed loops.
    Flow,
    /// Cyclical sounds: events at a rate or on triggers, with variation and sets.
    Cycle,
}

impl fmt::Display for AlgorithmKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            AlgorithmKind::Crossfader => "crossfader",
            AlgorithmKind::Burst => "burst",
            AlgorithmKind::Flow => "flow",
            AlgorithmKind::Cycle => "cycle",
        })
    }
}

/// A behaviour file as written, after parsing and validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BehaviorFile {
    /// Display name; defaults to the file stem.
    #[serde(default)]
    pub name: Option<String>,
    /// Which algorithm renders this behaviour.
    pub algorithm: AlgorithmKind,
    /// Directory of the bank the clips come from, relative to this file.
    pub bank: String,
    /// Named parameters the game drives (sorted by name; a parameter's index in
    /// this order is its [`ParamId`](crate::ParamId)).
    #[serde(default)]
    pub parameters: BTreeMap<String, ParamSpec>,
    /// Settings of the crossfader algorithm (required when `algorithm = "crossfader"`).
    #[serde(default)]
    pub crossfader: Option<CrossfaderSettings>,
    /// Settings of the burst algorithm (required when `algorithm = "burst"`).
    #[serde(default)]
    pub burst: Option<BurstSettings>,
    /// Settings of the flow algorithm (required when `algorithm = "flow"`).
    #[serde(default)]
    pub flow: Option<FlowSettings>,
    /// Settings of the cycle algorithm (required when `algorithm = "cycle"`).
    #[serde(default)]
    pub cycle: Option<CycleSettings>,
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
        let source = std::fs::read_to_string(path).map_err(|source| BehaviorError::Read {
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
        let file: BehaviorFile = match toml::from_str(source) {
            Ok(f) => f,
            Err(e) => {
                let offset = e.span().map(|s| s.start);
                report.error_at(offset, String::new(), e.message().trim().to_owned());
                return Err(BehaviorError::Invalid(report.diagnostics));
            }
        };
        file.validate(&mut report);
        if !report.diagnostics.is_empty() {
            return Err(BehaviorError::Invalid(report.diagnostics));
        }
        let name = file.name.clone().unwrap_or_else(|| {
            path.file_stem().map_or_else(
                || "behaviour".to_owned(),
                |s| s.to_string_lossy().into_owned(),
            )
        });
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
            validate_param(name, p, &FieldPath::key("parameters").k(name), r);
        }
        let p = &self.parameters;
        let given = [
            (AlgorithmKind::Crossfader, self.crossfader.is_some()),
            (AlgorithmKind::Burst, self.burst.is_some()),
            (AlgorithmKind::Flow, self.flow.is_some()),
            (AlgorithmKind::Cycle, self.cycle.is_some()),
        ];
        for (kind, present) in given {
            if present && kind != self.algorithm {
                r.error(
                    &FieldPath::key(&kind.to_string()),
                    format!(
                        "[{kind}] settings in a behaviour whose algorithm is {}",
                        self.algorithm
                    ),
                );
            }
        }
        let at = FieldPath::key(&self.algorithm.to_string());
        let missing = given
            .iter()
            .any(|&(k, present)| k == self.algorithm && !present);
        if missing {
            r.error(
                &FieldPath::key("algorithm"),
                format!("algorithm = \"{0}\" needs a [{0}] table", self.algorithm),
            );
        }
        match self.algorithm {
            AlgorithmKind::Crossfader => {
                if let Some(c) = &self.crossfader {
                    c.validate(p, &at, r);
                }
            }
            AlgorithmKind::Burst => {
                if let Some(c) = &self.burst {
                    c.validate(p, &at, r);
                }
            }
            AlgorithmKind::Flow => {
                if let Some(c) = &self.flow {
                    c.validate(p, &at, r);
                }
            }
            AlgorithmKind::Cycle => {
                if let Some(c) = &self.cycle {
                    c.validate(p, &at, r);
                }
            }
        }
    }
}

fn validate_param(name: &str, p: &ParamSpec, at: &FieldPath, r: &mut Report<'_>) {
    let fields = [
        ("min", p.min),
        ("max", p.max),
        ("default", p.default),
        ("smoothing_ms", p.smoothing_ms),
    ];
    let mut finite = true;
    for (field, v) in fields {
        if !v.is_finite() {
            r.error(&at.k(field), format!("{v} is not a finite number"));
            finite = false;
        }
    }
    if !finite {
        return;
    }
    if p.max <= p.min {
        r.error(
            &at.k("max"),
            format!(
                "parameter {name}: max ({}) must be greater than min ({})",
                p.max, p.min
            ),
        );
    } else if !(p.min..=p.max).contains(&p.default) {
        r.error(
            &at.k("default"),
            format!(
                "parameter {name}: default {} is outside {}..{}",
                p.default, p.min, p.max
            ),
        );
    }
    if p.smoothing_ms < 0.0 {
        r.error(&at.k("smoothing_ms"), "must be ≥ 0");
    }
    if p.is_switch() {
        let n = p.values.len() as f64;
        if p.min != 0.0 || p.max != n - 1.0 {
            r.error(
                &at.k("values"),
                format!(
                    "switch {name}: {} values need min = 0 and max = {}",
                    p.values.len(),
                    n - 1.0
                ),
            );
        }
        if p.values.len() < 2 {
            r.error(&at.k("values"), "a switch needs at least two values");
        }
        for (i, v) in p.values.iter().enumerate() {
            if v.trim().is_empty() || v.parse::<f64>().is_ok() {
                r.error(
                    &at.k("values").i(i),
                    "a value name must be a non-empty word, not a number",
                );
            } else if p.values[..i].contains(v) {
                r.error(&at.k("values").i(i), format!("value {v:?} is named twice"));
            }
        }
    }
}

/// Validate that `name` is a declared parameter; returns whether it is.
pub(crate) fn check_param(
    params: &BTreeMap<String, ParamSpec>,
    name: &str,
    at: &FieldPath,
    r: &mut Report<'_>,
) -> bool {
    if params.contains_key(name) {
        return true;
    }
    let known: Vec<&str> = params.keys().map(String::as_str).collect();
    r.error(
        at,
        format!(
            "no parameter named {name:?} (declared: {})",
            if known.is_empty() {
                "none".to_owned()
            } else {
                known.join(", ")
            }
        ),
    );
    false
}
