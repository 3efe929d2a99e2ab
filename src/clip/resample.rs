//! Load-time sample-rate conversion. (Stub: being written.)

use super::Clip;

/// Convert `clip` to `target_rate` Hz.
pub fn resample(clip: &Clip, _target_rate: f64) -> Clip {
    clip.clone()
}
