//! Compiling a behaviour into a [`Program`]: clips resolved and converted to the
//! engine rate, curves and crossfade laws resolved, layers aligned. Everything that
//! allocates or reads files happens here, so that rendering never has to.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Arc;

use crate::behavior::burst::BurstProgram;
use crate::behavior::crossfader::{CrossfaderProgram, CrossfaderSettings, ResolvedLayer};
use crate::behavior::cycle::{CycleProgram, SetProgram as CycleSetProgram};
use crate::behavior::flow::FlowProgram;
use crate::behavior::particles::{ParticleClip, Particles, PoolProgram, PoolSettings, Rate};
use crate::behavior::{AlgorithmKind, Behavior, BehaviorError, FieldPath, Report};
use crate::clip::playback::PlaybackClip;
use crate::clip::{resample, Bank, Clip, LoopPoints};
use crate::interp::Interpolator;
use crate::param::{Automation, AutomationError, ParamError, ParamSpec};
use crate::render::Instance;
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

/// The compiled algorithm.
#[derive(Debug, Clone)]
pub(crate) enum AlgorithmProgram {
    Crossfader(Arc<CrossfaderProgram>),
    Burst(Arc<BurstProgram>),
    Flow(Arc<FlowProgram>),
    Cycle(Arc<CycleProgram>),
}

