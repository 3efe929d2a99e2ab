//! Doppler: the OpenAL 1.1 formula (OpenAL 1.1 Specification, §3.5.2 "Velocity
//! Dependent Doppler Effect"), applied as a pitch change of the emitter's output.
//!
//! With `SL` the vector from source to listener, the velocities are projected on
//! it, `vls = SL·v_listener/|SL|`, `vss = SL·v_source/|SL|`, clamped to at most
//! `SS/DF`, and `f' = f·(SS − DF·vls)/(SS − DF·vss)` (`SS` the speed of sound,
//! `DF` the Doppler factor). The clamp alone lets the denominator reach 0 (a
//! source at the speed of sound), so the ratio is also kept in
//! [`MIN_RATIO`]`..=`[`MAX_RATIO`].
//!
//! The pitch change without clicks: the emitter's instance writes into a small ring
//! and a cubic (Catmull-Rom) reader pulls from it at the ratio, which moves towards
//! its target by a one-pole step per sample (time constant [`SMOOTHING_S`]), so a
//! new velocity bends the pitch rather than stepping it.

use serde::{Deserialize, Serialize};

use crate::render::Instance;

use super::space::Vec3;

/// Lowest pitch ratio.
pub const MIN_RATIO: f64 = 0.25;
/// Highest pitch ratio.
pub const MAX_RATIO: f64 = 4.0;
/// Time constant of the ratio's smoothing, seconds.
pub const SMOOTHING_S: f64 = 0.01;

/// The scene's `[effects.doppler]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct DopplerSettings {
    /// Speed of sound, m/s (OpenAL's default 343.3).
    pub speed_of_sound: f64,
    /// Doppler factor (0: no shift, 1: physical; up to 10).
    pub factor: f64,
}

impl Default for DopplerSettings {
    fn default() -> Self {
        Self {
            speed_of_sound: 343.3,
            factor: 1.0,
        }
    }
}

impl DopplerSettings {
    pub(crate) fn problems(&self) -> Vec<(&'static str, String)> {
        let mut p = Vec::new();
        if !(self.speed_of_sound.is_finite() && (1.0..=10_000.0).contains(&self.speed_of_sound)) {
            p.push((
                "speed_of_sound",
                format!("{} must be in 1..=10000 m/s", self.speed_of_sound),
            ));
        }
        if !(self.factor.is_finite() && (0.0..=10.0).contains(&self.factor)) {
            p.push(("factor", format!("{} must be in 0..=10", self.factor)));
        }
        p
    }

    /// The pitch ratio `f'/f` for a source and listener at these positions and
    /// velocities (the formula above), within `MIN_RATIO..=MAX_RATIO`.
    pub fn ratio(&self, source: Vec3, source_v: Vec3, listener: Vec3, listener_v: Vec3) -> f64 {
        let sl = listener - source;
        let mag = sl.length();
        if mag == 0.0 || self.factor == 0.0 {
            return 1.0;
        }
        let (ss, df) = (self.speed_of_sound, self.factor);
        let vls = (sl.dot(listener_v) / mag).min(ss / df);
        let vss = (sl.dot(source_v) / mag).min(ss / df);
        let r = (ss - df * vls) / (ss - df * vss);
        if r.is_nan() {
            MAX_RATIO
        } else {
            r.clamp(MIN_RATIO, MAX_RATIO)
        }
    }
}

/// Frames the ring holds (a power of two). The reader never lags the writer by
/// more than a pull plus the interpolator's reach.
const RING: usize = 256;
/// Frames pulled from the instance at a time.
const PULL: usize = 32;

/// One emitter's variable-rate reader.
#[derive(Debug, Clone)]
pub(crate) struct Doppler {
    /// Planar: channel `c` at `ring[c * RING ..]`.
    ring: Vec<f32>,
    /// Scratch for one pull, interleaved stereo.
    pull: Vec<f32>,
    /// Frames written into the ring so far.
    written: u64,
    /// Read position in frames since the ring was reset.
    read: f64,
    ratio: f64,
    target: f64,
    k: f64,
}

