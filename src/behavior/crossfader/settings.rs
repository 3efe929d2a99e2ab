//! What a behaviour file's `[crossfader]` table says, and its validation.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::behavior::validate::{check_param, too_many};
use crate::diagnostic::{FieldPath, Report};
use crate::dsp::filter::FilterKind;
use crate::interp::MAX_RATE;
use crate::param::{Curve, ParamSpec};

/// How two neighbouring layers share the sound between their keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
    #[serde(
        default = "default_rate_limits",
        deserialize_with = "crate::param::exact::array"
    )]
    pub rate_limits: [f64; 2],
    /// Bake a crossfade of this many milliseconds (0..=10000) into each loop seam, for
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
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
    #[serde(default, deserialize_with = "crate::param::exact::option")]
    pub rate_limits: Option<[f64; 2]>,
    /// Loop `[start, end)` in frames of the WAV file; default: the file's `smpl`
    /// loop, or the whole file.
    #[serde(
        default,
        rename = "loop",
        deserialize_with = "crate::param::exact::option"
    )]
    pub loop_frames: Option<[u64; 2]>,
}

/// A route (`[[crossfader.route]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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

/// Layers a crossfader may hold.
pub const MAX_LAYERS: usize = 256;
/// Sets a second axis may hold.
pub const MAX_SETS: usize = 64;
/// Routes a crossfader may hold.
pub const MAX_ROUTES: usize = 256;
/// Most that all gain routes together may raise a layer, dB (their highest values
/// summed): the bound `gain_db` has.
pub const MAX_ROUTE_BOOST_DB: f64 = 24.0;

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
    pub(crate) fn check(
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
            && !(0.0..=10_000.0).contains(&self.loop_crossfade_ms)
        {
            r.error(&at.k("loop_crossfade_ms"), "must be within 0..=10000 ms");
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
        if too_many(
            r,
            &at.k("layer"),
            self.layer.len(),
            MAX_LAYERS,
            "layers",
            "a crossfader",
        ) {
            // Each layer is checked below in constant time, but one bad field
            // repeated over a huge list would bury the message: stop here.
            return;
        }
        if too_many(
            r,
            &at.k("route"),
            self.route.len(),
            MAX_ROUTES,
            "routes",
            "a crossfader",
        ) {
            return;
        }
        if let Some(axis) = &self.second_axis {
            let sets_at = at.k("second_axis").k("sets");
            if !too_many(
                r,
                &sets_at,
                axis.sets.len(),
                MAX_SETS,
                "sets",
                "a second axis",
            ) {
                // A set without layers would leave the crossfade between sets with
                // nothing to play at that key.
                for name in axis.sets.keys() {
                    if !self.layer.iter().any(|l| l.set.as_ref() == Some(name)) {
                        r.error(
                            &at.k("second_axis").k("sets").k(name),
                            format!("set {name:?} has no layers: give it at least one [[crossfader.layer]] with set = {name:?}"),
                        );
                    }
                }
            }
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
        // The gain routes' boosts add up on a layer: past the bound their sum's
        // gain overflows (10^(dB/20) is infinite from ~6,200 dB in f64), and a
        // silent layer's weight 0 times an infinite gain is NaN in the mix. The
        // bound is the one `gain_db` has, for all gain routes together (their
        // highest values, counted whichever layers they drive).
        let mut boost_db = 0.0;
        for (i, route) in self.route.iter().enumerate() {
            let ra = at.k("route").i(i);
            check_param(params, &route.parameter, &ra.k("parameter"), r);
            if let Err(e) = route.curve.validate() {
                r.error(&ra.k("curve"), e.to_string());
            } else if route.target == RouteTarget::Cutoff && route_range(&route.curve).0 <= 0.0 {
                r.error(&ra.k("curve"), "cutoff curves must stay above 0 Hz");
            } else if route.target == RouteTarget::Gain {
                let before = boost_db;
                boost_db += route_range(&route.curve).1.max(0.0);
                if before <= MAX_ROUTE_BOOST_DB && boost_db > MAX_ROUTE_BOOST_DB {
                    r.error(
                        &ra.k("curve"),
                        format!(
                            "the gain routes boost by up to {boost_db} dB together here: \
                             at most +{MAX_ROUTE_BOOST_DB} dB"
                        ),
                    );
                }
            }
            if let Some(s) = &route.set {
                if !sets.is_some_and(|sets| sets.contains_key(s)) {
                    r.error(&ra.k("set"), format!("no set named {s:?}"));
                }
            }
            if route.layers.len() > MAX_LAYERS {
                r.error(
                    &ra.k("layers"),
                    format!("{} names: at most {MAX_LAYERS}", route.layers.len()),
                );
                continue;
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
