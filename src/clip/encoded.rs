//! Clips kept in their codec and decoded as they play: a program compiled from a
//! bundle holds the payload bytes (shared with the bundle) and a seek table, not
//! f32 frames.
//!
//! Playback reads an encoded clip exactly as it reads the same payload decoded up
//! front and laid out by [`PlaybackClip::new`]: each kernel call gets a window,
//! decoded on the stack, that holds the very samples (guards included) the PCM
//! layout has around the span, so the kernels make the same calls on the same
//! values and the output is bit for bit the same. Every pass of a loop plays the
//! frames a single decode of the payload gives (the loop start resumes the first
//! pass's history at the loop start, as IMA, Xbox and DSP hardware do; the PS2 SPU
//! instead runs on from the loop end's history, which can differ in the last bits
//! for a few samples after the seam) — that is what makes one seek table serve every
//! pass, and what makes the streamed render equal the decoded one.

use std::ops::Range;
use std::sync::Arc;

use super::playback::{PlaybackClip, Region};
use super::reader::ClipReader;
use super::{Clip, LoopPoints};
use crate::codec::{
    ChannelState, Codec, CodecError, CodecExtra, Decoder, DecoderState, Encoded, MAX_CHANNELS,
};
use crate::interp::{Interpolator, Span, FRAC_BITS, FRAC_ONE, MAX_RATE, PAD};

/// Frames between two entries of the seek table: a seek costs one lookup and at
/// most this many frames of decoding (a few µs), and the table costs 12 bytes per
/// channel per entry — under 2.5 % of the smallest payload (IMA: about 516 bytes
/// per channel per 1024 frames; PS-ADPCM 585, Xbox 567, DSP 585, PCM16 2048).
pub const SEEK_EVERY: usize = 1024;

/// Frames of one window per channel: what a control period reads at the highest
/// rate with the widest sinc (`64 · 8` frames, plus 127 before and 128 after, plus
/// the last position's own frame, is 760).
const WINDOW: usize = crate::clip::CONTROL_FRAMES * MAX_RATE as usize + 2 * PAD;

/// Frames decoded per call into the interleaving scratch.
const CHUNK: usize = 128;

/// A clip's payload, still encoded, with what playing it needs.
///
/// Built at compile time (decodes the payload once for the seek table; allocates
/// the table); read-only and shared between readers after.
#[derive(Debug, Clone)]
pub struct EncodedClip {
    data: Arc<[u8]>,
    range: Range<usize>,
    /// Positioned at frame 0, loop-free: loops are this module's business.
    decoder: Decoder,
    codec: Codec,
    channels: usize,
    frames: usize,
    loop_points: Option<LoopPoints>,
    /// Each channel's history before frame `k · SEEK_EVERY`, for every `k` inside
    /// the clip: `channels` entries per `k` (the position is implied).
    seek: Vec<ChannelState>,
    /// The state before the loop start, on the pass that reaches it from frame 0.
    loop_entry: DecoderState,
}

impl PartialEq for EncodedClip {
    fn eq(&self, other: &Self) -> bool {
        self.payload() == other.payload()
            && self.codec == other.codec
            && self.channels == other.channels
            && self.frames == other.frames
            && self.loop_points == other.loop_points
            && self.seek == other.seek
    }
}

/// What a stretch of a region plays from some frame on: silence (a guard), or
/// `len` consecutive frames of the clip from `start`.
enum Run {
    Zero(usize),
    Frames { start: usize, len: usize },
}

impl EncodedClip {
    /// The clip whose payload is `data[range]`: `frames` frames of `channels`
    /// channels in `codec`, looping over `loop_points`.
    ///
    /// # Errors
    /// What [`Decoder::new`] refuses (channels, loop, extra data), or a range
    /// outside `data`.
    pub fn new(
        data: Arc<[u8]>,
        range: Range<usize>,
        codec: Codec,
        channels: u16,
        frames: usize,
        loop_points: Option<LoopPoints>,
        extra: &CodecExtra,
    ) -> Result<Self, CodecError> {
        if data.get(range.clone()).is_none() {
            return Err(CodecError::BadInput(format!(
                "payload {}..{} lies outside the {} bytes of data",
                range.start,
                range.end,
                data.len()
            )));
        }
        // Validates the loop against the codec (PS-ADPCM's grid) as playback would.
        Decoder::new(codec, channels, frames, loop_points, extra)?;
        let decoder = Decoder::new(codec, channels, frames, None, extra)?;
        let mut clip = Self {
            data,
            range,
            decoder,
            codec,
            channels: usize::from(channels),
            frames,
            loop_points,
            seek: Vec::new(),
            loop_entry: DecoderState::default(),
        };
        clip.build_table();
        Ok(clip)
    }

