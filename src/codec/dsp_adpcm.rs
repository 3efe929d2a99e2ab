//! GameCube/Wii DSP-ADPCM (`.dsp`): 8-byte frames of 14 samples, eight predictor
//! coefficient pairs per channel.
//!
//! A frame's first byte is `pair << 4 | scale`; then 14 nibbles, high nibble
//! first. A sample is `((n << scale << 11) + 1024 + c1·h1 + c2·h2) >> 11`, clamped,
//! with coefficients in 4.11 fixed point (hcs64 `dspheaders.txt`; vgmstream
//! `ngc_dsp_decoder.c`). Channels are stored one after another, each as the ARAM
//! voice plays it.
//!
//! Coefficients are designed per clip: each frame's order-2 prediction problem is
//! summed into its covariance (`R`, `p`), and the frames are clustered into 8
//! predictors by the Linde–Buzo–Gray algorithm (split, then Lloyd iterations)
//! under the frame's own prediction error `r0 − 2·c·p + cᵀ·R·c` — so loud frames
//! weigh as much as they cost. Each frame then tries every pair × scale against the
//! decoder's exact rounding, from the decoder's history, keeping a beam of
//! `1 + lookahead` histories as PS-ADPCM does.

use super::decoder::{At, ChannelState};
use super::LoopPoints;
use super::{
    frame_search, Codec, CodecError, CodecExtra, DspChannel, EncodeOptions, Encoded, Rounding,
};

/// Samples per frame.
pub(crate) const FRAME_SAMPLES: usize = 14;
/// Bytes per frame.
pub(crate) const FRAME_BYTES: usize = 8;
/// Scales the encoder tries (a nibble reaches ±8 << 12 = full scale at 12).
const SCALES: i32 = 13;

pub(crate) fn bytes_per_channel(frames: usize) -> usize {
    frames.div_ceil(FRAME_SAMPLES) * FRAME_BYTES
}

pub(crate) fn check_pred_scale(ps: u16, field: &str) -> Result<(), CodecError> {
    if ps > 0x7f {
        return Err(CodecError::BadExtra(format!(
            "{field} {ps:#x}: coefficient pair is bits 6..4 and scale bits 3..0 of one byte"
        )));
    }
    Ok(())
}

/// The prediction part of a sample, already shifted down.
#[inline]
pub(crate) fn predict(h1: i32, h2: i32, c: [i16; 2], rounding: Rounding) -> i32 {
    let p = i64::from(c[0]) * i64::from(h1) + i64::from(c[1]) * i64::from(h2);
    let p = match rounding {
        Rounding::Hardware => (p + 1024) >> 11,
        Rounding::Ffmpeg => p >> 11,
    };
    p as i32
}

/// A decoded sample. `(n << scale << 11)` is a multiple of 2048, so adding it
/// before or after the `>> 11` gives the same value: both conventions are this.
#[inline]
fn reconstruct(n: i32, scale: i32, pred: i32) -> i32 {
    ((n << scale) + pred).clamp(-32768, 32767)
}

pub(crate) fn decode_sample(
    at: &At<'_>,
    dsp: &DspChannel,
    st: &mut ChannelState,
    k: usize,
) -> Option<i16> {
    let (f, j) = (k / FRAME_SAMPLES, k % FRAME_SAMPLES);
    let off = at.channel * bytes_per_channel(at.frames) + f * FRAME_BYTES;
    let frame = at.data.get(off..off + FRAME_BYTES)?;
    let (pair, scale) = (usize::from((frame[0] >> 4) & 7), i32::from(frame[0] & 15));
    let byte = frame[1 + j / 2];
    let n = i32::from(if j % 2 == 0 { byte >> 4 } else { byte & 15 });
    let n = (n << 28) >> 28;
    let pred = predict(st.s1, st.s2, dsp.coefs[pair], at.rounding);
    let s = reconstruct(n, scale, pred);
    (st.s1, st.s2) = (s, st.s1);
    Some(s as i16)
}

