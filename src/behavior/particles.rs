//! The particle scheduler shared by burst, flow and cycle.
//!
//! A *particle* is one playback of a short one-shot clip with its own gain, pitch,
//! pan, start delay and low-pass cutoff, all drawn from the instance's seeded
//! generator. The three particle algorithms only decide *when* particles happen and
//! from which [`PoolSettings`]; everything else lives here:
//!
//! * **Clip pools** with weights and a no-repeat rule: `no-repeat` (never the same clip
//!   twice in a row, with the long-run frequencies still matching the weights — the
//!   transition matrix is solved at compile time), `shuffle` (a bag holding each clip
//!   in proportion to its weight, drawn empty before it is refilled) or `avoid-last`
//!   (none of the last `avoid_last` clips).
//! * **Per-particle ranges** for gain (dB), pitch (semitones), pan, start jitter (ms)
//!   and low-pass cutoff (Hz), each optionally moved by a parameter through a curve
//!   (`[[….scale]]`).
//! * A **voice cap** per instance with priority stealing (`quietest` or `oldest`); a
//!   stolen particle fades out linearly over `steal_fade_ms`, so no sample step is
//!   larger than its gain divided by the fade length.
//! * Particles start at **sample-accurate** positions inside a control period.
//!
//! Everything here is allocated when an instance starts; scheduling, starting,
//! stealing and rendering never allocate.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{check_param, FieldPath, Report};
use crate::clip::playback::PlaybackClip;
use crate::dsp::filter::{FilterKind, LowPass};
use crate::interp::Interpolator;
use crate::param::{Curve, ParamSpec};
use crate::render::voice::{step_for, Voice};
use crate::render::CONTROL_FRAMES;

/// One entry of a pool's `clips`: a name, or a name with a weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ClipEntry {
    /// A clip name (weight 1).
    Name(String),
    /// `{ clip = "name", weight = 2.0 }`.
    Weighted {
        /// Clip name in the bank (file stem).
        clip: String,
        /// Relative weight, ≥ 0 (at least one clip of the pool must be > 0).
        weight: f64,
    },
}

impl ClipEntry {
    /// The clip name.
    pub fn name(&self) -> &str {
        match self {
            ClipEntry::Name(n) | ClipEntry::Weighted { clip: n, .. } => n,
        }
    }

    /// The weight (1 for a bare name).
    pub fn weight(&self) -> f64 {
        match self {
            ClipEntry::Name(_) => 1.0,
            ClipEntry::Weighted { weight, .. } => *weight,
        }
    }
}

/// How a pool avoids repeating itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Choice {
    /// Never the same clip twice in a row; long-run frequencies follow the weights
    /// (exactly, whenever no weight exceeds the sum of the others).
    #[default]
    NoRepeat,
    /// A shuffled bag holding each clip in proportion to its weight (rounded to
    /// whole copies relative to the smallest weight), drawn empty, then refilled;
    /// never the same clip across a refill either.
    Shuffle,
    /// Weighted, but none of the last `avoid_last` clips.
    AvoidLast,
}

/// What a `[[….scale]]` entry moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScaleTarget {
    /// The curve's output (dB) is added to every particle's gain.
    Gain,
    /// The curve's output (semitones) is added to every particle's pitch.
    Pitch,
    /// The pan range is multiplied by the curve's output (stereo spread).
    Pan,
    /// The start-jitter range is multiplied by the curve's output.
    Jitter,
    /// The low-pass cutoff range is multiplied by the curve's output.
    Cutoff,
}

/// A parameter moving one of a pool's ranges (`[[….scale]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScaleSettings {
    /// Which range.
    pub target: ScaleTarget,
    /// The parameter.
    pub parameter: String,
    /// Parameter value → dB, semitones or factor (see [`ScaleTarget`]).
    pub curve: Curve,
}

/// A pool of clips and the ranges its particles are drawn from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoolSettings {
    /// The clips: names, or `{ clip, weight }` tables. At least one.
    #[serde(default)]
    pub clips: Vec<ClipEntry>,
    /// Repeat avoidance. Default `no-repeat`.
    #[serde(default)]
    pub choice: Choice,
    /// For `choice = "avoid-last"`: how many recent clips to avoid, 1 ..< clip count.
    #[serde(default = "one")]
    pub avoid_last: usize,
    /// Gain range in dB `[low, high]`, each within −120..=24. Default `[0, 0]`.
    #[serde(default)]
    pub gain_db: [f64; 2],
    /// Pitch range in semitones `[low, high]`, within −36..=36. Default `[0, 0]`.
    #[serde(default)]
    pub pitch_semitones: [f64; 2],
    /// Pan range `[low, high]`, within −1 (left) ..= 1 (right). Default `[0, 0]`.
    #[serde(default)]
    pub pan: [f64; 2],
    /// Start delay range in ms `[low, high]`, ≥ 0. Default `[0, 0]`.
    #[serde(default)]
    pub start_jitter_ms: [f64; 2],
    /// Low-pass cutoff range in Hz `[low, high]` (> 0); none when absent. A
    /// particle whose cutoff is at or above 0.45 × the engine rate is not filtered.
    #[serde(default)]
    pub lowpass_hz: Option<[f64; 2]>,
    /// The particles' low-pass: `one-pole` (6 dB/oct, cheapest; default) or
    /// `biquad` (12 dB/oct, Butterworth).
    #[serde(default = "one_pole")]
    pub filter: FilterKind,
    /// Delay of this pool's particles after their event, ms ≥ 0. Default 0.
    #[serde(default)]
    pub delay_ms: f64,
    /// Parameters moving the ranges.
    #[serde(default)]
    pub scale: Vec<ScaleSettings>,
}