    /// The clip holding the whole of an encoder's output.
    ///
    /// # Errors
    /// As [`new`](Self::new).
    pub fn from_encoded(e: &Encoded) -> Result<Self, CodecError> {
        Self::new(
            e.data.clone().into(),
            0..e.data.len(),
            e.codec,
            e.channels,
            e.frames,
            e.loop_points,
            &e.extra,
        )
    }

    /// One pass over the payload, keeping the state every [`SEEK_EVERY`] frames
    /// and at the loop start.
    fn build_table(&mut self) {
        let mut dec = self.decoder.clone();
        let payload = self.payload();
        let loop_start = self.loop_points.map(|lp| lp.start);
        let mut seek = Vec::with_capacity(self.frames.div_ceil(SEEK_EVERY) * self.channels);
        let mut loop_entry = dec.snapshot();
        let mut pos = 0;
        while pos < self.frames {
            if pos.is_multiple_of(SEEK_EVERY) {
                seek.extend_from_slice(dec.snapshot().channel_states(self.channels));
            }
            if Some(pos) == loop_start {
                loop_entry = dec.snapshot();
            }
            let mut next = ((pos / SEEK_EVERY + 1) * SEEK_EVERY).min(self.frames);
            if let Some(s) = loop_start.filter(|&s| s > pos) {
                next = next.min(s);
            }
            // A payload that ends early (only a corrupt one) keeps its last state.
            let got = skip(&mut dec, payload, self.channels, next - pos);
            pos = if got == next - pos { next } else { self.frames };
        }
        self.seek = seek;
        self.loop_entry = loop_entry;
    }

    /// The payload bytes.
    pub fn payload(&self) -> &[u8] {
        self.data.get(self.range.clone()).unwrap_or(&[])
    }

    /// Its codec.
    pub fn codec(&self) -> Codec {
        self.codec
    }

    /// Channels (1 or 2).
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Frames of one pass.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The loop, in frames of the payload.
    pub fn loop_points(&self) -> Option<LoopPoints> {
        self.loop_points
    }

    /// Bytes it holds: the payload and the seek table.
    pub fn memory_bytes(&self) -> usize {
        self.range.len() + std::mem::size_of_val(self.seek.as_slice())
    }

    /// The whole pass decoded to f32, planar: what `codec::decode_all` gives (for
    /// compile-time analysis and for laying the clip out as PCM).
    pub fn decode_all(&self) -> Vec<Vec<f32>> {
        let mut dec = self.decoder.clone();
        let mut out = vec![Vec::with_capacity(self.frames); self.channels];
        let mut block = [0.0f32; MAX_CHANNELS * CHUNK];
        loop {
            let n = dec.decode(self.payload(), &mut block, CHUNK);
            for f in 0..n {
                for (c, o) in out.iter_mut().enumerate() {
                    o.push(block[f * self.channels + c]);
                }
            }
            if n < CHUNK {
                break;
            }
        }
        out
    }

    /// The clip decoded, as a [`Clip`] named `name` at `sample_rate`.
    pub fn to_clip(&self, name: &str, sample_rate: f64) -> Clip {
        Clip {
            name: name.to_owned(),
            sample_rate,
            channels: self.decode_all(),
            loop_points: self.loop_points,
        }
    }

    /// Frames in the intro region (before the loop, or the whole one-shot) and in
    /// the loop, as [`PlaybackClip::new`] lays them out.
    pub(super) fn regions(&self) -> (Region, Option<Region>) {
        match self.loop_points {
            Some(lp) => (Region::encoded(lp.start), Some(Region::encoded(lp.len()))),
            None => (Region::encoded(self.frames), None),
        }
    }

