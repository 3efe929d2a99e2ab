//! What a behaviour file's `[cycle]` table says, and its validation.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::behavior::particles::{
    default_max_particles, default_steal_fade_ms, finite, CapSettings, PoolSettings, Rate, Steal,
};
use crate::behavior::validate::check_param;
use crate::diagnostic::{FieldPath, Report};
use crate::param::ParamSpec;

/// One clip set (`[[cycle.set]]`): what plays for one value of the switch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct CycleSet {
    /// The switch value this set plays for (a name from the switch parameter's
    /// `values`); required with a `switch`, not allowed without.
    #[serde(default)]
    pub value: Option<String>,
    /// Pools taken in turn, event by event (left, right, left …). At least one.
    #[serde(default)]
    pub side: Vec<PoolSettings>,
}

/// Settings of a cycle behaviour (`[cycle]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct CycleSettings {
    /// Events per second: a number or `{ parameter, curve }`; none for triggered
    /// events only.
    #[serde(default)]
    pub rate: Option<Rate>,
    /// Name of the trigger that fires one event. Default `"step"`.
    #[serde(default = "default_step")]
    pub step: String,
    /// Name of a held trigger gating the rate (a gun's trigger); optional.
    #[serde(default)]
    pub hold: Option<String>,
    /// A switch parameter (one with `values`) choosing the set; optional.
    #[serde(default)]
    pub switch: Option<String>,
    /// Every n-th event is accented (0: none). Default 0.
    #[serde(default)]
    pub accent_every: u32,
    /// dB added to accented events, −60..=24. Default 3.
    #[serde(default = "default_accent")]
    pub accent_gain_db: f64,
    /// Output gain in dB, −120..=24. Default 0.
    #[serde(default)]
    pub gain_db: f64,
    /// Concurrent particles at most, 1..=1024. Default 32.
    #[serde(default = "default_max_particles")]
    pub max_particles: usize,
    /// Which particle a full cap cuts. Default `oldest`.
    #[serde(default = "oldest")]
    pub steal: Steal,
    /// Fade of a stolen particle, ms (0..=1000). Default 5.
    #[serde(default = "default_steal_fade_ms")]
    pub steal_fade_ms: f64,
    /// The clip sets; one per switch value, or a single one without a switch.
    #[serde(default)]
    pub set: Vec<CycleSet>,
    /// Played when the cycle starts (press, or the rate rising above 0).
    #[serde(default)]
    pub start: Option<PoolSettings>,
    /// Played once when it stops (release, or the rate falling to 0): the tail.
    #[serde(default)]
    pub stop: Option<PoolSettings>,
}

fn default_step() -> String {
    "step".to_owned()
}
fn default_accent() -> f64 {
    3.0
}
fn oldest() -> Steal {
    Steal::Oldest
}

impl CycleSettings {
    pub(crate) fn cap(&self) -> CapSettings {
        CapSettings {
            max_particles: self.max_particles,
            steal: self.steal,
            steal_fade_ms: self.steal_fade_ms,
        }
    }

    /// Every pool, with its field path.
    pub(crate) fn pools(&self, at: &FieldPath) -> Vec<(FieldPath, &PoolSettings)> {
        let mut v = Vec::new();
        for (i, s) in self.set.iter().enumerate() {
            for (j, p) in s.side.iter().enumerate() {
                v.push((at.k("set").i(i).k("side").i(j), p));
            }
        }
        v.extend(self.start.as_ref().map(|p| (at.k("start"), p)));
        v.extend(self.stop.as_ref().map(|p| (at.k("stop"), p)));
        v
    }

    pub(crate) fn check(
        &self,
        params: &BTreeMap<String, ParamSpec>,
        at: &FieldPath,
        r: &mut Report<'_>,
    ) {
        if let Some(rate) = &self.rate {
            rate.validate(params, &at.k("rate"), r);
        }
        if self.step.trim().is_empty() {
            r.error(&at.k("step"), "trigger name is empty");
        }
        if let Some(h) = &self.hold {
            if h.trim().is_empty() || *h == self.step {
                r.error(
                    &at.k("hold"),
                    "needs a name of its own, not the step trigger's",
                );
            }
            if self.rate.is_none() {
                r.error(&at.k("hold"), "a hold trigger gates the rate: give a rate");
            }
        }
        if finite(r, &at.k("accent_gain_db"), self.accent_gain_db)
            && !(-60.0..=24.0).contains(&self.accent_gain_db)
        {
            r.error(&at.k("accent_gain_db"), "must be within −60..=24 dB");
        }
        if finite(r, &at.k("gain_db"), self.gain_db) && !(-120.0..=24.0).contains(&self.gain_db) {
            r.error(&at.k("gain_db"), "must be within −120..=24 dB");
        }
        self.cap().validate(at, r);
        if self.set.is_empty() {
            r.error(&at.k("set"), "a cycle needs at least one [[cycle.set]]");
        }
        let values: Option<&Vec<String>> = match &self.switch {
            Some(sw) if check_param(params, sw, &at.k("switch"), r) => {
                let v = &params[sw].values;
                if v.is_empty() {
                    r.error(
                        &at.k("switch"),
                        format!("parameter {sw:?} is not a switch: give it `values = [...]`"),
                    );
                    None
                } else {
                    Some(v)
                }
            }
            _ => None,
        };
        for (i, s) in self.set.iter().enumerate() {
            let sa = at.k("set").i(i);
            if s.side.is_empty() {
                r.error(
                    &sa.k("side"),
                    "a set needs at least one [[cycle.set.side]] pool",
                );
            }
            match (&self.switch, &s.value, values) {
                (Some(_), None, _) => r.error(&sa, "with a switch every set needs a value"),
                (None, Some(_), _) => r.error(&sa.k("value"), "value given but there is no switch"),
                (Some(sw), Some(v), Some(values)) if !values.contains(v) => r.error(
                    &sa.k("value"),
                    format!(
                        "switch {sw:?} has no value {v:?} (values: {})",
                        values.join(", ")
                    ),
                ),
                _ => {}
            }
            if let Some(v) = &s.value {
                if self.set[..i].iter().any(|o| o.value.as_ref() == Some(v)) {
                    r.error(&sa.k("value"), format!("two sets for value {v:?}"));
                }
            }
        }
        if let (Some(sw), Some(values)) = (&self.switch, values) {
            for v in values {
                if !self.set.iter().any(|s| s.value.as_ref() == Some(v)) {
                    r.error(
                        &at.k("switch"),
                        format!("switch {sw:?} value {v:?} has no [[cycle.set]]"),
                    );
                }
            }
        }
        if self.switch.is_none() && self.set.len() > 1 {
            r.error(
                &at.k("set"),
                "several sets need a switch to choose between them",
            );
        }
        for (pa, p) in self.pools(at) {
            p.validate(params, &pa, r);
        }
    }
}
