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
use super::LoopPoints;
use super::{Codec, EncodeOptions, Encoded, Rounding};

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
    (off, if j.is_multiple_of(2) { 0 } else { 4 })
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

/// Nibbles worth trying from `(pred, index)` toward `t`, on the side of the
/// difference: the magnitude nearest by the step and its neighbours, and the
/// magnitudes that raise the step (the smallest step of the other side too when
/// the difference is below a step). Trying all 16 finds nothing better on the
/// demo clips; dropping the step-raising ones loses up to 15 dB on engine loops.
#[inline]
fn candidates(pred: i32, index: i32, t: i32) -> ([u8; 8], usize) {
    let step = STEPS[index as usize];
    let d = t - pred;
    let sign = if d < 0 { 8u8 } else { 0 };
    let m = ((d.abs() * 4) / step).min(7);
    let mut out = [0u8; 8];
    let mut n = 0;
    let lo = (m - 1).max(0);
    for mm in lo..=7 {
        // The three nearest, and above them the magnitudes that raise the step
        // (4..7 add 2..8 to the index): the paths that get ready for a louder part.
        if mm <= m + 1 || mm >= 4 {
            out[n] = sign | mm as u8;
            n += 1;
        }
    }
    if m == 0 {
        out[n] = 8 - sign;
        n += 1;
    }
    (out, n)
}

/// The search over one channel: a trellis over step-index states. Each sample,
/// every kept state (one per step index, the best path reaching it) extends by its
/// candidate nibbles; per new index the least-error path survives, and only the
/// indices within `lookahead` of the best one are kept (greedy at 0). A block
/// header resets the predictor exactly and may name any step index, so each block
/// starts from every index around the last block's best and is decided at its end.
/// Returns a nibble per frame (0 at block headers) and each block's header index.
fn search(layout: Layout, x: &[i16], opts: &EncodeOptions) -> (Vec<u8>, Vec<u8>) {
    let w = opts.lookahead.min(44) as i32;
    let slots = (2 * w + 1) as usize;
    let spb = layout.samples_per_block;
    let n = x.len();
    let mut nibbles = vec![0u8; n];
    let mut headers = vec![0u8; n.div_ceil(spb)];
    // Per sample of a block: the window's first index, then per slot (parent
    // index, nibble).
    let mut base = vec![0u8; spb];
    let mut back = vec![[0u8; 2]; spb * slots];
    const NONE: u64 = u64::MAX;
    let mut err = [NONE; 89];
    let mut pred = [0i32; 89];
    let mut next_err = [NONE; 89];
    let mut next_pred = [0i32; 89];
    let mut next_back = [[0u8; 2]; 89];
    let mut best_index = 0i32;
    for (b, block) in x.chunks(spb).enumerate() {
        // The header: the sample exactly, any index (all of them for the first block).
        let (lo, hi) = if b == 0 {
            (0, 88)
        } else {
            ((best_index - w).max(0), (best_index + w).min(88))
        };
        err.fill(NONE);
        for i in lo..=hi {
            err[i as usize] = 0;
            pred[i as usize] = i32::from(block[0]);
        }
        let (mut lo, mut hi) = (lo, hi);
        for (k, &target) in block.iter().enumerate().skip(1) {
            let t = i32::from(target);
            let (nlo, nhi) = ((lo - 1).max(0), (hi + 8).min(88));
            next_err[nlo as usize..=nhi as usize].fill(NONE);
            for i in lo..=hi {
                let e0 = err[i as usize];
                if e0 == NONE {
                    continue;
                }
                let p0 = pred[i as usize];
                let mut try_nibble = |nib: u8| {
                    let (p, ni) = expand(p0, i, nib, opts.rounding);
                    let d = i64::from(t - p);
                    let e = e0 + (d * d) as u64;
                    let ni = ni as usize;
                    if e < next_err[ni] {
                        next_err[ni] = e;
                        next_pred[ni] = p;
                        next_back[ni] = [i as u8, nib];
                    }
                };
                if w == 0 {
                    for nib in 0..16 {
                        try_nibble(nib);
                    }
                } else {
                    let (c, m) = candidates(p0, i, t);
                    for &nib in &c[..m] {
                        try_nibble(nib);
                    }
                }
            }
            // Keep the window around the best new index.
            let mut best = nlo;
            for i in nlo..=nhi {
                if next_err[i as usize] < next_err[best as usize] {
                    best = i;
                }
            }
            let (wlo, whi) = ((best - w).max(nlo), (best + w).min(nhi));
            base[k] = wlo as u8;
            err[lo as usize..=hi as usize].fill(NONE);
            for i in wlo..=whi {
                let iu = i as usize;
                err[iu] = next_err[iu];
                pred[iu] = next_pred[iu];
                back[k * slots + (i - wlo) as usize] = next_back[iu];
            }
            (lo, hi) = (wlo, whi);
        }
        // Decide the block: the best end state, traced back to its header.
        let mut i = lo;
        for j in lo..=hi {
            if err[j as usize] < err[i as usize] {
                i = j;
            }
        }
        best_index = i;
        let off = b * spb;
        for k in (1..block.len()).rev() {
            let [parent, nib] = back[k * slots + (i - i32::from(base[k])) as usize];
            nibbles[off + k] = nib;
            i = i32::from(parent);
        }
        headers[b] = i as u8;
    }
    (nibbles, headers)
}
