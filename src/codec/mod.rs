//! Export codecs: the formats a platform's sound hardware plays, each an encoder
//! and a decoder in its own file.
//!
//! | codec | file | frame / block | used by |
//! |---|---|---|---|
//! | [`Codec::Pcm16`] | `pcm16.rs` | 1 frame, interleaved i16 LE | pc |
//! | [`Codec::Ima`] | `ima.rs` | 512 bytes per channel (1017 frames), WAV tag 0x0011 | pc, mobile |
//! | [`Codec::XboxAdpcm`] | `xbox.rs` | 36 bytes per channel (64 frames), WAV tag 0x0069 | xbox |
//! | [`Codec::PsAdpcm`] | `ps_adpcm.rs` | 16 bytes → 28 frames, `.vag`; stereo interleaved per frame | ps2 |
//! | [`Codec::DspAdpcm`] | `dsp_adpcm.rs` | 8 bytes → 14 frames, `.dsp`; channels one after another | gamecube |
//!
//! [`encode`] takes planar f32 at the target rate and returns an [`Encoded`]: the
//! payload in the platform's layout plus what a player needs beside it
//! ([`CodecExtra`]). A [`Decoder`] plays an payload back on the audio thread
//! (fixed-size state, no allocation, never panics on any bytes); [`decode_all`]
//! decodes one pass for tools and tests. Loose files (`.vag`, `.dsp`, WAV) are
//! written and read by [`container`].
//!
//! Encoders search rather than guess: every candidate (filter × shift, coefficient
//! pair × scale, nibble) is scored by decoding it exactly as the decoder will,
//! from the decoder's own history, and [`EncodeOptions::lookahead`] widens the
//! search over the following frames or samples (a beam of candidate histories).
//!
//! ## Contract changes
//! Only additions so far: [`EncodeOptions::rounding`], [`EncodeOptions::thorough`], [`Decoder::with_rounding`],
//! [`DspChannel`], [`MAX_CHANNELS`], [`Encoded::bytes_per_channel`].
//! Changes of output: [`EncodeOptions::default`] is lookahead 1 (it was the
//! greedy 0), so exports encode with less noise and different bytes; and
//! lookahead 1 now keeps PS/DSP's nibble trellis to their noisiest frames (for
//! 200× real time), so the default's PS/DSP bytes changed again.
//!
//! ```
//! use animaudio::codec::{self, Codec, EncodeOptions};
//!
//! let tone: Vec<f32> = (0..4800).map(|i| (i as f32 * 0.05).sin() * 0.5).collect();
//! let enc = codec::encode(Codec::Pcm16, &[&tone], 48_000, None, &EncodeOptions::default())?;
//! let back = codec::decode_all(&enc);
//! assert!((back[0][100] - tone[100]).abs() < 1.0 / 32768.0);
//! # Ok::<(), codec::CodecError>(())
//! ```

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

internal! { mod baseline; }
pub mod container;
mod decoder;
mod dsp_adpcm;
mod frame_search;
mod ima;
mod loop_points;
mod pcm16;
mod ps_adpcm;
mod resample_loop;
mod xbox;

pub(crate) use decoder::ChannelState;
pub use decoder::{Decoder, DecoderState};
pub use loop_points::LoopPoints;

/// Most channels a codec payload carries (the decoder's state is fixed-size).
pub const MAX_CHANNELS: usize = 2;

/// Most frames one clip may hold (about 45 minutes at 48 kHz): the containers'
/// 32-bit sizes hold it for every codec, and readers refuse more before
/// allocating.
pub const MAX_FRAMES: usize = 1 << 27;

/// A codec a platform plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Codec {
    /// 16-bit PCM, interleaved little-endian.
    Pcm16,
    /// IMA ADPCM as in WAV (format tag 0x0011): 4 bits per sample.
    Ima,
    /// Xbox ADPCM (WAV tag 0x0069): IMA in fixed 36-byte blocks.
    XboxAdpcm,
    /// Sony PS-ADPCM (SPU, `.vag`): 16 bytes per 28 samples.
    PsAdpcm,
    /// Nintendo GameCube/Wii DSP-ADPCM (`.dsp`): 8 bytes per 14 samples.
    DspAdpcm,
}

