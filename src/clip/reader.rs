//! The clip reader: one playback of a [`PlaybackClip`], with a rate, a gain ramp per channel
//! and its position carried exactly between calls.

use std::sync::Arc;

use crate::clip::playback::{PlaybackClip, Region};
use crate::clip::CONTROL_FRAMES;
use crate::codec::DecoderState;
use crate::interp::{
    Interpolator, PanVoice, Slope, Span, FRAC_BITS, FRAC_ONE, MANY_FRAMES, MAX_RATE, MAX_SPAN, PAD,
};

/// Voices handed to one batched kernel call at most ([`ClipReader::render_many`]).
const BATCH: usize = 16;
const _: () = assert!(MANY_FRAMES == CONTROL_FRAMES);

/// The fixed-point step for a playback rate, clamped to `0 ..= MAX_RATE`.
pub fn step_for(rate: f64) -> u32 {
    let x = rate.clamp(0.0, MAX_RATE) * f64::from(FRAC_ONE);
    // `x.round() as u32` without the `round` call the baseline x86-64 target makes
    // (no SSE4.1): for 0 ≤ x ≤ 2^25 the integer part `i` is exact, so is `x − i`, and
    // rounding half away from zero is `i + (x − i ≥ ½)`, bit for bit (a NaN rate
    // gives 0 either way). Every crossfader layer and voice asks for it each period.
    let i = x as u32;
    i + u32::from(x - f64::from(i) >= 0.5)
}

/// Whole-period mono voices waiting for one batched kernel call, for a caller that
/// mixes its readers in its own order ([`ClipReader::period_voice`]): pushing voices
/// and flushing before anything else touches the outputs adds them exactly as
/// `render` on each reader in push order would.
pub(crate) struct VoiceBatch<'c> {
    voices: [PanVoice<'c>; BATCH],
    n: usize,
}

impl<'c> VoiceBatch<'c> {
    pub(crate) fn new() -> Self {
        Self {
            voices: [PanVoice::SILENT; BATCH],
            n: 0,
        }
    }

    /// Queue `v`; a full batch is mixed into the outputs (one control period each).
    pub(crate) fn push(
        &mut self,
        v: PanVoice<'c>,
        interp: &Interpolator,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        self.voices[self.n] = v;
        self.n += 1;
        if self.n == BATCH {
            self.flush(interp, out_l, out_r);
        }
    }

    /// Mix the queued voices into the outputs and empty the batch.
    pub(crate) fn flush(&mut self, interp: &Interpolator, out_l: &mut [f32], out_r: &mut [f32]) {
        let n = std::mem::take(&mut self.n);
        let voices = &self.voices[..n];
        if let (true, Ok(l), Ok(r)) = (
            n > 1,
            <&mut [f32; CONTROL_FRAMES]>::try_from(&mut *out_l),
            <&mut [f32; CONTROL_FRAMES]>::try_from(&mut *out_r),
        ) {
            interp.mix_pan_many(voices, l, r);
            return;
        }
        // One voice (a batch would only add a pass over the outputs), or not a period.
        for v in voices {
            let [gl, gr] = v.gains;
            interp.mix_pan(v.src, v.span, gl, gr, out_l, out_r);
        }
    }
}

/// One playback of a clip: intro, then loop (forever) or end.
///
/// `render` is real-time safe: it never allocates, locks or blocks.
#[derive(Debug, Clone)]
pub struct ClipReader {
    pub(super) clip: Arc<PlaybackClip>,
    pub(super) in_loop: bool,
    /// Position within the current region, in 2^-FRAC_BITS frames.
    pub(super) pos: u64,
    pub(super) gain: [f32; 2],
    pub(super) finished: bool,
    /// For an encoded clip, where its decoder was left (`encoded.rs`).
    pub(super) cursor: DecoderState,
}

