//! The crossfader algorithm: persistent sounds (engines, crowds, wind) from looped
//! layers keyed on a driving parameter, crossfaded and pitch-tracked in real time.
//!
//! * Layers are grouped in *sets* along an optional second axis (e.g. `load`:
//!   `off` / `on`); within a set they are sorted by `key` on the drive axis.
//! * Between two neighbouring keys both layers sound, with complementary gains from
//!   the crossfade `law`; each is pitch-shifted by `value / key` (pitch-follow).
//! * All pitch-following layers are **phase-locked**: every layer's position is
//!   derived from one shared integral of the drive value, so recordings of one engine
//!   stay in step at every speed instead of drifting apart and comb-filtering. At
//!   compile time each neighbour is aligned to the one below it by cross-correlation
//!   (`align`), and the `auto` law measures how correlated the aligned pair is and
//!   picks gains that keep the summed power constant for that correlation.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{check_param, FieldPath, Report};
use crate::clip::playback::PlaybackClip;
use crate::clip::CONTROL_FRAMES;
use crate::clip::{step_for, ClipReader};
use crate::dsp::filter::{FilterKind, LowPass};
use crate::interp::{Interpolator, MAX_RATE};
use crate::param::{Curve, ParamSpec};

/// How two neighbouring layers share the sound between their keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Law {
    /// `cos`/`sin` gains: constant power for uncorrelated material (noise, crowds).
    EqualPower,
    /// `1 − t` / `t`: constant amplitude for correlated, aligned material.
    EqualGain,
    /// The `law_curve` shape as the fade-in (`t` from 0 to 1 between the keys); the
    /// fade-out is the same curve mirrored.
    Curve,
    /// Measure the correlation ρ of each neighbouring pair at compile time and use
    /// gains `a, b ∝ (1 − t, t)` normalised so `a² + b² + 2abρ = 1`: constant power
    /// for whatever the material is (equal-gain at ρ = 1, equal-power-like at 0).
    #[default]
    Auto,
}

/// What a route drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RouteTarget {
    /// Gain in dB, added to the layer's.
    Gain,
    /// Pitch in semitones, added to pitch-follow. A layer with a pitch route leaves
    /// the phase lock and runs free.
    Pitch,
    /// Low-pass cutoff in Hz (the lowest of several routes wins).
    Cutoff,
}

/// Settings of a crossfader behaviour (`[crossfader]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrossfaderSettings {
    /// The parameter the layer keys are on (e.g. `rpm`).
    pub drive: String,
    /// Crossfade law between neighbouring keys. Default `auto`.
    #[serde(default)]
    pub law: Law,
    /// Fade-in shape for `law = "curve"`: input 0..1 (position between the keys),
    /// output gain 0..1.
    #[serde(default)]
    pub law_curve: Option<Curve>,
    /// Pitch each layer by `value / key`. Default true.
    #[serde(default = "yes")]
    pub pitch_follow: bool,
    /// Default bounds of the pitch-follow rate `[lowest, highest]`, within
    /// `(0, 8]`. Default `[0.25, 4.0]`.
    #[serde(default = "default_rate_limits")]
    pub rate_limits: [f64; 2],
    /// Bake a crossfade of this many milliseconds (≥ 0) into each loop seam, for
    /// recordings whose loops are not seamless. 0 (default) plays loops as they are.
    #[serde(default)]
    pub loop_crossfade_ms: f64,
    /// Align each layer to its lower neighbour by cross-correlation at compile
    /// time. Default true.
    #[serde(default = "yes")]
    pub align: bool,
    /// Low-pass used by `cutoff` routes. Default `biquad`.
    #[serde(default)]
    pub filter: FilterKind,
    /// Resonance of the biquad low-pass, 0.1..=20. Default 0.707 (Butterworth).
    #[serde(default = "default_q")]
    pub filter_q: f64,
    /// Output gain in dB, −120..=24. Default 0.
    #[serde(default)]
    pub gain_db: f64,
    /// Optional second axis (e.g. load) selecting between sets of layers.
    #[serde(default)]
    pub second_axis: Option<SecondAxis>,
    /// The layers: at least one.
    #[serde(default)]
    pub layer: Vec<LayerSettings>,
    /// Routes from parameters to layer gain, pitch or cutoff.
    #[serde(default)]
    pub route: Vec<RouteSettings>,
}