pub(crate) fn encode(
    pcm: &[&[i16]],
    rate: u32,
    loop_points: Option<LoopPoints>,
    opts: &EncodeOptions,
) -> Encoded {
    let frames = loop_points.map_or(pcm[0].len(), |lp| lp.end);
    let per = bytes_per_channel(frames);
    let mut data = vec![0u8; per * pcm.len()];
    let mut extra = CodecExtra::default();
    for (c, x) in pcm.iter().enumerate() {
        let x = &x[..frames];
        let coefs = design(x);
        let (bytes, decoded) = search(x, &coefs, opts);
        data[c * per..(c + 1) * per].copy_from_slice(&bytes);
        let hist_at = |i: usize| if i == 0 { 0 } else { decoded[i - 1] };
        let (loop_pred_scale, loop_hist) = match loop_points {
            Some(lp) => (
                u16::from(bytes[lp.start / FRAME_SAMPLES * FRAME_BYTES]),
                [hist_at(lp.start), hist_at(lp.start.saturating_sub(1))],
            ),
            None => (0, [0, 0]),
        };
        extra.dsp.push(DspChannel {
            coefs,
            gain: 0,
            pred_scale: u16::from(bytes[0]),
            hist: [0, 0],
            loop_pred_scale,
            loop_hist,
        });
    }
    Encoded {
        codec: Codec::DspAdpcm,
        channels: pcm.len() as u16,
        rate,
        frames,
        loop_points,
        data,
        extra,
    }
}

/// A frame's order-2 prediction problem: `r0`, `p = [Σ x·x₋₁, Σ x·x₋₂]`,
/// `R = [[Σ x₋₁², Σ x₋₁·x₋₂], [·, Σ x₋₂²]]`.
#[derive(Clone, Copy, Default)]
struct Stats {
    r0: f64,
    p: [f64; 2],
    r: [f64; 3], // r11, r12, r22
}

impl Stats {
    fn add(&mut self, o: &Stats) {
        self.r0 += o.r0;
        self.p[0] += o.p[0];
        self.p[1] += o.p[1];
        for i in 0..3 {
            self.r[i] += o.r[i];
        }
    }

    /// The frame's squared prediction error with predictor `c`.
    fn error(&self, c: [f64; 2]) -> f64 {
        self.r0 - 2.0 * (c[0] * self.p[0] + c[1] * self.p[1])
            + c[0] * c[0] * self.r[0]
            + 2.0 * c[0] * c[1] * self.r[1]
            + c[1] * c[1] * self.r[2]
    }

    /// The predictor of least error (ridge-regularised so silence and pure tones
    /// stay solvable), within 4.11's range and inside the stability triangle.
    fn solve(&self) -> [f64; 2] {
        let reg = 1e-6 * (self.r[0] + self.r[2]) + 1e-9;
        let (a, b, d) = (self.r[0] + reg, self.r[1], self.r[2] + reg);
        let det = a * d - b * b;
        if det.abs() < 1e-30 {
            return [0.0, 0.0];
        }
        let c1 = (d * self.p[0] - b * self.p[1]) / det;
        let c2 = (a * self.p[1] - b * self.p[0]) / det;
        // A second-order predictor x̂ = c1·x₋₁ + c2·x₋₂ is stable for |c2| < 1 and
        // |c1| < 1 − c2; kept just inside so quantisation noise cannot ring up.
        let c2 = c2.clamp(-0.998, 0.998);
        let lim = (1.0 - c2) * 0.999;
        [c1.clamp(-lim, lim), c2]
    }
}

fn frame_stats(x: &[i16]) -> Vec<Stats> {
    let at = |i: isize| if i < 0 { 0.0 } else { f64::from(x[i as usize]) };
    (0..x.len().div_ceil(FRAME_SAMPLES))
        .map(|f| {
            let mut s = Stats::default();
            for i in f * FRAME_SAMPLES..((f + 1) * FRAME_SAMPLES).min(x.len()) {
                let i = i as isize;
                let (x0, x1, x2) = (at(i), at(i - 1), at(i - 2));
                s.r0 += x0 * x0;
                s.p[0] += x0 * x1;
                s.p[1] += x0 * x2;
                s.r[0] += x1 * x1;
                s.r[1] += x1 * x2;
                s.r[2] += x2 * x2;
            }
            s
        })
        .collect()
}

