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

/// Mono IMA with the trellis at a given window and reach below the best index
/// (the benchmark's quality-against-speed table).
pub(crate) fn encode_window(x: &[i16], rate: u32, window: usize, below: usize) -> Encoded {
    #[cfg(target_arch = "x86_64")]
    let avx2 = is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    let avx2 = false;
    lay_out(IMA, Codec::Ima, &[x], rate, None, |x| {
        dense_search_at(IMA, x, Rounding::Hardware, avx2, window, below)
    })
}

/// Mono IMA (hardware rounding) by a beam keeping `k` predictors per step index
/// (the benchmark's bound on what any encoder of this format reaches; slow).
pub(crate) fn encode_beam(x: &[i16], rate: u32, k: usize) -> Encoded {
    lay_out(IMA, Codec::Ima, &[x], rate, None, |x| {
        beam_search(IMA, x, Rounding::Hardware, k)
    })
}

/// A state of [`beam_search`]: error so far, predictor, and how it was reached
/// (parent slot, nibble).
#[derive(Clone, Copy)]
struct BeamState {
    err: u64,
    pred: i32,
    parent: u32,
    nibble: u8,
}

/// The search over decoder states (predictor, step index) with up to `k`
/// predictors per index: each state extends by all sixteen nibbles, paths
/// reaching the same predictor and index merge (their futures are the same), and
/// each index keeps its `k` least-error predictors. `k = 1` is the trellis over
/// indices; as `k` grows it tends to the exact search over every state, so the
/// curve over `k` shows how much any encoder could still gain. Blocks are
/// independent (a header sets the predictor and any index), each decided at its
/// end.
fn beam_search(layout: Layout, x: &[i16], rounding: Rounding, k: usize) -> (Vec<u8>, Vec<u8>) {
    let k = k.max(1);
    let spb = layout.samples_per_block;
    let slots = 89 * k;
    let none = BeamState {
        err: u64::MAX,
        pred: 0,
        parent: 0,
        nibble: 0,
    };
    let mut nibbles = vec![0u8; x.len()];
    let mut headers = vec![0u8; x.len().div_ceil(spb)];
    let (mut cur, mut nxt) = (vec![none; slots], vec![none; slots]);
    let (mut cur_n, mut nxt_n) = (vec![0usize; 89], vec![0usize; 89]);
    let mut back = vec![(0u32, 0u8); spb * slots];
    for (b, block) in x.chunks(spb).enumerate() {
        cur_n.fill(1);
        for i in 0..89 {
            cur[i * k] = BeamState {
                err: 0,
                pred: i32::from(block[0]),
                parent: (i * k) as u32,
                nibble: 0,
            };
        }
        for (s, &t) in block.iter().enumerate().skip(1) {
            let t = i32::from(t);
            nxt_n.fill(0);
            for i in 0..89 {
                for j in 0..cur_n[i] {
                    let c = cur[i * k + j];
                    for nib in 0..16u8 {
                        let (p, ni) = expand(c.pred, i as i32, nib, rounding);
                        let e = i64::from(t - p);
                        let err = c.err + (e * e) as u64;
                        let ni = ni as usize;
                        let bucket = &mut nxt[ni * k..ni * k + k];
                        let mut cnt = nxt_n[ni];
                        if cnt == k && err >= bucket[k - 1].err {
                            continue;
                        }
                        if let Some(at) = bucket[..cnt].iter().position(|q| q.pred == p) {
                            if bucket[at].err <= err {
                                continue;
                            }
                            bucket.copy_within(at + 1..cnt, at);
                            cnt -= 1;
                        }
                        let at = bucket[..cnt].partition_point(|q| q.err <= err);
                        let end = cnt.min(k - 1);
                        bucket.copy_within(at..end, at + 1);
                        bucket[at] = BeamState {
                            err,
                            pred: p,
                            parent: (i * k + j) as u32,
                            nibble: nib,
                        };
                        nxt_n[ni] = (cnt + 1).min(k);
                    }
                }
            }
            let row = &mut back[s * slots..(s + 1) * slots];
            for i in 0..89 {
                for j in 0..nxt_n[i] {
                    let q = nxt[i * k + j];
                    row[i * k + j] = (q.parent, q.nibble);
                }
            }
            std::mem::swap(&mut cur, &mut nxt);
            std::mem::swap(&mut cur_n, &mut nxt_n);
        }
        let (mut slot, mut best) = (0, u64::MAX);
        for i in 0..89 {
            if cur_n[i] > 0 && cur[i * k].err < best {
                (slot, best) = (i * k, cur[i * k].err);
            }
        }
        for s in (1..block.len()).rev() {
            let (parent, nib) = back[s * slots + slot];
            nibbles[b * spb + s] = nib;
            slot = parent as usize;
        }
        headers[b] = (slot / k) as u8;
    }
    (nibbles, headers)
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
        #[cfg(target_arch = "x86_64")]
        let avx2 = is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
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

/// Step indices padded to a multiple of the vector width.
const N: usize = 96;
/// Padding either side of the candidate arrays. A window of targets reads its
/// moves' candidates up to 8 indices below and 16 above the sources' window; those
/// lanes are set to "unreachable" each sample, so nothing stale is read.
const PAD: usize = 16;
/// Length of a candidate array.
const CN: usize = N + 2 * PAD;
/// Indices a nibble of magnitude 4, 5, 6, 7 adds (the INDEX_STEP table's raises).
const RAISES: [usize; 4] = [2, 4, 6, 8];
/// Traceback bytes per sample: a nibble per step index (at the index), then the
/// sources of index 0 and index 88 (the two a nibble alone does not name, where
/// the index clamps).
const BACK: usize = N + 2;
const SRC0: usize = N;
const SRC88: usize = N + 1;

/// Step indices a block's first samples search over all of (the header's step
/// index is free, so the block starts from every index).
const DENSE_START: usize = 2;

/// The window widths the trellis is built for (lanes of step indices kept per
/// sample); `N` is every index, the exact trellis.
pub(crate) const WINDOWS: [usize; 5] = [16, 24, 32, 48, N];

/// The window a lookahead runs: every index (the exact trellis over indices)
/// from 1 on. A 32-index window reached 214× real time against the exact
/// trellis's 95× (`bench_codecs --quick`), but with 4 dB more noise over the demo
/// banks and 10 dB more on the bridge bank: an export is offline, so the noise
/// weighs more than the time.
pub(crate) fn window_for(_lookahead: usize) -> usize {
    N
}

/// The trellis over step indices, one sample at a time: each step index in a
/// window of `W` consecutive indices holds the least-error path reaching it
/// (error relative to the best, predictor). The window follows the best index,
/// reaching further below it than above (`below`): a path only loses one index
/// per sample, so a smaller step that will win when the signal falls must already
/// be kept, while larger steps are reached from the best in a sample or two. At
/// the full width (`N`) it is the exact Viterbi search over indices. Errors are
/// f32 renormalised to the best each sample: only differences between competing
/// paths matter, and those stay small enough for f32 to tell apart; the
/// arithmetic is elementwise, so the AVX2 build and the portable one give the
/// same bits.
struct Trellis {
    /// `diffs[m][i]`: magnitude `m`'s difference at step index `i` (0 past 88).
    diffs: [[i32; N]; 8],
    err: [f32; N],
    pred: [i32; N],
    /// Candidates per move into the next sample, at `PAD + source index`: the
    /// low move (nearest of magnitudes 0..3, to index − 1) and the four raises.
    cand_err: [[f32; CN]; 5],
    cand_pred: [[i32; CN]; 5],
    /// The low move's nibble (with the sign), and the sign alone.
    low_nib: [i32; CN],
    sign: [i32; CN],
    new_err: [f32; N],
    new_nib: [i32; N],
    /// First index of the window the states are in.
    lo: usize,
    /// The least-error index (the first of equals).
    best: usize,
    /// How far below the best index a window starts.
    below: usize,
}

#[inline(always)]
fn win<T, const W: usize>(a: &[T], at: usize) -> &[T; W] {
    a[at..at + W].try_into().unwrap()
}

#[inline(always)]
fn win_mut<T, const W: usize>(a: &mut [T], at: usize) -> &mut [T; W] {
    (&mut a[at..at + W]).try_into().unwrap()
}

impl Trellis {
    fn new(rounding: Rounding, below: usize) -> Box<Trellis> {
        let mut d = Box::new(Trellis {
            diffs: [[0; N]; 8],
            err: [f32::INFINITY; N],
            pred: [0; N],
            cand_err: [[f32::INFINITY; CN]; 5],
            cand_pred: [[0; CN]; 5],
            low_nib: [0; CN],
            sign: [0; CN],
            new_err: [f32::INFINITY; N],
            new_nib: [0; N],
            lo: 0,
            best: 0,
            below,
        });
        for (m, row) in d.diffs.iter_mut().enumerate() {
            for (i, &step) in STEPS.iter().enumerate() {
                row[i] = diff(step, m as i32, rounding);
            }
        }
        d
    }

    /// A block header: the exact sample, and any step index at no cost.
    fn start(&mut self, sample: i16) {
        self.err = [f32::INFINITY; N];
        self.err[..89].fill(0.0);
        self.pred = [i32::from(sample); N];
        self.lo = 0;
        self.best = 0;
    }

    /// A block header with the step index limited to the window of `w` from
    /// `lo`, following on from `centre` (the last block's end index).
    fn start_at(&mut self, sample: i16, lo: usize, w: usize, centre: usize) {
        self.err = [f32::INFINITY; N];
        self.err[lo..(lo + w).min(89)].fill(0.0);
        self.pred = [i32::from(sample); N];
        self.lo = lo;
        self.best = centre;
    }

    /// Where the next window of `WD` targets starts, from this one of `WS`: below
    /// the best index by `below`, within what the candidate padding covers, and
    /// inside the table.
    fn next_lo<const WS: usize, const WD: usize>(&self) -> usize {
        let lo = self.lo as isize;
        let want = self.best as isize - self.below as isize;
        let top = if WD >= 89 { N - WD } else { 89 - WD } as isize;
        want.clamp(lo - 8, lo + WS as isize - WD as isize + 15)
            .clamp(0, top) as usize
    }

    /// One sample: every kept index's path extends by its five moves, each index
    /// of the target window (from `lo_t`) keeps its best incoming one. Writes the
    /// traceback into `back`.
    #[inline(always)]
    fn step_body<const WS: usize, const WD: usize>(
        &mut self,
        lo_t: usize,
        t: i32,
        back: &mut [u8; BACK],
    ) {
        let lo = self.lo;
        // Unreachable beside the sources, where the targets' moves may read.
        for r in 0..5 {
            self.cand_err[r][lo..lo + PAD].fill(f32::INFINITY);
            self.cand_err[r][PAD + lo + WS..2 * PAD + lo + WS].fill(f32::INFINITY);
        }
        {
            // Candidates from every source index.
            let pred: &[i32; WS] = win(&self.pred, lo);
            let err: &[f32; WS] = win(&self.err, lo);
            let dd: [&[i32; WS]; 8] = [
                win(&self.diffs[0], lo),
                win(&self.diffs[1], lo),
                win(&self.diffs[2], lo),
                win(&self.diffs[3], lo),
                win(&self.diffs[4], lo),
                win(&self.diffs[5], lo),
                win(&self.diffs[6], lo),
                win(&self.diffs[7], lo),
            ];
            let [ce0, ce1, ce2, ce3, ce4] = &mut self.cand_err;
            let ce: [&mut [f32; WS]; 5] = [
                win_mut(ce0, PAD + lo),
                win_mut(ce1, PAD + lo),
                win_mut(ce2, PAD + lo),
                win_mut(ce3, PAD + lo),
                win_mut(ce4, PAD + lo),
            ];
            let [cp0, cp1, cp2, cp3, cp4] = &mut self.cand_pred;
            let cp: [&mut [i32; WS]; 5] = [
                win_mut(cp0, PAD + lo),
                win_mut(cp1, PAD + lo),
                win_mut(cp2, PAD + lo),
                win_mut(cp3, PAD + lo),
                win_mut(cp4, PAD + lo),
            ];
            let low_nib: &mut [i32; WS] = win_mut(&mut self.low_nib, PAD + lo);
            let sign_out: &mut [i32; WS] = win_mut(&mut self.sign, PAD + lo);
            for i in 0..WS {
                let pred = pred[i];
                let err = err[i];
                let d = t - pred;
                let neg = d < 0;
                let ad = d.abs();
                let mut best_d = dd[0][i];
                let mut best_m = 0;
                let mut best_gap = (ad - best_d).abs();
                for (m, row) in dd.iter().enumerate().take(4).skip(1) {
                    let dm = row[i];
                    let gap = (ad - dm).abs();
                    let better = gap < best_gap;
                    best_gap = if better { gap } else { best_gap };
                    best_d = if better { dm } else { best_d };
                    best_m = if better { m as i32 } else { best_m };
                }
                let sign = if neg { 8 } else { 0 };
                let p = (if neg { pred - best_d } else { pred + best_d }).clamp(-32768, 32767);
                let e = (t - p) as f32;
                ce[0][i] = err + e * e;
                cp[0][i] = p;
                low_nib[i] = best_m | sign;
                sign_out[i] = sign;
                for r in 0..4 {
                    let dm = dd[4 + r][i];
                    let p = (if neg { pred - dm } else { pred + dm }).clamp(-32768, 32767);
                    let e = (t - p) as f32;
                    ce[1 + r][i] = err + e * e;
                    cp[1 + r][i] = p;
                }
            }
        }
        // Into every target index: the low move from j + 1 and the raises from
        // j − 2k (fixed offsets into the candidate arrays, so the loads are
        // contiguous).
        {
            let at = PAD + lo_t + 1;
            let (le, lp, ln): (&[f32; WD], &[i32; WD], &[i32; WD]) = (
                win(&self.cand_err[0], at),
                win(&self.cand_pred[0], at),
                win(&self.low_nib, at),
            );
            macro_rules! raise {
                ($r:literal) => {{
                    let at = PAD + lo_t - RAISES[$r];
                    let r: (&[f32; WD], &[i32; WD], &[i32; WD]) = (
                        win(&self.cand_err[1 + $r], at),
                        win(&self.cand_pred[1 + $r], at),
                        win(&self.sign, at),
                    );
                    r
                }};
            }
            let (e4, p4, g4) = raise!(0);
            let (e5, p5, g5) = raise!(1);
            let (e6, p6, g6) = raise!(2);
            let (e7, p7, g7) = raise!(3);
            let ne: &mut [f32; WD] = win_mut(&mut self.new_err, lo_t);
            let np: &mut [i32; WD] = win_mut(&mut self.pred, lo_t);
            let nn: &mut [i32; WD] = win_mut(&mut self.new_nib, lo_t);
            for j in 0..WD {
                let (mut be, mut bp, mut bn) = (le[j].to_bits(), lp[j], ln[j]);
                // Selects by mask, not `if`: written as `if`, LLVM chose which
                // array to load from instead (a branch per candidate, no vectors),
                // which made the whole trellis three times slower.
                macro_rules! take {
                    ($e:ident, $p:ident, $g:ident, $m:literal) => {
                        let (e, p, n) = ($e[j], $p[j], $m | $g[j]);
                        let mask = -i32::from(e < f32::from_bits(be));
                        be ^= (be ^ e.to_bits()) & mask as u32;
                        bp ^= (bp ^ p) & mask;
                        bn ^= (bn ^ n) & mask;
                    };
                }
                take!(e4, p4, g4, 4);
                take!(e5, p5, g5, 5);
                take!(e6, p6, g6, 6);
                take!(e7, p7, g7, 7);
                ne[j] = f32::from_bits(be);
                np[j] = bp;
                nn[j] = bn;
            }
        }
        // The edges, where the index clamps: the low move from 0 stays at 0, and
        // raises past 88 land on 88.
        // 0 for 88: no raise from index 0 reaches it, so 0 says "not an edge move".
        let (mut src0, mut src88) = (1u8, 0u8);
        if lo_t == 0 {
            let c = self.cand_err[0][PAD];
            if c < self.new_err[0] {
                self.new_err[0] = c;
                self.pred[0] = self.cand_pred[0][PAD];
                self.new_nib[0] = self.low_nib[PAD];
                src0 = 0;
            }
        }
        if lo_t + WD > 88 {
            for (r, &raise) in RAISES.iter().enumerate() {
                for i in 89 - raise..89 {
                    let c = self.cand_err[1 + r][PAD + i];
                    if c < self.new_err[88] {
                        self.new_err[88] = c;
                        self.pred[88] = self.cand_pred[1 + r][PAD + i];
                        self.new_nib[88] = (4 + r as i32) | self.sign[PAD + i];
                        src88 = i as u8;
                    }
                }
            }
            // Past the table: nothing lives there.
            self.new_err[89..].fill(f32::INFINITY);
        }
        // Renormalise to the best.
        // Errors are ≥ 0, whose bit patterns order as their values do: an integer
        // minimum (which vectorises; a float one must honour NaN and does not).
        let ne: &[f32; WD] = win(&self.new_err, lo_t);
        let mut best_bits = i32::MAX;
        for &e in ne {
            best_bits = best_bits.min(e.to_bits() as i32);
        }
        let best = f32::from_bits(best_bits as u32);
        if WD < N {
            // Nothing lives outside the window: the live-range search
            // (`adaptive`) may place its next sources anywhere.
            self.err = [f32::INFINITY; N];
        }
        let er: &mut [f32; WD] = win_mut(&mut self.err, lo_t);
        for j in 0..WD {
            er[j] = ne[j] - best;
        }
        // Only a narrow window needs the best index each sample (to follow it).
        if WD < N {
            self.best = lo_t + er.iter().position(|&e| e == 0.0).unwrap_or(0);
        }
        let nn: &[i32; WD] = win(&self.new_nib, lo_t);
        let bk: &mut [u8; WD] = win_mut(back, lo_t);
        for j in 0..WD {
            bk[j] = nn[j] as u8;
        }
        back[SRC0] = src0;
        back[SRC88] = src88;
        self.lo = lo_t;
    }

    /// The least-error index of a window of `w` from `lo` (the first of equals).
    fn best_in(&self, w: usize) -> usize {
        let end = (self.lo + w).min(89);
        self.lo
            + self.err[self.lo..end]
                .iter()
                .position(|&e| e == 0.0)
                .unwrap_or(0)
    }

    /// One sample, with AVX2 where the CPU has it (the same arithmetic).
    #[inline]
    fn step<const WS: usize, const WD: usize>(
        &mut self,
        lo_t: usize,
        t: i32,
        back: &mut [u8; BACK],
        avx2: bool,
    ) {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the caller checked that the CPU supports AVX2.
            unsafe { self.step_avx2::<WS, WD>(lo_t, t, back) };
            return;
        }
        let _ = avx2;
        self.step_body::<WS, WD>(lo_t, t, back);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn step_avx2<const WS: usize, const WD: usize>(
        &mut self,
        lo_t: usize,
        t: i32,
        back: &mut [u8; BACK],
    ) {
        self.step_body::<WS, WD>(lo_t, t, back);
    }
}

/// The index a path at `j` came from, by its nibble (and, where the index
/// clamped, the sources the step stored).
#[inline]
fn source(j: usize, nib: u8, back: &[u8; BACK]) -> usize {
    let m = usize::from(nib & 7);
    if m < 4 {
        if j == 0 {
            usize::from(back[SRC0])
        } else {
            j + 1
        }
    } else if j == 88 && back[SRC88] != 0 {
        usize::from(back[SRC88])
    } else {
        j - RAISES[m - 4]
    }
}

/// Follow a block's traceback from step index `j` at its last sample: its nibbles
/// (written into `nibbles`, the block's; its first sample is the header's) and the
/// header's step index.
fn trace_back(back: &[[u8; BACK]], mut j: usize, nibbles: &mut [u8]) -> u8 {
    for k in (1..nibbles.len()).rev() {
        let row = &back[k];
        let nib = row[j];
        nibbles[k] = nib;
        j = source(j, nib, row);
    }
    j as u8
}

/// How far below the best index a window starts. Few: the paths that win later
/// are mostly those that kept a larger step than the best one so far (a smaller
/// step is one sample away, a larger one overloads less on the next rise), and
/// reaching further down costs SNR at every width (`bench_codecs`).
fn below_for(_w: usize) -> usize {
    2
}

/// [`search`] at lookahead ≥ 1: the trellis over step indices at `window`
/// (one of [`WINDOWS`]), each block decided at its end (its best end index traced
/// back to the header's).
fn dense_search(
    layout: Layout,
    x: &[i16],
    rounding: Rounding,
    avx2: bool,
    window: usize,
) -> (Vec<u8>, Vec<u8>) {
    dense_search_at(layout, x, rounding, avx2, window, below_for(window.min(N)))
}

/// [`dense_search`] with the window's reach below the best index given.
pub(crate) fn dense_search_at(
    layout: Layout,
    x: &[i16],
    rounding: Rounding,
    avx2: bool,
    window: usize,
    below: usize,
) -> (Vec<u8>, Vec<u8>) {
    match window {
        16 => windowed::<16>(layout, x, rounding, avx2, below),
        24 => windowed::<24>(layout, x, rounding, avx2, below),
        32 => windowed::<32>(layout, x, rounding, avx2, below),
        48 => windowed::<48>(layout, x, rounding, avx2, below),
        _ => windowed::<N>(layout, x, rounding, avx2, below),
    }
}

/// The trellis over the step indices still in reach: each sample, the indices
/// whose path is within `reach` squared steps (of the best index) of the best
/// path are live, and the step runs over the narrowest window (16, 24, 32, 48
/// or every index) holding every live index and where its moves land (one
/// below, eight above). Paths further behind are dropped. Steady stretches keep
/// few indices live and run narrow; at a transient, or where the level falls and
/// smaller steps catch up, many indices stay in reach and the step runs over
/// all of them, where a window that follows the best index loses the path that
/// wins later. The `up` indices above the best stay live whatever their error:
/// at a transient the best path overloads, and a path kept at a larger step,
/// however far behind, may win. `reach = ∞` is the exact trellis over indices.
/// Measured by `bench_codecs` (its live-range table): pruning by error loses
/// SNR over the banks at every reach tried, so no tier uses it.
fn adaptive(
    layout: Layout,
    x: &[i16],
    rounding: Rounding,
    avx2: bool,
    reach: f32,
    up: usize,
) -> (Vec<u8>, Vec<u8>) {
    let spb = layout.samples_per_block;
    let n = x.len();
    let mut nibbles = vec![0u8; n];
    let mut headers = vec![0u8; n.div_ceil(spb)];
    let mut tr = Trellis::new(rounding, 0);
    let mut back = vec![[0u8; BACK]; spb];
    // Squared steps, so the live limit is one multiply.
    let mut limit_at = [0f32; 89];
    for (l, &s) in limit_at.iter_mut().zip(&STEPS) {
        *l = reach * (s as f32) * (s as f32);
    }
    for (b, block) in x.chunks(spb).enumerate() {
        tr.start(block[0]);
        let mut best = 0usize;
        for (k, &t) in block.iter().enumerate().skip(1) {
            let (t, row) = (i32::from(t), &mut back[k]);
            // The live range [a, z] (branch-free: it vectorises). The best is
            // live (error 0), so the range is never empty.
            let limit = limit_at[best];
            let (mut a, mut z) = (N, 0);
            for (i, &e) in tr.err.iter().enumerate() {
                let live = e < limit;
                a = a.min(if live { i } else { N });
                z = z.max(if live { i } else { 0 });
            }
            let z = z.max((best + up).min(88));
            // Targets reach from a − 1 to z + 8.
            let need = z + 10 - a;
            macro_rules! narrow {
                ($w:literal) => {{
                    tr.lo = a.min(N - $w);
                    let lo_t = a.saturating_sub(1).min(89 - $w);
                    tr.step::<$w, $w>(lo_t, t, row, avx2);
                }};
            }
            if need <= 16 {
                narrow!(16)
            } else if need <= 24 {
                narrow!(24)
            } else if need <= 32 {
                narrow!(32)
            } else if need <= 48 {
                narrow!(48)
            } else {
                tr.lo = 0;
                tr.step::<N, N>(0, t, row, avx2);
            }
            best = tr.err.iter().position(|&e| e == 0.0).unwrap_or(0);
        }
        headers[b] = trace_back(&back, best, &mut nibbles[b * spb..b * spb + block.len()]);
    }
    (nibbles, headers)
}

/// Mono IMA (hardware rounding) by the live-range trellis at `reach`
/// (the benchmark's quality-against-speed table).
pub(crate) fn encode_adaptive(x: &[i16], rate: u32, reach: f32, up: usize) -> Encoded {
    #[cfg(target_arch = "x86_64")]
    let avx2 = is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    let avx2 = false;
    lay_out(IMA, Codec::Ima, &[x], rate, None, |x| {
        adaptive(IMA, x, Rounding::Hardware, avx2, reach, up)
    })
}

fn windowed<const W: usize>(
    layout: Layout,
    x: &[i16],
    rounding: Rounding,
    avx2: bool,
    below: usize,
) -> (Vec<u8>, Vec<u8>) {
    let spb = layout.samples_per_block;
    let n = x.len();
    let mut nibbles = vec![0u8; n];
    let mut headers = vec![0u8; n.div_ceil(spb)];
    let mut tr = Trellis::new(rounding, below.min(W));
    let mut back = vec![[0u8; BACK]; spb];
    // Short blocks (Xbox's 64 frames) start within the window around the last
    // block's end index rather than from every index: the dense start would be
    // a fifth of their cost.
    let short = W < N && spb < 256;
    let mut last_end = 0usize;
    for (b, block) in x.chunks(spb).enumerate() {
        let windowed_start = short && b > 0;
        if windowed_start {
            let lo = last_end
                .saturating_sub(tr.below)
                .min(89usize.saturating_sub(W));
            tr.start_at(block[0], lo, W, last_end);
        } else {
            tr.start(block[0]);
        }
        for (k, &t) in block.iter().enumerate().skip(1) {
            let (t, row) = (i32::from(t), &mut back[k]);
            if windowed_start {
                let lo_t = tr.next_lo::<W, W>();
                tr.step::<W, W>(lo_t, t, row, avx2);
            } else if W == N || k <= DENSE_START {
                tr.step::<N, N>(0, t, row, avx2);
            } else if k == DENSE_START + 1 {
                tr.best = tr.best_in(N);
                let lo_t = tr.next_lo::<N, W>();
                tr.step::<N, W>(lo_t, t, row, avx2);
            } else {
                let lo_t = tr.next_lo::<W, W>();
                tr.step::<W, W>(lo_t, t, row, avx2);
            }
        }
        let j = if !windowed_start && (W == N || block.len() <= DENSE_START + 1) {
            tr.best_in(N)
        } else {
            tr.best_in(W)
        };
        last_end = j;
        headers[b] = trace_back(&back, j, &mut nibbles[b * spb..b * spb + block.len()]);
    }
    (nibbles, headers)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A loud transient over a quiet tone: the step must rise fast and fall back.
    fn signal() -> Vec<i16> {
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
    const XBOX: Layout = Layout {
        block_bytes: 36,
        samples_per_block: 64,
    };

    fn replay(x: &[i16], nibbles: &[u8], headers: &[u8], rounding: Rounding) -> u64 {
        replay_in(IMA, x, nibbles, headers, rounding)
    }

    fn replay_in(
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

    /// At unbounded reach every index stays live, so the live-range search is
    /// the exact trellis, bit for bit; at a finite reach it stays deterministic
    /// across builds (AVX2 and portable agree) and never wins over the exact one.
    #[test]
    fn the_live_range_trellis_at_infinite_reach_is_the_exact_one() {
        let x = signal();
        for layout in [IMA, XBOX] {
            let exact = dense_search(layout, &x, Rounding::Hardware, false, N);
            let live = adaptive(layout, &x, Rounding::Hardware, false, f32::INFINITY, 0);
            assert!(
                live == exact,
                "{} frames a block: differs",
                layout.samples_per_block
            );
            let pruned = adaptive(layout, &x, Rounding::Hardware, false, 1.0, 8);
            #[cfg(target_arch = "x86_64")]
            if is_x86_feature_detected!("avx2") {
                let fast = adaptive(layout, &x, Rounding::Hardware, true, 1.0, 8);
                assert!(fast == pruned, "AVX2 and portable live range differ");
            }
            let e = replay_in(layout, &x, &exact.0, &exact.1, Rounding::Hardware);
            let p = replay_in(layout, &x, &pruned.0, &pruned.1, Rounding::Hardware);
            eprintln!(
                "{} frames a block: exact {e}, reach 1 {p}",
                layout.samples_per_block
            );
            assert!(p >= e, "pruned {p} beat the exact trellis {e}");
        }
    }

    /// The beam over predictors per index: one per index is the trellis over
    /// indices (exact integer errors, so no worse than the f32 trellis), and
    /// more per index decode to less error still.
    #[test]
    fn a_wider_beam_decodes_to_less_error() {
        let x = signal();
        let trellis = dense_search(IMA, &x, Rounding::Hardware, false, N);
        let t = replay(&x, &trellis.0, &trellis.1, Rounding::Hardware);
        let e: Vec<u64> = [1, 4]
            .iter()
            .map(|&k| {
                let b = beam_search(IMA, &x, Rounding::Hardware, k);
                replay(&x, &b.0, &b.1, Rounding::Hardware)
            })
            .collect();
        eprintln!("trellis {t}, beam 1 {}, beam 4 {}", e[0], e[1]);
        assert!(
            e[0] as f64 <= t as f64 * 1.001,
            "beam 1 {} vs trellis {t}",
            e[0]
        );
        assert!(e[1] < e[0], "beam 4 {} vs beam 1 {}", e[1], e[0]);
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