impl Codec {
    /// Every codec, in the order of this enum.
    pub const ALL: [Codec; 5] = [
        Codec::Pcm16,
        Codec::Ima,
        Codec::XboxAdpcm,
        Codec::PsAdpcm,
        Codec::DspAdpcm,
    ];

    /// The name used in files and on the command line (`"ps-adpcm"`).
    pub fn name(self) -> &'static str {
        match self {
            Codec::Pcm16 => "pcm16",
            Codec::Ima => "ima",
            Codec::XboxAdpcm => "xbox-adpcm",
            Codec::PsAdpcm => "ps-adpcm",
            Codec::DspAdpcm => "dsp-adpcm",
        }
    }

    /// Bytes of payload for `frames` frames of `channels` channels (one-shot
    /// clips of PS-ADPCM include the closing silent frame).
    pub fn payload_bytes(self, channels: usize, frames: usize, looped: bool) -> usize {
        match self {
            Codec::Pcm16 => 2 * channels * frames,
            Codec::Ima => ima::blocks(frames) * ima::BLOCK_BYTES * channels,
            Codec::XboxAdpcm => xbox::blocks(frames) * xbox::BLOCK_BYTES * channels,
            Codec::PsAdpcm => ps_adpcm::frames_in_payload(frames, looped) * 16 * channels,
            Codec::DspAdpcm => dsp_adpcm::bytes_per_channel(frames) * channels,
        }
    }
}

impl fmt::Display for Codec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Codec {
    type Err = CodecError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Codec::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| CodecError::UnknownCodec(s.to_owned()))
    }
}

/// Which decoder's arithmetic to match where a codec has two conventions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Rounding {
    /// The console hardware's documented arithmetic: PS-ADPCM adds 32 before the
    /// prediction's `>> 6` (psx-spx), DSP-ADPCM adds 1024 before `>> 11`
    /// (dspheaders.txt), IMA and Xbox use the shift-and-add step (the IMA
    /// reference, which sox follows).
    #[default]
    Hardware,
    /// What ffmpeg 5.1 computes: PS-ADPCM divides the prediction by 64 truncating
    /// toward zero and keeps the unclamped sample as history; DSP (`adpcm_thp`)
    /// omits the 1024; IMA WAV and Xbox multiply `(2n + 1)·step >> 3`.
    Ffmpeg,
}

/// How hard the encoder searches.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EncodeOptions {
    /// How hard the search looks ahead; 0 is greedy (each sample or frame the
    /// least error now). IMA and Xbox: ≥ 1 runs the trellis over all 89 step
    /// indices (exact up to the one predictor each index keeps; keeping more
    /// per index gains at most 0.65 dB more on the compared clips, at under 1×
    /// real time: `bench_codecs --bounds`). PS-ADPCM and DSP: 1 re-codes the best
    /// headers (PS two, DSP one) of the noisiest frames by a trellis over
    /// nibbles of 3 paths; ≥ 2 re-codes the two best headers of every frame with
    /// `2 + lookahead` paths and keeps `lookahead` candidate histories per frame
    /// (a beam: a frame may be chosen worse now for a better next one).
    pub lookahead: usize,
    /// The decoder the encoder's closed loop decodes like.
    pub rounding: Rounding,
}

impl Default for EncodeOptions {
    /// Lookahead 1: IMA's and Xbox's trellis over every step index (1.35–19.5 dB
    /// less noise than ffmpeg's and sox's IMA encoders on the compared clips) and
    /// PS/DSP's nibble trellis on their noisiest frames. `bench_codecs --quick`
    /// (thread CPU time) measures IMA and Xbox about 90–100×, PS-ADPCM 310–340×,
    /// DSP 205× real time per core (greedy, lookahead 0: 435×, 380×, 580×, 220×).
    fn default() -> Self {
        EncodeOptions {
            lookahead: 1,
            rounding: Rounding::Hardware,
        }
    }
}

impl EncodeOptions {
    /// Lookahead 2: for PS-ADPCM and DSP a wider nibble trellis on every frame and
    /// a beam of two histories (0.2–0.4 dB less noise than
    /// [`Default`](EncodeOptions::default) at a quarter of its speed); for IMA and
    /// Xbox the same full trellis over every step index as the default. For
    /// offline exports where time matters less than noise.
    pub fn thorough() -> Self {
        EncodeOptions {
            lookahead: 2,
            ..EncodeOptions::default()
        }
    }
}

