//! The scene file (`scenes/*.toml`): what it says (serde, `deny_unknown_fields`)
//! and its validation, every problem reported as `file:line: field: message`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::diagnostic::{FieldPath, Report};
use crate::dsp::limiter::LimiterSettings;

use super::air::AirSettings;
use super::distance::{DistanceSettings, MAX_DISTANCE_M};
use super::doppler::DopplerSettings;
use super::occlusion::Occlusion;
use super::reverb::ReverbSettings;

/// Emitters a scene holds at most.
pub const MAX_EMITTERS: usize = 4096;
/// Keys of one emitter's path at most.
pub const MAX_PATH_KEYS: usize = 10_000;
/// Bindings, fixed parameters or scheduled triggers of one emitter, each at most.
pub const MAX_PER_EMITTER: usize = 256;
/// Latest time a path key or trigger may name, seconds (a day).
pub const MAX_TIME_S: f64 = 86_400.0;
/// Fastest speed a scene may name, m/s.
pub const MAX_SPEED: f64 = 10_000.0;
/// Voices a scene may render at once at most.
pub const MAX_VOICES: usize = 1024;

/// The per-emitter effects a scene can build, in the order of the chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "kebab-case")]
pub enum EffectKind {
    /// Pitch change from the emitter's and listener's velocities.
    Doppler,
    /// Attenuation by distance.
    Distance,
    /// Air absorption per band.
    Air,
    /// Gain and low-pass set by the game.
    Occlusion,
    /// Equal-power stereo panning.
    Pan,
    /// A send to the scene's reverb.
    Reverb,
}

impl EffectKind {
    /// Every kind, in chain order.
    pub const ALL: [EffectKind; 6] = [
        EffectKind::Doppler,
        EffectKind::Distance,
        EffectKind::Air,
        EffectKind::Occlusion,
        EffectKind::Pan,
        EffectKind::Reverb,
    ];

    /// Its name in scene files.
    pub fn name(self) -> &'static str {
        match self {
            EffectKind::Doppler => "doppler",
            EffectKind::Distance => "distance",
            EffectKind::Air => "air",
            EffectKind::Occlusion => "occlusion",
            EffectKind::Pan => "pan",
            EffectKind::Reverb => "reverb",
        }
    }
}

/// `[listener]`: where the listener starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct ListenerFile {
    /// Position `[x, y, z]`, metres.
    pub position: [f64; 3],
    /// Direction ahead.
    pub forward: [f64; 3],
    /// Direction up.
    pub up: [f64; 3],
    /// Velocity, m/s (for Doppler).
    pub velocity: [f64; 3],
}

impl Default for ListenerFile {
    fn default() -> Self {
        Self {
            position: [0.0; 3],
            forward: [0.0, 0.0, -1.0],
            up: [0.0, 1.0, 0.0],
            velocity: [0.0; 3],
        }
    }
}

/// `[effects.occlusion]`: declares the occlusion stage (each emitter's occlusion
/// is its own, set in the file or by the game).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct OcclusionSettings {}

/// How a panner spreads an emitter over the speakers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "kebab-case")]
pub enum PanLaw {
    /// Equal-power stereo (`L² + R² = 1`).
    #[default]
    EqualPower,
}

/// `[effects.pan]`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct PanSettings {
    /// The law (only equal-power stereo for now).
    pub law: PanLaw,
}

/// `[effects]`: the effects the scene declares, with their settings. Only those
/// some emitter lists in its `effects` are built.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct EffectsFile {
    /// Attenuation by distance.
    pub distance: Option<DistanceSettings>,
    /// Air absorption.
    pub air: Option<AirSettings>,
    /// Occlusion.
    pub occlusion: Option<OcclusionSettings>,
    /// Doppler.
    pub doppler: Option<DopplerSettings>,
    /// Panning.
    pub pan: Option<PanSettings>,
    /// The reverb bus.
    pub reverb: Option<ReverbSettings>,
}

