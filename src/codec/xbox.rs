//! Xbox ADPCM (WAV tag 0x0069). Skeleton: encoder and decoder follow.
use super::decoder::{At, ChannelState};
use super::{EncodeOptions, Encoded};
use crate::clip::LoopPoints;

pub(crate) const BLOCK_BYTES: usize = 36;
pub(crate) const SAMPLES_PER_BLOCK: usize = 64;

pub(crate) fn blocks(frames: usize) -> usize {
    frames.div_ceil(SAMPLES_PER_BLOCK)
}

pub(crate) fn encode(
    _pcm: &[&[i16]],
    _rate: u32,
    _loop_points: Option<LoopPoints>,
    _opts: &EncodeOptions,
) -> Encoded {
    todo!("Xbox encoder")
}

pub(crate) fn decode_sample(_at: &At<'_>, _st: &mut ChannelState, _k: usize) -> Option<i16> {
    None
}