    /// What frame `i` of the intro (`in_loop` false) or the loop region plays, and
    /// for how long, with the guards [`PlaybackClip::new`] gives: silence before the
    /// intro and after a one-shot, the loop's continuation after the intro, the
    /// loop's own tail and head around the loop.
    fn run_at(&self, in_loop: bool, i: isize) -> Run {
        let tail = |lp: LoopPoints, j: usize| {
            let j = j % lp.len();
            Run::Frames {
                start: lp.start + j,
                len: lp.len() - j,
            }
        };
        match self.loop_points {
            Some(lp) if in_loop => tail(lp, i.rem_euclid(lp.len() as isize) as usize),
            _ if i < 0 => Run::Zero(i.unsigned_abs()),
            Some(lp) if (i as usize) < lp.start => Run::Frames {
                start: i as usize,
                len: lp.start - i as usize,
            },
            Some(lp) => tail(lp, i as usize - lp.start),
            None if (i as usize) < self.frames => Run::Frames {
                start: i as usize,
                len: self.frames - i as usize,
            },
            None => Run::Zero(usize::MAX),
        }
    }

    /// Bring `dec` to just before frame `c`: nothing if it is there, the loop entry
    /// at the loop start, decoding on if it is a little behind, else the nearest
    /// seek-table entry and decoding on from it.
    fn seek(&self, dec: &mut Decoder, payload: &[u8], c: usize) {
        let at = dec.position();
        if at == c {
            return;
        }
        if self.loop_points.is_some_and(|lp| lp.start == c) {
            dec.restore(&self.loop_entry);
            return;
        }
        if at < c && c - at < SEEK_EVERY {
            skip(dec, payload, self.channels, c - at);
            return;
        }
        let k = c / SEEK_EVERY;
        match self.seek.get(k * self.channels..(k + 1) * self.channels) {
            Some(s) => dec.restore(&DecoderState::at(k * SEEK_EVERY, s)),
            None => dec.seek_start(),
        }
        let at = dec.position();
        if at < c {
            skip(dec, payload, self.channels, c - at);
        }
    }

    /// Fill `win[..channels][..len]` with frames `a .. a + len` of the region
    /// (`in_loop`), starting the decoder from `cursor`; leave in `cursor` the state
    /// before region frame `keep` (or wherever decoding stopped, if it never got
    /// there) — the next call starts near it.
    fn fill(
        &self,
        cursor: &mut DecoderState,
        in_loop: bool,
        a: isize,
        len: usize,
        keep: isize,
        win: &mut [[f32; WINDOW]; MAX_CHANNELS],
    ) {
        let payload = self.payload();
        let ch = self.channels;
        let mut dec = self.decoder.clone();
        dec.restore(cursor);
        let mut kept = false;
        let mut scratch = [0.0f32; MAX_CHANNELS * CHUNK];
        let (mut i, mut done) = (a, 0usize);
        while done < len {
            let mut k = len - done;
            if !kept && keep > i {
                k = k.min((keep - i) as usize);
            }
            match self.run_at(in_loop, i) {
                Run::Zero(z) => {
                    k = k.min(z);
                    for w in win.iter_mut().take(ch) {
                        w[done..done + k].fill(0.0);
                    }
                    if !kept && keep == i {
                        kept = true;
                    }
                }
                Run::Frames { start, len: run } => {
                    k = k.min(run);
                    self.seek(&mut dec, payload, start);
                    if !kept && keep == i {
                        *cursor = dec.snapshot();
                        kept = true;
                    }
                    let mut got = 0;
                    while got < k {
                        let m = (k - got).min(CHUNK);
                        let n = dec.decode(payload, &mut scratch[..ch * m], m);
                        for (c, w) in win.iter_mut().enumerate().take(ch) {
                            for f in 0..n {
                                w[done + got + f] = scratch[f * ch + c];
                            }
                        }
                        if n < m {
                            // Only a corrupt payload ends early: silence for the rest.
                            for w in win.iter_mut().take(ch) {
                                w[done + got + n..done + k].fill(0.0);
                            }
                            break;
                        }
                        got += m;
                    }
                }
            }
            done += k;
            i += k as isize;
        }
        if !kept {
            *cursor = dec.snapshot();
        }
    }
}

/// Decode and drop `frames` frames; the frames actually decoded.
fn skip(dec: &mut Decoder, payload: &[u8], channels: usize, frames: usize) -> usize {
    let mut scratch = [0.0f32; MAX_CHANNELS * CHUNK];
    let mut done = 0;
    while done < frames {
        let m = (frames - done).min(CHUNK);
        let n = dec.decode(payload, &mut scratch[..channels * m], m);
        done += n;
        if n < m {
            break;
        }
    }
    done
}