fn one() -> usize {
    1
}
fn one_pole() -> FilterKind {
    FilterKind::OnePole
}

/// How a full voice cap picks the particle to cut.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Steal {
    /// The particle with the lowest gain.
    #[default]
    Quietest,
    /// The particle that started first.
    Oldest,
}

/// The voice-cap fields every particle algorithm has.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CapSettings {
    pub(crate) max_particles: usize,
    pub(crate) steal: Steal,
    pub(crate) steal_fade_ms: f64,
}

pub(crate) fn default_max_particles() -> usize {
    32
}
pub(crate) fn default_steal_fade_ms() -> f64 {
    5.0
}

pub(crate) fn finite(r: &mut Report<'_>, at: &FieldPath, v: f64) -> bool {
    if v.is_finite() {
        true
    } else {
        r.error(at, format!("{v} is not a finite number"));
        false
    }
}

fn check_range(r: &mut Report<'_>, at: &FieldPath, v: [f64; 2], lo: f64, hi: f64, unit: &str) {
    if finite(r, &at.i(0), v[0]) && finite(r, &at.i(1), v[1]) {
        if v[0] > v[1] {
            r.error(at, "low must not exceed high");
        } else if v[0] < lo || v[1] > hi {
            r.error(at, format!("must be within {lo}..={hi} {unit}"));
        }
    }
}

impl CapSettings {
    pub(crate) fn validate(&self, at: &FieldPath, r: &mut Report<'_>) {
        if !(1..=1024).contains(&self.max_particles) {
            r.error(&at.k("max_particles"), "must be within 1..=1024");
        }
        if finite(r, &at.k("steal_fade_ms"), self.steal_fade_ms)
            && !(0.0..=1000.0).contains(&self.steal_fade_ms)
        {
            r.error(&at.k("steal_fade_ms"), "must be within 0..=1000 ms");
        }
    }
}

impl PoolSettings {
    pub(crate) fn validate(
        &self,
        params: &BTreeMap<String, ParamSpec>,
        at: &FieldPath,
        r: &mut Report<'_>,
    ) {
        if self.clips.is_empty() {
            r.error(
                &at.k("clips"),
                "the clip pool is empty: name at least one clip",
            );
        }
        let mut total = 0.0;
        let mut weights_ok = true;
        for (i, c) in self.clips.iter().enumerate() {
            if c.name().trim().is_empty() {
                r.error(&at.k("clips").i(i), "clip name is empty");
            }
            let w = c.weight();
            if !w.is_finite() || w < 0.0 {
                r.error(
                    &at.k("clips").i(i),
                    format!("weight {w} must be a finite number ≥ 0"),
                );
                weights_ok = false;
            } else {
                total += w;
            }
        }
        if weights_ok && !self.clips.is_empty() && total <= 0.0 {
            r.error(
                &at.k("clips"),
                "all weights are zero: no clip could ever play",
            );
        }
        if self.choice == Choice::AvoidLast
            && !(1..self.clips.len().max(2)).contains(&self.avoid_last)
        {
            r.error(
                &at.k("avoid_last"),
                format!(
                    "must be within 1..{} (fewer than the pool's clips)",
                    self.clips.len()
                ),
            );
        }
        check_range(r, &at.k("gain_db"), self.gain_db, -120.0, 24.0, "dB");
        check_range(
            r,
            &at.k("pitch_semitones"),
            self.pitch_semitones,
            -36.0,
            36.0,
            "semitones",
        );
        check_range(r, &at.k("pan"), self.pan, -1.0, 1.0, "");
        check_range(
            r,
            &at.k("start_jitter_ms"),
            self.start_jitter_ms,
            0.0,
            60_000.0,
            "ms",
        );
        if let Some(lp) = self.lowpass_hz {
            check_range(r, &at.k("lowpass_hz"), lp, 1.0, 1e6, "Hz");
        }
        if finite(r, &at.k("delay_ms"), self.delay_ms) && !(0.0..=60_000.0).contains(&self.delay_ms)
        {
            r.error(&at.k("delay_ms"), "must be within 0..=60000 ms");
        }
        for (i, s) in self.scale.iter().enumerate() {
            let sa = at.k("scale").i(i);
            check_param(params, &s.parameter, &sa.k("parameter"), r);
            if let Err(e) = s.curve.validate() {
                r.error(&sa.k("curve"), e.to_string());
            } else if matches!(
                s.target,
                ScaleTarget::Pan | ScaleTarget::Jitter | ScaleTarget::Cutoff
            ) && curve_range(&s.curve).0 < 0.0
            {
                r.error(&sa.k("curve"), "a factor must stay ≥ 0");
            }
            if s.target == ScaleTarget::Cutoff && self.lowpass_hz.is_none() {
                r.error(
                    &sa.k("target"),
                    "cutoff scaling needs the pool's lowpass_hz",
                );
            }
        }
    }
}

/// Lowest and highest output a curve can produce.
pub(crate) fn curve_range(c: &Curve) -> (f64, f64) {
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

/// A rate (events or particles per second): a fixed number, or a parameter
/// through a curve (`{ parameter = "speed", curve = { … } }`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Rate {
    /// A fixed rate per second, ≥ 0.
    Fixed(f64),
    /// A parameter mapped through a curve to a rate per second (outputs ≥ 0).
    Driven {
        /// The parameter.
        parameter: String,
        /// Parameter value → rate per second.
        curve: Curve,
    },
}