impl Doppler {
    pub(crate) fn new(rate: f64) -> Self {
        Self {
            ring: vec![0.0; 2 * RING],
            pull: vec![0.0; 2 * PULL],
            written: 0,
            read: 1.0,
            ratio: 1.0,
            target: 1.0,
            k: 1.0 - (-1.0 / (SMOOTHING_S * rate)).exp(),
        }
    }

    /// Forget the ring (after the instance skipped while virtual) and stand at `ratio`.
    pub(crate) fn reset(&mut self, ratio: f64) {
        self.ring.fill(0.0);
        self.written = 0;
        // One frame behind the writer: the interpolator reads one frame back.
        self.read = 1.0;
        self.ratio = ratio;
        self.target = ratio;
    }

    pub(crate) fn set_target(&mut self, ratio: f64) {
        self.target = ratio;
    }

    fn fill(&mut self, inst: &mut Instance, channels: usize) {
        inst.process(&mut self.pull);
        let w = (self.written as usize) & (RING - 1);
        for (i, f) in self.pull.chunks_exact(2).enumerate() {
            let at = (w + i) & (RING - 1);
            if channels == 1 {
                self.ring[at] = 0.5 * (f[0] + f[1]);
            } else {
                self.ring[at] = f[0];
                self.ring[RING + at] = f[1];
            }
        }
        self.written += PULL as u64;
    }

    /// Render `out[c][..n]` for `channels` (1: the instance's stereo mixed to
    /// mono) at the moving ratio. Real-time safe.
    pub(crate) fn render(
        &mut self,
        inst: &mut Instance,
        channels: usize,
        out: &mut [Vec<f32>; 2],
        n: usize,
    ) {
        for j in 0..n {
            self.ratio += (self.target - self.ratio) * self.k;
            let i = self.read.floor();
            let t = (self.read - i) as f32;
            let i = i as u64;
            while self.written < i + 3 {
                self.fill(inst, channels);
            }
            for (c, o) in out.iter_mut().enumerate().take(channels) {
                let base = c * RING;
                let at = |k: u64| self_ring(&self.ring, base, k);
                let (y0, y1, y2, y3) = (at(i - 1), at(i), at(i + 1), at(i + 2));
                // Catmull-Rom: passes through y1 at t = 0 and y2 at t = 1.
                let a = -0.5 * y0 + 1.5 * y1 - 1.5 * y2 + 0.5 * y3;
                let b = y0 - 2.5 * y1 + 2.0 * y2 - 0.5 * y3;
                let c1 = 0.5 * (y2 - y0);
                o[j] = ((a * t + b) * t + c1) * t + y1;
            }
            self.read += self.ratio;
        }
    }
}

#[inline]
fn self_ring(ring: &[f32], base: usize, k: u64) -> f32 {
    ring[base + (k as usize & (RING - 1))]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approaching_raises_and_receding_lowers_by_the_formula() {
        let d = DopplerSettings::default();
        let src = Vec3::new(-100.0, 0.0, 0.0);
        let toward = d.ratio(src, Vec3::new(30.0, 0.0, 0.0), Vec3::ZERO, Vec3::ZERO);
        assert!((toward - 343.3 / (343.3 - 30.0)).abs() < 1e-12);
        let away = d.ratio(src, Vec3::new(-30.0, 0.0, 0.0), Vec3::ZERO, Vec3::ZERO);
        assert!((away - 343.3 / 373.3).abs() < 1e-12);
        // The listener moving towards the source: SL points away from the
        // source, so vls < 0 and the pitch rises.
        let l = d.ratio(src, Vec3::ZERO, Vec3::ZERO, Vec3::new(-20.0, 0.0, 0.0));
        assert!((l - (343.3 + 20.0) / 343.3).abs() < 1e-12);
        // At the speed of sound the ratio is bounded, not infinite.
        let sonic = d.ratio(src, Vec3::new(400.0, 0.0, 0.0), Vec3::ZERO, Vec3::ZERO);
        assert_eq!(sonic, MAX_RATIO);
    }
}
