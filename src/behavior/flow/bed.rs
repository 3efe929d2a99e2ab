//! A flow's bed that never repeats: two plays of the bed's crossfader, each
//! starting at a random point of its loops, take turns. Every few seconds the one
//! playing hands over to the other, freshly started somewhere else, through an
//! equal-power crossfade (the two are unrelated noise, so their powers add).
//!
//! A bed loop alone repeats exactly every turn of its loop (a 4 s rain loop
//! correlated 0.96 with itself 4 s later). Played in random stretches from random
//! points, no two moments a lag apart come from the same place in the loop, so
//! the bed has no period, and it still costs one crossfader except while handing
//! over.

use std::sync::Arc;

use crate::behavior::crossfader::{CrossfaderProgram, CrossfaderState};
use crate::clip::CONTROL_FRAMES;
use crate::dsp::random::unit;
use crate::interp::Interpolator;

/// Shortest and longest stretch one play holds before handing over, seconds.
const HOLD_S: [f64; 2] = [1.2, 2.8];
/// Length of a handover, seconds.
const HANDOVER_S: f64 = 0.5;

/// The bed of a playing flow. Real-time safe after `new`.
#[derive(Debug, Clone)]
pub(crate) struct Bed {
    plays: [CrossfaderState; 2],
    /// The play heard outside a handover.
    current: usize,
    /// Frames until the next handover starts.
    hold: f64,
    /// Frames of the handover done so far; `None` outside one.
    handover: Option<f64>,
    /// Handover length in frames.
    handover_frames: f64,
    rate: f64,
    scratch: [Vec<f32>; 4],
}

impl Bed {
    pub(crate) fn new(prog: Arc<CrossfaderProgram>, rate: f64, rng: &mut impl rand::Rng) -> Self {
        let a = CrossfaderState::new(Arc::clone(&prog), rng);
        let b = CrossfaderState::new(prog, rng);
        let mut bed = Self {
            plays: [a, b],
            current: 0,
            hold: 0.0,
            handover: None,
            handover_frames: (HANDOVER_S * rate).max(1.0),
            rate,
            scratch: std::array::from_fn(|_| vec![0.0; CONTROL_FRAMES]),
        };
        bed.hold = bed.draw_hold(rng);
        bed
    }

    fn draw_hold(&self, rng: &mut impl rand::Rng) -> f64 {
        (HOLD_S[0] + (HOLD_S[1] - HOLD_S[0]) * unit(rng)) * self.rate
    }

    /// Start again as `new` would (the same draws in the same order).
    pub(crate) fn restart(&mut self, rng: &mut impl rand::Rng) {
        for p in &mut self.plays {
            p.restart(rng);
        }
        self.current = 0;
        self.handover = None;
        self.hold = self.draw_hold(rng);
    }

    /// Render one control period, added into the outputs.
    pub(crate) fn render(
        &mut self,
        params: &[f64],
        interp: &Interpolator,
        rng: &mut impl rand::Rng,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        let frames = out_l.len();
        if self.handover.is_none() {
            self.plays[self.current].render(params, interp, out_l, out_r);
            self.hold -= frames as f64;
            if self.hold <= 0.0 {
                // The other play starts afresh at a random point, unheard so far.
                self.plays[1 - self.current].restart(rng);
                self.handover = Some(0.0);
            }
            return;
        }
        let done = self.handover.unwrap_or(0.0);
        let [ol, or, il, ir] = &mut self.scratch;
        let (ol, or, il, ir) = (
            &mut ol[..frames],
            &mut or[..frames],
            &mut il[..frames],
            &mut ir[..frames],
        );
        for b in [&mut *ol, &mut *or, &mut *il, &mut *ir] {
            b.fill(0.0);
        }
        let (outgoing, incoming) = if self.current == 0 {
            let (a, b) = self.plays.split_at_mut(1);
            (&mut a[0], &mut b[0])
        } else {
            let (a, b) = self.plays.split_at_mut(1);
            (&mut b[0], &mut a[0])
        };
        outgoing.render(params, interp, ol, or);
        incoming.render(params, interp, il, ir);
        for i in 0..frames {
            let t = ((done + i as f64 + 0.5) / self.handover_frames).min(1.0);
            let angle = t * std::f64::consts::FRAC_PI_2;
            let (g_in, g_out) = (angle.sin() as f32, angle.cos() as f32);
            out_l[i] += g_out * ol[i] + g_in * il[i];
            out_r[i] += g_out * or[i] + g_in * ir[i];
        }
        let done = done + frames as f64;
        if done >= self.handover_frames {
            self.current = 1 - self.current;
            self.handover = None;
            self.hold = self.draw_hold(rng);
        } else {
            self.handover = Some(done);
        }
    }

    /// Let `frames` pass unheard: a handover under way completes at once.
    pub(crate) fn advance(&mut self, params: &[f64], frames: u64) {
        if self.handover.take().is_some() {
            self.current = 1 - self.current;
        }
        self.plays[self.current].advance(params, frames);
        self.hold -= frames as f64;
    }
}