impl Rate {
    pub(crate) fn validate(
        &self,
        params: &BTreeMap<String, ParamSpec>,
        at: &FieldPath,
        r: &mut Report<'_>,
    ) {
        match self {
            Rate::Fixed(v) => {
                if finite(r, at, *v) && !(0.0..=10_000.0).contains(v) {
                    r.error(at, format!("rate {v} must be within 0..=10000 per second"));
                }
            }
            Rate::Driven { parameter, curve } => {
                check_param(params, parameter, &at.k("parameter"), r);
                if let Err(e) = curve.validate() {
                    r.error(&at.k("curve"), e.to_string());
                } else {
                    let (lo, hi) = curve_range(curve);
                    if lo < 0.0 || hi > 10_000.0 {
                        r.error(
                            &at.k("curve"),
                            "a rate curve must stay within 0..=10000 per second",
                        );
                    }
                }
            }
        }
    }

    pub(crate) fn build(&self, param_index: &dyn Fn(&str) -> usize) -> RateProgram {
        match self {
            Rate::Fixed(v) => RateProgram::Fixed(*v),
            Rate::Driven { parameter, curve } => {
                RateProgram::Driven(param_index(parameter), curve.clone())
            }
        }
    }
}

/// A compiled [`Rate`].
#[derive(Debug, Clone)]
pub(crate) enum RateProgram {
    Fixed(f64),
    Driven(usize, Curve),
}

impl RateProgram {
    /// Per second, for the current parameter values (never negative).
    pub(crate) fn eval(&self, params: &[f64]) -> f64 {
        match self {
            RateProgram::Fixed(v) => *v,
            RateProgram::Driven(p, c) => c.eval(params[*p]).max(0.0),
        }
    }

    pub(crate) fn describe(&self, params: &[(String, ParamSpec)]) -> String {
        match self {
            RateProgram::Fixed(v) => format!("{v} per second"),
            RateProgram::Driven(p, c) => format!(
                "{} per second from {} ({:?})",
                {
                    let (lo, hi) = curve_range(c);
                    format!("{lo}..{hi}")
                },
                params[*p].0,
                c.shape
            ),
        }
    }
}

// ───────────────────────────── compiled form ─────────────────────────────

/// A clip resolved at compile time, shared by every pool that names it.
#[derive(Debug, Clone)]
pub(crate) struct ParticleClip {
    pub(crate) clip: Arc<PlaybackClip>,
    /// Clip rate / engine rate.
    pub(crate) rate_scale: f64,
}

/// A compiled pool.
#[derive(Debug, Clone)]
pub(crate) struct PoolProgram {
    /// Indices into [`Particles::clips`].
    pub(crate) clips: Vec<u32>,
    pub(crate) names: Vec<String>,
    pub(crate) weights: Vec<f64>,
    /// For no-repeat: row `i` is the cumulative distribution of the next clip after
    /// clip `i` (row `n` is the first draw).
    pub(crate) next_cdf: Vec<Vec<f64>>,
    pub(crate) choice: Choice,
    pub(crate) avoid_last: usize,
    /// Shuffle bag contents (pool positions), length ≥ clip count.
    pub(crate) bag: Vec<u32>,
    pub(crate) gain_db: [f64; 2],
    pub(crate) pitch: [f64; 2],
    pub(crate) pan: [f64; 2],
    /// Frames.
    pub(crate) jitter: [f64; 2],
    pub(crate) lowpass: Option<[f64; 2]>,
    pub(crate) filter: FilterKind,
    /// Frames.
    pub(crate) delay: f64,
    pub(crate) scale: Vec<(ScaleTarget, usize, Curve)>,
    /// As written, for `describe`.
    pub(crate) jitter_ms: [f64; 2],
    pub(crate) delay_ms: f64,
}

impl PoolProgram {
    /// Build from validated settings; `clip_index` gives each clip's table index.
    pub(crate) fn build(
        s: &PoolSettings,
        clip_index: &dyn Fn(&str) -> u32,
        param_index: &dyn Fn(&str) -> usize,
        sample_rate: f64,
    ) -> Self {
        let weights: Vec<f64> = s.clips.iter().map(ClipEntry::weight).collect();
        let ms = sample_rate * 1e-3;
        Self {
            clips: s.clips.iter().map(|c| clip_index(c.name())).collect(),
            names: s.clips.iter().map(|c| c.name().to_owned()).collect(),
            next_cdf: no_repeat_table(&weights),
            bag: bag_for(&weights),
            weights,
            choice: s.choice,
            avoid_last: s.avoid_last,
            gain_db: s.gain_db,
            pitch: s.pitch_semitones,
            pan: s.pan,
            jitter: [s.start_jitter_ms[0] * ms, s.start_jitter_ms[1] * ms],
            lowpass: s.lowpass_hz,
            filter: s.filter,
            delay: s.delay_ms * ms,
            jitter_ms: s.start_jitter_ms,
            delay_ms: s.delay_ms,
            scale: s
                .scale
                .iter()
                .map(|x| (x.target, param_index(&x.parameter), x.curve.clone()))
                .collect(),
        }
    }

