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
//! * A **particle cap** per instance with priority stealing (`quietest` or `oldest`); a
//!   stolen particle fades out linearly over `steal_fade_ms`, so no sample step is
//!   larger than its gain divided by the fade length.
//! * Particles start at **sample-accurate** positions inside a control period.
//!
//! This file holds the settings, their validation and the compiled form;
//! `scheduler.rs` the running state. Everything is allocated when an instance starts;
//! scheduling, starting, stealing and rendering never allocate.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::validate::{check_param, too_many};
use crate::clip::playback::PlaybackClip;
use crate::diagnostic::{FieldPath, Report};
use crate::dsp::filter::FilterKind;
use crate::param::{Curve, ParamSpec};

/// One entry of a pool's `clips`: a name, or a name with a weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
    #[serde(default, deserialize_with = "crate::param::exact::array")]
    pub gain_db: [f64; 2],
    /// Pitch range in semitones `[low, high]`, within −36..=36. Default `[0, 0]`.
    #[serde(default, deserialize_with = "crate::param::exact::array")]
    pub pitch_semitones: [f64; 2],
    /// Pan range `[low, high]`, within −1 (left) ..= 1 (right). Default `[0, 0]`.
    #[serde(default, deserialize_with = "crate::param::exact::array")]
    pub pan: [f64; 2],
    /// Start delay range in ms `[low, high]`, ≥ 0. Default `[0, 0]`.
    #[serde(default, deserialize_with = "crate::param::exact::array")]
    pub start_jitter_ms: [f64; 2],
    /// Low-pass cutoff range in Hz `[low, high]` (> 0); none when absent. A
    /// particle whose cutoff is at or above 0.45 × the output rate is not filtered.
    #[serde(default, deserialize_with = "crate::param::exact::option")]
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

/// Clips a pool may hold.
pub const MAX_POOL_CLIPS: usize = 1024;
/// Largest `avoid_last`.
pub const MAX_AVOID_LAST: usize = 64;
/// `[[….scale]]` entries a pool may hold.
pub const MAX_SCALES: usize = 64;

fn one() -> usize {
    1
}
fn one_pole() -> FilterKind {
    FilterKind::OnePole
}

/// How a full particle cap picks the particle to cut.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "kebab-case")]
pub enum Steal {
    /// The particle with the lowest gain.
    #[default]
    Quietest,
    /// The particle that started first.
    Oldest,
}

/// The particle-cap fields every particle algorithm has.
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
        if too_many(
            r,
            &at.k("clips"),
            self.clips.len(),
            MAX_POOL_CLIPS,
            "clips",
            "a pool",
        ) || too_many(
            r,
            &at.k("scale"),
            self.scale.len(),
            MAX_SCALES,
            "scale entries",
            "a pool",
        ) {
            return;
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
        if self.choice == Choice::AvoidLast && self.avoid_last > MAX_AVOID_LAST {
            r.error(
                &at.k("avoid_last"),
                format!("must be at most {MAX_AVOID_LAST}"),
            );
        } else if self.choice == Choice::AvoidLast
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
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
    /// Clip rate / output rate.
    pub(crate) rate_scale: f64,
}

/// A compiled pool.
#[derive(Debug, Clone)]
pub(crate) struct PoolProgram {
    /// Indices into [`Particles::clips`].
    pub(crate) clips: Vec<u32>,
    pub(crate) names: Vec<String>,
    pub(crate) weights: Vec<f64>,
    /// The cumulative distribution of the weights (the first draw, and the
    /// fallback of `avoid-last`).
    pub(crate) first_cdf: Vec<f64>,
    /// For no-repeat: the distribution of the next clip after each clip (built
    /// only for `choice = "no-repeat"`).
    pub(crate) next: NextTable,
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
            first_cdf: weight_cdf(&weights),
            next: if s.choice == Choice::NoRepeat {
                NextTable::build(&weights)
            } else {
                NextTable::Rows(Vec::new())
            },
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

/// Pools up to this size keep the full no-repeat table (`n + 1` rows, solved as
/// it always was, so their draws stay bit-identical); larger pools use the
/// factored form, linear in memory and time.
const FULL_TABLE_CLIPS: usize = 64;

/// The cumulative distribution of the normalised weights: row `n` of
/// [`no_repeat_table`], computed the same way.
fn weight_cdf(weights: &[f64]) -> Vec<f64> {
    let total: f64 = weights.iter().sum();
    let w: Vec<f64> = weights.iter().map(|x| x / total.max(1e-300)).collect();
    let sum: f64 = w.iter().sum();
    let mut acc = 0.0;
    w.iter()
        .map(|x| {
            acc += x / sum;
            acc
        })
        .collect()
}

/// How a no-repeat pool draws the clip after the last one.
#[derive(Debug, Clone)]
pub(crate) enum NextTable {
    /// Row `i` is the cumulative distribution of the next clip after clip `i`
    /// (pools of at most [`FULL_TABLE_CLIPS`] clips; row `n` is the first draw).
    Rows(Vec<Vec<f64>>),
    /// The same chain in factored form: the flow matrix is `dᵢwᵢ · wⱼdⱼ` off the
    /// diagonal, so `P(j | i) ∝ vⱼ = wⱼdⱼ` for `j ≠ i`. `cum` holds the running
    /// sums of `v`; a draw excluding `i` is one binary search.
    Factored { v: Vec<f64>, cum: Vec<f64> },
}

impl NextTable {
    fn build(weights: &[f64]) -> Self {
        if weights.len() <= FULL_TABLE_CLIPS {
            return NextTable::Rows(no_repeat_table(weights));
        }
        let v = factored_flow(weights);
        let mut acc = 0.0;
        let cum = v
            .iter()
            .map(|x| {
                acc += x;
                acc
            })
            .collect();
        NextTable::Factored { v, cum }
    }

