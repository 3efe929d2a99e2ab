//! Clips laid out for the interpolating kernels: guard samples around every region
//! so that no kernel ever needs a bounds check or a wrap inside its loop.

use std::sync::Arc;

use super::encoded::EncodedClip;
use super::Clip;
use crate::interp::PAD;

/// One channel's samples with [`PAD`] guard samples on each side.
#[derive(Debug, Clone, PartialEq)]
pub struct Padded {
    data: Vec<f32>,
    frames: usize,
}

impl Padded {
    fn new(body: &[f32], before: &dyn Fn(usize) -> f32, after: &dyn Fn(usize) -> f32) -> Self {
        let mut data = Vec::with_capacity(body.len() + 2 * PAD);
        data.extend((0..PAD).map(|i| before(PAD - i)));
        data.extend_from_slice(body);
        data.extend((0..PAD).map(after));
        Self {
            data,
            frames: body.len(),
        }
    }

    /// The whole buffer, guards included; frame `i` of the body is at `PAD + i`.
    pub fn samples(&self) -> &[f32] {
        &self.data
    }

    /// Frames in the body.
    pub fn frames(&self) -> usize {
        self.frames
    }
}

/// A region of a clip (its intro, its loop, or the whole of a one-shot), per channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// One padded buffer per channel; none when the clip is encoded (its samples
    /// are decoded as it plays).
    pub channels: Vec<Padded>,
    frames: usize,
}

impl Region {
    fn pcm(channels: Vec<Padded>) -> Self {
        let frames = channels.first().map_or(0, Padded::frames);
        Self { channels, frames }
    }

    /// The region of an encoded clip: its length only.
    pub(super) fn encoded(frames: usize) -> Self {
        Self {
            channels: Vec::new(),
            frames,
        }
    }

    /// Frames in the region.
    pub fn frames(&self) -> usize {
        self.frames
    }
}

/// A clip ready to play: an optional intro, then either a loop or the end.
///
/// Built at compile time (allocates); read-only and shared between voices after.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaybackClip {
    /// Name of the source clip.
    pub name: String,
    /// Exact rate of the content in Hz.
    pub sample_rate: f64,
    /// Frames before the loop (the whole clip for a one-shot). May be empty.
    pub intro: Region,
    /// The loop, guarded by its own tail before and its own head after, so reads
    /// across the seam see the periodic continuation.
    pub looped: Option<Region>,
    /// The payload the regions are decoded from as they play, for a clip kept
    /// encoded (then the regions hold no samples).
    pub encoded: Option<Arc<EncodedClip>>,
}

impl PlaybackClip {
    /// Lay out `clip`. With `crossfade_frames > 0` and a loop, the last frames of the
    /// loop are crossfaded (equal power) into the material just before its start —
    /// from the intro, or from the loop's own head when the loop starts at 0, in
    /// which case the loop shrinks by that many frames — so an imperfect loop
    /// becomes seamless.
    pub fn new(clip: &Clip, crossfade_frames: usize) -> Arc<Self> {
        let loop_points = clip.loop_points;
        let channels = clip.channels.len();
        let zero = |_: usize| 0.0f32;
        let mut intro = Vec::with_capacity(channels);
        let mut looped = Vec::with_capacity(channels);
        for ch in &clip.channels {
            match loop_points {
                None => intro.push(Padded::new(ch, &zero, &zero)),
                Some(lp) => {
                    let body = crossfaded_loop(ch, lp.start, lp.end, crossfade_frames);
                    let n = body.len();
                    let head = |i: usize| body[i % n];
                    let tail = |i: usize| body[(n - i % n) % n];
                    let start = lp.end - n;
                    intro.push(Padded::new(&ch[..start], &zero, &head));
                    looped.push(Padded::new(&body, &tail, &head));
                }
            }
        }
        Arc::new(Self {
            name: clip.name.clone(),
            sample_rate: clip.sample_rate,
            intro: Region::pcm(intro),
            looped: loop_points.map(|_| Region::pcm(looped)),
            encoded: None,
        })
    }

