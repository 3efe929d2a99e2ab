//! IMA ADPCM in WAV (format tag 0x0011), and the IMA machinery Xbox ADPCM shares.
//!
//! A block holds, per channel, a 4-byte header (the first sample as i16 — it is
//! output —, the step index, a zero byte) and then 4-byte groups of eight nibbles,
//! channel after channel, low nibble first (Microsoft RIFF multimedia docs;
//! vgmstream `ima_decoder.c`). Blocks here are 512 bytes per channel, 1017 frames.
//!
//! The encoder is a beam search over decoder states `(predictor, step index)`:
//! each sample extends every kept state by the nibbles nearest the target, states
//! that coincide are merged, and the `1 + 4·lookahead` with the least squared error
//! so far survive; the path of the best one is traced back at the end. With
//! `lookahead = 0` it is greedy (the best of all 16 nibbles per sample).

use super::decoder::{At, ChannelState};
use super::{Codec, EncodeOptions, Encoded, Rounding};
use crate::clip::LoopPoints;

/// Bytes per block per channel.
pub(crate) const BLOCK_BYTES: usize = 512;
/// Frames per block: the header sample + 2 per byte after the headers.
pub(crate) const SAMPLES_PER_BLOCK: usize = (BLOCK_BYTES - 4) * 2 + 1;

/// A block layout: IMA WAV's and Xbox's differ only in size.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    /// Bytes per channel per block, header included.
    pub block_bytes: usize,
    /// Frames a block decodes to (Xbox leaves its last nibble as padding).
    pub samples_per_block: usize,
}

pub(crate) const IMA: Layout = Layout {
    block_bytes: BLOCK_BYTES,
    samples_per_block: SAMPLES_PER_BLOCK,
};

pub(crate) fn blocks(frames: usize) -> usize {
    frames.div_ceil(SAMPLES_PER_BLOCK)
}

/// Step sizes by index (the IMA Digital Audio Focus and Technical Working Group's
/// 1992 recommendation, table 2; the same in every IMA decoder).
#[rustfmt::skip]
pub(crate) const STEPS: [i32; 89] = [
    7, 8, 9, 10, 11, 12, 13, 14, 16, 17, 19, 21, 23, 25, 28, 31, 34, 37, 41, 45,
    50, 55, 60, 66, 73, 80, 88, 97, 107, 118, 130, 143, 157, 173, 190, 209, 230,
    253, 279, 307, 337, 371, 408, 449, 494, 544, 598, 658, 724, 796, 876, 963,
    1060, 1166, 1282, 1411, 1552, 1707, 1878, 2066, 2272, 2499, 2749, 3024, 3327,
    3660, 4026, 4428, 4871, 5358, 5894, 6484, 7132, 7845, 8630, 9493, 10442,
    11487, 12635, 13899, 15289, 16818, 18500, 20350, 22385, 24623, 27086, 29794,
    32767,
];

/// Step-index change by nibble magnitude (same recommendation, table 1).
#[rustfmt::skip]
const INDEX_STEP: [i32; 8] = [-1, -1, -1, -1, 2, 4, 6, 8];

/// The difference a nibble of magnitude `m` (0..8) adds at step `step`.
#[inline]
fn diff(step: i32, m: i32, rounding: Rounding) -> i32 {
    match rounding {
        // The reference's shift-and-add: each bit adds its truncated share.
        Rounding::Hardware => {
            let mut d = step >> 3;
            if m & 4 != 0 {
                d += step;
            }
            if m & 2 != 0 {
                d += step >> 1;
            }
            if m & 1 != 0 {
                d += step >> 2;
            }
            d
        }
        // ffmpeg's `adpcm_ima_expand_nibble`: one multiply, one truncation.
        Rounding::Ffmpeg => ((2 * m + 1) * step) >> 3,
    }
}

