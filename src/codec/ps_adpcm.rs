//! PS-ADPCM (PlayStation SPU, `.vag`). Skeleton: encoder and decoder follow.
use super::decoder::{At, ChannelState};
use super::{EncodeOptions, Encoded};
use crate::clip::LoopPoints;

pub(crate) const FRAME_SAMPLES: usize = 28;

pub(crate) fn frames_in_payload(frames: usize, looped: bool) -> usize {
    frames.div_ceil(FRAME_SAMPLES) + usize::from(!looped)
}

pub(crate) fn encode(
    _f32: &[&[f32]],
    _pcm: &[&[i16]],
    _rate: u32,
    _loop_points: Option<LoopPoints>,
    _opts: &EncodeOptions,
) -> Encoded {
    todo!("PS-ADPCM encoder")
}

pub(crate) fn decode_sample(_at: &At<'_>, _st: &mut ChannelState, _k: usize) -> Option<i16> {
    None
}