/// Eight coefficient pairs for one channel: LBG over the frames' problems.
fn design(x: &[i16]) -> [[i16; 2]; 8] {
    let stats = frame_stats(x);
    let mut total = Stats::default();
    for s in &stats {
        total.add(s);
    }
    let mut centres = vec![total.solve()];
    let mut assign = vec![0usize; stats.len()];
    while centres.len() < 8 {
        // Split every centre in two, nudged apart along both coefficients.
        centres = centres
            .iter()
            .flat_map(|c| {
                [
                    [c[0] * 1.01 + 0.01, c[1] * 0.99],
                    [c[0] * 0.99 - 0.01, c[1] * 1.01],
                ]
            })
            .collect();
        for _ in 0..8 {
            for (a, s) in assign.iter_mut().zip(&stats) {
                *a = nearest(&centres, s);
            }
            let mut sums = vec![Stats::default(); centres.len()];
            for (&a, s) in assign.iter().zip(&stats) {
                sums[a].add(s);
            }
            for (c, sum) in centres.iter_mut().zip(&sums) {
                if sum.r[0] + sum.r[2] > 0.0 {
                    *c = sum.solve();
                }
            }
        }
    }
    let mut out = [[0i16; 2]; 8];
    for (o, c) in out.iter_mut().zip(&centres) {
        *o = [to_fixed(c[0]), to_fixed(c[1])];
    }
    out
}

fn nearest(centres: &[[f64; 2]], s: &Stats) -> usize {
    let mut best = (f64::INFINITY, 0);
    for (i, &c) in centres.iter().enumerate() {
        let e = s.error(c);
        if e < best.0 {
            best = (e, i);
        }
    }
    best.1
}

fn to_fixed(c: f64) -> i16 {
    (c * 2048.0).round().clamp(-32768.0, 32767.0) as i16
}

/// Coefficient pairs coded per frame: the four (of eight) whose open-loop
/// residual is least. The closed-loop winner is almost always among them, and
/// coding all eight costs twice the time (`bench_codecs` measures both).
const DSP_TRY_PAIRS: usize = 4;

/// DSP-ADPCM for the shared frame search: the likeliest coefficient pairs × scales.
struct Model<'a> {
    coefs: &'a [[i16; 2]; 8],
    rounding: Rounding,
}

impl frame_search::FrameModel for Model<'_> {
    const SAMPLES: usize = FRAME_SAMPLES;
    const TRY_FILTERS: usize = DSP_TRY_PAIRS;
    // The best header only, on frames from the mean error on: DSP's greedy
    // search alone is near 200× real time, so the trellis is kept to where the
    // noise is (`bench_codecs`).
    const RECODE: usize = 1;
    const GATE: u64 = 4;
    fn filters(&self) -> u8 {
        8
    }
    fn header(&self, pair: u8, q: i32) -> Option<u8> {
        (0..SCALES).contains(&q).then_some(pair << 4 | q as u8)
    }
    #[inline]
    fn predict(&self, h: u8, s1: i32, s2: i32) -> i32 {
        predict(s1, s2, self.coefs[usize::from(h >> 4)], self.rounding)
    }
    #[inline]
    fn q(&self, h: u8) -> i32 {
        i32::from(h & 15)
    }
    #[inline]
    fn reconstruct(&self, n: i32, h: u8, pred: i32) -> (i16, i32) {
        let s = reconstruct(n, i32::from(h & 15), pred);
        (s as i16, s)
    }
}

/// The payload of one channel and its decoded samples.
fn search(x: &[i16], coefs: &[[i16; 2]; 8], opts: &EncodeOptions) -> (Vec<u8>, Vec<i16>) {
    use frame_search::FrameModel;
    let model = Model {
        coefs,
        rounding: opts.rounding,
    };
    let coded = frame_search::search(&model, x, opts.lookahead);
    let mut bytes = vec![0u8; coded.len() * FRAME_BYTES];
    let mut decoded = Vec::with_capacity(coded.len() * FRAME_SAMPLES);
    let (mut h1, mut h2) = (0i32, 0i32);
    for (f, (h, nib)) in coded.iter().enumerate() {
        let fr = &mut bytes[f * FRAME_BYTES..(f + 1) * FRAME_BYTES];
        fr[0] = *h;
        for j in 0..FRAME_SAMPLES / 2 {
            fr[1 + j] = nib[2 * j] << 4 | nib[2 * j + 1];
        }
        for &n in &nib[..FRAME_SAMPLES] {
            let n = (i32::from(n) << 28) >> 28;
            let (s, hv) = model.reconstruct(n, *h, model.predict(*h, h1, h2));
            decoded.push(s);
            (h1, h2) = (hv, h1);
        }
    }
    decoded.truncate(x.len());
    (bytes, decoded)
}
