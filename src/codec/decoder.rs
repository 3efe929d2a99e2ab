//! The streaming [`Decoder`]: plays a payload from its position onward, loops, and
//! is real-time safe — its state is a few integers per channel, it reads the
//! payload in place, and every read is bounds-checked, so no byte sequence makes it
//! allocate or panic.

use super::LoopPoints;
use super::{
    check_loop, dsp_adpcm, ima, pcm16, ps_adpcm, xbox, Codec, CodecError, CodecExtra, DspChannel,
    Rounding, MAX_CHANNELS, MAX_FRAMES,
};

/// A channel's running decoder state: the last two samples (PS, DSP) or the
/// predictor and step index (IMA, Xbox: `s1` and `index`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct ChannelState {
    pub s1: i32,
    pub s2: i32,
    pub index: i32,
}

/// Where a [`Decoder`] is and what it carries there: the next frame and each
/// channel's history. A few integers, `Copy`: a seek table is a list of these, and
/// a clip reader keeps one to resume decoding where it left off.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderState {
    pos: usize,
    state: [ChannelState; MAX_CHANNELS],
}

impl DecoderState {
    /// The next frame to be decoded.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// The first `channels` channels' histories: all a seek table needs to keep
    /// where it knows the position (12 bytes a channel instead of 32 a state).
    pub(crate) fn channel_states(&self, channels: usize) -> &[ChannelState] {
        &self.state[..channels.min(MAX_CHANNELS)]
    }

    /// The state before frame `pos` with these channel histories (the
    /// [`channel_states`](Self::channel_states) of a state there).
    pub(crate) fn at(pos: usize, channels: &[ChannelState]) -> DecoderState {
        let mut state = [ChannelState::default(); MAX_CHANNELS];
        for (s, c) in state.iter_mut().zip(channels) {
            *s = *c;
        }
        DecoderState { pos, state }
    }
}

/// Where one sample of one channel sits, and how to read it.
pub(crate) struct At<'a> {
    pub data: &'a [u8],
    pub channels: usize,
    pub channel: usize,
    pub frames: usize,
    pub rounding: Rounding,
}

/// Decodes a payload as it plays: continues from its position, jumps to the loop
/// start at the loop end (with the history the hardware would have there), and
/// stops at a one-shot's end.
///
/// Real-time safe: [`decode`](Self::decode), [`seek_start`](Self::seek_start) and
/// [`position`](Self::position) never allocate, lock or block, and never panic on
/// any payload bytes (a payload shorter than its frames ends early).
#[derive(Debug, Clone)]
pub struct Decoder {
    codec: Codec,
    channels: usize,
    frames: usize,
    loop_points: Option<LoopPoints>,
    rounding: Rounding,
    pos: usize,
    state: [ChannelState; MAX_CHANNELS],
    at_loop: [ChannelState; MAX_CHANNELS],
    dsp: [DspChannel; MAX_CHANNELS],
}

impl Decoder {
    /// A decoder for a payload of `frames` frames of `channels` channels, looping
    /// over `loop_points` if given, with the hardware's rounding.
    ///
    /// # Errors
    /// A channel count outside 1..=2, a loop outside the frames, a PS-ADPCM loop
    /// off the 28-frame grid, or extra data that does not fit the codec.
    pub fn new(
        codec: Codec,
        channels: u16,
        frames: usize,
        loop_points: Option<LoopPoints>,
        extra: &CodecExtra,
    ) -> Result<Decoder, CodecError> {
        let ch = usize::from(channels);
        if ch == 0 || ch > MAX_CHANNELS {
            return Err(CodecError::BadChannels(ch));
        }
        if frames > MAX_FRAMES {
            return Err(CodecError::TooLong(frames));
        }
        if let Some(lp) = loop_points {
            check_loop(lp, frames)?;
            if codec == Codec::PsAdpcm
                && (lp.start % ps_adpcm::FRAME_SAMPLES != 0
                    || lp.end % ps_adpcm::FRAME_SAMPLES != 0)
            {
                return Err(CodecError::BadLoop(format!(
                    "ps-adpcm loop {}..{} must start and end on 28-sample frame boundaries",
                    lp.start, lp.end
                )));
            }
        }
        let mut dsp = [DspChannel::default(); MAX_CHANNELS];
        if codec == Codec::DspAdpcm {
            if extra.dsp.len() != ch {
                return Err(CodecError::BadExtra(format!(
                    "dsp-adpcm needs one channel context per channel: {} for {ch} channel(s)",
                    extra.dsp.len()
                )));
            }
            for (d, e) in dsp.iter_mut().zip(&extra.dsp) {
                dsp_adpcm::check_pred_scale(e.pred_scale, "pred_scale")?;
                dsp_adpcm::check_pred_scale(e.loop_pred_scale, "loop_pred_scale")?;
                *d = *e;
            }
        } else if !extra.is_empty() {
            return Err(CodecError::BadExtra(format!(
                "{codec} carries no extra data"
            )));
        }
        let mut dec = Decoder {
            codec,
            channels: ch,
            frames,
            loop_points,
            rounding: Rounding::Hardware,
            pos: 0,
            state: [ChannelState::default(); MAX_CHANNELS],
            at_loop: [ChannelState::default(); MAX_CHANNELS],
            dsp,
        };
        dec.seek_start();
        Ok(dec)
    }

