//! The compile context every algorithm's settings compile in: the clip loader
//! (clips resolved in the bank, converted to the output rate, laid out for the
//! interpolators), the behaviour's parameters, the trigger list and the report
//! that collects problems with the file, line and field they are about.

use std::collections::BTreeMap;
use std::sync::Arc;

use super::particles::{ParticleClip, PoolProgram, PoolSettings};
use crate::clip::playback::PlaybackClip;
use crate::clip::{resample, Bank, Clip, LoopPoints};
use crate::diagnostic::{FieldPath, Report};
use crate::param::ParamSpec;

/// Everything an algorithm's settings compile against.
pub(crate) struct Compiler<'a> {
    /// Loads and converts the clips.
    pub(crate) loader: ClipLoader,
    /// The behaviour's parameters, in id order.
    pub(crate) params: &'a [(String, ParamSpec)],
    /// Problems found, each naming its file, line and field.
    pub(crate) report: Report<'a>,
    /// The triggers the program will answer to, in id order (an algorithm adds its own).
    pub(crate) triggers: Vec<String>,
    /// Output sample rate in Hz.
    pub(crate) sample_rate: f64,
}

impl<'a> Compiler<'a> {
    /// Whether no problem has been reported yet.
    pub(crate) fn ok(&self) -> bool {
        self.report.diagnostics.is_empty()
    }
}

/// The index of a validated parameter (`params` as in [`Compiler::params`]).
pub(crate) fn param_index(params: &[(String, ParamSpec)]) -> impl Fn(&str) -> usize + '_ {
    |name| {
        params
            .iter()
            .position(|(n, _)| n == name)
            .expect("validated")
    }
}

type LoopKey = (String, Option<[u64; 2]>, usize);

/// Loads clips for one compile: looped clips for crossfader layers (cached by
/// name, loop and seam crossfade) and one-shots for particle pools (one table
/// shared by every pool of the behaviour).
pub(crate) struct ClipLoader {
    source: Arc<dyn ClipStore>,
    pub(crate) sample_rate: f64,
    pub(crate) sources: BTreeMap<String, String>,
    /// Keyed by clip name, loop points and seam crossfade.
    loops: BTreeMap<LoopKey, Arc<PlaybackClip>>,
    pub(crate) one_shots: Vec<ParticleClip>,
    one_shot_index: BTreeMap<String, u32>,
    /// Samples (frames × channels) of every clip converted so far.
    converted: u64,
    /// Bytes the laid-out clips hold (`PlaybackClip::memory_bytes`).
    pub(crate) clip_bytes: u64,
    /// The interpolation the program plays its clips with (the crossfader's `auto`
    /// law measures its layers as they will be heard). Sinc unless set.
    pub(crate) interpolation: crate::interp::Interpolation,
    /// Whether algorithms run their compile-time analysis (the crossfader's
    /// alignment and `auto` law). An export compiles a behaviour only to check it
    /// and find its clips, and drops the program, so it turns this off.
    pub(crate) analyse: bool,
}

/// Samples (frames × channels, at the output rate) one behaviour's clips may hold
/// in all once converted: 2²⁷, 512 MiB of f32 — about 23 minutes of stereo at 48 kHz.
pub const MAX_CONVERTED_SAMPLES: u64 = 1 << 27;

impl ClipLoader {
    /// A loader reading clips from `source` (a [`Bank`] or a bundle), converting
    /// them to `sample_rate`.
    pub(crate) fn new(source: Arc<dyn ClipStore>, sample_rate: f64) -> Self {
        Self {
            source,
            sample_rate,
            sources: BTreeMap::new(),
            loops: BTreeMap::new(),
            one_shots: Vec::new(),
            one_shot_index: BTreeMap::new(),
            converted: 0,
            clip_bytes: 0,
            interpolation: crate::interp::Interpolation::Sinc,
            analyse: true,
        }
    }

