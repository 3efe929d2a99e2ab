//! GameCube DSP-ADPCM (`.dsp`). Skeleton: encoder and decoder follow.
use super::decoder::{At, ChannelState};
use super::{CodecError, DspChannel, EncodeOptions, Encoded};
use crate::clip::LoopPoints;

pub(crate) fn bytes_per_channel(frames: usize) -> usize {
    frames.div_ceil(14) * 8
}

pub(crate) fn check_pred_scale(ps: u16, field: &str) -> Result<(), CodecError> {
    if ps > 0x7f {
        return Err(CodecError::BadExtra(format!(
            "{field} {ps:#x}: coefficient pair is bits 6..4 and scale bits 3..0 of one byte"
        )));
    }
    Ok(())
}

pub(crate) fn encode(
    _pcm: &[&[i16]],
    _rate: u32,
    _loop_points: Option<LoopPoints>,
    _opts: &EncodeOptions,
) -> Encoded {
    todo!("DSP encoder")
}

pub(crate) fn decode_sample(
    _at: &At<'_>,
    _dsp: &DspChannel,
    _st: &mut ChannelState,
    _k: usize,
) -> Option<i16> {
    None
}
