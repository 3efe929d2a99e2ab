//! IMA ADPCM in WAV (format tag 0x0011), and the IMA machinery Xbox ADPCM shares.
//!
//! A block holds, per channel, a 4-byte header (the first sample as i16 — it is
//! output —, the step index, a zero byte) and then 4-byte groups of eight nibbles,
//! channel after channel, low nibble first (Microsoft RIFF multimedia docs;
//! vgmstream `ima_decoder.c`). Blocks here are 512 bytes per channel, 1017 frames.
//!
//! The encoder is a trellis (Viterbi) over decoder states (`Trellis`): each step
//! index of a window keeps the least-error path reaching it, each sample extends
//! each by the five nibbles that lead to distinct indices, and a block is decided
//! at its end (the best end state traced back, which also picks the header's step
//! index). Paths reaching the same index merge, so over every index 0..=88
//! (`lookahead ≥ 1`, the default) this is exact up to the predictor each index
//! keeps. A narrower window following the best index (`WINDOWS`, measured by
//! `bench_codecs`) is faster but loses up to 10 dB on some banks, so no tier uses
//! it. With `lookahead = 0` it is greedy (the nearest of all sixteen nibbles per
//! sample).

use super::decoder::{At, ChannelState};
use super::LoopPoints;
use super::{Codec, EncodeOptions, Encoded, Rounding};

mod bounds;
mod trellis;

pub(crate) use bounds::{encode_adaptive, encode_beam, encode_window};
use trellis::{avx2, dense_search};
pub(crate) use trellis::{window_for, WINDOWS};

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
    lay_out(layout, codec, pcm, rate, loop_points, |x| {
        search(layout, x, opts)
    })
}

