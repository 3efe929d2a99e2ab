//! Occlusion: what stands between an emitter and the listener, as a gain and a
//! low-pass, both set by the game at run time (`Engine::set_occlusion`). The
//! low-pass is the crate's two-pole state-variable filter at Butterworth
//! resonance (Q = 1/√2, −3 dB at the cutoff), which may move every period without
//! clicks.

use serde::{Deserialize, Serialize};

use crate::dsp::filter::LowPass;
use crate::FilterKind;

/// Highest cutoff, Hz: at or above it (or above 0.45 × the sample rate) the
/// filter is open and skipped.
pub const OPEN_HZ: f64 = 20_000.0;

/// An emitter's occlusion: `occlusion = { gain_db = -12.0, cutoff_hz = 1500.0 }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct Occlusion {
    /// Gain through the obstacle, dB (−120..=0).
    pub gain_db: f64,
    /// Low-pass cutoff, Hz (20..=20 000; 20 000 is open).
    pub cutoff_hz: f64,
}

impl Default for Occlusion {
    /// Nothing in the way.
    fn default() -> Self {
        Self {
            gain_db: 0.0,
            cutoff_hz: OPEN_HZ,
        }
    }
}

impl Occlusion {
    pub(crate) fn problems(&self) -> Vec<(&'static str, String)> {
        let mut p = Vec::new();
        if !(self.gain_db.is_finite() && (-120.0..=0.0).contains(&self.gain_db)) {
            p.push(("gain_db", format!("{} must be in -120..=0", self.gain_db)));
        }
        if !(self.cutoff_hz.is_finite() && (20.0..=OPEN_HZ).contains(&self.cutoff_hz)) {
            p.push((
                "cutoff_hz",
                format!("{} must be in 20..=20000", self.cutoff_hz),
            ));
        }
        p
    }

    /// The linear gain.
    pub fn gain(&self) -> f64 {
        10f64.powf(self.gain_db / 20.0)
    }
}

/// One emitter's occlusion filter (a channel each).
#[derive(Debug, Clone)]
pub(crate) struct OcclusionFilter {
    filters: [LowPass; 2],
    cutoff: f64,
    rate: f64,
}

impl OcclusionFilter {
    pub(crate) fn new(rate: f64) -> Self {
        Self {
            filters: [LowPass::new(FilterKind::Biquad, std::f32::consts::FRAC_1_SQRT_2); 2],
            cutoff: f64::INFINITY,
            rate,
        }
    }

    fn open(&self, hz: f64) -> bool {
        hz >= OPEN_HZ.min(0.45 * self.rate)
    }

    /// Move the cutoff (at a period boundary); an open filter is bypassed and
    /// forgets its state (so closing it again starts from silence, not a stale tail).
    pub(crate) fn set_cutoff(&mut self, hz: f64) {
        if hz == self.cutoff {
            return;
        }
        if self.open(hz) {
            for f in &mut self.filters {
                f.reset();
            }
        } else {
            for f in &mut self.filters {
                f.set_cutoff(hz as f32, self.rate as f32);
            }
        }
        self.cutoff = hz;
    }

    pub(crate) fn process(&mut self, ch: usize, buf: &mut [f32]) {
        if !self.open(self.cutoff) {
            self.filters[ch].process(buf);
        }
    }
}