/// The decoder state DSP-ADPCM keeps beside a channel's payload (the `.dsp` header).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DspChannel {
    /// Eight predictor coefficient pairs, 4.11 fixed point: `[c1, c2]` per pair.
    pub coefs: [[i16; 2]; 8],
    /// Gain (always 0 for sound effects).
    pub gain: u16,
    /// Predictor/scale byte of the first frame.
    pub pred_scale: u16,
    /// History (previous sample, the one before) at the start.
    pub hist: [i16; 2],
    /// Predictor/scale byte of the frame holding the loop start.
    pub loop_pred_scale: u16,
    /// History at the loop start: the two decoded samples before it.
    pub loop_hist: [i16; 2],
}

/// What a player needs beside the payload: DSP's coefficients and contexts, one
/// per channel; empty for the other codecs.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CodecExtra {
    /// DSP-ADPCM channel contexts (empty for every other codec).
    pub dsp: Vec<DspChannel>,
}

/// Bytes of one [`DspChannel`] in [`CodecExtra::to_bytes`].
const DSP_CHANNEL_BYTES: usize = 16 * 2 + 2 + 2 + 4 + 2 + 4;

impl CodecExtra {
    /// True when there is nothing beside the payload.
    pub fn is_empty(&self) -> bool {
        self.dsp.is_empty()
    }

    /// A fixed little-endian layout: per DSP channel 16 × i16 coefficients, gain,
    /// pred/scale, 2 × i16 history, loop pred/scale, 2 × i16 loop history (46 bytes).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.dsp.len() * DSP_CHANNEL_BYTES);
        for ch in &self.dsp {
            for pair in ch.coefs {
                out.extend_from_slice(&pair[0].to_le_bytes());
                out.extend_from_slice(&pair[1].to_le_bytes());
            }
            out.extend_from_slice(&ch.gain.to_le_bytes());
            out.extend_from_slice(&ch.pred_scale.to_le_bytes());
            out.extend_from_slice(&ch.hist[0].to_le_bytes());
            out.extend_from_slice(&ch.hist[1].to_le_bytes());
            out.extend_from_slice(&ch.loop_pred_scale.to_le_bytes());
            out.extend_from_slice(&ch.loop_hist[0].to_le_bytes());
            out.extend_from_slice(&ch.loop_hist[1].to_le_bytes());
        }
        out
    }

    /// Reads [`to_bytes`](Self::to_bytes)'s layout back, checking it fits the codec.
    ///
    /// # Errors
    /// [`CodecError::BadExtra`] when the length does not match the codec and channel
    /// count, or a predictor/scale byte names a pair or scale that does not exist.
    pub fn from_bytes(codec: Codec, channels: u16, bytes: &[u8]) -> Result<Self, CodecError> {
        let channels = usize::from(channels);
        if codec != Codec::DspAdpcm {
            return if bytes.is_empty() {
                Ok(CodecExtra::default())
            } else {
                Err(CodecError::BadExtra(format!(
                    "{codec} carries no extra data, found {} bytes",
                    bytes.len()
                )))
            };
        }
        if channels == 0 || channels > MAX_CHANNELS {
            return Err(CodecError::BadChannels(channels));
        }
        if bytes.len() != channels * DSP_CHANNEL_BYTES {
            return Err(CodecError::BadExtra(format!(
                "dsp-adpcm with {channels} channel(s) needs {} bytes of extra data, found {}",
                channels * DSP_CHANNEL_BYTES,
                bytes.len()
            )));
        }
        let mut dsp = Vec::with_capacity(channels);
        for chunk in bytes.chunks_exact(DSP_CHANNEL_BYTES) {
            let word = |i: usize| [chunk[2 * i], chunk[2 * i + 1]];
            let mut ch = DspChannel::default();
            for (p, pair) in ch.coefs.iter_mut().enumerate() {
                pair[0] = i16::from_le_bytes(word(2 * p));
                pair[1] = i16::from_le_bytes(word(2 * p + 1));
            }
            ch.gain = u16::from_le_bytes(word(16));
            ch.pred_scale = u16::from_le_bytes(word(17));
            ch.hist = [i16::from_le_bytes(word(18)), i16::from_le_bytes(word(19))];
            ch.loop_pred_scale = u16::from_le_bytes(word(20));
            ch.loop_hist = [i16::from_le_bytes(word(21)), i16::from_le_bytes(word(22))];
            dsp_adpcm::check_pred_scale(ch.pred_scale, "pred_scale")?;
            dsp_adpcm::check_pred_scale(ch.loop_pred_scale, "loop_pred_scale")?;
            dsp.push(ch);
        }
        Ok(CodecExtra { dsp })
    }
}