    /// The same decoder computing like `rounding` (to match an independent decoder).
    pub fn with_rounding(mut self, rounding: Rounding) -> Decoder {
        self.rounding = rounding;
        self
    }

    /// Back to the first frame, with the start history.
    pub fn seek_start(&mut self) {
        self.pos = 0;
        for c in 0..self.channels {
            self.state[c] = self.start_state(c);
        }
    }

    fn start_state(&self, c: usize) -> ChannelState {
        match self.codec {
            Codec::DspAdpcm => ChannelState {
                s1: i32::from(self.dsp[c].hist[0]),
                s2: i32::from(self.dsp[c].hist[1]),
                index: 0,
            },
            _ => ChannelState::default(),
        }
    }

    /// Where it is, to [`restore`](Self::restore) later (the loop-start history of
    /// a looped decoder is not part of it).
    pub fn snapshot(&self) -> DecoderState {
        DecoderState {
            pos: self.pos,
            state: self.state,
        }
    }

    /// Continue from `at`, a [`snapshot`](Self::snapshot) of a decoder of the same
    /// payload. Real-time safe; a state from elsewhere decodes garbage, never panics.
    pub fn restore(&mut self, at: &DecoderState) {
        self.pos = at.pos;
        self.state = at.state;
    }

    /// The next frame to be decoded (within the loop once it has wrapped).
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Frames of one pass.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Decode up to `frames` frames (and at most what `out` holds) into `out`,
    /// interleaved, as i16 / 32768. Returns the frames written: all of them for a
    /// looped clip, fewer at a one-shot's end or where the payload runs out.
    pub fn decode(&mut self, data: &[u8], out: &mut [f32], frames: usize) -> usize {
        let ch = self.channels;
        let n = frames.min(out.len() / ch);
        self.run(data, n, |f, c, s| out[f * ch + c] = f32::from(s) / 32768.0)
    }

    /// [`decode`](Self::decode) as i16 samples.
    pub fn decode_i16(&mut self, data: &[u8], out: &mut [i16], frames: usize) -> usize {
        let ch = self.channels;
        let n = frames.min(out.len() / ch);
        self.run(data, n, |f, c, s| out[f * ch + c] = s)
    }

    fn run(&mut self, data: &[u8], n: usize, mut emit: impl FnMut(usize, usize, i16)) -> usize {
        for f in 0..n {
            if let Some(lp) = self.loop_points {
                if self.pos == lp.end {
                    self.pos = lp.start;
                    for c in 0..self.channels {
                        self.state[c] = self.loop_state(c);
                    }
                }
                if self.pos == lp.start {
                    self.at_loop = self.state;
                }
            }
            if self.pos >= self.frames {
                return f;
            }
            for c in 0..self.channels {
                let at = At {
                    data,
                    channels: self.channels,
                    channel: c,
                    frames: self.frames,
                    rounding: self.rounding,
                };
                let st = &mut self.state[c];
                let s = match self.codec {
                    Codec::Pcm16 => pcm16::decode_sample(&at, self.pos),
                    Codec::Ima => ima::decode_sample(&at, st, self.pos),
                    Codec::XboxAdpcm => xbox::decode_sample(&at, st, self.pos),
                    Codec::PsAdpcm => ps_adpcm::decode_sample(&at, st, self.pos),
                    Codec::DspAdpcm => dsp_adpcm::decode_sample(&at, &self.dsp[c], st, self.pos),
                };
                match s {
                    Some(s) => emit(f, c, s),
                    None => return f,
                }
            }
            self.pos += 1;
        }
        n
    }

    /// The state a channel resumes the loop with: DSP loads the header's loop
    /// history (as the hardware does), PS-ADPCM keeps running on from the loop end
    /// (the SPU does), IMA and Xbox resume the state they had at the loop start.
    fn loop_state(&self, c: usize) -> ChannelState {
        match self.codec {
            Codec::DspAdpcm => ChannelState {
                s1: i32::from(self.dsp[c].loop_hist[0]),
                s2: i32::from(self.dsp[c].loop_hist[1]),
                index: 0,
            },
            Codec::PsAdpcm => self.state[c],
            _ => self.at_loop[c],
        }
    }
}