    pub(crate) fn describe(&self, params: &[(String, ParamSpec)]) -> String {
        let clips: Vec<String> = self
            .names
            .iter()
            .zip(&self.weights)
            .map(|(n, w)| {
                if *w == 1.0 {
                    n.clone()
                } else {
                    format!("{n}×{w}")
                }
            })
            .collect();
        let choice = match self.choice {
            Choice::NoRepeat => "no-repeat".to_owned(),
            Choice::Shuffle => format!("shuffle bag of {}", self.bag.len()),
            Choice::AvoidLast => format!("avoid the last {}", self.avoid_last),
        };
        let mut s = format!(
            "{} clips, {choice}: {}\n      gain {}..{} dB, pitch {}..{} st, pan {}..{}, start jitter {}..{} ms",
            self.clips.len(),
            clips.join(" "),
            self.gain_db[0],
            self.gain_db[1],
            self.pitch[0],
            self.pitch[1],
            self.pan[0],
            self.pan[1],
            self.jitter_ms[0],
            self.jitter_ms[1]
        );
        if let Some(lp) = self.lowpass {
            s += &format!(
                ", low-pass {}..{} Hz ({})",
                lp[0],
                lp[1],
                match self.filter {
                    FilterKind::OnePole => "one-pole",
                    FilterKind::Biquad => "biquad",
                }
            );
        }
        if self.delay_ms > 0.0 {
            s += &format!(", delay {} ms", self.delay_ms);
        }
        for (t, p, c) in &self.scale {
            let (what, unit) = match t {
                ScaleTarget::Gain => ("gain", " dB added"),
                ScaleTarget::Pitch => ("pitch", " st added"),
                ScaleTarget::Pan => ("pan range", "×"),
                ScaleTarget::Jitter => ("jitter range", "×"),
                ScaleTarget::Cutoff => ("cutoff range", "×"),
            };
            let (lo, hi) = curve_range(c);
            s += &format!(
                "\n      {what} follows {} ({lo}..{hi}{unit}, {:?})",
                params[*p].0, c.shape
            );
        }
        s
    }
}

/// The no-repeat transition table: a symmetric flow matrix `F` with zero diagonal
/// and row sums equal to the normalised weights (Sinkhorn scaling of `wᵢwⱼ`), so
/// that the chain `P(j | i) = Fᵢⱼ / wᵢ` never repeats and visits each clip in
/// proportion to its weight. Row `n` is the first draw (the weights themselves).
fn no_repeat_table(weights: &[f64]) -> Vec<Vec<f64>> {
    let n = weights.len();
    let total: f64 = weights.iter().sum();
    let w: Vec<f64> = weights.iter().map(|x| x / total.max(1e-300)).collect();
    let k = |i: usize, j: usize| if i == j { 0.0 } else { w[i] * w[j] };
    let mut d = vec![1.0; n];
    for _ in 0..500 {
        for i in 0..n {
            if w[i] == 0.0 {
                continue;
            }
            let s: f64 = (0..n).map(|j| k(i, j) * d[j]).sum();
            if s > 0.0 {
                d[i] = (d[i] * w[i] / s).sqrt();
            }
        }
    }
    let cdf = |row: Vec<f64>| {
        let sum: f64 = row.iter().sum();
        let mut acc = 0.0;
        row.iter()
            .map(|x| {
                acc += x / sum;
                acc
            })
            .collect::<Vec<f64>>()
    };
    let mut table: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut row: Vec<f64> = (0..n).map(|j| d[i] * k(i, j) * d[j]).collect();
            if !row.iter().all(|x| x.is_finite()) {
                // No exact solution (one weight above all the others together):
                // the weights themselves, without a repeat.
                row = (0..n).map(|j| if i == j { 0.0 } else { w[j] }).collect();
            }
            if row.iter().sum::<f64>() > 0.0 {
                cdf(row)
            } else {
                // A clip with no other clip to go to (a pool of one): repeat is forced.
                cdf(w.clone())
            }
        })
        .collect();
    table.push(cdf(w));
    table
}

/// Shuffle-bag contents: each clip `round(w / smallest positive w)` times, at most
/// 256 entries in all.
fn bag_for(weights: &[f64]) -> Vec<u32> {
    let min = weights
        .iter()
        .copied()
        .filter(|&w| w > 0.0)
        .fold(f64::INFINITY, f64::min);
    let total: f64 = weights.iter().map(|w| w / min).sum();
    let scale = if total > 256.0 { 256.0 / total } else { 1.0 };
    let mut bag = Vec::new();
    for (i, &w) in weights.iter().enumerate() {
        if w > 0.0 {
            let copies = ((w / min) * scale).round().max(1.0) as usize;
            bag.extend(std::iter::repeat_n(i as u32, copies));
        }
    }
    bag
}

/// The particle machinery compiled for one behaviour: its clip table and voice cap.
#[derive(Debug, Clone)]
pub(crate) struct Particles {
    pub(crate) clips: Vec<ParticleClip>,
    pub(crate) cap: usize,
    pub(crate) steal: Steal,
    /// Frames.
    pub(crate) fade: u32,
    pub(crate) sample_rate: f64,
    /// Capacity of the queue of particles scheduled for later.
    pub(crate) queue: usize,
}

impl Particles {
    pub(crate) fn new(
        clips: Vec<ParticleClip>,
        cap: &CapSettings,
        sample_rate: f64,
        queue: usize,
    ) -> Self {
        Self {
            clips,
            cap: cap.max_particles,
            steal: cap.steal,
            fade: (cap.steal_fade_ms * 1e-3 * sample_rate).round().max(1.0) as u32,
            sample_rate,
            queue,
        }
    }

    pub(crate) fn describe(&self) -> String {
        format!(
            "voice cap {} particles; when full the {} fades out over {:.1} ms",
            self.cap,
            match self.steal {
                Steal::Quietest => "quietest",
                Steal::Oldest => "oldest",
            },
            f64::from(self.fade) / self.sample_rate * 1e3
        )
    }
}

// ───────────────────────────── running state ─────────────────────────────