/// One nibble through the decoder: the new predictor and step index.
#[inline]
pub(crate) fn expand(pred: i32, index: i32, nibble: u8, rounding: Rounding) -> (i32, i32) {
    let m = i32::from(nibble & 7);
    let d = diff(STEPS[index as usize], m, rounding);
    let p = if nibble & 8 != 0 { pred - d } else { pred + d };
    (
        p.clamp(-32768, 32767),
        (index + INDEX_STEP[m as usize]).clamp(0, 88),
    )
}

/// Byte offset and shift of frame `k`'s nibble for `channel` (k ≥ 1 within a block).
#[inline]
fn nibble_at(
    layout: Layout,
    channels: usize,
    channel: usize,
    block: usize,
    k: usize,
) -> (usize, u32) {
    let j = k - 1;
    let off = block * layout.block_bytes * channels
        + 4 * channels
        + ((j / 8) * channels + channel) * 4
        + (j % 8) / 2;
    (off, if j % 2 == 0 { 0 } else { 4 })
}

/// Decode frame `k` of one channel: the block header at a block's first frame,
/// a nibble after it. `None` where the payload ends.
pub(crate) fn decode_in(
    layout: Layout,
    at: &At<'_>,
    st: &mut ChannelState,
    k: usize,
) -> Option<i16> {
    let block = k / layout.samples_per_block;
    let i = k % layout.samples_per_block;
    if i == 0 {
        let h = block * layout.block_bytes * at.channels + 4 * at.channel;
        let b = at.data.get(h..h + 4)?;
        st.s1 = i32::from(i16::from_le_bytes([b[0], b[1]]));
        // An index past the table is corrupt; clamping keeps every read in bounds.
        st.index = i32::from(b[2]).min(88);
    } else {
        let (off, shift) = nibble_at(layout, at.channels, at.channel, block, i);
        let n = (at.data.get(off)? >> shift) & 15;
        (st.s1, st.index) = expand(st.s1, st.index, n, at.rounding);
    }
    Some(st.s1 as i16)
}

pub(crate) fn decode_sample(at: &At<'_>, st: &mut ChannelState, k: usize) -> Option<i16> {
    decode_in(IMA, at, st, k)
}

pub(crate) fn encode(
    pcm: &[&[i16]],
    rate: u32,
    loop_points: Option<LoopPoints>,
    opts: &EncodeOptions,
) -> Encoded {
    encode_in(IMA, Codec::Ima, pcm, rate, loop_points, opts)
}

/// Encode with a layout: each channel searched on its own, then laid out in blocks.
pub(crate) fn encode_in(
    layout: Layout,
    codec: Codec,
    pcm: &[&[i16]],
    rate: u32,
    loop_points: Option<LoopPoints>,
    opts: &EncodeOptions,
) -> Encoded {
    let frames = loop_points.map_or(pcm[0].len(), |lp| lp.end);
    let channels = pcm.len();
    let blocks = frames.div_ceil(layout.samples_per_block);
    let mut data = vec![0u8; blocks * layout.block_bytes * channels];
    for (c, x) in pcm.iter().enumerate() {
        let (nibbles, headers) = search(layout, &x[..frames], opts);
        for (b, &index) in headers.iter().enumerate() {
            let h = b * layout.block_bytes * channels + 4 * c;
            let first = x[b * layout.samples_per_block];
            data[h..h + 2].copy_from_slice(&first.to_le_bytes());
            data[h + 2] = index;
        }
        for (k, &n) in nibbles.iter().enumerate() {
            let (block, i) = (k / layout.samples_per_block, k % layout.samples_per_block);
            if i != 0 {
                let (off, shift) = nibble_at(layout, channels, c, block, i);
                data[off] |= n << shift;
            }
        }
    }
    Encoded {
        codec,
        channels: channels as u16,
        rate,
        frames,
        loop_points,
        data,
        extra: Default::default(),
    }
}

