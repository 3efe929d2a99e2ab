//! Xbox ADPCM (WAV tag 0x0069): IMA's block layout in fixed 36-byte blocks per
//! channel, 64 frames each — the header sample and 63 nibbles; the 64th nibble is
//! padding (vgmstream `decode_xbox_ima`; the Xbox SDK's
//! `INIT_XBOX_ADPCM_WAVEFORMAT`). Encoding and decoding are IMA's (`ima.rs`).

use super::decoder::{At, ChannelState};
use super::ima::{self, Layout};
use super::LoopPoints;
use super::{Codec, EncodeOptions, Encoded};

/// Bytes per block per channel.
pub(crate) const BLOCK_BYTES: usize = 36;
/// Frames per block.
pub(crate) const SAMPLES_PER_BLOCK: usize = 64;

const XBOX: Layout = Layout {
    block_bytes: BLOCK_BYTES,
    samples_per_block: SAMPLES_PER_BLOCK,
};

pub(crate) fn blocks(frames: usize) -> usize {
    frames.div_ceil(SAMPLES_PER_BLOCK)
}

pub(crate) fn encode(
    pcm: &[&[i16]],
    rate: u32,
    loop_points: Option<LoopPoints>,
    opts: &EncodeOptions,
) -> Encoded {
    ima::encode_in(XBOX, Codec::XboxAdpcm, pcm, rate, loop_points, opts)
}

pub(crate) fn decode_sample(at: &At<'_>, st: &mut ChannelState, k: usize) -> Option<i16> {
    ima::decode_in(XBOX, at, st, k)
}