    /// Count `clip` against [`MAX_CONVERTED_SAMPLES`] before it is converted to the
    /// output rate (which would allocate it), refusing it when it does not fit.
    fn reserve(&mut self, name: &str, clip: &Clip) -> Result<(), String> {
        let ratio = self.sample_rate / clip.sample_rate.max(1.0);
        let samples = (clip.frames() as f64 * ratio).ceil() * clip.channels.len() as f64;
        let total = self.converted as f64 + samples;
        if total.is_nan() || total > MAX_CONVERTED_SAMPLES as f64 {
            return Err(format!(
                "clip {name:?} is too long: at {} Hz it needs {samples:.0} samples, and a behaviour's clips may hold {MAX_CONVERTED_SAMPLES} in all ({} used)",
                self.sample_rate, self.converted
            ));
        }
        self.converted = total as u64;
        Ok(())
    }

    /// A looped clip for a layer; `None` (with the problem reported) if it fails.
    pub(crate) fn load_loop(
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
        let how = ClipUse::Loop(loop_frames);
        if let Some(laid) = self
            .source
            .load_playback(name, how, self.sample_rate, xf_frames)
        {
            return match laid {
                Ok((pc, describe)) => {
                    self.sources.insert(name.to_owned(), describe);
                    self.clip_bytes += pc.memory_bytes() as u64;
                    self.loops.insert(key, pc.clone());
                    Some(pc)
                }
                Err(e) => {
                    report.error_help(&at.k(e.field), e.message, e.help);
                    None
                }
            };
        }
        let (clip, converted) =
            match self
                .source
                .load(name, ClipUse::Loop(loop_frames), self.sample_rate)
            {
                Ok(c) => c,
                Err(e) => {
                    report.error_help(&at.k(e.field), e.message, e.help);
                    return None;
                }
            };
        if let Err(msg) = self.reserve(name, &clip) {
            report.error(&at.k("clip"), msg);
            return None;
        }
        self.sources
            .insert(name.to_owned(), self.source.describe(name, &clip));
        let converted = if converted {
            clip
        } else {
            resample(&clip, self.sample_rate)
        };
        let pc = PlaybackClip::new(&converted, xf_frames);
        self.clip_bytes += pc.memory_bytes() as u64;
        self.loops.insert(key, pc.clone());
        Some(pc)
    }

    /// Load every clip of a pool as a one-shot (any loop points are ignored).
    pub(crate) fn load_pool(
        &mut self,
        pool: &PoolSettings,
        at: &FieldPath,
        report: &mut Report<'_>,
    ) {
        for (i, entry) in pool.clips.iter().enumerate() {
            let name = entry.name();
            if self.one_shot_index.contains_key(name) {
                continue;
            }
            if let Some(laid) =
                self.source
                    .load_playback(name, ClipUse::OneShot, self.sample_rate, 0)
            {
                match laid {
                    Ok((pc, describe)) => {
                        self.sources.insert(name.to_owned(), describe);
                        self.add_one_shot(name, pc);
                    }
                    Err(e) => report.error_help(&at.k("clips").i(i), e.message, e.help),
                }
                continue;
            }
            let (clip, converted) = match self.source.load(name, ClipUse::OneShot, self.sample_rate)
            {
                Ok(c) => c,
                Err(e) => {
                    report.error_help(&at.k("clips").i(i), e.message, e.help);
                    continue;
                }
            };
            if clip.frames() == 0 {
                report.error(&at.k("clips").i(i), format!("clip {name:?} is empty"));
                continue;
            }
            if let Err(msg) = self.reserve(name, &clip) {
                report.error(&at.k("clips").i(i), msg);
                continue;
            }
            self.sources
                .insert(name.to_owned(), self.source.describe(name, &clip));
            let converted = if converted {
                clip
            } else {
                resample(&clip, self.sample_rate)
            };
            let pc = PlaybackClip::new(&converted, 0);
            self.add_one_shot(name, pc);
        }
    }

    fn add_one_shot(&mut self, name: &str, pc: Arc<PlaybackClip>) {
        self.clip_bytes += pc.memory_bytes() as u64;
        self.one_shot_index
            .insert(name.to_owned(), self.one_shots.len() as u32);
        self.one_shots.push(ParticleClip {
            rate_scale: pc.sample_rate / self.sample_rate,
            clip: pc,
        });
    }