/// Each channel searched on its own by `search` (nibble per frame, header
/// indices), then laid out in blocks.
fn lay_out(
    layout: Layout,
    codec: Codec,
    pcm: &[&[i16]],
    rate: u32,
    loop_points: Option<LoopPoints>,
    search: impl Fn(&[i16]) -> (Vec<u8>, Vec<u8>),
) -> Encoded {
    let frames = loop_points.map_or(pcm[0].len(), |lp| lp.end);
    let channels = pcm.len();
    let blocks = frames.div_ceil(layout.samples_per_block);
    let mut data = vec![0u8; blocks * layout.block_bytes * channels];
    for (c, x) in pcm.iter().enumerate() {
        let (nibbles, headers) = search(&x[..frames]);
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

/// Most decoder states the search keeps per sample.
const MAX_STATES: usize = 16;

/// How many states a lookahead keeps: 1 (greedy) at 0, then `1 + lookahead`.
fn states_for(lookahead: usize) -> usize {
    (1 + lookahead).min(MAX_STATES)
}

/// A decoder state the search keeps: error so far, predictor, step index.
#[derive(Clone, Copy)]
struct State {
    err: u64,
    pred: i32,
    index: u8,
}

/// The best path reaching one step index this sample: error, predictor, parent
/// slot, nibble.
#[derive(Clone, Copy)]
struct Reach {
    err: u64,
    pred: i32,
    parent: u8,
    nibble: u8,
}

/// The search over one channel: a pruned trellis (Viterbi) over decoder states.
///
/// From step index `i` a nibble leads to only five indices: magnitudes 0..3 all
/// to `i − 1`, and 4, 5, 6, 7 to `i + 2, + 4, + 6, + 8`. Of the paths reaching the
/// same index only the least-error one survives (their futures differ only by the
/// predictor), so each kept state extends by five nibbles: the nearest of
/// magnitudes 0..3 and each of 4..7, all on the side of the difference (the other
/// side is farther from the target and leads to the same index). Of the new
/// states the `1 + lookahead` with least squared error so far are kept; at 0 this
/// is greedy, the nearest of all sixteen nibbles. A block header sets the
/// predictor exactly and may name any step index: each block starts from every
/// index near the last block's end (every index for the first block), so the
/// header's index is chosen by the same search, and the block is decided at its
/// end. Returns a nibble per frame (0 at block headers) and each header's index.
fn search(layout: Layout, x: &[i16], opts: &EncodeOptions) -> (Vec<u8>, Vec<u8>) {
    if opts.lookahead > 0 {
        let avx2 = avx2();
        return dense_search(layout, x, opts.rounding, avx2, window_for(opts.lookahead));
    }
    let keep = states_for(opts.lookahead);
    // Each index's eight differences, so the inner loop is a table read.
    let mut diffs = [[0i32; 8]; 89];
    for (row, &step) in diffs.iter_mut().zip(&STEPS) {
        for (m, d) in row.iter_mut().enumerate() {
            *d = diff(step, m as i32, opts.rounding);
        }
    }
    let spb = layout.samples_per_block;
    let n = x.len();
    let mut nibbles = vec![0u8; n];
    let mut headers = vec![0u8; n.div_ceil(spb)];
    // Per sample of a block and kept slot: (parent slot, nibble).
    let mut back = vec![[0u8; 2]; spb * MAX_STATES];
    const NONE: u64 = u64::MAX;
    let mut reach = [Reach {
        err: NONE,
        pred: 0,
        parent: 0,
        nibble: 0,
    }; 89];
    // The indices `reach` holds this sample.
    let mut touched = [0u8; 89];
    let mut states = [State {
        err: 0,
        pred: 0,
        index: 0,
    }; 89];
    let mut first = [0u8; 89];
    let mut last_index = 0i32;
    for (b, block) in x.chunks(spb).enumerate() {
        // Header candidates: the exact sample, indices near the last block's end
        // (a block that follows on needs about the step it left with).
        let (lo, hi) = if b == 0 {
            (0, 88)
        } else {
            ((last_index - 8).max(0), (last_index + 8).min(88))
        };
        let mut n_states = 0;
        for i in lo..=hi {
            states[n_states] = State {
                err: 0,
                pred: i32::from(block[0]),
                index: i as u8,
            };
            first[n_states] = i as u8;
            n_states += 1;
        }
        for (k, &target) in block.iter().enumerate().skip(1) {
            let t = i32::from(target);
            let mut n_touched = 0;
            for (slot, s) in states[..n_states].iter().enumerate() {
                let d = t - s.pred;
                let (sign, ad) = if d < 0 { (8u8, -d) } else { (0, d) };
                let row = &diffs[usize::from(s.index)];
                // The nearest of magnitudes 0..3 (they all lead to index − 1).
                let mut m0 = 0usize;
                for m in 1..4 {
                    if (ad - row[m]).abs() < (ad - row[m0]).abs() {
                        m0 = m;
                    }
                }
                let i = i32::from(s.index);
                for (m, ni) in [(m0, i - 1), (4, i + 2), (5, i + 4), (6, i + 6), (7, i + 8)] {
                    let p = if sign != 0 {
                        s.pred - row[m]
                    } else {
                        s.pred + row[m]
                    }
                    .clamp(-32768, 32767);
                    let e = i64::from(t - p);
                    let e = s.err + (e * e) as u64;
                    let r = &mut reach[ni.clamp(0, 88) as usize];
                    if r.err == NONE {
                        touched[n_touched] = ni.clamp(0, 88) as u8;
                        n_touched += 1;
                    }
                    if e < r.err {
                        *r = Reach {
                            err: e,
                            pred: p,
                            parent: slot as u8,
                            nibble: sign | m as u8,
                        };
                    }
                }
            }
            // Keep the `keep` least-error indices (insertion into a short list).
            let mut kept = [0u8; MAX_STATES];
            let mut n_kept = 0;
            for &ni in &touched[..n_touched] {
                let e = reach[usize::from(ni)].err;
                if n_kept == keep && reach[usize::from(kept[keep - 1])].err <= e {
                    continue;
                }
                let mut at = n_kept;
                while at > 0 && reach[usize::from(kept[at - 1])].err > e {
                    at -= 1;
                }
                let end = n_kept.min(keep - 1);
                kept.copy_within(at..end, at + 1);
                kept[at] = ni;
                n_kept = (n_kept + 1).min(keep);
            }
            for (slot, &ni) in kept[..n_kept].iter().enumerate() {
                let r = reach[usize::from(ni)];
                states[slot] = State {
                    err: r.err,
                    pred: r.pred,
                    index: ni,
                };
                back[k * MAX_STATES + slot] = [r.parent, r.nibble];
            }
            for &ni in &touched[..n_touched] {
                reach[usize::from(ni)].err = NONE;
            }
            n_states = n_kept;
        }
        // Decide the block: the best end state (the kept list is sorted, except
        // for a block of one sample), traced back to its header.
        let mut slot = 0usize;
        if block.len() == 1 {
            slot = states[..n_states]
                .iter()
                .position(|s| i32::from(s.index) == last_index)
                .unwrap_or(0);
        }
        last_index = i32::from(states[slot].index);
        let off = b * spb;
        for k in (1..block.len()).rev() {
            let [parent, nib] = back[k * MAX_STATES + slot];
            nibbles[off + k] = nib;
            slot = usize::from(parent);
        }
        headers[b] = first[slot];
    }
    (nibbles, headers)
}

#[cfg(test)]
mod tests {
    use super::trellis::N;
    use super::*;

    /// A loud transient over a quiet tone: the step must rise fast and fall back.
    pub(super) fn signal() -> Vec<i16> {
        let mut seed = 1u32;
        (0..3 * SAMPLES_PER_BLOCK)
            .map(|i| {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                let noise = (seed >> 16) as i32 - 32768;
                let burst = if (1200..1400).contains(&i) {
                    noise / 2
                } else {
                    noise / 200
                };
                let tone = ((i as f64 * 0.03).sin() * 3000.0) as i32;
                (tone + burst).clamp(-32768, 32767) as i16
            })
            .collect()
    }

    /// Xbox's block layout (its 64-frame blocks start windowed).
    pub(super) const XBOX: Layout = Layout {
        block_bytes: 36,
        samples_per_block: 64,
    };

    pub(super) fn replay(x: &[i16], nibbles: &[u8], headers: &[u8], rounding: Rounding) -> u64 {
        replay_in(IMA, x, nibbles, headers, rounding)
    }

    pub(super) fn replay_in(
        layout: Layout,
        x: &[i16],
        nibbles: &[u8],
        headers: &[u8],
        rounding: Rounding,
    ) -> u64 {
        let spb = layout.samples_per_block;
        let mut err = 0u64;
        let (mut p, mut i) = (0i32, 0i32);
        for (k, &t) in x.iter().enumerate() {
            if k % spb == 0 {
                (p, i) = (i32::from(t), i32::from(headers[k / spb]));
            } else {
                (p, i) = expand(p, i, nibbles[k], rounding);
            }
            err += (i64::from(t) - i64::from(p)).pow(2) as u64;
        }
        err
    }

    /// The AVX2 build of the trellis and the portable one make the same bits
    /// (same input and options ⇒ the same payload on every machine).
    #[test]
    fn avx2_and_portable_trellis_agree() {
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") {
            let x = signal();
            for rounding in [Rounding::Hardware, Rounding::Ffmpeg] {
                for (layout, window) in [(IMA, N), (IMA, 32), (XBOX, 32), (XBOX, window_for(1))] {
                    let a = dense_search(layout, &x, rounding, true, window);
                    let b = dense_search(layout, &x, rounding, false, window);
                    assert!(
                        a == b,
                        "{rounding:?}, window {window}: AVX2 and portable trellis differ"
                    );
                }
            }
        }
    }

    /// The trellis's nibbles decode to less error than greedy's, by a margin a
    /// listener hears on a transient (greedy lags the step behind the burst):
    /// 2.8 dB here.
    #[test]
    fn the_trellis_beats_greedy_on_a_transient() {
        let x = signal();
        let greedy_opts = EncodeOptions {
            lookahead: 0,
            ..EncodeOptions::default()
        };
        let greedy = search(IMA, &x, &greedy_opts);
        let trellis = dense_search(IMA, &x, Rounding::Hardware, false, N);
        let g = replay(&x, &greedy.0, &greedy.1, Rounding::Hardware);
        let t = replay(&x, &trellis.0, &trellis.1, Rounding::Hardware);
        eprintln!("greedy {g}, trellis {t}");
        let gain_db = 10.0 * (g as f64 / t as f64).log10();
        assert!(gain_db >= 2.0, "trellis {t} vs greedy {g}: {gain_db:.2} dB");
    }

    /// The default window (32 step indices following the best) keeps most of
    /// the trellis's lead over greedy on the transient, in both block layouts:
    /// 2.31 dB in IMA's 1017-frame blocks (every index: 2.84), 1.81 dB in Xbox's
    /// 64-frame ones, whose blocks start within the window (every index: 2.70).
    #[test]
    fn the_default_window_beats_greedy_on_a_transient() {
        let x = signal();
        let greedy_opts = EncodeOptions {
            lookahead: 0,
            ..EncodeOptions::default()
        };
        for layout in [IMA, XBOX] {
            let greedy = search(layout, &x, &greedy_opts);
            let window = search(layout, &x, &EncodeOptions::default());
            let exact = dense_search(layout, &x, Rounding::Hardware, false, N);
            let g = replay_in(layout, &x, &greedy.0, &greedy.1, Rounding::Hardware);
            let w = replay_in(layout, &x, &window.0, &window.1, Rounding::Hardware);
            let e = replay_in(layout, &x, &exact.0, &exact.1, Rounding::Hardware);
            let gain_db = 10.0 * (g as f64 / w as f64).log10();
            eprintln!(
                "{} frames a block: greedy {g}, window {w}, every index {e}: {gain_db:.2} dB over greedy",
                layout.samples_per_block
            );
            assert!(
                gain_db >= 1.5,
                "{} frames a block: window {w} vs greedy {g}: {gain_db:.2} dB",
                layout.samples_per_block
            );
        }
    }
}