impl EffectsFile {
    /// Whether the scene declares `kind`.
    pub fn declares(&self, kind: EffectKind) -> bool {
        match kind {
            EffectKind::Doppler => self.doppler.is_some(),
            EffectKind::Distance => self.distance.is_some(),
            EffectKind::Air => self.air.is_some(),
            EffectKind::Occlusion => self.occlusion.is_some(),
            EffectKind::Pan => self.pan.is_some(),
            EffectKind::Reverb => self.reverb.is_some(),
        }
    }
}

/// `[master]`: the master bus.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct MasterFile {
    /// Gain, dB (−96..=24).
    pub gain_db: f64,
    /// Voices rendered at once at most (1..=1024); beyond it the lowest priority,
    /// then the quietest, emitters go virtual.
    pub max_voices: usize,
    /// The output limiter the master bus ends in (offline renders; live, the
    /// engine's own output limiter, `EngineSettings::limiter`, does the same).
    pub limiter: LimiterSettings,
}

impl Default for MasterFile {
    fn default() -> Self {
        Self {
            gain_db: 0.0,
            max_voices: 64,
            limiter: LimiterSettings::default(),
        }
    }
}

/// What an emitter's state a binding reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "kebab-case")]
pub enum BindSource {
    /// The emitter's speed, m/s.
    Speed,
    /// Its distance to the listener, metres.
    Distance,
}

/// `[[emitter.bind]]`: emitter state driving a behaviour parameter, linearly from
/// `range` onto `to` (clamped at the ends).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct BindFile {
    /// What drives it.
    pub from: BindSource,
    /// The behaviour's parameter.
    pub param: String,
    /// Input range (speed in m/s or distance in metres).
    pub range: [f64; 2],
    /// Parameter values at the two ends of `range`.
    pub to: [f64; 2],
}

/// `[[emitter.trigger]]`: a trigger fired at a scene time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct TriggerFile {
    /// When, seconds from the scene's start.
    pub at_s: f64,
    /// The trigger's name (default: the behaviour's first).
    #[serde(default)]
    pub name: Option<String>,
    /// Intensity 0..=1 (0 releases a hold trigger).
    #[serde(default = "one")]
    pub intensity: f64,
}

fn one() -> f64 {
    1.0
}

fn minus_six() -> f64 {
    -6.0
}

/// `[[emitter]]`: one sound in the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct EmitterFile {
    /// Its name (unique in the scene; the game and `--emitter` use it).
    pub name: String,
    /// The behaviour file, relative to the scene file.
    pub behaviour: PathBuf,
    /// The effects it goes through (each declared under `[effects]`).
    #[serde(default)]
    pub effects: Vec<EffectKind>,
    /// Position at the start, metres (default the origin; not with `path`).
    #[serde(default)]
    pub position: Option<[f64; 3]>,
    /// Constant velocity, m/s (the emitter moves by it; not with `path`).
    #[serde(default)]
    pub velocity: Option<[f64; 3]>,
    /// Keyframed path: `[seconds, x, y, z]` keys in increasing time.
    #[serde(default)]
    pub path: Option<Vec<[f64; 4]>>,
    /// Priority (higher is kept real first over `max_voices`).
    #[serde(default)]
    pub priority: u8,
    /// Gain, dB (−96..=24).
    #[serde(default)]
    pub gain_db: f64,
    /// Send to the reverb bus, dB (−96..=12; with the `reverb` effect).
    #[serde(default = "minus_six")]
    pub reverb_send_db: f64,
    /// Occlusion at the start (with the `occlusion` effect).
    #[serde(default)]
    pub occlusion: Occlusion,
    /// Seed of its instance (default: from its index).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Behaviour parameters set at the start.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// Emitter state driving parameters.
    #[serde(default)]
    pub bind: Vec<BindFile>,
    /// Triggers at scene times.
    #[serde(default)]
    pub trigger: Vec<TriggerFile>,
}