/// A uniform draw in `[0, 1)` with 53 bits of resolution.
pub(crate) fn unit(rng: &mut impl rand::Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

fn between(rng: &mut impl rand::Rng, r: [f64; 2]) -> f64 {
    if r[0] == r[1] {
        // Still draw, so that changing a range never shifts the rest of the stream.
        let _ = rng.next_u64();
        r[0]
    } else {
        r[0] + (r[1] - r[0]) * unit(rng)
    }
}

fn pick_cdf(cdf: &[f64], u: f64) -> usize {
    cdf.iter()
        .position(|&c| u < c)
        .unwrap_or(cdf.len().saturating_sub(1))
}

/// Running state of one pool: what it played last and its bag.
#[derive(Debug, Clone)]
pub(crate) struct PoolState {
    /// Pool positions played most recently, newest first (`avoid_last` entries).
    recent: Vec<u32>,
    recent_len: usize,
    bag: Vec<u32>,
    bag_left: usize,
    last: Option<u32>,
}

impl PoolState {
    pub(crate) fn new(p: &PoolProgram) -> Self {
        Self {
            recent: vec![0; p.avoid_last.max(1)],
            recent_len: 0,
            bag: p.bag.clone(),
            bag_left: 0,
            last: None,
        }
    }

    pub(crate) fn reset(&mut self) {
        self.recent_len = 0;
        self.bag_left = 0;
        self.last = None;
    }

    /// Draw the next clip (a position in the pool). Real-time safe.
    pub(crate) fn draw(&mut self, p: &PoolProgram, rng: &mut impl rand::Rng) -> usize {
        let n = p.clips.len();
        let i = match p.choice {
            Choice::NoRepeat => {
                let row = self.last.map_or(n, |l| l as usize);
                pick_cdf(&p.next_cdf[row], unit(rng))
            }
            Choice::Shuffle => {
                if self.bag_left == 0 {
                    self.bag_left = self.bag.len();
                }
                // Draw one of the remaining entries, avoiding the last clip when it can.
                let mut k = (unit(rng) * self.bag_left as f64) as usize;
                if Some(self.bag[k]) == self.last && self.bag_left > 1 {
                    if let Some(j) = (0..self.bag_left).find(|&j| Some(self.bag[j]) != self.last) {
                        k = j;
                    }
                }
                let v = self.bag[k];
                self.bag.swap(k, self.bag_left - 1);
                self.bag_left -= 1;
                v as usize
            }
            Choice::AvoidLast => {
                let recent = &self.recent[..self.recent_len];
                let allowed = |j: usize| !recent.contains(&(j as u32)) && p.weights[j] > 0.0;
                let total: f64 = (0..n).filter(|&j| allowed(j)).map(|j| p.weights[j]).sum();
                let u = unit(rng) * total;
                let mut acc = 0.0;
                let mut pick = None;
                for j in (0..n).filter(|&j| allowed(j)) {
                    acc += p.weights[j];
                    pick = Some(j);
                    if u < acc {
                        break;
                    }
                }
                let pick = pick.unwrap_or_else(|| pick_cdf(&p.next_cdf[n], unit(rng)));
                let k = self.recent.len();
                self.recent.copy_within(0..k - 1, 1);
                self.recent[0] = pick as u32;
                self.recent_len = (self.recent_len + 1).min(k);
                pick
            }
        };
        self.last = Some(i as u32);
        i
    }
}

/// A particle decided but not yet started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pending {
    /// Absolute start frame.
    pub(crate) at: u64,
    pub(crate) clip: u32,
    pub(crate) gain: f32,
    pub(crate) pan: f32,
    pub(crate) step: u32,
    /// Hz; 0 for no filter.
    pub(crate) cutoff: f32,
    pub(crate) filter: FilterKind,
}

#[derive(Debug, Clone)]
struct Slot {
    voice: Voice,
    active: bool,
    /// Target gains (left, right).
    gains: [f32; 2],
    /// Gain of the particle (for `quietest`).
    level: f32,
    step: u32,
    /// Offset in the current period where the particle starts (0 once running).
    start: usize,
    /// Fade-out gain decrement per frame, per channel; zero while not fading.
    fade_step: [f32; 2],
    /// Offset in the current period where the fade begins (0 once fading).
    fade_start: usize,
    born: u64,
    filter: Option<[ParticleFilter; 2]>,
    /// For a filtered mono clip: the voice renders the mono signal (its gains are
    /// `[level, 0]`), which is filtered once and then panned by these gains.
    mono_pan: Option<[f32; 2]>,
}

/// A particle's low-pass. Its cutoff is fixed for the particle's life, so the
/// one-pole runs four samples per step of its recursion (the look-ahead form
/// `y[n+k] = b^k·y[n] + Σ a·b^j·x[n+k−j]`): one dependent multiply-add per four
/// samples instead of one per sample, which is what made it the particles' hot spot.
#[derive(Debug, Clone, Copy)]
enum ParticleFilter {
    OnePole { a: f32, y: f32 },
    Biquad(LowPass),
}

impl ParticleFilter {
    fn new(kind: FilterKind, cutoff_hz: f32, sample_rate: f32) -> Self {
        match kind {
            FilterKind::OnePole => {
                let fc = cutoff_hz.clamp(10.0, 0.49 * sample_rate);
                let a = 1.0 - (-2.0 * std::f32::consts::PI * fc / sample_rate).exp();
                ParticleFilter::OnePole { a, y: 0.0 }
            }
            FilterKind::Biquad => {
                let mut f = LowPass::new(FilterKind::Biquad, std::f32::consts::FRAC_1_SQRT_2);
                f.set_cutoff(cutoff_hz, sample_rate);
                ParticleFilter::Biquad(f)
            }
        }
    }