/// The second axis (`[crossfader.second_axis]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SecondAxis {
    /// The parameter (e.g. `load`).
    pub parameter: String,
    /// Set names and their key on this axis (e.g. `{ off = 0.0, on = 1.0 }`), at least two.
    pub sets: BTreeMap<String, f64>,
    /// Law between neighbouring sets: `equal-power` (default), `equal-gain` or `curve`
    /// (with the crossfader's `law_curve`).
    #[serde(default = "equal_power")]
    pub law: Law,
}

/// One layer (`[[crossfader.layer]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSettings {
    /// Clip name in the bank (file stem).
    pub clip: String,
    /// Drive value the clip was recorded at (e.g. 3000 rpm); > 0 with pitch-follow.
    pub key: f64,
    /// Set on the second axis; required when there is one.
    #[serde(default)]
    pub set: Option<String>,
    /// Layer gain in dB, −120..=24. Default 0.
    #[serde(default)]
    pub gain_db: f64,
    /// Pan, −1 (left) ..= 1 (right). Default 0.
    #[serde(default)]
    pub pan: f64,
    /// Pitch-follow rate bounds for this layer (overrides the crossfader's).
    #[serde(default)]
    pub rate_limits: Option<[f64; 2]>,
    /// Loop `[start, end)` in frames of the WAV file; default: the file's `smpl`
    /// loop, or the whole file.
    #[serde(default, rename = "loop")]
    pub loop_frames: Option<[u64; 2]>,
}

/// A route (`[[crossfader.route]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteSettings {
    /// Source parameter.
    pub parameter: String,
    /// What it drives.
    pub target: RouteTarget,
    /// Mapping from the parameter to the target's unit (dB, semitones, Hz).
    pub curve: Curve,
    /// Only layers of this set (default: every set).
    #[serde(default)]
    pub set: Option<String>,
    /// Only these clips (default: every layer).
    #[serde(default)]
    pub layers: Vec<String>,
}

fn yes() -> bool {
    true
}
fn default_rate_limits() -> [f64; 2] {
    [0.25, 4.0]
}
fn default_q() -> f64 {
    std::f64::consts::FRAC_1_SQRT_2
}
fn equal_power() -> Law {
    Law::EqualPower
}

fn finite(r: &mut Report<'_>, at: &FieldPath, v: f64) -> bool {
    if v.is_finite() {
        true
    } else {
        r.error(at, format!("{v} is not a finite number"));
        false
    }
}

fn check_limits(r: &mut Report<'_>, at: &FieldPath, l: [f64; 2]) {
    if finite(r, &at.i(0), l[0])
        && finite(r, &at.i(1), l[1])
        && !(l[0] > 0.0 && l[0] <= l[1] && l[1] <= MAX_RATE)
    {
        r.error(
            at,
            format!("rate limits must satisfy 0 < low ≤ high ≤ {MAX_RATE}"),
        );
    }
}

