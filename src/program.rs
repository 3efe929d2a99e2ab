//! Compiling a behaviour into a [`Program`]: clips resolved and converted to the
//! output rate, curves and crossfade laws resolved, layers aligned. Everything that
//! allocates or reads files happens here, so that rendering never has to.
//! (Instances are started from a program by [`Program::instance`], defined with
//! [`Instance`](crate::Instance) in `render/`, which builds on this module.)

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Arc;

use crate::behavior::compile::{ClipLoader, ClipStore, Compiler};
use crate::behavior::{Behavior, BehaviorError, CompiledAlgorithm, Described, FieldPath};
use crate::clip::Bank;
use crate::interp::Interpolator;
use crate::param::{Automation, AutomationError, ParamError, ParamSpec};
use crate::Quality;

/// Engine-wide settings a behaviour is compiled for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompileOptions {
    /// Output sample rate in Hz (8 000 ..= 384 000).
    pub sample_rate: f64,
    /// Interpolation quality tier.
    pub quality: Quality,
}

impl Default for CompileOptions {
    fn default() -> Self {
        Self {
            sample_rate: 48_000.0,
            quality: Quality::Game,
        }
    }
}

/// Index of a parameter within its program (see [`Program::param_id`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamId(pub(crate) usize);

/// Index of a trigger within its program (see [`Program::trigger_id`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TriggerId(pub(crate) usize);

/// A compiled behaviour, immutable and cheap to share: start any number of
/// [`Instance`](crate::Instance)s from it.
#[derive(Debug, Clone)]
pub struct Program {
    name: String,
    params: Vec<(String, ParamSpec)>,
    pub(crate) algorithm: Arc<dyn CompiledAlgorithm>,
    options: CompileOptions,
    pub(crate) interp: Interpolator,
    /// Which file each clip came from (for `inspect`).
    sources: BTreeMap<String, String>,
    clip_memory_bytes: u64,
    /// Trigger names, in [`TriggerId`] order.
    triggers: Vec<String>,
}

impl Program {
    /// Compile `behavior` for `options`: load, convert and lay out its clips.
    ///
    /// # Errors
    /// [`BehaviorError::Invalid`] naming the file, line and field of every clip that
    /// could not be loaded or does not fit (missing file, corrupt WAV, bad loop).
    pub fn compile(behavior: &Behavior, options: &CompileOptions) -> Result<Self, BehaviorError> {
        let bank = if behavior.file.clips_outside_bank {
            Bank::unconfined(behavior.bank_dir())
        } else {
            Bank::new(behavior.bank_dir())
        };
        Self::compile_from(behavior, options, Arc::new(bank))
    }

    /// Compile `behavior` with its clips from `source` (a bundle) instead of its bank.
    pub(crate) fn compile_from(
        behavior: &Behavior,
        options: &CompileOptions,
        source: Arc<dyn ClipStore>,
    ) -> Result<Self, BehaviorError> {
        Self::compile_inner(behavior, options, source, true)
    }

    /// Check that `behavior` compiles for `options` with its clips from `source`,
    /// which sees every clip it loads (an export's recording bank), without the
    /// compile-time analysis that only playing the program needs: the same clips
    /// are asked for in the same way and the same problems reported as by
    /// [`Program::compile_from`], at a fraction of the cost for a crossfader.
    pub(crate) fn check_from(
        behavior: &Behavior,
        options: &CompileOptions,
        source: Arc<dyn ClipStore>,
    ) -> Result<(), BehaviorError> {
        Self::compile_inner(behavior, options, source, false).map(drop)
    }

    fn compile_inner(
        behavior: &Behavior,
        options: &CompileOptions,
        source: Arc<dyn ClipStore>,
        analyse: bool,
    ) -> Result<Self, BehaviorError> {
        let mut report = behavior.report();
        if !(8_000.0..=384_000.0).contains(&options.sample_rate) {
            report.error(
                &FieldPath::default(),
                format!(
                    "output sample rate {} Hz is outside 8000..=384000",
                    options.sample_rate
                ),
            );
            return Err(BehaviorError::Invalid(report.diagnostics));
        }
        let params: Vec<(String, ParamSpec)> =
            behavior.file.parameters.clone().into_iter().collect();
        let settings = behavior.file.settings().expect("validated");
        let mut cx = Compiler {
            loader: ClipLoader::new(source, options.sample_rate),
            params: &params,
            report,
            triggers: Vec::new(),
            sample_rate: options.sample_rate,
        };
        cx.loader.interpolation = options.quality.interpolation();
        cx.loader.analyse = analyse;
        let algorithm = match settings.compile(&mut cx) {
            Some(a) if cx.ok() => a,
            _ => return Err(BehaviorError::Invalid(cx.report.diagnostics)),
        };
        let Compiler {
            loader, triggers, ..
        } = cx;
        Ok(Self {
            name: behavior.name.clone(),
            algorithm,
            options: *options,
            interp: Interpolator::new(options.quality.interpolation()),
            clip_memory_bytes: loader.clip_bytes,
            sources: loader.sources,
            triggers,
            params,
        })
    }

    /// The behaviour's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Bytes its clips hold in memory: f32 frames (with the interpolators' guards)
    /// for clips from a bank, the encoded payload and its seek table for clips
    /// streamed from a bundle.
    pub fn clip_memory_bytes(&self) -> u64 {
        self.clip_memory_bytes
    }

    /// The settings it was compiled for.
    pub fn options(&self) -> &CompileOptions {
        &self.options
    }

    /// Its parameters, in [`ParamId`] order.
    pub fn params(&self) -> &[(String, ParamSpec)] {
        &self.params
    }