/// A clip encoded for a platform.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Encoded {
    /// The codec of `data`.
    pub codec: Codec,
    /// Channel count (1 or 2).
    pub channels: u16,
    /// Sample rate in Hz.
    pub rate: u32,
    /// Frames the decoder plays (after PS-ADPCM moved the loop onto frame
    /// boundaries, the moved length; a looped clip ends at its loop end).
    pub frames: usize,
    /// The loop as the decoder plays it.
    pub loop_points: Option<LoopPoints>,
    /// The payload in the platform's layout: PCM16 interleaved i16 LE; IMA and Xbox
    /// whole WAV blocks (channels' 4-byte groups interleaved, the last block padded);
    /// PS-ADPCM 16-byte frames interleaved per channel, a one-shot closed by a
    /// silent end frame; DSP each channel's 8-byte frames, channel after channel.
    pub data: Vec<u8>,
    /// What the decoder needs beside the payload (DSP's contexts).
    pub extra: CodecExtra,
}

impl Encoded {
    /// Payload bytes of one channel for the codecs that store channels one after
    /// another (DSP); for interleaved layouts, the payload divided by the channels.
    pub fn bytes_per_channel(&self) -> usize {
        self.data.len() / usize::from(self.channels.max(1))
    }
}

/// Why a clip could not be encoded, or a payload or file not read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CodecError {
    /// A codec name that does not exist.
    #[error("unknown codec `{0}` (expected one of pcm16, ima, xbox-adpcm, ps-adpcm, dsp-adpcm)")]
    UnknownCodec(String),
    /// Channel count outside 1..=2.
    #[error("{0} channels: codecs take 1 or 2")]
    BadChannels(usize),
    /// Channels of different lengths, or no frames.
    #[error("bad input: {0}")]
    BadInput(String),
    /// Loop points outside the clip.
    #[error("bad loop: {0}")]
    BadLoop(String),
    /// Sample rate of zero or beyond what the containers hold.
    #[error("sample rate {0} Hz is not supported (1..=384000)")]
    BadRate(u32),
    /// More frames than [`MAX_FRAMES`].
    #[error("{0} frames: at most {MAX_FRAMES} per clip")]
    TooLong(usize),
    /// The extra data does not fit the codec.
    #[error("bad codec extra data: {0}")]
    BadExtra(String),
    /// A payload shorter than its frame count needs.
    #[error("{codec} payload of {frames} frames × {channels} channels needs {needed} bytes, found {found}")]
    ShortPayload {
        /// The codec.
        codec: Codec,
        /// Frames claimed.
        frames: usize,
        /// Channels.
        channels: u16,
        /// Bytes needed.
        needed: usize,
        /// Bytes found.
        found: usize,
    },
    /// A loose file that is truncated or corrupt: what was wrong, and where.
    #[error("{format}: {message}")]
    BadFile {
        /// The container (`"vag"`, `"dsp"`, `"wav"`).
        format: &'static str,
        /// What was wrong, with the byte offset or field.
        message: String,
    },
}