impl CrossfaderSettings {
    pub(crate) fn validate(
        &self,
        params: &BTreeMap<String, ParamSpec>,
        at: &FieldPath,
        r: &mut Report<'_>,
    ) {
        check_param(params, &self.drive, &at.k("drive"), r);
        if self.law == Law::Curve && self.law_curve.is_none() {
            r.error(&at.k("law"), "law = \"curve\" needs a law_curve");
        }
        if let Some(c) = &self.law_curve {
            if let Err(e) = c.validate() {
                r.error(&at.k("law_curve"), e.to_string());
            }
        }
        check_limits(r, &at.k("rate_limits"), self.rate_limits);
        if finite(r, &at.k("loop_crossfade_ms"), self.loop_crossfade_ms)
            && self.loop_crossfade_ms < 0.0
        {
            r.error(&at.k("loop_crossfade_ms"), "must be ≥ 0");
        }
        if finite(r, &at.k("filter_q"), self.filter_q) && !(0.1..=20.0).contains(&self.filter_q) {
            r.error(&at.k("filter_q"), "must be within 0.1..=20");
        }
        if finite(r, &at.k("gain_db"), self.gain_db) && !(-120.0..=24.0).contains(&self.gain_db) {
            r.error(&at.k("gain_db"), "must be within −120..=24 dB");
        }
        if let Some(axis) = &self.second_axis {
            let a = at.k("second_axis");
            check_param(params, &axis.parameter, &a.k("parameter"), r);
            if axis.sets.len() < 2 {
                r.error(&a.k("sets"), "a second axis needs at least two sets");
            }
            for (name, &k) in &axis.sets {
                finite(r, &a.k("sets").k(name), k);
            }
            let mut keys: Vec<f64> = axis.sets.values().copied().collect();
            keys.sort_by(f64::total_cmp);
            if keys.windows(2).any(|w| w[0] == w[1]) {
                r.error(&a.k("sets"), "two sets share a key");
            }
            match axis.law {
                Law::Auto => r.error(
                    &a.k("law"),
                    "auto is for the drive axis; use equal-power, equal-gain or curve",
                ),
                Law::Curve if self.law_curve.is_none() => r.error(
                    &a.k("law"),
                    "law = \"curve\" needs the crossfader's law_curve",
                ),
                _ => {}
            }
        }
        if self.layer.is_empty() {
            r.error(
                &at.k("layer"),
                "a crossfader needs at least one [[crossfader.layer]]",
            );
        }
        let sets = self.second_axis.as_ref().map(|a| &a.sets);
        let mut seen: BTreeMap<(Option<&str>, u64), usize> = BTreeMap::new();
        for (i, l) in self.layer.iter().enumerate() {
            let la = at.k("layer").i(i);
            if l.clip.trim().is_empty() {
                r.error(&la.k("clip"), "clip name is empty");
            }
            if finite(r, &la.k("key"), l.key) && self.pitch_follow && l.key <= 0.0 {
                r.error(
                    &la.k("key"),
                    "keys must be > 0 with pitch_follow (rate = value / key)",
                );
            }
            match (sets, &l.set) {
                (Some(sets), Some(s)) if !sets.contains_key(s) => r.error(
                    &la.k("set"),
                    format!(
                        "no set {s:?} on the second axis (sets: {})",
                        sets.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                ),
                (Some(_), None) => r.error(&la, "with a second axis every layer needs a set"),
                (None, Some(_)) => r.error(
                    &la.k("set"),
                    "set given but there is no [crossfader.second_axis]",
                ),
                _ => {}
            }
            if let Some(prev) = seen.insert((l.set.as_deref(), l.key.to_bits()), i) {
                r.error(
                    &la.k("key"),
                    format!("layer {prev} of the same set already has key {}", l.key),
                );
            }
            if finite(r, &la.k("gain_db"), l.gain_db) && !(-120.0..=24.0).contains(&l.gain_db) {
                r.error(&la.k("gain_db"), "must be within −120..=24 dB");
            }
            if finite(r, &la.k("pan"), l.pan) && !(-1.0..=1.0).contains(&l.pan) {
                r.error(&la.k("pan"), "must be within −1..=1");
            }
            if let Some(lim) = l.rate_limits {
                check_limits(r, &la.k("rate_limits"), lim);
            }
            if let Some([s, e]) = l.loop_frames {
                if e <= s {
                    r.error(&la.k("loop"), "loop end must be after loop start");
                }
            }
        }
        for (i, route) in self.route.iter().enumerate() {
            let ra = at.k("route").i(i);
            check_param(params, &route.parameter, &ra.k("parameter"), r);
            if let Err(e) = route.curve.validate() {
                r.error(&ra.k("curve"), e.to_string());
            } else if route.target == RouteTarget::Cutoff && route_range(&route.curve).0 <= 0.0 {
                r.error(&ra.k("curve"), "cutoff curves must stay above 0 Hz");
            }
            if let Some(s) = &route.set {
                if !sets.is_some_and(|sets| sets.contains_key(s)) {
                    r.error(&ra.k("set"), format!("no set named {s:?}"));
                }
            }
            for (j, name) in route.layers.iter().enumerate() {
                if !self.layer.iter().any(|l| &l.clip == name) {
                    r.error(
                        &ra.k("layers").i(j),
                        format!("no layer plays clip {name:?}"),
                    );
                }
            }
        }
    }
}

/// Lowest and highest output a curve can produce.
fn route_range(c: &Curve) -> (f64, f64) {
    let vals: Vec<f64> = if c.points.is_empty() {
        c.to.to_vec()
    } else {
        c.points.iter().map(|p| p[1]).collect()
    };
    vals.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

// ───────────────────────────── compiled form ─────────────────────────────

/// A layer resolved at compile time.
#[derive(Debug, Clone)]
pub(crate) struct LayerProgram {
    pub(crate) clip: Arc<PlaybackClip>,
    pub(crate) key: f64,
    pub(crate) set: usize,
    pub(crate) gain: f32,
    pub(crate) pan: f32,
    pub(crate) rate_limits: [f64; 2],
    /// Clip rate / output rate: the rate that plays the clip at its own pitch.
    pub(crate) rate_scale: f64,
    /// Loop length in frames.
    pub(crate) loop_frames: f64,
    /// Alignment offset in frames of this layer's loop.
    pub(crate) offset: f64,
    pub(crate) filtered: bool,
    pub(crate) free_running: bool,
}

/// A route resolved at compile time.
#[derive(Debug, Clone)]
pub(crate) struct RouteProgram {
    pub(crate) param: usize,
    pub(crate) target: RouteTarget,
    pub(crate) curve: Curve,
    /// Which layers it applies to.
    pub(crate) layers: Vec<bool>,
}

/// How a pair of neighbours is crossfaded, resolved from the law.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum PairLaw {
    EqualPower,
    EqualGain,
    Curve(Curve),
    /// Power-normalised for correlation ρ.
    Correlated(f64),
}

impl PairLaw {
    /// Gains of the lower and upper neighbour at position `t` in `0..=1`.
    pub(crate) fn gains(&self, t: f64) -> (f64, f64) {
        match self {
            PairLaw::EqualPower => {
                let a = t * std::f64::consts::FRAC_PI_2;
                (a.cos(), a.sin())
            }
            PairLaw::EqualGain => (1.0 - t, t),
            PairLaw::Curve(c) => (c.eval(1.0 - t), c.eval(t)),
            PairLaw::Correlated(rho) => {
                let (a, b) = (1.0 - t, t);
                let p = a * a + b * b + 2.0 * a * b * rho;
                let g = 1.0 / p.sqrt();
                (a * g, b * g)
            }
        }
    }