impl ClipReader {
    /// A reader at the start of `clip`, silent (its gains ramp from 0).
    pub fn new(clip: Arc<PlaybackClip>) -> Self {
        let in_loop = clip.intro.frames() == 0 && clip.looped.is_some();
        Self {
            clip,
            in_loop,
            pos: 0,
            gain: [0.0; 2],
            finished: false,
            cursor: DecoderState::default(),
        }
    }

    /// The clip.
    pub fn clip(&self) -> &Arc<PlaybackClip> {
        &self.clip
    }

    /// Whether a one-shot has played to its end.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Current gains (left, right) — the end of the last ramp.
    pub fn gain(&self) -> [f32; 2] {
        self.gain
    }

    /// Jump the gains (no ramp): the next [`render`](Self::render) starts from them.
    pub fn set_gain(&mut self, gain: [f32; 2]) {
        self.gain = gain;
    }

    /// Position in frames within the current region (intro or loop).
    pub fn position(&self) -> f64 {
        self.pos as f64 / f64::from(FRAC_ONE)
    }

    /// Jump into the loop at `frames` (wrapped into the loop). No effect on a one-shot.
    pub fn seek_loop(&mut self, frames: f64) {
        if let Some(len) = self.clip.loop_frames() {
            let f = frames.rem_euclid(len as f64);
            self.in_loop = true;
            self.finished = false;
            self.pos = ((f * f64::from(FRAC_ONE)).round() as u64) % ((len as u64) << FRAC_BITS);
        }
    }

    pub(super) fn region(&self) -> &Region {
        self.region_in(&self.clip)
    }

    /// A render call's set-up, shared by the PCM and streamed paths: the gains'
    /// step per frame towards `gain` over `frames`, and the most frames one kernel
    /// call may cover at `step`.
    pub(super) fn call_bounds(
        &self,
        step: u32,
        gain: [f32; 2],
        frames: usize,
    ) -> ([f32; 2], usize) {
        let inv = 1.0 / frames as f32;
        let d = [
            (gain[0] - self.gain[0]) * inv,
            (gain[1] - self.gain[1]) * inv,
        ];
        // The division below bounds a kernel call's span; a period usually does not
        // need it (the span is far below `MAX_SPAN`), so it is skipped when a
        // multiplication shows it cannot bind: same bound, less time.
        let span_total = u64::from(step) * frames as u64;
        let max_frames = if span_total <= u64::from(MAX_SPAN) << FRAC_BITS {
            frames
        } else {
            ((u64::from(MAX_SPAN) << FRAC_BITS) / u64::from(step)) as usize
        };
        (d, max_frames)
    }

    /// Left and right gain ramps from the period's start gain, `done` frames into
    /// it, moving by `d` per frame (the streamed and the PCM paths share them, so
    /// both feed the kernels the same values).
    pub(super) fn slopes(&self, d: [f32; 2], done: usize) -> [Slope; 2] {
        let k = done as f32;
        [0, 1].map(|c| Slope {
            start: self.gain[c] + d[c] * k,
            step: d[c],
        })
    }