/// A scene file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// The scene's name (default: the file stem).
    #[serde(default)]
    pub name: Option<String>,
    /// The listener at the start.
    #[serde(default)]
    pub listener: ListenerFile,
    /// The effects the scene declares.
    #[serde(default)]
    pub effects: EffectsFile,
    /// The master bus.
    #[serde(default)]
    pub master: MasterFile,
    /// The emitters (`[[emitter]]`).
    #[serde(default, rename = "emitter")]
    pub emitters: Vec<EmitterFile>,
}

fn finite3(v: &[f64], limit: f64) -> bool {
    v.iter().all(|x| x.is_finite() && x.abs() <= limit)
}

fn range(r: &mut Report<'_>, at: &FieldPath, v: f64, lo: f64, hi: f64) {
    if !(v.is_finite() && (lo..=hi).contains(&v)) {
        r.error(at, format!("{v} must be in {lo}..={hi}"));
    }
}

impl SceneFile {
    pub(crate) fn validate(&self, r: &mut Report<'_>) {
        let l = FieldPath::key("listener");
        for (f, v, lim) in [
            ("position", self.listener.position, MAX_DISTANCE_M),
            ("forward", self.listener.forward, MAX_DISTANCE_M),
            ("up", self.listener.up, MAX_DISTANCE_M),
            ("velocity", self.listener.velocity, MAX_SPEED),
        ] {
            if !finite3(&v, lim) {
                r.error(
                    &l.k(f),
                    format!("{v:?}: each component must be finite and within ±{lim}"),
                );
            }
        }
        let (fw, up) = (
            super::space::Vec3::from_array(self.listener.forward),
            super::space::Vec3::from_array(self.listener.up),
        );
        if fw.cross(up).length() < 1e-9 * (fw.length() * up.length()).max(1e-300)
            || fw.length() == 0.0
        {
            r.error(
                &l.k("up"),
                "forward and up must be non-zero and not parallel",
            );
        }
        let e = FieldPath::key("effects");
        let sections: [(&str, Vec<(&'static str, String)>); 4] = [
            (
                "distance",
                self.effects
                    .distance
                    .map(|s| s.problems())
                    .unwrap_or_default(),
            ),
            (
                "air",
                self.effects.air.map(|s| s.problems()).unwrap_or_default(),
            ),
            (
                "doppler",
                self.effects
                    .doppler
                    .map(|s| s.problems())
                    .unwrap_or_default(),
            ),
            (
                "reverb",
                self.effects
                    .reverb
                    .map(|s| s.problems())
                    .unwrap_or_default(),
            ),
        ];
        for (name, problems) in sections {
            for (field, msg) in problems {
                r.error(&e.k(name).k(field), msg);
            }
        }
        let m = FieldPath::key("master");
        range(r, &m.k("gain_db"), self.master.gain_db, -96.0, 24.0);
        if !(1..=MAX_VOICES).contains(&self.master.max_voices) {
            r.error(
                &m.k("max_voices"),
                format!("{} must be in 1..={MAX_VOICES}", self.master.max_voices),
            );
        }
        if let Err(e) = self.master.limiter.validate() {
            r.error(&m.k("limiter").k(e.field), e.message);
        }
        if self.emitters.len() > MAX_EMITTERS {
            r.error(
                &FieldPath::key("emitter"),
                format!(
                    "{} emitters; a scene holds at most {MAX_EMITTERS}",
                    self.emitters.len()
                ),
            );
            return;
        }
        let mut names = BTreeSet::new();
        for (i, em) in self.emitters.iter().enumerate() {
            let at = FieldPath::key("emitter").i(i);
            if em.name.trim().is_empty() {
                r.error(&at.k("name"), "an emitter needs a name");
            } else if !names.insert(em.name.as_str()) {
                r.error(
                    &at.k("name"),
                    format!("a second emitter named {:?}", em.name),
                );
            } else if em.name.contains(['.', '=', ';']) {
                r.error(
                    &at.k("name"),
                    format!("{:?}: a name may not contain '.', '=' or ';'", em.name),
                );
            }
            em.validate(&self.effects, &at, r);
        }
    }
}

impl EmitterFile {
    fn validate(&self, effects: &EffectsFile, at: &FieldPath, r: &mut Report<'_>) {
        let mut seen = BTreeSet::new();
        for (j, &k) in self.effects.iter().enumerate() {
            if !seen.insert(k) {
                r.error(
                    &at.k("effects").i(j),
                    format!("`{}` is listed twice", k.name()),
                );
            } else if !effects.declares(k) {
                r.error(
                    &at.k("effects").i(j),
                    format!(
                        "`{0}` is not declared: add an [effects.{0}] table",
                        k.name()
                    ),
                );
            }
        }
        if let Some(p) = self.position {
            if !finite3(&p, MAX_DISTANCE_M) {
                r.error(
                    &at.k("position"),
                    format!("{p:?}: each component must be finite and within ±{MAX_DISTANCE_M}"),
                );
            }
        }
        if let Some(v) = self.velocity {
            if !finite3(&v, MAX_SPEED) {
                r.error(
                    &at.k("velocity"),
                    format!("{v:?}: each component must be finite and within ±{MAX_SPEED} m/s"),
                );
            }
        }
        if let Some(path) = &self.path {
            if self.position.is_some() || self.velocity.is_some() {
                r.error(
                    &at.k("path"),
                    "a path replaces position and velocity: give one or the other",
                );
            }
            if path.is_empty() || path.len() > MAX_PATH_KEYS {
                r.error(
                    &at.k("path"),
                    format!("{} keys; a path has 1..={MAX_PATH_KEYS}", path.len()),
                );
            } else {
                let mut last = f64::NEG_INFINITY;
                for (k, key) in path.iter().enumerate() {
                    let t = key[0];
                    if !(t.is_finite() && (0.0..=MAX_TIME_S).contains(&t)) {
                        r.error(
                            &at.k("path").i(k),
                            format!("time {t} must be in 0..={MAX_TIME_S} s"),
                        );
                    } else if t <= last {
                        r.error(
                            &at.k("path").i(k),
                            format!("time {t} must be after the previous key's ({last})"),
                        );
                    }
                    if !finite3(&key[1..], MAX_DISTANCE_M) {
                        r.error(
                            &at.k("path").i(k),
                            format!(
                                "{key:?}: positions must be finite and within ±{MAX_DISTANCE_M}"
                            ),
                        );
                    }
                    last = t;
                }
            }
        }
        range(r, &at.k("gain_db"), self.gain_db, -96.0, 24.0);
        range(r, &at.k("reverb_send_db"), self.reverb_send_db, -96.0, 12.0);
        for (field, msg) in self.occlusion.problems() {
            r.error(&at.k("occlusion").k(field), msg);
        }
        for (what, n) in [
            ("params", self.params.len()),
            ("bind", self.bind.len()),
            ("trigger", self.trigger.len()),
        ] {
            if n > MAX_PER_EMITTER {
                r.error(
                    &at.k(what),
                    format!("{n} entries; at most {MAX_PER_EMITTER}"),
                );
            }
        }
        for (name, v) in &self.params {
            if !v.is_finite() {
                r.error(
                    &at.k("params").k(name),
                    format!("{v} is not a finite number"),
                );
            }
        }
        for (j, b) in self.bind.iter().enumerate() {
            let bp = at.k("bind").i(j);
            if !(finite3(&b.range, 1e9) && b.range[0] != b.range[1]) {
                r.error(
                    &bp.k("range"),
                    format!("{:?}: two different finite numbers", b.range),
                );
            }
            if !finite3(&b.to, 1e9) {
                r.error(&bp.k("to"), format!("{:?}: two finite numbers", b.to));
            }
        }
        for (j, t) in self.trigger.iter().enumerate() {
            let tp = at.k("trigger").i(j);
            range(r, &tp.k("at_s"), t.at_s, 0.0, MAX_TIME_S);
            range(r, &tp.k("intensity"), t.intensity, 0.0, 1.0);
        }
    }
}