    pub(crate) fn describe(&self) -> String {
        match self {
            PairLaw::EqualPower => "equal-power".into(),
            PairLaw::EqualGain => "equal-gain".into(),
            PairLaw::Curve(_) => "curve".into(),
            PairLaw::Correlated(rho) => format!("auto (measured ρ = {rho:.2})"),
        }
    }
}

/// One set of layers on the drive axis, sorted by key.
#[derive(Debug, Clone)]
pub(crate) struct SetProgram {
    pub(crate) name: String,
    pub(crate) key: f64,
    /// Layer indices sorted by key.
    pub(crate) layers: Vec<usize>,
    /// Law of each neighbouring pair (`layers.len() − 1` entries).
    pub(crate) pairs: Vec<PairLaw>,
}

/// A compiled crossfader.
#[derive(Debug, Clone)]
pub(crate) struct CrossfaderProgram {
    pub(crate) drive: usize,
    pub(crate) axis: Option<(usize, PairLaw)>,
    pub(crate) sets: Vec<SetProgram>,
    pub(crate) layers: Vec<LayerProgram>,
    pub(crate) routes: Vec<RouteProgram>,
    pub(crate) pitch_follow: bool,
    pub(crate) filter: FilterKind,
    pub(crate) filter_q: f32,
    pub(crate) gain: f32,
    pub(crate) sample_rate: f64,
}

pub(crate) fn db_to_gain(db: f64) -> f64 {
    10f64.powf(db / 20.0)
}

/// Inputs the program builder needs from the compile step.
pub(crate) struct ResolvedLayer {
    pub(crate) clip: Arc<PlaybackClip>,
}

impl CrossfaderProgram {
    /// Build from validated settings and the clips each layer resolved to
    /// (`clips[i]` for `settings.layer[i]`), at `sample_rate`.
    pub(crate) fn build(
        s: &CrossfaderSettings,
        param_index: &dyn Fn(&str) -> usize,
        clips: Vec<ResolvedLayer>,
        sample_rate: f64,
    ) -> Self {
        let set_names: Vec<(String, f64)> = match &s.second_axis {
            Some(a) => {
                let mut v: Vec<(String, f64)> =
                    a.sets.iter().map(|(n, &k)| (n.clone(), k)).collect();
                v.sort_by(|x, y| x.1.total_cmp(&y.1));
                v
            }
            None => vec![(String::new(), 0.0)],
        };
        let route_pitch: Vec<bool> = (0..s.layer.len())
            .map(|i| {
                s.route
                    .iter()
                    .any(|r| r.target == RouteTarget::Pitch && route_applies(r, &s.layer[i]))
            })
            .collect();
        let layers: Vec<LayerProgram> = s
            .layer
            .iter()
            .zip(clips)
            .enumerate()
            .map(|(i, (l, c))| {
                let loop_frames = c.clip.loop_frames().unwrap_or(c.clip.intro.frames()) as f64;
                LayerProgram {
                    rate_scale: c.clip.sample_rate / sample_rate,
                    clip: c.clip,
                    key: l.key,
                    set: l
                        .set
                        .as_ref()
                        .and_then(|n| set_names.iter().position(|(sn, _)| sn == n))
                        .unwrap_or(0),
                    gain: db_to_gain(l.gain_db) as f32,
                    pan: l.pan as f32,
                    rate_limits: l.rate_limits.unwrap_or(s.rate_limits),
                    loop_frames,
                    offset: 0.0,
                    filtered: s
                        .route
                        .iter()
                        .any(|r| r.target == RouteTarget::Cutoff && route_applies(r, l)),
                    free_running: route_pitch[i],
                }
            })
            .collect();
        let mut program = Self {
            drive: param_index(&s.drive),
            axis: s.second_axis.as_ref().map(|a| {
                let law = match a.law {
                    Law::EqualGain => PairLaw::EqualGain,
                    Law::Curve => PairLaw::Curve(
                        s.law_curve
                            .clone()
                            .unwrap_or_else(|| Curve::linear([0.0, 1.0], [0.0, 1.0])),
                    ),
                    _ => PairLaw::EqualPower,
                };
                (param_index(&a.parameter), law)
            }),
            sets: Vec::new(),
            routes: s
                .route
                .iter()
                .map(|r| RouteProgram {
                    param: param_index(&r.parameter),
                    target: r.target,
                    curve: r.curve.clone(),
                    layers: s.layer.iter().map(|l| route_applies(r, l)).collect(),
                })
                .collect(),
            layers,
            pitch_follow: s.pitch_follow,
            filter: s.filter,
            filter_q: s.filter_q as f32,
            gain: db_to_gain(s.gain_db) as f32,
            sample_rate,
        };
        for (si, (name, key)) in set_names.into_iter().enumerate() {
            let mut idx: Vec<usize> = (0..program.layers.len())
                .filter(|&i| program.layers[i].set == si)
                .collect();
            idx.sort_by(|&a, &b| program.layers[a].key.total_cmp(&program.layers[b].key));
            let mut pairs = Vec::new();
            for w in idx.windows(2) {
                let (lo, hi) = (w[0], w[1]);
                let analysis = if s.align || s.law == Law::Auto {
                    Some(super::align::analyse(
                        &program.layers[lo],
                        &program.layers[hi],
                        s.pitch_follow,
                    ))
                } else {
                    None
                };
                if let (true, Some(a)) = (s.align, &analysis) {
                    program.layers[hi].offset = a.offset;
                }
                pairs.push(match s.law {
                    Law::EqualPower => PairLaw::EqualPower,
                    Law::EqualGain => PairLaw::EqualGain,
                    Law::Curve => PairLaw::Curve(s.law_curve.clone().expect("validated")),
                    Law::Auto => PairLaw::Correlated(
                        analysis
                            .map_or(0.0, |a| if s.align { a.best } else { a.at_zero })
                            .clamp(0.0, 1.0),
                    ),
                });
            }
            program.sets.push(SetProgram {
                name,
                key,
                layers: idx,
                pairs,
            });
        }
        program
    }
}

fn route_applies(r: &RouteSettings, l: &LayerSettings) -> bool {
    r.set.as_ref().is_none_or(|s| l.set.as_ref() == Some(s))
        && (r.layers.is_empty() || r.layers.contains(&l.clip))
}

/// Find the neighbours of `v` among sorted keys: `(lower index, upper index, t)`.
fn neighbours(keys: impl Iterator<Item = f64> + Clone, v: f64) -> (usize, usize, f64) {
    let n = keys.clone().count();
    let mut prev: Option<(usize, f64)> = None;
    for (i, k) in keys.enumerate() {
        if v < k {
            return match prev {
                None => (i, i, 0.0),
                Some((j, kj)) => (j, i, ((v - kj) / (k - kj)).clamp(0.0, 1.0)),
            };
        }
        prev = Some((i, k));
    }
    (n.saturating_sub(1), n.saturating_sub(1), 0.0)
}

// ───────────────────────────── running state ─────────────────────────────

#[derive(Debug, Clone)]
struct LayerState {
    reader: ClipReader,
    filter: Option<[LowPass; 2]>,
    /// Whether the layer sounded in the previous period (else it re-syncs on entry).
    audible: bool,
}

/// A playing crossfader.
#[derive(Debug, Clone)]
pub(crate) struct CrossfaderState {
    prog: Arc<CrossfaderProgram>,
    /// The shared clock: the integral of the drive value over output frames (or of
    /// 1 without pitch-follow). Every phase-locked layer's position is
    /// `offset + tau / key · rate_scale` (mod its loop).
    tau: f64,
    layers: Vec<LayerState>,
    weights: Vec<f64>,
    scratch: Vec<f32>,
}

impl CrossfaderState {
    /// A crossfader whose shared clock starts at a random point drawn from `rng`,
    /// so two instances of one behaviour never play in lock-step (which would comb
    /// filter), while one seed always starts in the same place.
    pub(crate) fn new(prog: Arc<CrossfaderProgram>, rng: &mut impl rand::Rng) -> Self {
        let layers = prog
            .layers
            .iter()
            .map(|l| LayerState {
                reader: ClipReader::new(l.clip.clone()),
                filter: l
                    .filtered
                    .then(|| [LowPass::new(prog.filter, prog.filter_q); 2]),
                audible: false,
            })
            .collect();
        let mut s = Self {
            weights: vec![0.0; prog.layers.len()],
            scratch: vec![0.0; 2 * CONTROL_FRAMES],
            layers,
            tau: 0.0,
            prog,
        };
        s.reset(rng);
        s
    }

