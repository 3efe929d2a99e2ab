//! What a behaviour file's `[flow]` table says, and its validation.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::behavior::crossfader::CrossfaderSettings;
use crate::behavior::particles::{
    default_max_particles, default_steal_fade_ms, finite, CapSettings, PoolSettings, Rate, Steal,
};
use crate::diagnostic::{FieldPath, Report};
use crate::param::ParamSpec;

/// Settings of a flow behaviour (`[flow]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct FlowSettings {
    /// Arrivals per second: a number, or `{ parameter, curve }` (0..=10000).
    pub rate: Rate,
    /// Chance (0..=1) that an arrival brings a cluster. Default 0.
    #[serde(default)]
    pub cluster_probability: f64,
    /// Extra particles in a cluster `[min, max]`. Default `[1, 3]`.
    #[serde(
        default = "default_cluster_size",
        deserialize_with = "crate::param::exact::array"
    )]
    pub cluster_size: [u32; 2],
    /// A cluster's particles follow within this many ms (> 0). Default 100.
    #[serde(default = "default_cluster_spread")]
    pub cluster_spread_ms: f64,
    /// Output gain of the particles in dB, −120..=24. Default 0.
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
    /// The particles.
    pub pool: PoolSettings,
    /// Loops underneath: a crossfader, with all of its settings.
    #[serde(default)]
    pub bed: Option<CrossfaderSettings>,
}

fn default_cluster_size() -> [u32; 2] {
    [1, 3]
}
fn default_cluster_spread() -> f64 {
    100.0
}

impl FlowSettings {
    pub(crate) fn cap(&self) -> CapSettings {
        CapSettings {
            max_particles: self.max_particles,
            steal: self.steal,
            steal_fade_ms: self.steal_fade_ms,
        }
    }

    pub(crate) fn check(
        &self,
        params: &BTreeMap<String, ParamSpec>,
        at: &FieldPath,
        r: &mut Report<'_>,
    ) {
        self.rate.validate(params, &at.k("rate"), r);
        if finite(r, &at.k("cluster_probability"), self.cluster_probability)
            && !(0.0..=1.0).contains(&self.cluster_probability)
        {
            r.error(&at.k("cluster_probability"), "must be within 0..=1");
        }
        let [a, b] = self.cluster_size;
        if a > b || b > 64 {
            r.error(&at.k("cluster_size"), "must satisfy min ≤ max ≤ 64");
        }
        if finite(r, &at.k("cluster_spread_ms"), self.cluster_spread_ms)
            && !(self.cluster_spread_ms > 0.0 && self.cluster_spread_ms <= 10_000.0)
        {
            r.error(&at.k("cluster_spread_ms"), "must be within (0, 10000] ms");
        }
        if finite(r, &at.k("gain_db"), self.gain_db) && !(-120.0..=24.0).contains(&self.gain_db) {
            r.error(&at.k("gain_db"), "must be within −120..=24 dB");
        }
        self.cap().validate(at, r);
        self.pool.validate(params, &at.k("pool"), r);
        if let Some(bed) = &self.bed {
            bed.check(params, &at.k("bed"), r);
        }
    }
}
