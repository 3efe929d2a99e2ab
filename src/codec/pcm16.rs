//! 16-bit PCM: interleaved little-endian i16, the reference every other codec is
//! compared with.

use super::decoder::At;
use super::Encoded;
use super::LoopPoints;

pub(crate) fn encode(pcm: &[&[i16]], rate: u32, loop_points: Option<LoopPoints>) -> Encoded {
    let frames = pcm[0].len();
    let mut data = Vec::with_capacity(2 * frames * pcm.len());
    for f in 0..frames {
        for ch in pcm {
            data.extend_from_slice(&ch[f].to_le_bytes());
        }
    }
    Encoded {
        codec: super::Codec::Pcm16,
        channels: pcm.len() as u16,
        rate,
        frames,
        loop_points,
        data,
        extra: Default::default(),
    }
}

pub(crate) fn decode_sample(at: &At<'_>, k: usize) -> Option<i16> {
    let i = 2 * (k * at.channels + at.channel);
    let b = at.data.get(i..i + 2)?;
    Some(i16::from_le_bytes([b[0], b[1]]))
}
