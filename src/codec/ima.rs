//! IMA ADPCM in WAV (format tag 0x0011). Skeleton: encoder and decoder follow.
use super::decoder::{At, ChannelState};
use super::{EncodeOptions, Encoded};
use crate::clip::LoopPoints;

pub(crate) const BLOCK_BYTES: usize = 512;
pub(crate) const SAMPLES_PER_BLOCK: usize = 1017;

pub(crate) fn blocks(frames: usize) -> usize {
    frames.div_ceil(SAMPLES_PER_BLOCK)
}

pub(crate) fn encode(
    _pcm: &[&[i16]],
    _rate: u32,
    _loop_points: Option<LoopPoints>,
    _opts: &EncodeOptions,
) -> Encoded {
    todo!("IMA encoder")
}

pub(crate) fn decode_sample(_at: &At<'_>, _st: &mut ChannelState, _k: usize) -> Option<i16> {
    None
}