    pub(crate) fn reset(&mut self, rng: &mut impl rand::Rng) {
        // One whole turn of the longest loop, in units of the clock.
        let span = self
            .prog
            .layers
            .iter()
            .map(|l| {
                l.loop_frames * if self.prog.pitch_follow { l.key } else { 1.0 } / l.rate_scale
            })
            .fold(0.0, f64::max);
        self.tau = unit(rng) * span;
        for (l, p) in self.layers.iter_mut().zip(&self.prog.layers) {
            l.reader = ClipReader::new(p.clip.clone());
            if p.free_running {
                l.reader.seek_loop(unit(rng) * p.loop_frames);
            }
            l.audible = false;
            if let Some(f) = &mut l.filter {
                f.iter_mut().for_each(LowPass::reset);
            }
        }
    }

    /// Crossfade weight of every layer for drive value `v` and axis value `a`.
    fn compute_weights(&mut self, v: f64, a: f64) {
        self.weights.iter_mut().for_each(|w| *w = 0.0);
        let prog = &*self.prog;
        let (s_lo, s_hi, s_t) = neighbours(prog.sets.iter().map(|s| s.key), a);
        let (g_lo, g_hi) = match &prog.axis {
            Some((_, law)) if s_lo != s_hi => law.gains(s_t),
            _ => (1.0, 0.0),
        };
        let pair = [(s_lo, g_lo), (s_hi, g_hi)];
        for &(si, sg) in &pair[..if s_lo == s_hi { 1 } else { 2 }] {
            if sg == 0.0 {
                continue;
            }
            let set = &prog.sets[si];
            let (lo, hi, t) = neighbours(set.layers.iter().map(|&i| prog.layers[i].key), v);
            if lo == hi {
                self.weights[set.layers[lo]] += sg;
            } else {
                let (a, b) = set.pairs[lo].gains(t);
                self.weights[set.layers[lo]] += sg * a;
                self.weights[set.layers[hi]] += sg * b;
            }
        }
    }

