//! Parameters (named game-state inputs), curves that map them to gains, pitches and
//! cutoffs, and offline automation.

mod automation;
mod curve;
mod smoother;

pub use automation::{Automation, AutomationError};
pub use curve::{Curve, CurveError, Shape};
pub use smoother::Smoother;

use serde::{Deserialize, Serialize};

/// A named game-state input as a behaviour declares it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
}

impl ParamSpec {
    /// Clamp a finite value into range.
    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.min, self.max)
    }
}