    /// The pool position after `last` for a uniform draw `u` in `[0, 1)`, or
    /// `None` when the first-draw distribution applies (no last clip, or no other
    /// clip to go to). Real-time safe: no allocation, O(log n) for large pools.
    pub(crate) fn next(&self, last: usize, u: f64) -> Option<usize> {
        match self {
            NextTable::Rows(rows) => rows.get(last).map(|row| {
                row.iter()
                    .position(|&c| u < c)
                    .unwrap_or(row.len().saturating_sub(1))
            }),
            NextTable::Factored { v, cum } => {
                let n = v.len();
                let total = cum.last().copied().unwrap_or(0.0);
                let before = if last == 0 { 0.0 } else { cum[last - 1] };
                let rest = total - v[last];
                if rest.is_nan() || rest <= 0.0 {
                    return None;
                }
                let mut x = u * rest;
                if x >= before {
                    x += v[last];
                }
                let j = cum.partition_point(|&c| c <= x).min(n - 1);
                Some(j)
            }
        }
    }
}

/// The Sinkhorn scaling of [`no_repeat_table`] in O(n) per sweep: row `i`'s sum
/// `Σⱼ≠ᵢ wᵢwⱼdⱼ` is `wᵢ(S − wᵢdᵢ)` with `S = Σⱼ wⱼdⱼ`, kept up to date as the
/// sweep moves. Returns `vⱼ = wⱼdⱼ` (the weights themselves when the scaling has
/// no finite solution: one weight above all the others together).
fn factored_flow(weights: &[f64]) -> Vec<f64> {
    let n = weights.len();
    let total: f64 = weights.iter().sum();
    let w: Vec<f64> = weights.iter().map(|x| x / total.max(1e-300)).collect();
    let mut d = vec![1.0; n];
    for _ in 0..500 {
        let mut sum: f64 = w.iter().zip(&d).map(|(w, d)| w * d).sum();
        for i in 0..n {
            if w[i] == 0.0 {
                continue;
            }
            let s = w[i] * (sum - w[i] * d[i]);
            if s > 0.0 {
                let new = (d[i] * w[i] / s).sqrt();
                sum += w[i] * (new - d[i]);
                d[i] = new;
            }
        }
    }
    let v: Vec<f64> = w.iter().zip(&d).map(|(w, d)| w * d).collect();
    if v.iter().all(|x| x.is_finite()) {
        v
    } else {
        w
    }
}

/// The no-repeat transition table: a symmetric flow matrix `F` with zero diagonal
/// and row sums equal to the normalised weights (Sinkhorn scaling of `wᵢwⱼ`), so
/// that the chain `P(j | i) = Fᵢⱼ / wᵢ` never repeats and visits each clip in
/// proportion to its weight. Row `n` is the first draw (the weights themselves).
pub(crate) fn no_repeat_table(weights: &[f64]) -> Vec<Vec<f64>> {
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

/// The particle machinery compiled for one behaviour: its clip table and particle cap.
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
            "particle cap {} particles; when full the {} fades out over {:.1} ms",
            self.cap,
            match self.steal {
                Steal::Quietest => "quietest",
                Steal::Oldest => "oldest",
            },
            f64::from(self.fade) / self.sample_rate * 1e3
        )
    }
}

mod scheduler;
#[cfg(test)]
mod tests;

#[cfg(test)]
pub(crate) use scheduler::HELD_VOICE_PERIODS;
pub(crate) use scheduler::{PoolState, Scheduler};