    /// Render one control period (`out_l.len() == CONTROL_FRAMES`) into the outputs
    /// (added). `params` are the smoothed parameter values for this period.
    pub(crate) fn render_period(
        &mut self,
        params: &[f64],
        interp: &Interpolator,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        let frames = out_l.len();
        let v = params[self.prog.drive];
        let a = self.prog.axis.as_ref().map_or(0.0, |(p, _)| params[*p]);
        self.compute_weights(v, a);
        let tau_start = self.tau;
        // The shared clock runs at the drive value with pitch-follow (so that every
        // layer's phase is `tau / key`), else at one per frame.
        let speed = if self.prog.pitch_follow { v } else { 1.0 };
        self.tau += speed * frames as f64;
        let prog = Arc::clone(&self.prog);
        for (i, lp) in prog.layers.iter().enumerate() {
            let (mut db, mut semis, mut cutoff) = (0.0, 0.0, f64::INFINITY);
            for r in prog.routes.iter().filter(|r| r.layers[i]) {
                let y = r.curve.eval(params[r.param]);
                match r.target {
                    RouteTarget::Gain => db += y,
                    RouteTarget::Pitch => semis += y,
                    RouteTarget::Cutoff => cutoff = cutoff.min(y),
                }
            }
            let g = (self.weights[i] * db_to_gain(db)) as f32 * lp.gain * prog.gain;
            let gains = if lp.clip.channel_count() == 1 {
                let angle = (lp.pan + 1.0) * std::f32::consts::FRAC_PI_4;
                [g * angle.cos(), g * angle.sin()]
            } else {
                [g * (1.0 - lp.pan).min(1.0), g * (1.0 + lp.pan).min(1.0)]
            };
            let follow = if prog.pitch_follow { v / lp.key } else { 1.0 };
            let clamped = follow.clamp(lp.rate_limits[0], lp.rate_limits[1]);
            let rate = clamped * (semis / 12.0).exp2() * lp.rate_scale;
            let state = &mut self.layers[i];
            let silent = g == 0.0 && state.reader.gain() == [0.0; 2];
            let locked = !lp.free_running && clamped == follow;
            if silent {
                state.audible = false;
                if !locked {
                    state.reader.skip(step_for(rate), frames);
                }
                continue;
            }
            let mut step = step_for(rate);
            if locked {
                let per_key = if prog.pitch_follow { lp.key } else { 1.0 };
                let phase = |tau: f64| lp.offset + tau / per_key * lp.rate_scale;
                if !state.audible {
                    state.reader.seek_loop(phase(tau_start));
                }
                // Steer the step so the reader lands on the locked phase at the end of
                // the period: no drift, ever, and no jumps (at most ±0.5 % pitch).
                let target = phase(self.tau).rem_euclid(lp.loop_frames);
                let err = wrap_half(
                    target - state.reader.position() - rate * frames as f64,
                    lp.loop_frames,
                );
                let correction = (err / frames as f64).clamp(-0.005 * rate, 0.005 * rate);
                step = step_for(rate + correction);
            }
            state.audible = true;
            match &mut state.filter {
                None => state.reader.render(interp, step, gains, out_l, out_r),
                Some(filters) => {
                    let (sl, sr) = self.scratch.split_at_mut(CONTROL_FRAMES);
                    let (sl, sr) = (&mut sl[..frames], &mut sr[..frames]);
                    sl.fill(0.0);
                    sr.fill(0.0);
                    state.reader.render(interp, step, gains, sl, sr);
                    for (f, buf) in filters.iter_mut().zip([&mut *sl, &mut *sr]) {
                        f.set_cutoff(cutoff.min(1e6) as f32, prog.sample_rate as f32);
                        f.process(buf);
                    }
                    out_l.iter_mut().zip(sl.iter()).for_each(|(o, s)| *o += s);
                    out_r.iter_mut().zip(sr.iter()).for_each(|(o, s)| *o += s);
                }
            }
        }
    }
}

/// A uniform draw in `[0, 1)` with 53 bits of resolution.
fn unit(rng: &mut impl rand::Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// `x` wrapped into `(−len/2, len/2]`.
fn wrap_half(x: f64, len: f64) -> f64 {
    let y = x.rem_euclid(len);
    if y > len / 2.0 {
        y - len
    } else {
        y
    }
}

// ───────────── engine support (src/engine): virtual instances ─────────────

impl CrossfaderState {
    /// Let `frames` pass unheard (a virtual instance), in O(layers) whatever
    /// `frames`: the shared clock moves on at the drive value in `params`, so
    /// phase-locked layers re-seek to where they would be on their next audible
    /// period; free-running loops advance at their rate.
    pub(crate) fn skip(&mut self, params: &[f64], frames: u64) {
        let v = params[self.prog.drive];
        let speed = if self.prog.pitch_follow { v } else { 1.0 };
        self.tau += speed * frames as f64;
        for (state, lp) in self.layers.iter_mut().zip(&self.prog.layers) {
            state.audible = false;
            if lp.free_running {
                let follow = if self.prog.pitch_follow {
                    v / lp.key
                } else {
                    1.0
                };
                let rate = follow.clamp(lp.rate_limits[0], lp.rate_limits[1]) * lp.rate_scale;
                state.reader.skip(step_for(rate), frames as usize);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correlated_law_keeps_power_constant_for_its_rho() {
        for rho in [0.0, 0.3, 0.87, 1.0] {
            let law = PairLaw::Correlated(rho);
            for i in 0..=20 {
                let (a, b) = law.gains(f64::from(i) / 20.0);
                let p = a * a + b * b + 2.0 * a * b * rho;
                assert!((p - 1.0).abs() < 1e-12, "ρ {rho}: power {p}");
            }
        }
        assert_eq!(PairLaw::Correlated(1.0).gains(0.25), (0.75, 0.25));
    }

    #[test]
    fn neighbours_clamp_outside_the_keys() {
        let keys = [1000.0, 2000.0, 4000.0];
        assert_eq!(neighbours(keys.iter().copied(), 500.0), (0, 0, 0.0));
        assert_eq!(neighbours(keys.iter().copied(), 3000.0), (1, 2, 0.5));
        assert_eq!(neighbours(keys.iter().copied(), 9000.0), (2, 2, 0.0));
        assert_eq!(neighbours(keys.iter().copied(), 1000.0), (0, 1, 0.0));
    }
}