    /// Number of channels (1 or 2).
    pub fn channel_count(&self) -> usize {
        match &self.encoded {
            Some(e) => e.channels(),
            None => self.intro.channels.len(),
        }
    }

    /// Bytes its samples take: the padded f32 buffers, or the encoded payload and
    /// its seek table (the payload is shared with the bundle it came from).
    pub fn memory_bytes(&self) -> usize {
        match &self.encoded {
            Some(e) => e.memory_bytes(),
            None => self
                .intro
                .channels
                .iter()
                .chain(self.looped.iter().flat_map(|r| &r.channels))
                .map(|p| std::mem::size_of_val(p.samples()))
                .sum(),
        }
    }

    /// Loop length in frames, if looped.
    pub fn loop_frames(&self) -> Option<usize> {
        self.looped.as_ref().map(Region::frames)
    }
}

/// The loop body `ch[start..end]`, with its last `xf` frames crossfaded into what
/// precedes `start` (or, when nothing does, into its own first `xf` frames, which
/// are then dropped from the loop).
fn crossfaded_loop(ch: &[f32], start: usize, end: usize, xf: usize) -> Vec<f32> {
    let len = end - start;
    let xf = xf.min(len / 2);
    if xf == 0 {
        return ch[start..end].to_vec();
    }
    let (body_start, pre_start) = if start >= xf {
        (start, start - xf)
    } else {
        // Loop the region [start + xf, end): its end fades into [start, start + xf),
        // which is exactly what precedes the new loop start.
        (start + xf, start)
    };
    let mut body = ch[body_start..end].to_vec();
    let n = body.len();
    for j in 0..xf {
        let t = (j as f32 + 0.5) / xf as f32;
        let (fade_out, fade_in) = (
            (t * std::f32::consts::FRAC_PI_2).cos(),
            (t * std::f32::consts::FRAC_PI_2).sin(),
        );
        let k = n - xf + j;
        body[k] = body[k] * fade_out + ch[pre_start + j] * fade_in;
    }
    body
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clip::LoopPoints;

    fn clip(data: Vec<f32>, lp: Option<LoopPoints>) -> Clip {
        Clip {
            name: "t".into(),
            sample_rate: 48_000.0,
            channels: vec![data],
            loop_points: lp,
        }
    }

    #[test]
    fn loop_guards_hold_the_periodic_continuation() {
        let data: Vec<f32> = (0..100).map(|i| i as f32).collect();
        let pc = PlaybackClip::new(&clip(data, Some(LoopPoints { start: 10, end: 60 })), 0);
        let lp = &pc.looped.as_ref().unwrap().channels[0];
        let s = lp.samples();
        assert_eq!(lp.frames(), 50);
        assert_eq!(s[PAD], 10.0);
        assert_eq!(s[PAD - 1], 59.0, "guard before the loop is its tail");
        assert_eq!(s[PAD + 50], 10.0, "guard after the loop is its head");
        assert_eq!(s[PAD + 50 + 60], 20.0, "guards wrap around short loops");
        let intro = &pc.intro.channels[0];
        assert_eq!(intro.frames(), 10);
        assert_eq!(
            intro.samples()[PAD + 10],
            10.0,
            "the intro runs on into the loop"
        );
        assert_eq!(intro.samples()[PAD - 1], 0.0);
    }

    #[test]
    fn loop_crossfade_removes_the_seam_jump() {
        // A ramp loops with a jump of 99 at its seam; crossfaded over 20 frames, the
        // seam itself steps by about one ramp step and the fade spreads the
        // remaining difference over its 20 frames.
        let data: Vec<f32> = (0..100).map(|i| i as f32).collect();
        let pc = PlaybackClip::new(&clip(data, Some(LoopPoints { start: 0, end: 100 })), 20);
        let lp = &pc.looped.as_ref().unwrap().channels[0];
        assert_eq!(lp.frames(), 80);
        let s = &lp.samples()[PAD - 1..PAD + 81];
        let seam = (s[1] - s[0]).abs();
        assert!(seam < 4.0, "seam jump {seam}");
        let worst = s
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f32::max);
        assert!(worst < 99.0 / 10.0, "worst jump {worst}");
    }
}
