//! PS-ADPCM, the PlayStation SPU's format (`.vag`): 16-byte frames of 28 samples.
//!
//! Byte 0 is `filter << 4 | shift`, byte 1 the flags, bytes 2..16 the 28 nibbles,
//! low nibble first. A sample is `(nibble << 12 >> shift) + prediction`, the
//! prediction `(s1·K0 + s2·K1) / 64` with the filter's pair K (psx-spx "SPU ADPCM";
//! FFmpeg `libavcodec/adpcm.c`; vgmstream `psx_decoder.c`). Flags: bit 0 loop end
//! (jump to the repeat address), bit 1 repeat (clear: the voice mutes), bit 2
//! loop start. Stereo payloads interleave the channels frame by frame.
//!
//! The encoder is closed-loop: for each frame every filter × shift (5 × 13) is
//! decoded exactly as the decoder will, from the decoder's own history, nibbles
//! rounded to the nearest level, and the least squared error wins. With
//! `lookahead` n the search keeps the `n + 1` best distinct histories (a beam), so
//! a frame may be chosen worse now for a better next one. A candidate stops as soon
//! as its error passes the worst one still kept.

use super::decoder::{At, ChannelState};
use super::LoopPoints;
use super::{frame_search, quantise, resample_loop, Codec, EncodeOptions, Encoded, Rounding};

/// Samples per frame.
pub(crate) const FRAME_SAMPLES: usize = 28;
/// Bytes per frame.
pub(crate) const FRAME_BYTES: usize = 16;
/// Prediction filter pairs K0, K1 in 1/64 (psx-spx; FFmpeg's `xa_adpcm_table`).
#[rustfmt::skip]
pub(crate) const FILTERS: [[i32; 2]; 5] = [[0, 0], [60, 0], [115, -52], [98, -55], [122, -60]];
/// Valid shifts: 0..=12 (13..15 are not used by encoders).
pub(crate) const SHIFTS: i32 = 13;

/// Frame flags.
pub(crate) const FLAG_LOOP_END: u8 = 0x01;
pub(crate) const FLAG_REPEAT: u8 = 0x02;
pub(crate) const FLAG_LOOP_START: u8 = 0x04;
/// "End without decoding": FFmpeg plays the frame as silence.
const FLAG_SILENT: u8 = 0x07;

/// Frames of payload per channel for `frames` samples: a one-shot adds the closing
/// silent end + mute frame.
pub(crate) fn frames_in_payload(frames: usize, looped: bool) -> usize {
    frames.div_ceil(FRAME_SAMPLES) + usize::from(!looped)
}

/// The prediction from the last two samples.
#[inline]
pub(crate) fn predict(s1: i32, s2: i32, k: [i32; 2], rounding: Rounding) -> i32 {
    let p = s1 * k[0] + s2 * k[1];
    match rounding {
        Rounding::Hardware => (p + 32) >> 6,
        // C's division truncates toward zero.
        Rounding::Ffmpeg => p / 64,
    }
}

/// One decoded sample: what is output, and what the history keeps (FFmpeg keeps
/// the unclamped value; the hardware the clamped one). The history is bounded so
/// that hostile frames cannot overflow it.
#[inline]
pub(crate) fn reconstruct(nibble: i32, shift: i32, pred: i32, rounding: Rounding) -> (i16, i32) {
    let v = ((nibble << 12) >> shift) + pred;
    let out = v.clamp(-32768, 32767);
    let hist = match rounding {
        Rounding::Hardware => out,
        Rounding::Ffmpeg => v.clamp(-(1 << 20), 1 << 20),
    };
    (out as i16, hist)
}

pub(crate) fn decode_sample(at: &At<'_>, st: &mut ChannelState, k: usize) -> Option<i16> {
    let (f, j) = (k / FRAME_SAMPLES, k % FRAME_SAMPLES);
    let off = (f * at.channels + at.channel) * FRAME_BYTES;
    let frame = at.data.get(off..off + FRAME_BYTES)?;
    let (filter, shift) = (usize::from(frame[0] >> 4), i32::from(frame[0] & 15));
    if frame[1] & 7 == FLAG_SILENT {
        (st.s1, st.s2) = (0, st.s1);
        return Some(0);
    }
    // Filters past the table are corrupt: they predict nothing.
    let kp = FILTERS.get(filter).copied().unwrap_or([0, 0]);
    let byte = frame[2 + j / 2];
    let nib = i32::from(if j % 2 == 0 { byte & 15 } else { byte >> 4 });
    let nib = (nib << 28) >> 28;
    let pred = predict(st.s1, st.s2, kp, at.rounding);
    let (out, hist) = reconstruct(nib, shift, pred, at.rounding);
    (st.s1, st.s2) = (hist, st.s1);
    Some(out)
}

