//! Air absorption: per band, an exponential fall with distance, `gain = e^(−c·d)`
//! with `c` per metre per band — Steam Audio's model and default coefficients
//! (`AirAbsorptionModel::kDefaultCoefficients` in Steam Audio's core,
//! `{0.0002, 0.0017, 0.0182}` for its bands below 800 Hz, 800 Hz–8 kHz, above
//! 8 kHz). Applied as the cheap three-band split of `bands.rs`: two
//! one-pole filters and three multiplies per sample.

use serde::{Deserialize, Serialize};

use super::bands::Split;

/// The scene's `[effects.air]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct AirSettings {
    /// Absorption per metre in the low, mid and high bands (each 0..=1, nepers
    /// per metre of amplitude).
    pub coefficients: [f64; 3],
}

impl Default for AirSettings {
    fn default() -> Self {
        Self {
            coefficients: [0.0002, 0.0017, 0.0182],
        }
    }
}

impl AirSettings {
    pub(crate) fn problems(&self) -> Vec<(&'static str, String)> {
        if self
            .coefficients
            .iter()
            .all(|c| c.is_finite() && (0.0..=1.0).contains(c))
        {
            Vec::new()
        } else {
            vec![(
                "coefficients",
                format!("{:?}: each must be in 0..=1 per metre", self.coefficients),
            )]
        }
    }

    /// Band gains at distance `d` metres.
    pub fn gains(&self, d: f64) -> [f32; 3] {
        std::array::from_fn(|b| (-self.coefficients[b] * d.max(0.0)).exp() as f32)
    }
}

/// One emitter's air absorption: a split per channel, band gains ramped linearly
/// over each control period (distance moves every period; a step would zipper).
#[derive(Debug, Clone)]
pub(crate) struct Air {
    splits: [Split; 2],
    gains: [f32; 3],
}

impl Air {
    pub(crate) fn new(rate: f64) -> Self {
        Self {
            splits: [Split::new(rate); 2],
            gains: [1.0; 3],
        }
    }

    pub(crate) fn reset(&mut self, to: [f32; 3]) {
        for s in &mut self.splits {
            s.reset();
        }
        self.gains = to;
    }

    /// Filter `buf` (one channel, `ch`) moving the band gains to `to` over it.
    /// Call once per channel with the same `to`; the last channel commits it.
    pub(crate) fn process(&mut self, ch: usize, buf: &mut [f32], to: [f32; 3], last: bool) {
        let n = buf.len() as f32;
        let step: [f32; 3] = std::array::from_fn(|b| (to[b] - self.gains[b]) / n);
        let mut g = self.gains;
        let s = &mut self.splits[ch];
        for x in buf.iter_mut() {
            for b in 0..3 {
                g[b] += step[b];
            }
            *x = s.tick(*x, g);
        }
        s.flush();
        if last {
            self.gains = to;
        }
    }
}