    /// The region of `clip` (this reader's clip) the reader is in.
    fn region_in<'c>(&self, clip: &'c PlaybackClip) -> &'c Region {
        match (&clip.looped, self.in_loop) {
            (Some(l), true) => l,
            _ => &clip.intro,
        }
    }

    /// Move past the end of the current region: into (or around) the loop, or finish.
    pub(super) fn wrap(&mut self) {
        loop {
            let end = (self.region().frames() as u64) << FRAC_BITS;
            if self.pos < end {
                return;
            }
            match self.clip.loop_frames() {
                Some(len) if len > 0 => {
                    if self.in_loop {
                        self.pos %= end;
                    } else {
                        self.pos -= end;
                        self.in_loop = true;
                    }
                }
                _ => {
                    self.finished = true;
                    self.pos = end;
                    return;
                }
            }
        }
    }

    /// Advance `frames` at `step` without producing sound (an inaudible voice).
    pub fn skip(&mut self, step: u32, frames: usize) {
        if self.finished {
            return;
        }
        self.pos += u64::from(step) * frames as u64;
        self.wrap();
    }

    /// Add `out_l.len()` frames into `out_l`/`out_r` at fixed-point `step` (see
    /// [`step_for`]), ramping the gains linearly from their current values to
    /// `gain`. A mono clip is panned by the two gains; a stereo clip sends its left
    /// channel through the left gain and its right through the right.
    ///
    /// Real-time safe. A voice whose gains are and stay zero only advances.
    pub fn render(
        &mut self,
        interp: &Interpolator,
        step: u32,
        gain: [f32; 2],
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        let frames = out_l.len().min(out_r.len());
        self.render_into(
            interp,
            step,
            gain,
            &mut out_l[..frames],
            Some(&mut out_r[..frames]),
        );
    }

    /// Add `out.len()` frames of a mono clip into one buffer at fixed-point `step`,
    /// ramping the gain from its current value to `gain` (the right gain is kept at
    /// zero). For particles that are filtered before they are panned: half the work
    /// of [`render`](Self::render). A stereo clip contributes its left channel.
    ///
    /// Real-time safe.
    pub fn render_mono(&mut self, interp: &Interpolator, step: u32, gain: f32, out: &mut [f32]) {
        self.render_into(interp, step, [gain, 0.0], out, None);
    }

    /// Render one control period of many voices into `out_l` / `out_r`: the same
    /// result, bit for bit, as [`render`](Self::render) on each reader in order with
    /// `voice(i)`'s step and gains, but mono voices that need no wrap inside the
    /// period (nearly all of them) go to the kernels in batches, which keep the
    /// outputs in registers from voice to voice ([`Interpolator::mix_pan_many`]).
    /// `voice` is asked twice per reader and must answer the same.
    ///
    /// Real-time safe.
    pub fn render_many(
        interp: &Interpolator,
        readers: &mut [ClipReader],
        voice: impl Fn(usize) -> (u32, [f32; 2]),
        out_l: &mut [f32; CONTROL_FRAMES],
        out_r: &mut [f32; CONTROL_FRAMES],
    ) {
        let mut i = 0;
        while i < readers.len() {
            // The run of batchable voices from `i` (at most `BATCH`).
            let mut j = i;
            {
                let all: &[ClipReader] = readers;
                let mut batch = [PanVoice::SILENT; BATCH];
                while j < all.len() && j - i < BATCH {
                    let (step, gain) = voice(j);
                    let Some(v) = all[j].whole_period(step, gain) else {
                        break;
                    };
                    batch[j - i] = v;
                    j += 1;
                }
                match j - i {
                    0 => {}
                    // One voice: a batch would only add a pass over the outputs.
                    1 => {
                        let [gl, gr] = batch[0].gains;
                        interp.mix_pan(batch[0].src, batch[0].span, gl, gr, out_l, out_r);
                    }
                    n => interp.mix_pan_many(&batch[..n], out_l, out_r),
                }
            }
            for (k, r) in readers.iter_mut().enumerate().take(j).skip(i) {
                let (step, gain) = voice(k);
                r.advance_period(step, gain);
            }
            if j == i {
                let (step, gain) = voice(i);
                readers[i].render(interp, step, gain, out_l, out_r);
                j = i + 1;
            }
            i = j;
        }
    }

    /// The one kernel call [`render`](Self::render) would make for a control period
    /// at `step` ramping to `gain`, if it makes exactly one `mix_pan`: a mono clip,
    /// playing and audible, whose period stays inside the current region and inside
    /// `MAX_SPAN`. Its span and slopes are computed as `render_into` computes them.
    #[inline]
    fn whole_period(&self, step: u32, gain: [f32; 2]) -> Option<PanVoice<'_>> {
        self.period_voice(&self.clip, step, gain)
    }

    /// [`whole_period`](Self::whole_period) reading the samples from `clip`, which
    /// must be this reader's clip: the voice then borrows the caller's clip rather
    /// than the reader, so the reader can be advanced ([`advance_period`](Self::advance_period))
    /// while its voice waits in a [`VoiceBatch`].
    #[inline]
    pub(crate) fn period_voice<'c>(
        &self,
        clip: &'c PlaybackClip,
        step: u32,
        gain: [f32; 2],
    ) -> Option<PanVoice<'c>> {
        debug_assert!(
            std::ptr::eq(clip, &*self.clip),
            "period_voice: another clip"
        );
        if self.finished || (self.gain == [0.0; 2] && gain == [0.0; 2]) {
            return None;
        }
        let region = self.region_in(clip);
        let [mono] = region.channels.as_slice() else {
            return None;
        };
        let end = (region.frames() as u64) << FRAC_BITS;
        let span_total = u64::from(step) * CONTROL_FRAMES as u64;
        if span_total > u64::from(MAX_SPAN) << FRAC_BITS || self.pos + span_total > end {
            return None;
        }
        let inv = 1.0 / CONTROL_FRAMES as f32;
        let d = [
            (gain[0] - self.gain[0]) * inv,
            (gain[1] - self.gain[1]) * inv,
        ];
        let k = 0.0f32;
        Some(PanVoice {
            src: mono.samples(),
            span: Span {
                start: PAD + (self.pos >> FRAC_BITS) as usize,
                frac: (self.pos & u64::from(FRAC_ONE - 1)) as u32,
                step,
            },
            gains: [
                Slope {
                    start: self.gain[0] + d[0] * k,
                    step: d[0],
                },
                Slope {
                    start: self.gain[1] + d[1] * k,
                    step: d[1],
                },
            ],
        })
    }

    /// What [`render`](Self::render) does to the reader's state over a control period
    /// whose voice [`period_voice`](Self::period_voice) gave: the position moves on
    /// (through a wrap at the region's end) and the gains reach `gain`.
    #[inline]
    pub(crate) fn advance_period(&mut self, step: u32, gain: [f32; 2]) {
        self.pos += u64::from(step) * CONTROL_FRAMES as u64;
        self.wrap();
        self.gain = gain;
    }

    fn render_into(
        &mut self,
        interp: &Interpolator,
        step: u32,
        gain: [f32; 2],
        out_l: &mut [f32],
        mut out_r: Option<&mut [f32]>,
    ) {
        let frames = out_l.len();
        if frames == 0 {
            return;
        }
        if self.finished || (self.gain == [0.0; 2] && gain == [0.0; 2]) {
            self.skip(step, frames);
            self.gain = gain;
            return;
        }
        if self.clip.encoded.is_some() {
            self.render_encoded(interp, step, gain, out_l, out_r);
            return;
        }
        let (d, max_frames) = self.call_bounds(step, gain, frames);
        let mut done = 0;
        while done < frames && !self.finished {
            let region = self.region();
            let end = (region.frames() as u64) << FRAC_BITS;
            let mut n = (frames - done).min(max_frames);
            if step > 0 && self.pos + u64::from(step) * n as u64 > end {
                let to_end = (end - self.pos).div_ceil(u64::from(step));
                n = n.min(to_end as usize);
            }
            let span = Span {
                start: PAD + (self.pos >> FRAC_BITS) as usize,
                frac: (self.pos & u64::from(FRAC_ONE - 1)) as u32,
                step,
            };
            let [rl, rr] = self.slopes(d, done);
            let ol = &mut out_l[done..done + n];
            match (region.channels.as_slice(), out_r.as_deref_mut()) {
                ([mono], Some(or)) => {
                    interp.mix_pan(mono.samples(), span, rl, rr, ol, &mut or[done..done + n])
                }
                ([left, right, ..], Some(or)) => {
                    interp.mix(left.samples(), span, rl, ol);
                    interp.mix(right.samples(), span, rr, &mut or[done..done + n]);
                }
                ([first, ..], None) => interp.mix(first.samples(), span, rl, ol),
                ([], _) => {}
            }
            self.pos += u64::from(step) * n as u64;
            done += n;
            self.wrap();
        }
        self.gain = gain;
    }
}

