//! A layer as compiled: its clip laid out for playback and where it sits.

use std::sync::Arc;

use crate::clip::PlaybackClip;

/// A layer resolved at compile time.
#[derive(Debug, Clone)]
pub(crate) struct LayerProgram {
    pub(crate) clip: Arc<PlaybackClip>,
    pub(crate) key: f64,
    pub(crate) set: usize,
    pub(crate) gain: f32,
    pub(crate) pan: f32,
    pub(crate) rate_limits: [f64; 2],
    /// Clip rate / output rate: the rate that plays the clip at its own pitch.
    pub(crate) rate_scale: f64,
    /// Loop length in frames.
    pub(crate) loop_frames: f64,
    /// Alignment offset in frames of this layer's loop.
    pub(crate) offset: f64,
    pub(crate) filtered: bool,
    pub(crate) free_running: bool,
}