    /// Compile a pool whose clips [`load_pool`](Self::load_pool) has loaded.
    pub(crate) fn build_pool(
        &self,
        pool: &PoolSettings,
        index: &dyn Fn(&str) -> usize,
    ) -> PoolProgram {
        PoolProgram::build(
            pool,
            &|name| self.one_shot_index[name],
            index,
            self.sample_rate,
        )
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

/// How a behaviour asks for a clip: to play once (any loop points dropped), or
/// looped with the behaviour's `loop` (in frames of the source) or the clip's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) enum ClipUse {
    /// A particle's clip, played once.
    OneShot,
    /// A layer's clip, looped.
    Loop(Option<[u64; 2]>),
}

impl ClipUse {
    /// The name a clip used this way has in a bundle: `name` for a one-shot,
    /// `name@loop` looped at its own points, `name@A..B` looped at the behaviour's.
    pub(crate) fn key(self, name: &str) -> String {
        match self {
            Self::OneShot => name.to_owned(),
            Self::Loop(None) => format!("{name}@loop"),
            Self::Loop(Some([a, b])) => format!("{name}@{a}..{b}"),
        }
    }
}

/// Why a clip could not be loaded, and which field of the behaviour is to blame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ClipLoadError {
    /// `clip` (missing or corrupt) or `loop` (bad loop points).
    pub(crate) field: &'static str,
    pub(crate) message: String,
    /// "did you mean …?"
    pub(crate) help: Option<String>,
}

/// Where a compile's clips come from: a bank directory, or a bundle (which decodes
/// them from its codec).
pub(crate) trait ClipStore: Send + Sync {
    /// The clip `name` used as `how` asks (its loop applied or dropped), at whatever
    /// rate the store holds it, and whether it is already what resampling its
    /// source to `rate` Hz gives (a bundle's clip exported for that rate), so the
    /// loader does not resample it again.
    fn load(&self, name: &str, how: ClipUse, rate: f64) -> Result<(Clip, bool), ClipLoadError>;
    /// Where a loaded clip came from, for `inspect`.
    fn describe(&self, name: &str, clip: &Clip) -> String;
    /// The clip laid out for playback by the store itself — a bundle keeps it
    /// encoded, to be decoded as it plays — with where it came from; `None` to load
    /// it through [`load`](Self::load) (decoded, resampled, laid out as f32).
    /// `xf_frames` is the seam crossfade a loop asks for.
    fn load_playback(
        &self,
        _name: &str,
        _how: ClipUse,
        _rate: f64,
        _xf_frames: usize,
    ) -> Option<Result<(Arc<PlaybackClip>, String), ClipLoadError>> {
        None
    }
}

impl ClipStore for Bank {
    fn load(&self, name: &str, how: ClipUse, _rate: f64) -> Result<(Clip, bool), ClipLoadError> {
        load_from_bank(self, name, how).map(|c| (c, false))
    }

    fn describe(&self, name: &str, clip: &Clip) -> String {
        format!(
            "← {} ({} ch, {} Hz, {} frames)",
            self.path_of(name).display(),
            clip.channels.len(),
            clip.sample_rate,
            clip.frames()
        )
    }
}

/// The clip `name` from `bank` used as `how` asks: its loop applied (the
/// behaviour's, checked against the clip) or dropped.
pub(crate) fn load_from_bank(bank: &Bank, name: &str, how: ClipUse) -> Result<Clip, ClipLoadError> {
    let clip = bank.load(name).map_err(|e| ClipLoadError {
        field: "clip",
        help: missing_clip_help(bank, name, &e),
        message: e.to_string(),
    })?;
    match how {
        ClipUse::OneShot => Ok(Clip {
            loop_points: None,
            ..clip
        }),
        ClipUse::Loop(frames) => set_loop(clip, frames).map_err(|message| ClipLoadError {
            field: "loop",
            message,
            help: None,
        }),
    }
}

/// "did you mean `engine_on_3000`?" for a clip the bank does not have, from the
/// names of the WAVs beside where it was looked for.
fn missing_clip_help(bank: &Bank, name: &str, e: &crate::clip::WavError) -> Option<String> {
    if !matches!(e, crate::clip::WavError::NotFound { .. }) {
        return None;
    }
    let prefix = name.rsplit_once('/').map_or("", |(p, _)| p);
    let names: Vec<String> = Bank::new(bank.dir().join(prefix))
        .names()
        .ok()?
        .into_iter()
        .map(|n| {
            if prefix.is_empty() {
                n
            } else {
                format!("{prefix}/{n}")
            }
        })
        .collect();
    crate::diagnostic::did_you_mean(name, names.iter().map(String::as_str))
}