pub(crate) fn encode(
    input: &[&[f32]],
    pcm: &[&[i16]],
    rate: u32,
    loop_points: Option<LoopPoints>,
    opts: &EncodeOptions,
) -> Encoded {
    // A loop moves onto the frame grid (two frames at least: a one-frame loop
    // would need flags 0x07, which decoders read as "silent").
    let moved;
    let (pcm, loop_points): (Vec<&[i16]>, _) = match loop_points {
        Some(lp)
            if lp.start % FRAME_SAMPLES != 0
                || lp.len() % FRAME_SAMPLES != 0
                || lp.len() < 2 * FRAME_SAMPLES =>
        {
            let (x, lp) = resample_loop::to_grid(input, lp, FRAME_SAMPLES, 2);
            moved = x.iter().map(|c| quantise(c)).collect::<Vec<_>>();
            (moved.iter().map(Vec::as_slice).collect(), Some(lp))
        }
        Some(lp) => (pcm.iter().map(|c| &c[..lp.end]).collect(), Some(lp)),
        None => (pcm.to_vec(), None),
    };
    let frames = pcm[0].len();
    let channels = pcm.len();
    let n_frames = frames_in_payload(frames, loop_points.is_some());
    let mut data = vec![0u8; n_frames * FRAME_BYTES * channels];
    for (c, x) in pcm.iter().enumerate() {
        let coded = search(x, opts);
        for (f, fr) in coded.iter().enumerate() {
            let off = (f * channels + c) * FRAME_BYTES;
            data[off..off + FRAME_BYTES].copy_from_slice(fr);
        }
        for f in 0..n_frames {
            let off = (f * channels + c) * FRAME_BYTES;
            data[off + 1] = flags(f, n_frames, loop_points);
        }
    }
    Encoded {
        codec: Codec::PsAdpcm,
        channels: channels as u16,
        rate,
        frames,
        loop_points,
        data,
        extra: Default::default(),
    }
}

/// The flags of frame `f`: loop start, body, end + repeat for a loop; for a
/// one-shot nothing until the closing silent frame, end + mute.
fn flags(f: usize, n_frames: usize, lp: Option<LoopPoints>) -> u8 {
    match lp {
        Some(lp) => {
            let (s, e) = (lp.start / FRAME_SAMPLES, lp.end / FRAME_SAMPLES);
            if f == s {
                FLAG_LOOP_START | FLAG_REPEAT
            } else if f + 1 == e {
                FLAG_LOOP_END | FLAG_REPEAT
            } else if f > s {
                FLAG_REPEAT
            } else {
                0
            }
        }
        None if f + 1 == n_frames => FLAG_LOOP_END,
        None => 0,
    }
}

/// One frame of `x` (zero-padded past its end) coded with `filter` and `shift`
/// from history `(s1, s2)`: its squared error — or `None` once it passes `limit` —
/// and the history after it.
#[inline]
pub(crate) fn try_frame(
    x: &[i32; FRAME_SAMPLES],
    hist: (i32, i32),
    filter: usize,
    shift: i32,
    rounding: Rounding,
    limit: u64,
    nibbles: Option<&mut [u8; FRAME_SAMPLES]>,
) -> Option<(u64, (i32, i32))> {
    let (mut s1, mut s2) = hist;
    let k = FILTERS[filter];
    let q = 12 - shift; // a nibble step is 2^q
    let half = if q > 0 { 1 << (q - 1) } else { 0 };
    let mut err = 0u64;
    let mut out_n = [0u8; FRAME_SAMPLES];
    for (j, &t) in x.iter().enumerate() {
        let pred = predict(s1, s2, k, rounding);
        let n = ((t - pred + half) >> q).clamp(-8, 7);
        let (out, h) = reconstruct(n, shift, pred, rounding);
        let e = i64::from(t - i32::from(out));
        err += (e * e) as u64;
        if err >= limit {
            return None;
        }
        out_n[j] = (n & 15) as u8;
        (s1, s2) = (h, s1);
    }
    if let Some(dst) = nibbles {
        *dst = out_n;
    }
    Some((err, (s1, s2)))
}

/// PS-ADPCM for the shared frame search: every filter × shift.
struct Model {
    rounding: Rounding,
}

impl frame_search::FrameModel for Model {
    const SAMPLES: usize = FRAME_SAMPLES;
    // All five: PS frames are twice as long as DSP's, so coding them is cheap.
    const TRY_FILTERS: usize = 5;
    // Both best headers, on frames from half the mean error on: most of the
    // trellis's gain at about half its cost (`bench_codecs`).
    const RECODE: usize = 2;
    const GATE: u64 = 2;
    fn filters(&self) -> u8 {
        FILTERS.len() as u8
    }
    fn header(&self, filter: u8, q: i32) -> Option<u8> {
        (0..SHIFTS)
            .contains(&q)
            .then_some(filter << 4 | (12 - q) as u8)
    }
    #[inline]
    fn predict(&self, h: u8, s1: i32, s2: i32) -> i32 {
        predict(s1, s2, FILTERS[usize::from(h >> 4)], self.rounding)
    }
    #[inline]
    fn q(&self, h: u8) -> i32 {
        12 - i32::from(h & 15)
    }
    #[inline]
    fn reconstruct(&self, n: i32, h: u8, pred: i32) -> (i16, i32) {
        reconstruct(n, i32::from(h & 15), pred, self.rounding)
    }
}

/// The frames of one channel (header byte and nibbles; flags set by the caller).
fn search(x: &[i16], opts: &EncodeOptions) -> Vec<[u8; FRAME_BYTES]> {
    let model = Model {
        rounding: opts.rounding,
    };
    frame_search::search(&model, x, opts.lookahead)
        .into_iter()
        .map(|(h, nib)| {
            let mut fr = [0u8; FRAME_BYTES];
            fr[0] = h;
            for j in 0..FRAME_SAMPLES / 2 {
                fr[2 + j] = nib[2 * j] | nib[2 * j + 1] << 4;
            }
            fr
        })
        .collect()
}