impl PlaybackClip {
    /// A clip played from its encoded payload (see the module documentation).
    pub fn encoded(name: &str, sample_rate: f64, clip: EncodedClip) -> Arc<Self> {
        let (intro, looped) = clip.regions();
        Arc::new(Self {
            name: name.to_owned(),
            sample_rate,
            intro,
            looped,
            encoded: Some(Arc::new(clip)),
        })
    }

    /// The clip laid out as f32 frames: itself, or an encoded clip decoded (for
    /// compile-time analysis that reads the samples; allocates).
    pub fn pcm(self: &Arc<Self>) -> Arc<Self> {
        match &self.encoded {
            None => Arc::clone(self),
            Some(e) => PlaybackClip::new(&e.to_clip(&self.name, self.sample_rate), 0),
        }
    }
}

impl ClipReader {
    /// [`render_into`](ClipReader::render) for an encoded clip: the same pieces,
    /// slopes and spans as the PCM path, each span read from a window decoded on the
    /// stack. Real-time safe: the window and the decoder are on the stack.
    pub(super) fn render_encoded(
        &mut self,
        interp: &Interpolator,
        step: u32,
        gain: [f32; 2],
        out_l: &mut [f32],
        mut out_r: Option<&mut [f32]>,
    ) {
        let frames = out_l.len();
        let (d, max_frames) = self.call_bounds(step, gain, frames);
        let (before, after) = interp.reach(step);
        // The most any step reads before a position: where the decoder is kept
        // between calls, so that the next call only decodes forward.
        let keep_back = interp.reach(u32::MAX).0 as isize;
        // The last position a window can serve (never binding for a control period
        // at up to `MAX_RATE`, so the pieces are the PCM path's).
        let last_max = (WINDOW - before - after - 1) as u64;
        let mut win = [[0.0f32; WINDOW]; MAX_CHANNELS];
        let mut done = 0;
        while done < frames && !self.finished {
            let end = (self.region().frames() as u64) << FRAC_BITS;
            let Some(enc) = self.clip.encoded.as_deref() else {
                return;
            };
            let mut n = (frames - done).min(max_frames);
            if step > 0 && self.pos + u64::from(step) * n as u64 > end {
                let to_end = (end - self.pos).div_ceil(u64::from(step));
                n = n.min(to_end as usize);
            }
            let first = (self.pos >> FRAC_BITS) as usize;
            let frac = (self.pos & u64::from(FRAC_ONE - 1)) as u32;
            if step > 0 {
                let fit = (((last_max + 1) << FRAC_BITS) - 1 - u64::from(frac)) / u64::from(step);
                n = n.min(fit as usize + 1);
            }
            let last = ((u64::from(frac) + u64::from(step) * (n as u64 - 1)) >> FRAC_BITS) as usize;
            let a = first as isize - before as isize;
            let len = before + last + after + 1;
            let next = ((self.pos + u64::from(step) * n as u64) >> FRAC_BITS) as isize - keep_back;
            enc.fill(
                &mut self.cursor,
                self.in_loop,
                a,
                len,
                next.max(a),
                &mut win,
            );
            let span = Span {
                start: before,
                frac,
                step,
            };
            let [rl, rr] = self.slopes(d, done);
            let ol = &mut out_l[done..done + n];
            let [w0, w1] = &win;
            match (enc.channels, out_r.as_deref_mut()) {
                (1, Some(or)) => {
                    interp.mix_pan(&w0[..len], span, rl, rr, ol, &mut or[done..done + n])
                }
                (_, Some(or)) => {
                    interp.mix(&w0[..len], span, rl, ol);
                    interp.mix(&w1[..len], span, rr, &mut or[done..done + n]);
                }
                (_, None) => interp.mix(&w0[..len], span, rl, ol),
            }
            self.pos += u64::from(step) * n as u64;
            done += n;
            self.wrap();
        }
        self.gain = gain;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::{encode, EncodeOptions};
    use crate::interp::Interpolation;

    /// A looped and a one-shot clip of each codec, played through every tier at
    /// rates from 0.3 to 8 with seeks: the same samples as the decoded layout.
    #[test]
    fn streamed_reads_equal_decoded_reads() {
        let x: Vec<f32> = (0..5000)
            .map(|i| (i as f32 * 0.031).sin() * 0.6 + (i as f32 * 0.17).cos() * 0.2)
            .collect();
        let y: Vec<f32> = x.iter().map(|v| -0.5 * v).collect();
        for codec in Codec::ALL {
            for (chans, lp) in [
                (1, None),
                (
                    2,
                    Some(LoopPoints {
                        start: 1400,
                        end: 4200,
                    }),
                ),
                (
                    1,
                    Some(LoopPoints {
                        start: 0,
                        end: 2800,
                    }),
                ),
            ] {
                let planar: Vec<&[f32]> = [&x[..], &y[..]][..chans].to_vec();
                let e = encode(codec, &planar, 48_000, lp, &EncodeOptions::default()).unwrap();
                let enc = EncodedClip::from_encoded(&e).unwrap();
                let pcm = PlaybackClip::new(&enc.to_clip("t", 48_000.0), 0);
                let streamed = PlaybackClip::encoded("t", 48_000.0, enc);
                for kind in [
                    Interpolation::Nearest,
                    Interpolation::Linear,
                    Interpolation::Cubic,
                    Interpolation::Sinc,
                ] {
                    let interp = Interpolator::new(kind);
                    let (mut a, mut b) = (
                        ClipReader::new(pcm.clone()),
                        ClipReader::new(streamed.clone()),
                    );
                    for p in 0..300usize {
                        if p % 97 == 50 {
                            a.seek_loop(p as f64 * 37.3);
                            b.seek_loop(p as f64 * 37.3);
                        }
                        let step = crate::clip::step_for(0.3 + (p % 11) as f64 * 0.8);
                        let g = [0.5 + (p % 3) as f32 * 0.1, 0.4];
                        let (mut l1, mut r1) = ([0.0f32; 64], [0.0f32; 64]);
                        let (mut l2, mut r2) = ([0.0f32; 64], [0.0f32; 64]);
                        a.render(&interp, step, g, &mut l1, &mut r1);
                        b.render(&interp, step, g, &mut l2, &mut r2);
                        let bits = |v: &[f32]| v.iter().map(|s| s.to_bits()).collect::<Vec<_>>();
                        assert_eq!(
                            bits(&l1),
                            bits(&l2),
                            "{codec} {chans} {lp:?} {kind:?} period {p}"
                        );
                        assert_eq!(
                            bits(&r1),
                            bits(&r2),
                            "{codec} {chans} {lp:?} {kind:?} period {p}"
                        );
                        assert_eq!(a.is_finished(), b.is_finished());
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod cursor_tests {
    use super::*;
    use crate::codec::{encode, EncodeOptions};

    /// Each window leaves the decoder at the frame the next window starts from
    /// (`keep`), so playing a streamed clip decodes every frame about once. Left
    /// anywhere past it, the next window cannot run the decoder backwards and
    /// starts again from the seek table's entry before it: up to `SEEK_EVERY`
    /// (1024) frames decoded again for every 64-frame control period, several
    /// times the work of each streamed voice on the audio thread, for the same
    /// samples.
    #[test]
    fn a_window_leaves_the_decoder_where_the_next_one_starts() {
        let x: Vec<f32> = (0..6000).map(|i| (i as f32 * 0.013).sin() * 0.5).collect();
        for codec in Codec::ALL {
            let e = encode(codec, &[&x[..]], 48_000, None, &EncodeOptions::default()).unwrap();
            let enc = EncodedClip::from_encoded(&e).unwrap();
            let mut win = [[0.0f32; WINDOW]; MAX_CHANNELS];
            let mut cursor = DecoderState::default();
            // Windows of 200 frames, each keeping the decoder 100 frames in,
            // across two seek-table entries (1024, 2048).
            for a in (900..2300).step_by(100) {
                enc.fill(&mut cursor, false, a, 200, a + 100, &mut win);
                assert_eq!(
                    cursor.position(),
                    a as usize + 100,
                    "{codec}: window at {a} kept the decoder at {}",
                    cursor.position()
                );
            }
            // And the samples are the clip's, read on from there.
            let all = enc.decode_all();
            assert_eq!(&win[0][..200], &all[0][2200..2400], "{codec}");
        }
    }
}