    /// Look a parameter up by name.
    ///
    /// # Errors
    /// [`ParamError::Unknown`] listing the parameters that exist.
    pub fn param_id(&self, name: &str) -> Result<ParamId, ParamError> {
        self.params
            .iter()
            .position(|(n, _)| n == name)
            .map(ParamId)
            .ok_or_else(|| ParamError::Unknown {
                name: name.to_owned(),
                known: self
                    .params
                    .iter()
                    .map(|(n, _)| n.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Trigger names (a burst's `hit`, a cycle's `step` and `hold`), in
    /// [`TriggerId`] order. The first is the default for `--trigger SECONDS`.
    pub fn triggers(&self) -> &[String] {
        &self.triggers
    }

    /// Look a trigger up by name.
    ///
    /// # Errors
    /// [`ParamError::UnknownTrigger`] listing the triggers that exist.
    pub fn trigger_id(&self, name: &str) -> Result<TriggerId, ParamError> {
        self.triggers
            .iter()
            .position(|n| n == name)
            .map(TriggerId)
            .ok_or_else(|| ParamError::UnknownTrigger {
                name: name.to_owned(),
                known: if self.triggers.is_empty() {
                    "none".to_owned()
                } else {
                    self.triggers.join(", ")
                },
            })
    }

    /// Parse `NAME=SPEC` automation as [`Automation::parse`] does, also accepting
    /// the value names of switch parameters (`surface=gravel`,
    /// `surface=0:gravel,4:metal`); a switch's breakpoints hold each value until
    /// the next instead of ramping through the ones between.
    ///
    /// # Errors
    /// [`ParamError`] for an unknown parameter or switch value, or bad syntax.
    pub fn parse_automation(&self, text: &str) -> Result<(String, Automation), ParamError> {
        let bad = |e: AutomationError| ParamError::Automation(e.to_string());
        let Some((name, spec)) = text.split_once('=') else {
            return Automation::parse(text).map_err(bad);
        };
        let id = self.param_id(name.trim())?;
        let p = &self.params[id.0].1;
        if !p.is_switch() {
            return Automation::parse(text).map_err(bad);
        }
        let word = |w: &str| -> Result<String, ParamError> {
            let w = w.trim();
            if let Some(v) = p.value_of(w) {
                return Ok(v.to_string());
            }
            match w.parse::<f64>() {
                Ok(v) if p.values.get(v as usize).is_some() && v.fract() == 0.0 => Ok(w.to_owned()),
                _ => Err(ParamError::UnknownValue {
                    name: name.trim().to_owned(),
                    value: w.to_owned(),
                    known: p.values.join(", "),
                }),
            }
        };
        let resolved = if spec.contains(':') {
            let mut parts = Vec::new();
            for pair in spec.split(',') {
                let (t, v) = pair
                    .split_once(':')
                    .ok_or_else(|| bad(AutomationError::Syntax(text.to_owned())))?;
                parts.push(format!("{t}:{}", word(v)?));
            }
            parts.join(",")
        } else if spec.contains("..") {
            return Err(ParamError::Automation(format!(
                "{text:?}: a switch cannot ramp; give a value or T:VALUE breakpoints"
            )));
        } else {
            word(spec)?
        };
        let (n, a) = Automation::parse(&format!("{name}={resolved}")).map_err(bad)?;
        let a = match a {
            Automation::Breakpoints(points) => Automation::Steps(points),
            other => other,
        };
        Ok((n, a))
    }

    /// The trigger that is held rather than fired (a cycle's `hold`), if any.
    pub(crate) fn hold_trigger(&self) -> Option<TriggerId> {
        self.algorithm.hold_trigger().map(TriggerId)
    }

    /// Whether instances play until stopped (crossfaders, flows) rather than
    /// finishing on their own.
    pub(crate) fn never_finishes(&self) -> bool {
        self.algorithm.never_finishes()
    }

    /// The names of the clips it plays (from its bank).
    pub fn clips(&self) -> impl Iterator<Item = &str> {
        self.sources.keys().map(String::as_str)
    }

    /// The parameter a crossfader's layers are keyed on; `None` for algorithms
    /// without layers.
    pub fn drive(&self) -> Option<&ParamSpec> {
        self.algorithm.drive().map(|i| &self.params[i].1)
    }

    /// Each layer's drive-axis crossfade gain at drive value `v` (each set on its
    /// own, before routes and the second axis), in layer order; empty for
    /// algorithms without layers.
    pub fn layer_gains(&self, v: f64) -> Vec<crate::behavior::crossfader::LayerGain> {
        self.algorithm.layer_gains(v)
    }

    /// A human-readable description: parameters, layers, the clips they resolve to,
    /// and the crossfade laws chosen.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "behaviour {} — compiled for {} Hz, quality {:?}",
            self.name, self.options.sample_rate, self.options.quality
        );
        let _ = writeln!(s, "parameters:");
        for (n, p) in &self.params {
            if p.is_switch() {
                let _ = writeln!(
                    s,
                    "  {n:<12} switch: {}  default {}",
                    p.values.join(" | "),
                    p.values[(p.default as usize).min(p.values.len() - 1)]
                );
                continue;
            }
            let _ = writeln!(
                s,
                "  {n:<12} {} ..= {}  default {}  smoothing {} ms",
                p.min, p.max, p.default, p.smoothing_ms
            );
        }
        let cx = Described {
            params: &self.params,
            sources: &self.sources,
        };
        self.algorithm.describe(&cx, &mut s);
        if !self.triggers.is_empty() {
            let _ = writeln!(s, "triggers: {}", self.triggers.join(", "));
        }
        if self.algorithm.lists_clips() {
            let _ = writeln!(s, "clips ({}):", self.sources.len());
            for (name, src) in &self.sources {
                let _ = writeln!(s, "  {name:<20} {src}");
            }
        }
        s
    }
}
