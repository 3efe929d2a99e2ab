//! Attenuation by distance: the OpenAL 1.1 models, exactly as the specification
//! writes them (OpenAL 1.1 Specification and Reference, §3.4 "Attenuation By
//! Distance": 3.4.1 inverse, 3.4.2 linear, 3.4.3 exponential, each with its
//! clamped form), with the result clamped to `0..=1` as OpenAL clamps to the
//! default `AL_MIN_GAIN`/`AL_MAX_GAIN`.

use serde::{Deserialize, Serialize};

/// Which distance model (OpenAL's `alDistanceModel`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "kebab-case")]
pub enum DistanceModel {
    /// `ref / (ref + rolloff·(d − ref))`.
    Inverse,
    /// Inverse with `d` clamped to `ref..=max` first (OpenAL's default model).
    #[default]
    InverseClamped,
    /// `1 − rolloff·(d − ref)/(max − ref)`, `d` limited to `max`.
    Linear,
    /// Linear with `d` clamped to `ref..=max` first.
    LinearClamped,
    /// `(d/ref)^(−rolloff)`.
    Exponent,
    /// Exponent with `d` clamped to `ref..=max` first.
    ExponentClamped,
}

/// The scene's `[effects.distance]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct DistanceSettings {
    /// The model.
    pub model: DistanceModel,
    /// Reference distance, metres (> 0): where the gain is 1.
    pub reference_m: f64,
    /// Maximum distance, metres (> reference): beyond it an emitter goes virtual
    /// (and the clamped and linear models stop attenuating further).
    pub max_m: f64,
    /// Rolloff factor (≥ 0; 0: no attenuation).
    pub rolloff: f64,
}

impl Default for DistanceSettings {
    fn default() -> Self {
        Self {
            model: DistanceModel::InverseClamped,
            reference_m: 1.0,
            max_m: 500.0,
            rolloff: 1.0,
        }
    }
}

/// Largest distance a scene may name, metres.
pub const MAX_DISTANCE_M: f64 = 1.0e6;

impl DistanceSettings {
    /// What is wrong with the settings, as `(field, message)`.
    pub(crate) fn problems(&self) -> Vec<(&'static str, String)> {
        let mut p = Vec::new();
        if !(self.reference_m.is_finite() && self.reference_m > 0.0) {
            p.push((
                "reference_m",
                format!("{} must be a finite number > 0", self.reference_m),
            ));
        }
        if !(self.max_m.is_finite() && self.max_m <= MAX_DISTANCE_M) {
            p.push((
                "max_m",
                format!("{} must be finite and ≤ {MAX_DISTANCE_M}", self.max_m),
            ));
        } else if self.reference_m.is_finite() && self.max_m <= self.reference_m {
            p.push((
                "max_m",
                format!(
                    "{} must be greater than reference_m ({})",
                    self.max_m, self.reference_m
                ),
            ));
        }
        if !(self.rolloff.is_finite() && (0.0..=100.0).contains(&self.rolloff)) {
            p.push(("rolloff", format!("{} must be in 0..=100", self.rolloff)));
        }
        p
    }

    /// The gain at distance `d` metres, `0..=1`.
    pub fn gain(&self, d: f64) -> f64 {
        let (r, m, k) = (self.reference_m, self.max_m, self.rolloff);
        let clamped = |d: f64| d.clamp(r, m);
        let g = match self.model {
            DistanceModel::Inverse => r / (r + k * (d - r)),
            DistanceModel::InverseClamped => r / (r + k * (clamped(d) - r)),
            DistanceModel::Linear => 1.0 - k * (d.min(m) - r) / (m - r),
            DistanceModel::LinearClamped => 1.0 - k * (clamped(d) - r) / (m - r),
            DistanceModel::Exponent => (d.max(f64::MIN_POSITIVE) / r).powf(-k),
            DistanceModel::ExponentClamped => (clamped(d) / r).powf(-k),
        };
        // A negative denominator (inverse, rolloff > 1 near the source) gives a
        // negative or huge value: OpenAL's gain clamp keeps it in range.
        if g.is_nan() {
            1.0
        } else {
            g.clamp(0.0, 1.0)
        }
    }
}