/// A compiled behaviour, immutable and cheap to share: start any number of
/// [`Instance`]s from it.
#[derive(Debug, Clone)]
pub struct Program {
    name: String,
    params: Vec<(String, ParamSpec)>,
    pub(crate) algorithm: AlgorithmProgram,
    options: CompileOptions,
    pub(crate) interp: Interpolator,
    /// Which file each clip came from (for `inspect`).
    sources: BTreeMap<String, String>,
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
        let mut report = behavior.report();
        if !(8_000.0..=384_000.0).contains(&options.sample_rate) {
            report.error(
                &FieldPath::default(),
                format!(
                    "engine sample rate {} Hz is outside 8000..=384000",
                    options.sample_rate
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
        let mut loader = ClipLoader {
            bank: Bank::new(behavior.bank_dir()),
            sample_rate: options.sample_rate,
            sources: BTreeMap::new(),
            loops: BTreeMap::new(),
            one_shots: Vec::new(),
            one_shot_index: BTreeMap::new(),
        };
        let file = &behavior.file;
        let mut triggers = Vec::new();
        let rate = options.sample_rate;
        let algorithm = match file.algorithm {
            AlgorithmKind::Crossfader => {
                let s = file.crossfader.as_ref().expect("validated");
                let prog = compile_crossfader(
                    s,
                    &FieldPath::key("crossfader"),
                    &mut loader,
                    &index,
                    &mut report,
                );
                match prog {
                    Some(p) => AlgorithmProgram::Crossfader(Arc::new(p)),
                    None => return Err(BehaviorError::Invalid(report.diagnostics)),
                }
            }
            AlgorithmKind::Burst => {
                let s = file.burst.as_ref().expect("validated");
                let at = FieldPath::key("burst");
                for (field, pool) in s.pools() {
                    loader.load_pool(pool, &at.k(field), &mut report);
                }
                if !report.diagnostics.is_empty() {
                    return Err(BehaviorError::Invalid(report.diagnostics));
                }
                let build = |p: &PoolSettings| loader.build_pool(p, &index);
                let max_count = s
                    .count
                    .eval(0.0)
                    .max(s.count.eval(1.0))
                    .max(crate::behavior::particles::curve_range(&s.count).1);
                let prog = BurstProgram {
                    pool: build(&s.pool),
                    body: s.body.as_ref().map(build),
                    tail: s.tail.as_ref().map(build),
                    trigger: s.trigger.clone(),
                    count: s.count.clone(),
                    duration_ms: s.duration_ms.clone(),
                    loudness_db: s.loudness_db.clone(),
                    attack: s.attack_ms * 1e-3 * rate,
                    envelope: s.envelope,
                    gain_db: s.gain_db,
                    particles: Arc::new(Particles::new(
                        loader.one_shots.clone(),
                        &s.cap(),
                        rate,
                        (8.0 * max_count) as usize + 64,
                    )),
                };
                triggers.push(s.trigger.clone());
                AlgorithmProgram::Burst(Arc::new(prog))
            }
            AlgorithmKind::Flow => {
                let s = file.flow.as_ref().expect("validated");
                let at = FieldPath::key("flow");
                loader.load_pool(&s.pool, &at.k("pool"), &mut report);
                let bed = s.bed.as_ref().and_then(|b| {
                    compile_crossfader(b, &at.k("bed"), &mut loader, &index, &mut report)
                });
                if !report.diagnostics.is_empty() {
                    return Err(BehaviorError::Invalid(report.diagnostics));
                }
                let max_rate = match &s.rate {
                    Rate::Fixed(v) => *v,
                    Rate::Driven { curve, .. } => crate::behavior::particles::curve_range(curve).1,
                };
                let prog = FlowProgram {
                    pool: loader.build_pool(&s.pool, &index),
                    rate: s.rate.build(&index),
                    cluster_probability: s.cluster_probability,
                    cluster_size: s.cluster_size,
                    cluster_spread: s.cluster_spread_ms * 1e-3 * rate,
                    gain_db: s.gain_db,
                    bed: bed.map(Arc::new),
                    // Room for a second of arrivals (with clusters) waiting on jitter.
                    particles: Arc::new(Particles::new(
                        loader.one_shots.clone(),
                        &s.cap(),
                        rate,
                        (max_rate * f64::from(1 + s.cluster_size[1])) as usize + 256,
                    )),
                };
                AlgorithmProgram::Flow(Arc::new(prog))
            }
            AlgorithmKind::Cycle => {
                let s = file.cycle.as_ref().expect("validated");
                let at = FieldPath::key("cycle");
                for (pa, pool) in s.pools(&at) {
                    loader.load_pool(pool, &pa, &mut report);
                }
                if !report.diagnostics.is_empty() {
                    return Err(BehaviorError::Invalid(report.diagnostics));
                }
                let switch = s.switch.as_ref().map(|n| index(n));
                let values: Vec<String> = switch.map_or(Vec::new(), |i| params[i].1.values.clone());
                let sets: Vec<CycleSetProgram> = s
                    .set
                    .iter()
                    .map(|set| CycleSetProgram {
                        value: set.value.clone().unwrap_or_default(),
                        sides: set
                            .side
                            .iter()
                            .map(|p| loader.build_pool(p, &index))
                            .collect(),
                    })
                    .collect();
                let set_of_value = if values.is_empty() {
                    vec![0]
                } else {
                    values
                        .iter()
                        .map(|v| sets.iter().position(|s| &s.value == v).expect("validated"))
                        .collect()
                };
                let prog = CycleProgram {
                    rate: s.rate.as_ref().map(|r| r.build(&index)),
                    step: s.step.clone(),
                    hold: s.hold.clone(),
                    switch,
                    set_of_value,
                    sets,
                    start: s.start.as_ref().map(|p| loader.build_pool(p, &index)),
                    stop: s.stop.as_ref().map(|p| loader.build_pool(p, &index)),
                    accent_every: s.accent_every,
                    accent_db: s.accent_gain_db,
                    gain_db: s.gain_db,
                    particles: Arc::new(Particles::new(
                        loader.one_shots.clone(),
                        &s.cap(),
                        rate,
                        1024,
                    )),
                };
                triggers.push(s.step.clone());
                triggers.extend(s.hold.clone());
                AlgorithmProgram::Cycle(Arc::new(prog))
            }
        };
        let sources = loader.sources;
        Ok(Self {
            name: behavior.name.clone(),
            params,
            algorithm,
            options: *options,
            interp: Interpolator::new(options.quality.interpolation()),
            sources,
            triggers,
        })
    }

    /// The behaviour's name.
    pub fn name(&self) -> &str {
        &self.name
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
        match &self.algorithm {
            AlgorithmProgram::Crossfader(c) => self.describe_crossfader(c, &mut s),
            AlgorithmProgram::Burst(b) => b.describe(&self.params, &mut s),
            AlgorithmProgram::Flow(f) => {
                f.describe(&self.params, &mut s);
                if let Some(bed) = &f.bed {
                    self.describe_crossfader(bed, &mut s);
                }
            }
            AlgorithmProgram::Cycle(c) => c.describe(&self.params, &mut s),
        }
        if !self.triggers.is_empty() {
            let _ = writeln!(s, "triggers: {}", self.triggers.join(", "));
        }
        if !matches!(self.algorithm, AlgorithmProgram::Crossfader(_)) {
            let _ = writeln!(s, "clips ({}):", self.sources.len());
            for (name, src) in &self.sources {
                let _ = writeln!(s, "  {name:<20} {src}");
            }
        }
        s
    }

    fn describe_crossfader(&self, c: &CrossfaderProgram, s: &mut String) {
        let drive = &self.params[c.drive].0;
        let _ = writeln!(
            *s,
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

type LoopKey = (String, Option<[u64; 2]>, usize);

/// Loads clips for one compile: looped clips for crossfader layers (cached by
/// name, loop and seam crossfade) and one-shots for particle pools (one table
/// shared by every pool of the behaviour).
struct ClipLoader {
    bank: Bank,
    sample_rate: f64,
    sources: BTreeMap<String, String>,
    /// Keyed by clip name, loop points and seam crossfade.
    loops: BTreeMap<LoopKey, Arc<PlaybackClip>>,
    one_shots: Vec<ParticleClip>,
    one_shot_index: BTreeMap<String, u32>,
}

impl ClipLoader {
    /// A looped clip for a layer; `None` (with the problem reported) if it fails.
    fn load_loop(
        &mut self,
        name: &str,
        loop_frames: Option<[u64; 2]>,
        xf_frames: usize,
        at: &FieldPath,
        report: &mut Report<'_>,
    ) -> Option<Arc<PlaybackClip>> {
        let key = (name.to_owned(), loop_frames, xf_frames);
        if let Some(c) = self.loops.get(&key) {
            return Some(c.clone());
        }
        let clip = match self.bank.load(name) {
            Ok(c) => c,
            Err(e) => {
                report.error(&at.k("clip"), e.to_string());
                return None;
            }
        };
        let clip = match set_loop(clip, loop_frames) {
            Ok(c) => c,
            Err(msg) => {
                report.error(&at.k("loop"), msg);
                return None;
            }
        };
        self.sources
            .insert(name.to_owned(), describe_source(&self.bank, name, &clip));
        let converted = resample(&clip, self.sample_rate);
        let pc = PlaybackClip::new(&converted, xf_frames);
        self.loops.insert(key, pc.clone());
        Some(pc)
    }

    /// Load every clip of a pool as a one-shot (any loop points are ignored).
    fn load_pool(&mut self, pool: &PoolSettings, at: &FieldPath, report: &mut Report<'_>) {
        for (i, entry) in pool.clips.iter().enumerate() {
            let name = entry.name();
            if self.one_shot_index.contains_key(name) {
                continue;
            }
            let mut clip = match self.bank.load(name) {
                Ok(c) => c,
                Err(e) => {
                    report.error(&at.k("clips").i(i), e.to_string());
                    continue;
                }
            };
            if clip.frames() == 0 {
                report.error(&at.k("clips").i(i), format!("clip {name:?} is empty"));
                continue;
            }
            clip.loop_points = None;
            self.sources
                .insert(name.to_owned(), describe_source(&self.bank, name, &clip));
            let converted = resample(&clip, self.sample_rate);
            let pc = PlaybackClip::new(&converted, 0);
            self.one_shot_index
                .insert(name.to_owned(), self.one_shots.len() as u32);
            self.one_shots.push(ParticleClip {
                rate_scale: pc.sample_rate / self.sample_rate,
                clip: pc,
            });
        }
    }

    /// Compile a pool whose clips [`load_pool`](Self::load_pool) has loaded.
    fn build_pool(&self, pool: &PoolSettings, index: &dyn Fn(&str) -> usize) -> PoolProgram {
        PoolProgram::build(
            pool,
            &|name| self.one_shot_index[name],
            index,
            self.sample_rate,
        )
    }
}

/// Compile crossfader settings — a crossfader behaviour, or a flow's bed — loading
/// its layers through `loader`. `None` when a clip failed (reported under `at`).
fn compile_crossfader(
    s: &CrossfaderSettings,
    at: &FieldPath,
    loader: &mut ClipLoader,
    index: &dyn Fn(&str) -> usize,
    report: &mut Report<'_>,
) -> Option<CrossfaderProgram> {
    let xf_frames = (s.loop_crossfade_ms * 1e-3 * loader.sample_rate).round() as usize;
    let before = report.diagnostics.len();
    let mut layers = Vec::with_capacity(s.layer.len());
    for (i, l) in s.layer.iter().enumerate() {
        let la = at.k("layer").i(i);
        if let Some(clip) = loader.load_loop(&l.clip, l.loop_frames, xf_frames, &la, report) {
            layers.push(ResolvedLayer { clip });
        }
    }
    if report.diagnostics.len() > before {
        return None;
    }
    Some(CrossfaderProgram::build(
        s,
        index,
        layers,
        loader.sample_rate,
    ))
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