/// A kept decoder state and the squared error of the path that reached it.
#[derive(Clone, Copy, Debug)]
struct Node {
    pred: i32,
    index: i32,
    err: u64,
    /// Where it came from in the previous sample's beam.
    parent: u8,
    nibble: u8,
}

const MAX_BEAM: usize = 64;

/// The beam search over one channel: a nibble per frame (0 at block headers) and
/// each block's header step index.
fn search(layout: Layout, x: &[i16], opts: &EncodeOptions) -> (Vec<u8>, Vec<u8>) {
    let width = (1 + 4 * opts.lookahead).min(MAX_BEAM);
    let n = x.len();
    let spb = layout.samples_per_block;
    // Back-pointers: per frame, per beam slot, (parent, nibble, index after).
    let mut trace: Vec<[u8; 3]> = vec![[0; 3]; n * width];
    let mut beam: Vec<Node> = Vec::with_capacity(width);
    let mut next: Vec<Node> = Vec::with_capacity(width * 16 + 89);
    for (k, &target) in x.iter().enumerate() {
        let t = i32::from(target);
        next.clear();
        if k % spb == 0 {
            // A block header stores the sample exactly and any step index. The
            // first block tries indices across the table; later ones continue each
            // path's own index.
            if k == 0 {
                for index in (0..89).step_by(4) {
                    next.push(Node {
                        pred: t,
                        index,
                        err: 0,
                        parent: 0,
                        nibble: 0,
                    });
                }
            } else {
                for (p, node) in beam.iter().enumerate() {
                    next.push(Node {
                        pred: t,
                        index: node.index,
                        err: node.err,
                        parent: p as u8,
                        nibble: 0,
                    });
                }
            }
        } else {
            for (p, node) in beam.iter().enumerate() {
                let mut push = |nib: u8| {
                    let (pred, index) = expand(node.pred, node.index, nib, opts.rounding);
                    let e = i64::from(t - pred);
                    next.push(Node {
                        pred,
                        index,
                        err: node.err + (e * e) as u64,
                        parent: p as u8,
                        nibble: nib,
                    });
                };
                if width == 1 {
                    // Greedy: the best of all 16.
                    for nib in 0..16 {
                        push(nib);
                    }
                } else {
                    // The nearest magnitude by the step, and its neighbours.
                    let step = STEPS[node.index as usize];
                    let d = t - node.pred;
                    let sign = if d < 0 { 8u8 } else { 0 };
                    let m = ((d.abs() * 4) / step).clamp(0, 7);
                    for mm in (m - 1).max(0)..=(m + 1).min(7) {
                        push(sign | mm as u8);
                    }
                    if m == 0 {
                        push(8 - sign); // the other side's smallest step
                    }
                }
            }
        }
        select(&mut next, width);
        for (s, node) in next.iter().enumerate() {
            trace[k * width + s] = [node.parent, node.nibble, node.index as u8];
        }
        std::mem::swap(&mut beam, &mut next);
    }
    // Trace the best path back.
    let mut nibbles = vec![0u8; n];
    let mut headers = vec![0u8; n.div_ceil(spb)];
    let mut slot = 0usize; // `select` leaves the best first
    for k in (0..n).rev() {
        let [parent, nibble, index] = trace[k * width + slot];
        nibbles[k] = nibble;
        if k % spb == 0 {
            headers[k / spb] = index;
        }
        slot = usize::from(parent);
    }
    (nibbles, headers)
}

/// Keep the `width` best distinct states, best first.
fn select(nodes: &mut Vec<Node>, width: usize) {
    nodes.sort_unstable_by_key(|n| (n.err, n.pred, n.index));
    let mut kept = 0;
    for i in 0..nodes.len() {
        if kept == width {
            break;
        }
        let n = nodes[i];
        if nodes[..kept]
            .iter()
            .any(|m| m.pred == n.pred && m.index == n.index)
        {
            continue;
        }
        nodes[kept] = n;
        kept += 1;
    }
    nodes.truncate(kept);
}