impl ClipReader {
    /// How many whole control periods from now, at most `max`, one [`render`](Self::render)
    /// call at `step` can cover with the reader's gains held where they are (`gain` is
    /// its current gain): a mono clip in memory, audible, whose span stays strictly
    /// inside the current region (no loop wrap, no end: nothing about the voice
    /// changes) and inside `MAX_SPAN`. Such a call gives the same bits as one
    /// `render` per period: positions are exact fixed point and the gains' slope is 0.
    /// 0 when the voice cannot be held steady for even one period.
    pub(crate) fn steady_periods(&self, step: u32, gain: [f32; 2], max: usize) -> usize {
        if self.finished || gain != self.gain || gain == [0.0; 2] || self.clip.encoded.is_some() {
            return 0;
        }
        let region = self.region();
        if region.channels.len() != 1 {
            return 0;
        }
        let end = (region.frames() as u64) << FRAC_BITS;
        let per_period = u64::from(step) * CONTROL_FRAMES as u64;
        if per_period == 0 {
            // A voice at rate 0 reads one position for ever; rare: not held.
            return 0;
        }
        // Periods `n` with `pos + n·per_period < end`, and a span within `MAX_SPAN`.
        let left = end.saturating_sub(self.pos + 1);
        let by_end = left / per_period;
        let by_span = (u64::from(MAX_SPAN) << FRAC_BITS) / per_period;
        by_end.min(by_span).min(max as u64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clip::{Clip, LoopPoints};
    use crate::interp::Interpolation;

    fn looped(data: Vec<f32>) -> Arc<PlaybackClip> {
        let n = data.len();
        PlaybackClip::new(
            &Clip {
                name: "t".into(),
                sample_rate: 48_000.0,
                channels: vec![data],
                loop_points: Some(LoopPoints { start: 0, end: n }),
            },
            0,
        )
    }

    /// `step_for` is the rounded fixed-point rate it always was (`round`, half away
    /// from zero), at halves, near halves, the clamps and a sweep of rates.
    #[test]
    fn step_for_rounds_as_round_does() {
        let want = |rate: f64| (rate.clamp(0.0, MAX_RATE) * f64::from(FRAC_ONE)).round() as u32;
        let one = f64::from(FRAC_ONE);
        let mut rates = vec![0.0, -0.0, -1.0, 8.0, 9.0, f64::NAN, f64::INFINITY, 1.0];
        for k in [1u32, 2, 3, 1000, 4_194_303, 33_554_431] {
            let half = (f64::from(k) + 0.5) / one;
            rates.extend([half, half.next_up(), half.next_down()]);
        }
        rates.extend((0..100_000).map(|i| f64::from(i) * 8.1e-5 + 1e-9 * f64::from(i % 7)));
        for r in rates {
            assert_eq!(step_for(r), want(r), "rate {r}");
        }
    }

    #[test]
    fn a_loop_plays_round_and_round_at_unit_rate() {
        let clip = looped((0..10).map(|i| i as f32).collect());
        let mut v = ClipReader::new(clip);
        v.gain = [1.0, 1.0];
        let interp = Interpolator::new(Interpolation::Linear);
        let (mut l, mut r) = (vec![0.0; 25], vec![0.0; 25]);
        v.render(&interp, FRAC_ONE, [1.0, 1.0], &mut l, &mut r);
        let want: Vec<f32> = (0..25).map(|i| (i % 10) as f32).collect();
        assert_eq!(l, want);
        assert_eq!(r, want);
    }

    #[test]
    fn render_mono_matches_the_left_of_a_hard_left_render() {
        let clip = looped((0..50).map(|i| (i as f32 * 0.37).sin()).collect());
        let interp = Interpolator::new(Interpolation::Cubic);
        let (mut a, mut b) = (ClipReader::new(clip.clone()), ClipReader::new(clip));
        let (mut l, mut r, mut m) = (vec![0.0; 77], vec![0.0; 77], vec![0.0; 77]);
        let step = step_for(1.37);
        a.render(&interp, step, [0.8, 0.0], &mut l, &mut r);
        b.render_mono(&interp, step, 0.8, &mut m);
        assert_eq!(l, m);
        assert!(r.iter().all(|&x| x == 0.0));
        assert_eq!(a.position(), b.position());
    }

    /// `render_many` is `render` reader after reader, bit for bit, through loop seams,
    /// one-shots ending mid-period, stereo clips and silent voices.
    #[test]
    fn render_many_is_render_voice_after_voice() {
        let mono = looped((0..1000).map(|i| (i as f32 * 0.37).sin()).collect());
        let short = looped((0..90).map(|i| (i as f32 * 0.21).cos()).collect());
        let stereo = PlaybackClip::new(
            &Clip {
                name: "s".into(),
                sample_rate: 48_000.0,
                channels: vec![vec![0.5; 300], vec![-0.25; 300]],
                loop_points: None,
            },
            0,
        );
        let one_shot = PlaybackClip::new(
            &Clip {
                name: "o".into(),
                sample_rate: 48_000.0,
                channels: vec![(0..200).map(|i| i as f32 / 200.0).collect()],
                loop_points: None,
            },
            0,
        );
        let clips = [mono, short, stereo, one_shot];
        let readers: Vec<ClipReader> = (0..40)
            .map(|i| {
                let mut r = ClipReader::new(clips[i % 4].clone());
                r.seek_loop(i as f64 * 13.7);
                r
            })
            .collect();
        let voice = |p: usize| {
            move |i: usize| {
                let step = step_for(0.6 + 0.09 * ((i * 7 + p) % 23) as f64);
                // Every fifth voice is silent in even periods.
                let g = if i.is_multiple_of(5) && p.is_multiple_of(2) {
                    0.0
                } else {
                    0.3 + 0.01 * i as f32
                };
                (step, [g, 0.7 * g])
            }
        };
        for kind in [
            Interpolation::Linear,
            Interpolation::Cubic,
            Interpolation::Sinc,
        ] {
            let interp = Interpolator::new(kind);
            let (mut a, mut b) = (readers.clone(), readers.clone());
            for p in 0..40 {
                let (mut l, mut r) = ([0.1f32; CONTROL_FRAMES], [-0.1f32; CONTROL_FRAMES]);
                let (mut l2, mut r2) = (l, r);
                for (i, v) in a.iter_mut().enumerate() {
                    let (step, gain) = voice(p)(i);
                    v.render(&interp, step, gain, &mut l, &mut r);
                }
                ClipReader::render_many(&interp, &mut b, voice(p), &mut l2, &mut r2);
                let bits = |x: &[f32]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&l), bits(&l2), "{kind:?} period {p} left");
                assert_eq!(bits(&r), bits(&r2), "{kind:?} period {p} right");
                for (x, y) in a.iter().zip(&b) {
                    assert_eq!(x.position(), y.position());
                    assert_eq!(x.is_finished(), y.is_finished());
                }
            }
        }
    }

    #[test]
    fn a_one_shot_finishes_and_then_costs_nothing() {
        let clip = PlaybackClip::new(
            &Clip {
                name: "t".into(),
                sample_rate: 48_000.0,
                channels: vec![vec![1.0; 10]],
                loop_points: None,
            },
            0,
        );
        let mut v = ClipReader::new(clip);
        v.gain = [1.0, 1.0];
        let interp = Interpolator::new(Interpolation::Nearest);
        let (mut l, mut r) = (vec![0.0; 16], vec![0.0; 16]);
        v.render(&interp, FRAC_ONE, [1.0, 1.0], &mut l, &mut r);
        assert!(v.is_finished());
        assert_eq!(&l[..10], &[1.0; 10]);
        assert_eq!(&l[10..], &[0.0; 6]);
    }
}