    fn process(&mut self, buf: &mut [f32]) {
        match self {
            ParticleFilter::Biquad(f) => f.process(buf),
            ParticleFilter::OnePole { a, y } => {
                let (a, b) = (*a, 1.0 - *a);
                let (b2, b3, b4) = (b * b, b * b * b, b * b * b * b);
                let mut y0 = *y;
                let mut chunks = buf.chunks_exact_mut(4);
                for c in &mut chunks {
                    let x1 = a * c[0];
                    let u2 = a * c[1] + b * x1;
                    let u3 = a * c[2] + b * u2;
                    let u4 = a * c[3] + b * u3;
                    c[0] = x1 + b * y0;
                    c[1] = u2 + b2 * y0;
                    c[2] = u3 + b3 * y0;
                    y0 = u4 + b4 * y0;
                    c[3] = y0;
                }
                for x in chunks.into_remainder() {
                    y0 = a * *x + b * y0;
                    *x = y0;
                }
                // Never let a silent tail reach denormals.
                *y = if y0.abs() < 1e-20 { 0.0 } else { y0 };
            }
        }
    }
}

/// Per-instance particle state: the voice slots and the queue of scheduled particles.
#[derive(Debug, Clone)]
pub(crate) struct ParticleEngine {
    prog: Arc<Particles>,
    slots: Vec<Slot>,
    /// Indices of the active slots (render order).
    order: Vec<u16>,
    /// Indices of the inactive slots.
    free: Vec<u16>,
    queue: Vec<Pending>,
    live: usize,
    born: u64,
    scratch: Vec<f32>,
    /// Particles dropped because the queue was full.
    pub(crate) dropped: u64,
    /// Particles started so far.
    pub(crate) started: u64,
    /// Particles stolen so far.
    pub(crate) stolen: u64,
}

impl ParticleEngine {
    pub(crate) fn new(prog: Arc<Particles>) -> Self {
        let silent = Arc::clone(&prog.clips[0].clip);
        // Twice the cap: every live particle may have a stolen one fading beside it.
        let slots: Vec<Slot> = (0..2 * prog.cap)
            .map(|_| Slot {
                voice: Voice::new(Arc::clone(&silent)),
                active: false,
                gains: [0.0; 2],
                level: 0.0,
                step: 0,
                start: 0,
                fade_step: [0.0; 2],
                fade_start: 0,
                born: 0,
                filter: None,
                mono_pan: None,
            })
            .collect();
        let n = slots.len();
        Self {
            queue: Vec::with_capacity(prog.queue),
            scratch: vec![0.0; 2 * CONTROL_FRAMES],
            order: Vec::with_capacity(n),
            free: (0..n as u16).rev().collect(),
            slots,
            live: 0,
            born: 0,
            dropped: 0,
            started: 0,
            stolen: 0,
            prog,
        }
    }

    pub(crate) fn reset(&mut self) {
        for s in &mut self.slots {
            s.active = false;
        }
        self.order.clear();
        self.free.clear();
        self.free.extend((0..self.slots.len() as u16).rev());
        self.queue.clear();
        self.live = 0;
        self.born = 0;
        self.dropped = 0;
        self.started = 0;
        self.stolen = 0;
    }

    /// Whether nothing is sounding or scheduled.
    pub(crate) fn is_idle(&self) -> bool {
        self.queue.is_empty() && self.order.is_empty()
    }

    /// Particles sounding and not being faded out (never more than the cap).
    pub(crate) fn live(&self) -> usize {
        self.live
    }

    /// Particles sounding, fading ones included.
    pub(crate) fn sounding(&self) -> usize {
        self.order.len()
    }