/// Encode planar f32 `channels` at `rate` (already the target rate) with `codec`.
/// Samples are quantised to i16 first (×32768, round to nearest, clamp).
///
/// # Errors
/// Bad channel count, ragged or empty channels, a loop outside the clip, a rate
/// of 0, or more than [`MAX_FRAMES`] frames.
pub fn encode(
    codec: Codec,
    channels: &[&[f32]],
    rate: u32,
    loop_points: Option<LoopPoints>,
    opts: &EncodeOptions,
) -> Result<Encoded, CodecError> {
    if channels.is_empty() || channels.len() > MAX_CHANNELS {
        return Err(CodecError::BadChannels(channels.len()));
    }
    let frames = channels[0].len();
    if channels.iter().any(|c| c.len() != frames) {
        return Err(CodecError::BadInput(
            "channels have different lengths".into(),
        ));
    }
    if frames == 0 {
        return Err(CodecError::BadInput("no frames".into()));
    }
    if frames > MAX_FRAMES {
        return Err(CodecError::TooLong(frames));
    }
    check_rate(rate)?;
    if let Some(lp) = loop_points {
        check_loop(lp, frames)?;
    }
    let pcm: Vec<Vec<i16>> = channels.iter().map(|c| quantise(c)).collect();
    let planar: Vec<&[i16]> = pcm.iter().map(Vec::as_slice).collect();
    let n_ch = channels.len() as u16;
    Ok(match codec {
        Codec::Pcm16 => pcm16::encode(&planar, rate, loop_points),
        Codec::Ima => ima::encode(&planar, rate, loop_points, opts),
        Codec::XboxAdpcm => xbox::encode(&planar, rate, loop_points, opts),
        Codec::PsAdpcm => ps_adpcm::encode(channels, &planar, rate, loop_points, opts),
        Codec::DspAdpcm => dsp_adpcm::encode(&planar, rate, loop_points, opts),
    }
    .with_channels(n_ch))
}

impl Encoded {
    fn with_channels(mut self, channels: u16) -> Self {
        self.channels = channels;
        self
    }
}

/// One pass over the clip, planar, as f32 (i16 / 32768); the loop is not repeated.
pub fn decode_all(enc: &Encoded) -> Vec<Vec<f32>> {
    decode_all_i16(enc)
        .into_iter()
        .map(|c| c.into_iter().map(|s| f32::from(s) / 32768.0).collect())
        .collect()
}

/// One pass over the clip, planar, as i16, with the hardware's rounding.
pub fn decode_all_i16(enc: &Encoded) -> Vec<Vec<i16>> {
    decode_all_with(enc, Rounding::Hardware)
}

/// One pass over the clip, planar, as i16, with the given decoder arithmetic.
/// A payload too short for its frames decodes as far as it goes.
pub fn decode_all_with(enc: &Encoded, rounding: Rounding) -> Vec<Vec<i16>> {
    let channels = usize::from(enc.channels).clamp(1, MAX_CHANNELS);
    let Ok(dec) = Decoder::new(enc.codec, enc.channels, enc.frames, None, &enc.extra) else {
        return vec![Vec::new(); channels];
    };
    let mut dec = dec.with_rounding(rounding);
    let mut out = vec![Vec::with_capacity(enc.frames); channels];
    let mut block = [0i16; 2 * 1024];
    loop {
        let n = dec.decode_i16(&enc.data, &mut block, 1024);
        for f in 0..n {
            for (c, o) in out.iter_mut().enumerate() {
                o.push(block[f * channels + c]);
            }
        }
        if n < 1024 {
            break;
        }
    }
    out
}

/// f32 to i16: ×32768, rounded to nearest, clamped (the clip layer's WAV rule).
pub(crate) fn quantise(x: &[f32]) -> Vec<i16> {
    x.iter()
        .map(|&s| {
            let s = if s.is_finite() { s } else { 0.0 };
            (s * 32768.0).round().clamp(-32768.0, 32767.0) as i16
        })
        .collect()
}

pub(crate) fn check_rate(rate: u32) -> Result<(), CodecError> {
    if rate == 0 || rate > 384_000 {
        return Err(CodecError::BadRate(rate));
    }
    Ok(())
}

pub(crate) fn check_loop(lp: LoopPoints, frames: usize) -> Result<(), CodecError> {
    if lp.start >= lp.end || lp.end > frames {
        return Err(CodecError::BadLoop(format!(
            "loop {}..{} must satisfy start < end <= {frames} frames",
            lp.start, lp.end
        )));
    }
    Ok(())
}

/// The energy of `reference` over the energy of the difference, in dB, on i16
/// samples; infinite when they agree. Shared by tests and the benchmark.
pub fn snr_db(reference: &[i16], decoded: &[i16]) -> f64 {
    let n = reference.len().min(decoded.len());
    let (mut sig, mut err) = (0.0f64, 0.0f64);
    for (&r, &d) in reference[..n].iter().zip(&decoded[..n]) {
        sig += f64::from(r) * f64::from(r);
        let e = f64::from(r) - f64::from(d);
        err += e * e;
    }
    if err == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (sig / err).log10()
    }
}
