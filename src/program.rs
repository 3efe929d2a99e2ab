//! Compiling a behaviour into a [`Program`]: clips resolved and converted to the
//! engine rate, curves and crossfade laws resolved, layers aligned. Everything that
//! allocates or reads files happens here, so that rendering never has to.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Arc;

use crate::behavior::crossfader::{CrossfaderProgram, ResolvedLayer};
use crate::behavior::{AlgorithmKind, Behavior, BehaviorError, FieldPath};
use crate::clip::playback::PlaybackClip;
use crate::clip::{resample, Bank, Clip, LoopPoints};
use crate::interp::{Interpolator, Quality};
use crate::param::{ParamError, ParamSpec};
use crate::render::Instance;

/// Engine-wide settings a behaviour is compiled for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineConfig {
    /// Output sample rate in Hz (8 000 ..= 384 000).
    pub sample_rate: f64,
    /// Interpolation quality tier.
    pub quality: Quality,
}

impl Default for EngineConfig {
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

/// The compiled algorithm.
#[derive(Debug, Clone)]
pub(crate) enum AlgorithmProgram {
    Crossfader(Arc<CrossfaderProgram>),
}

/// A compiled behaviour, immutable and cheap to share: start any number of
/// [`Instance`]s from it.
#[derive(Debug, Clone)]
pub struct Program {
    name: String,
    params: Vec<(String, ParamSpec)>,
    pub(crate) algorithm: AlgorithmProgram,
    config: EngineConfig,
    pub(crate) interp: Interpolator,
    /// Which file each clip came from (for `inspect`).
    sources: BTreeMap<String, String>,
}

impl Program {
    /// Compile `behavior` for `config`: load, convert and lay out its clips.
    ///
    /// # Errors
    /// [`BehaviorError::Invalid`] naming the file, line and field of every clip that
    /// could not be loaded or does not fit (missing file, corrupt WAV, bad loop).
    pub fn compile(behavior: &Behavior, config: &EngineConfig) -> Result<Self, BehaviorError> {
        let mut report = behavior.report();
        if !(8_000.0..=384_000.0).contains(&config.sample_rate) {
            report.error(
                &FieldPath::default(),
                format!(
                    "engine sample rate {} Hz is outside 8000..=384000",
                    config.sample_rate
                ),
            );
            return Err(BehaviorError::Invalid(report.diagnostics));
        }
        let params: Vec<(String, ParamSpec)> =
            behavior.file.parameters.clone().into_iter().collect();
        let index = |name: &str| {
            params
                .iter()
                .position(|(n, _)| n == name)
                .expect("validated")
        };
        let bank = Bank::new(behavior.bank_dir());
        let mut sources = BTreeMap::new();
        let algorithm = match behavior.file.algorithm {
            AlgorithmKind::Crossfader => {
                let s = behavior.file.crossfader.as_ref().expect("validated");
                let xf_frames = (s.loop_crossfade_ms * 1e-3 * config.sample_rate).round() as usize;
                let mut cache: BTreeMap<(String, Option<[u64; 2]>), Arc<PlaybackClip>> =
                    BTreeMap::new();
                let mut layers = Vec::with_capacity(s.layer.len());
                for (i, l) in s.layer.iter().enumerate() {
                    let at = FieldPath::key("crossfader").k("layer").i(i);
                    let key = (l.clip.clone(), l.loop_frames);
                    if let Some(c) = cache.get(&key) {
                        layers.push(ResolvedLayer { clip: c.clone() });
                        continue;
                    }
                    let clip = match bank.load(&l.clip) {
                        Ok(c) => c,
                        Err(e) => {
                            report.error(&at.k("clip"), e.to_string());
                            continue;
                        }
                    };
                    let clip = match set_loop(clip, l.loop_frames) {
                        Ok(c) => c,
                        Err(msg) => {
                            report.error(&at.k("loop"), msg);
                            continue;
                        }
                    };
                    sources.insert(l.clip.clone(), describe_source(&bank, &l.clip, &clip));
                    let converted = resample(&clip, config.sample_rate);
                    let pc = PlaybackClip::new(&converted, xf_frames);
                    cache.insert(key, pc.clone());
                    layers.push(ResolvedLayer { clip: pc });
                }
                if !report.diagnostics.is_empty() {
                    return Err(BehaviorError::Invalid(report.diagnostics));
                }
                AlgorithmProgram::Crossfader(Arc::new(CrossfaderProgram::build(
                    s,
                    &index,
                    layers,
                    config.sample_rate,
                )))
            }
        };
        Ok(Self {
            name: behavior.name.clone(),
            params,
            algorithm,
            config: *config,
            interp: Interpolator::new(config.quality.interpolation()),
            sources,
        })
    }

