//! Parameters (named game-state inputs), curves that map them to gains, pitches and
//! cutoffs, and offline automation.

mod automation;
mod curve;
pub(crate) mod exact;
mod smoother;

pub use automation::{Automation, AutomationError};
pub use curve::{Curve, CurveError, Shape, MAX_CURVE_MAGNITUDE, MIN_CURVE_MAGNITUDE};
pub use smoother::Smoother;

use serde::{Deserialize, Serialize};

/// A named game-state input as a behaviour declares it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ParamSpec {
    /// Lowest value (in the parameter's own unit, e.g. rpm). Values below are clamped.
    pub min: f64,
    /// Highest value; `max > min`. Values above are clamped.
    pub max: f64,
    /// Value before the game sets one; within `min..=max`.
    pub default: f64,
    /// Smoothing time constant in milliseconds (≥ 0): a step in the value is followed
    /// exponentially with this time constant, so changes never click or zipper.
    #[serde(default = "default_smoothing_ms")]
    pub smoothing_ms: f64,
    /// For a *switch* parameter (e.g. `surface`): the names of its values, value `i`
    /// naming the number `i` (so `min = 0`, `max = values.len() − 1`). Switches are
    /// never smoothed, and the CLI accepts the names (`--param surface=gravel`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub values: Vec<String>,
}

fn default_smoothing_ms() -> f64 {
    50.0
}

/// Why a parameter value was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamError {
    /// NaN or infinite values are never accepted.
    #[error("parameter {name}: value {value} is not a finite number")]
    NotFinite {
        /// The parameter (shared, so that refusing a value never allocates).
        name: std::sync::Arc<str>,
        /// The value offered.
        value: f64,
    },
    /// No parameter of that name in this behaviour.
    #[error("no parameter named {name:?} (this behaviour has: {known})")]
    Unknown {
        /// The name asked for.
        name: String,
        /// The names that exist, comma-separated.
        known: String,
    },
    /// No trigger of that name in this behaviour.
    #[error("no trigger named {name:?} (this behaviour has: {known})")]
    UnknownTrigger {
        /// The name asked for.
        name: String,
        /// The triggers that exist, comma-separated.
        known: String,
    },
    /// A switch parameter was given a value it does not name.
    #[error("parameter {name}: no value {value:?} (values: {known})")]
    UnknownValue {
        /// The switch parameter.
        name: String,
        /// The value asked for.
        value: String,
        /// Its values, comma-separated.
        known: String,
    },
    /// Automation text that does not parse.
    #[error("{0}")]
    Automation(String),
}

impl ParamSpec {
    /// Whether this is a switch (it names its values).
    pub fn is_switch(&self) -> bool {
        !self.values.is_empty()
    }

    /// The number a switch value's name stands for.
    pub fn value_of(&self, name: &str) -> Option<f64> {
        self.values.iter().position(|v| v == name).map(|i| i as f64)
    }

    /// Clamp a finite value into range.
    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.min, self.max)
    }
}