    /// Draw a particle from `pool` for an event at absolute frame `at` and queue it.
    /// `params` are the current parameter values; `gain_db` is added to the
    /// particle's own. Real-time safe: a full queue drops the particle (counted).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn schedule(
        &mut self,
        pool: &PoolProgram,
        state: &mut PoolState,
        at: u64,
        gain_db: f64,
        params: &[f64],
        rng: &mut impl rand::Rng,
    ) {
        let i = state.draw(pool, rng);
        let (mut db, mut semis, mut pan_k, mut jit_k, mut cut_k) = (gain_db, 0.0, 1.0, 1.0, 1.0);
        for (t, p, c) in &pool.scale {
            let y = c.eval(params[*p]);
            match t {
                ScaleTarget::Gain => db += y,
                ScaleTarget::Pitch => semis += y,
                ScaleTarget::Pan => pan_k *= y,
                ScaleTarget::Jitter => jit_k *= y,
                ScaleTarget::Cutoff => cut_k *= y,
            }
        }
        db += between(rng, pool.gain_db);
        semis += between(rng, pool.pitch);
        let pan = (between(rng, pool.pan) * pan_k).clamp(-1.0, 1.0);
        let delay = pool.delay + between(rng, pool.jitter) * jit_k;
        let cutoff = pool.lowpass.map_or(0.0, |lp| between(rng, lp) * cut_k);
        let clip = pool.clips[i];
        let rate = self.prog.clips[clip as usize].rate_scale * (semis / 12.0).exp2();
        if self.queue.len() == self.queue.capacity() {
            self.dropped += 1;
            return;
        }
        self.queue.push(Pending {
            at: at + delay.round().max(0.0) as u64,
            clip,
            gain: 10f64.powf(db / 20.0) as f32,
            pan: pan as f32,
            step: step_for(rate),
            // A cutoff near Nyquist filters nothing: skip the filter.
            cutoff: if cutoff >= 0.45 * self.prog.sample_rate {
                0.0
            } else {
                cutoff.max(0.0) as f32
            },
            filter: pool.filter,
        });
    }

    /// Start a queued particle now, at `offset` frames into the current period.
    /// Start a particle `offset` frames into the period; returns its slot (None if
    /// it was dropped).
    fn start(&mut self, p: Pending, offset: usize) -> Option<usize> {
        // The victim fades from the new particle's own sample on.
        let prog = Arc::clone(&self.prog);
        if self.live >= prog.cap {
            // Steal: pick the victim among live particles, fade it out.
            let slots = &self.slots;
            let victim = self
                .order
                .iter()
                .map(|&i| i as usize)
                .filter(|&i| slots[i].fade_step == [0.0; 2])
                .min_by(|&a, &b| {
                    let (a, b) = (&slots[a], &slots[b]);
                    match prog.steal {
                        Steal::Quietest => a.level.total_cmp(&b.level).then(a.born.cmp(&b.born)),
                        Steal::Oldest => a.born.cmp(&b.born),
                    }
                });
            if let Some(v) = victim {
                let s = &mut self.slots[v];
                let fade = prog.fade as f32;
                s.fade_step = [
                    (s.gains[0] / fade).max(f32::MIN_POSITIVE),
                    (s.gains[1] / fade).max(f32::MIN_POSITIVE),
                ];
                s.fade_start = offset;
                self.live -= 1;
                self.stolen += 1;
            }
        }
        let free = match self.free.pop() {
            Some(i) => {
                self.order.push(i);
                i as usize
            }
            None => {
                // Every slot holds a live or fading particle: cut the fading one
                // nearest its end (the quietest now).
                let slots = &self.slots;
                match self
                    .order
                    .iter()
                    .map(|&i| i as usize)
                    .filter(|&i| slots[i].fade_step != [0.0; 2])
                    .min_by(|&a, &b| {
                        let (a, b) = (slots[a].voice.gain(), slots[b].voice.gain());
                        (a[0] + a[1]).total_cmp(&(b[0] + b[1]))
                    }) {
                    Some(i) => i,
                    None => {
                        self.dropped += 1;
                        return None;
                    }
                }
            }
        };
        let pc = &prog.clips[p.clip as usize];
        let g = p.gain;
        let mono = pc.clip.channel_count() == 1;
        let pan = if mono {
            let angle = (p.pan + 1.0) * std::f32::consts::FRAC_PI_4;
            // (cos π/2 is −4e-8 in f32: a hard pan must leave the other side silent.)
            [angle.cos().max(0.0), angle.sin().max(0.0)]
        } else {
            [(1.0 - p.pan).min(1.0), (1.0 + p.pan).min(1.0)]
        };
        let filtered = p.cutoff > 0.0;
        let gains = if filtered && mono {
            [g, 0.0]
        } else {
            [g * pan[0], g * pan[1]]
        };
        let s = &mut self.slots[free];
        s.voice = Voice::new(Arc::clone(&pc.clip));
        s.voice.set_gain(gains);
        s.active = true;
        s.gains = gains;
        s.level = g;
        s.step = p.step;
        s.start = offset;
        s.fade_step = [0.0; 2];
        s.fade_start = 0;
        s.born = self.born;
        s.mono_pan = (filtered && mono).then_some(pan);
        s.filter = filtered.then(|| {
            let f = ParticleFilter::new(p.filter, p.cutoff, prog.sample_rate as f32);
            [f; 2]
        });
        self.born += 1;
        self.live += 1;
        self.started += 1;
        Some(free)
    }

    /// Advance `[now, now + frames)` without a sound (a virtual instance): every
    /// particle moves on by the frames it would have played, particles that end in
    /// the span are released, and particles due in the span start and move on
    /// from their own start. No new particles are scheduled by the caller, so an
    /// inaudible stream pauses rather than piling up. Real-time safe.
    pub(crate) fn skip(&mut self, now: u64, frames: u64) {
        let end = now + frames;
        for &i in &self.order {
            let s = &mut self.slots[i as usize];
            s.start = 0;
            s.voice.skip(s.step, frames as usize);
        }
        loop {
            let mut best: Option<usize> = None;
            for (i, p) in self.queue.iter().enumerate() {
                if p.at < end && best.is_none_or(|b| p.at < self.queue[b].at) {
                    best = Some(i);
                }
            }
            let Some(b) = best else { break };
            let p = self.queue.remove(b);
            let played = end - p.at.max(now);
            if let Some(i) = self.start(p, 0) {
                let s = &mut self.slots[i];
                s.voice.skip(s.step, played as usize);
            }
        }
        let mut k = 0;
        while k < self.order.len() {
            let i = self.order[k] as usize;
            let s = &mut self.slots[i];
            if s.voice.is_finished() {
                if s.fade_step == [0.0; 2] {
                    self.live -= 1;
                }
                s.active = false;
                self.order.swap_remove(k);
                self.free.push(i as u16);
            } else {
                k += 1;
            }
        }
    }

    /// Start every queued particle due before `now + frames` and render the period
    /// `[now, now + frames)` into the outputs (added). Real-time safe.
    pub(crate) fn render_period(
        &mut self,
        now: u64,
        interp: &Interpolator,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        let frames = out_l.len();
        let end = now + frames as u64;
        // Start due particles in time order (then queue order), so stealing is
        // decided as it would be sample by sample.
        loop {
            let mut best: Option<usize> = None;
            for (i, p) in self.queue.iter().enumerate() {
                if p.at < end && best.is_none_or(|b| p.at < self.queue[b].at) {
                    best = Some(i);
                }
            }
            let Some(b) = best else { break };
            let p = self.queue.remove(b);
            let offset = p.at.saturating_sub(now) as usize;
            self.start(p, offset);
        }
        let mut k = 0;
        while k < self.order.len() {
            let i = self.order[k] as usize;
            let s = &mut self.slots[i];
            let start = s.start.min(frames);
            s.start = 0;
            let fading = s.fade_step != [0.0; 2];
            if !fading && s.filter.is_none() {
                // The common case: a steady, unfiltered particle.
                let g = s.gains;
                s.voice
                    .render(interp, s.step, g, &mut out_l[start..], &mut out_r[start..]);
            } else {
                Self::render_slow(s, &mut self.scratch, start, interp, out_l, out_r);
            }
            let done = s.voice.is_finished() || (fading && s.voice.gain() == [0.0; 2]);
            if done {
                if !fading {
                    self.live -= 1;
                }
                s.active = false;
                self.order.swap_remove(k);
                self.free.push(i as u16);
            } else {
                k += 1;
            }
        }
    }

    /// Render a fading or filtered particle: up to two segments (steady until the
    /// fade starts, then the fade), each through the filter when it has one.
    fn render_slow(
        s: &mut Slot,
        scratch: &mut [f32],
        start: usize,
        interp: &Interpolator,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        let frames = out_l.len();
        // Up to two segments: steady until the fade starts, then the fade.
        let fading = s.fade_step != [0.0; 2];
        let split = if fading {
            s.fade_start.clamp(start, frames)
        } else {
            frames
        };
        for (lo, hi, fade) in [(start, split, false), (split, frames, true)] {
            if hi <= lo || (fade && !fading) {
                continue;
            }
            let n = hi - lo;
            let target = if fade {
                let g = s.voice.gain();
                [
                    (g[0] - s.fade_step[0] * n as f32).max(0.0),
                    (g[1] - s.fade_step[1] * n as f32).max(0.0),
                ]
            } else {
                s.voice.gain()
            };
            match &mut s.filter {
                None => s.voice.render(
                    interp,
                    s.step,
                    target,
                    &mut out_l[lo..hi],
                    &mut out_r[lo..hi],
                ),
                Some(filters) => {
                    let (sl, sr) = scratch.split_at_mut(CONTROL_FRAMES);
                    let (sl, sr) = (&mut sl[..n], &mut sr[..n]);
                    sl.fill(0.0);
                    if s.mono_pan.is_some() {
                        s.voice.render_mono(interp, s.step, target[0], sl);
                    } else {
                        sr.fill(0.0);
                        s.voice.render(interp, s.step, target, sl, sr);
                    }
                    filters[0].process(sl);
                    match s.mono_pan {
                        Some([pl, pr]) => {
                            for ((ol, or), x) in out_l[lo..hi]
                                .iter_mut()
                                .zip(out_r[lo..hi].iter_mut())
                                .zip(sl.iter())
                            {
                                *ol += pl * x;
                                *or += pr * x;
                            }
                        }
                        None => {
                            filters[1].process(sr);
                            out_l[lo..hi]
                                .iter_mut()
                                .zip(sl.iter())
                                .for_each(|(o, x)| *o += x);
                            out_r[lo..hi]
                                .iter_mut()
                                .zip(sr.iter())
                                .for_each(|(o, x)| *o += x);
                        }
                    }
                }
            }
        }
        s.fade_start = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_repeat_table_keeps_the_weights_and_never_repeats() {
        let w = [1.0, 2.0, 3.0, 4.0];
        let t = no_repeat_table(&w);
        let n = w.len();
        // Stationary distribution of P(j|i) is the normalised weights.
        let total: f64 = w.iter().sum();
        for j in 0..n {
            let mut into = 0.0;
            for i in 0..n {
                let p = t[i][j] - if j == 0 { 0.0 } else { t[i][j - 1] };
                if i == j {
                    assert!(p.abs() < 1e-12, "self-transition {i}: {p}");
                }
                into += w[i] / total * p;
            }
            assert!((into - w[j] / total).abs() < 1e-9, "clip {j}: {into}");
        }
    }

    #[test]
    fn the_four_step_one_pole_matches_the_plain_recursion() {
        let mut f = ParticleFilter::new(FilterKind::OnePole, 1200.0, 48_000.0);
        let ParticleFilter::OnePole { a, .. } = f else {
            unreachable!()
        };
        let x: Vec<f32> = (0..203)
            .map(|i| ((i * 7919) % 23) as f32 / 11.0 - 1.0)
            .collect();
        let mut want = x.clone();
        let mut y = 0.0f32;
        for v in &mut want {
            y += a * (*v - y);
            *v = y;
        }
        let mut got = x.clone();
        // In uneven pieces, as periods split it.
        for piece in got.chunks_mut(37) {
            f.process(piece);
        }
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-5, "{g} vs {w}");
        }
    }

    #[test]
    fn a_dominant_weight_still_never_repeats() {
        for w in [[1.0, 1.0, 10.0], [0.0, 1.0, 1e6], [1e-9, 1.0, 1.0]] {
            let t = no_repeat_table(&w);
            for (i, row) in t.iter().enumerate().take(w.len()) {
                assert!(row.iter().all(|c| c.is_finite()), "{w:?}: row {i} {row:?}");
                let p_self = row[i] - if i == 0 { 0.0 } else { row[i - 1] };
                if w[i] > 0.0 {
                    assert!(p_self.abs() < 1e-12, "{w:?}: clip {i} repeats ({p_self})");
                }
            }
        }
    }

    #[test]
    fn bags_hold_clips_in_proportion() {
        assert_eq!(bag_for(&[1.0, 2.0, 0.0, 1.0]), vec![0, 1, 1, 3]);
    }
}
