//! What a behaviour file's `[burst]` table says, and its validation.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::behavior::particles::{
    curve_range, default_max_particles, default_steal_fade_ms, finite, CapSettings, PoolSettings,
    Steal,
};
use crate::diagnostic::{FieldPath, Report};
use crate::param::{Curve, ParamSpec};

/// How particle start times are spread over a burst.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "kebab-case")]
pub enum Envelope {
    /// Linear rise over `attack_ms`, then density decaying exponentially (time
    /// constant a third of the duration; 95 % land within the duration, the rest
    /// up to twice it), each particle quieter the later it lands (energy
    /// e^(−t/τ)): the burst's energy is 26 dB down at the duration and dies away.
    #[default]
    Exponential,
    /// Evenly likely anywhere in the duration (after the attack's rise).
    Uniform,
}

/// Settings of a burst behaviour (`[burst]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct BurstSettings {
    /// Name of the trigger that fires a burst. Default `"hit"`.
    #[serde(default = "default_trigger")]
    pub trigger: String,
    /// Intensity (0..1) → number of particles (rounded; 0..=1000).
    pub count: Curve,
    /// Intensity → duration of the time envelope in ms (> 0). Default 500 ms.
    #[serde(default = "default_duration")]
    pub duration_ms: Curve,
    /// Intensity → dB added to every particle, body and tail. Default 0 dB.
    #[serde(default)]
    pub loudness_db: Option<Curve>,
    /// Rise of the particle density at the start of a burst, ms ≥ 0. Default 5.
    #[serde(default = "default_attack")]
    pub attack_ms: f64,
    /// Shape of the density after the attack. Default `exponential`.
    #[serde(default)]
    pub envelope: Envelope,
    /// Output gain in dB, −120..=24. Default 0.
    #[serde(default)]
    pub gain_db: f64,
    /// Concurrent particles at most, 1..=1024. Default 32.
    #[serde(default = "default_max_particles")]
    pub max_particles: usize,
    /// Which particle a full cap cuts. Default `quietest`.
    #[serde(default)]
    pub steal: Steal,
    /// Fade of a stolen particle, ms (0..=1000). Default 5.
    #[serde(default = "default_steal_fade_ms")]
    pub steal_fade_ms: f64,
    /// The particles (debris, shards).
    pub pool: PoolSettings,
    /// One particle per trigger at the start (the boom); optional.
    #[serde(default)]
    pub body: Option<PoolSettings>,
    /// One particle per trigger, usually delayed (`delay_ms`); optional.
    #[serde(default)]
    pub tail: Option<PoolSettings>,
}

fn default_trigger() -> String {
    "hit".to_owned()
}
fn default_duration() -> Curve {
    Curve::linear([0.0, 1.0], [500.0, 500.0])
}
fn default_attack() -> f64 {
    5.0
}

impl BurstSettings {
    pub(crate) fn cap(&self) -> CapSettings {
        CapSettings {
            max_particles: self.max_particles,
            steal: self.steal,
            steal_fade_ms: self.steal_fade_ms,
        }
    }

    /// Every pool, with its field name.
    pub(crate) fn pools(&self) -> Vec<(&'static str, &PoolSettings)> {
        let mut v = vec![("pool", &self.pool)];
        v.extend(self.body.as_ref().map(|p| ("body", p)));
        v.extend(self.tail.as_ref().map(|p| ("tail", p)));
        v
    }

    pub(crate) fn check(
        &self,
        params: &BTreeMap<String, ParamSpec>,
        at: &FieldPath,
        r: &mut Report<'_>,
    ) {
        if self.trigger.trim().is_empty() {
            r.error(&at.k("trigger"), "trigger name is empty");
        }
        for (field, c, lo, hi) in [
            ("count", &self.count, 0.0, 1000.0),
            ("duration_ms", &self.duration_ms, 0.0, 60_000.0),
        ] {
            match c.validate() {
                Err(e) => r.error(&at.k(field), e.to_string()),
                Ok(()) => {
                    let (a, b) = curve_range(c);
                    if a < lo || b > hi {
                        r.error(&at.k(field), format!("must stay within {lo}..={hi}"));
                    }
                }
            }
        }
        if let Some(c) = &self.loudness_db {
            if let Err(e) = c.validate() {
                r.error(&at.k("loudness_db"), e.to_string());
            }
        }
        if finite(r, &at.k("attack_ms"), self.attack_ms)
            && !(0.0..=10_000.0).contains(&self.attack_ms)
        {
            r.error(&at.k("attack_ms"), "must be within 0..=10000 ms");
        }
        if finite(r, &at.k("gain_db"), self.gain_db) && !(-120.0..=24.0).contains(&self.gain_db) {
            r.error(&at.k("gain_db"), "must be within −120..=24 dB");
        }
        self.cap().validate(at, r);
        for (field, p) in self.pools() {
            p.validate(params, &at.k(field), r);
        }
    }
}