    /// The behaviour's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The settings it was compiled for.
    pub fn config(&self) -> &EngineConfig {
        &self.config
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

    /// Start an instance with its own parameter values and random stream.
    pub fn instance(&self, seed: u64) -> Instance {
        Instance::new(self, seed)
    }

    /// A human-readable description: parameters, layers, the clips they resolve to,
    /// and the crossfade laws chosen.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "behaviour {} — compiled for {} Hz, quality {:?}",
            self.name, self.config.sample_rate, self.config.quality
        );
        let _ = writeln!(s, "parameters:");
        for (n, p) in &self.params {
            let _ = writeln!(
                s,
                "  {n:<12} {} ..= {}  default {}  smoothing {} ms",
                p.min, p.max, p.default, p.smoothing_ms
            );
        }
        match &self.algorithm {
            AlgorithmProgram::Crossfader(c) => {
                let drive = &self.params[c.drive].0;
                let _ = writeln!(
                    s,
                    "algorithm: crossfader driven by {drive}{}",
                    if c.pitch_follow { ", pitch-follow" } else { "" }
                );
                if let Some((p, law)) = &c.axis {
                    let _ = writeln!(s, "second axis: {} ({})", self.params[*p].0, law.describe());
                }
                for set in &c.sets {
                    if !set.name.is_empty() {
                        let _ = writeln!(s, "set {} (key {}):", set.name, set.key);
                    }
                    for (j, &li) in set.layers.iter().enumerate() {
                        let l = &c.layers[li];
                        let src = self.sources.get(&l.clip.name).map_or("", String::as_str);
                        let _ = writeln!(
                            s,
                            "  key {:>8}  {:<14} loop {} frames  offset {:.1}  rate {}..{}  {}",
                            l.key,
                            l.clip.name,
                            l.loop_frames,
                            l.offset,
                            l.rate_limits[0],
                            l.rate_limits[1],
                            src
                        );
                        if let Some(pair) = set.pairs.get(j) {
                            let _ = writeln!(s, "      └ crossfade to next: {}", pair.describe());
                        }
                    }
                }
                for r in &c.routes {
                    let _ = writeln!(
                        s,
                        "route: {} → {:?} ({} layers)",
                        self.params[r.param].0,
                        r.target,
                        r.layers.iter().filter(|&&b| b).count()
                    );
                }
            }
        }
        s
    }
}

fn set_loop(mut clip: Clip, frames: Option<[u64; 2]>) -> Result<Clip, String> {
    let n = clip.frames() as u64;
    match frames {
        Some([start, end]) => {
            if end > n {
                return Err(format!(
                    "loop end {end} is past the end of the clip ({n} frames)"
                ));
            }
            clip.loop_points = Some(LoopPoints {
                start: start as usize,
                end: end as usize,
            });
        }
        None if clip.loop_points.is_none() => {
            clip.loop_points = Some(LoopPoints {
                start: 0,
                end: n as usize,
            });
        }
        None => {}
    }
    Ok(clip)
}

fn describe_source(bank: &Bank, name: &str, clip: &Clip) -> String {
    format!(
        "← {} ({} ch, {} Hz, {} frames)",
        bank.path_of(name).display(),
        clip.channels.len(),
        clip.sample_rate,
        clip.frames()
    )
}
