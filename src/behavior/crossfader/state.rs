//! A playing crossfader: the shared clock, one clip reader per layer, gains and
//! filters per period.

use std::sync::Arc;

use super::bands::{band_gains, BandEq, BANDS};
use super::program::{db_to_gain, neighbours, CrossfaderProgram};
use super::settings::RouteTarget;
use crate::clip::{step_for, ClipReader, CONTROL_FRAMES};
use crate::dsp::filter::LowPass;
use crate::dsp::random::unit;
use crate::interp::Interpolator;

#[derive(Debug, Clone)]
struct LayerState {
    reader: ClipReader,
    filter: Option<[LowPass; 2]>,
    /// Whether the layer sounded in the previous period (else it re-syncs on entry).
    audible: bool,
}

/// A playing crossfader.
#[derive(Debug, Clone)]
pub(crate) struct CrossfaderState {
    prog: Arc<CrossfaderProgram>,
    /// The shared clock: the integral of the drive value over output frames (or of
    /// 1 without pitch-follow). Every phase-locked layer's position is
    /// `offset + tau / key · rate_scale` (mod its loop).
    tau: f64,
    layers: Vec<LayerState>,
    weights: Vec<f64>,
    scratch: Vec<f32>,
    /// Per set: the per-band equaliser of its pair's mix (`auto` law), the band
    /// gains this period (`None`: the set is not crossfading, no band work), and a
    /// period of the set's mix (left then right).
    eqs: Vec<BandEq>,
    eq_gains: Vec<Option<[f32; BANDS]>>,
    set_mix: Vec<f32>,
}

impl CrossfaderState {
    /// A crossfader whose shared clock starts at a random point drawn from `rng`,
    /// so two instances of one behaviour never play in lock-step (which would comb
    /// filter), while one seed always starts in the same place.
    pub(crate) fn new(prog: Arc<CrossfaderProgram>, rng: &mut impl rand::Rng) -> Self {
        let layers = prog
            .layers
            .iter()
            .map(|l| LayerState {
                reader: ClipReader::new(l.clip.clone()),
                filter: l
                    .filtered
                    .then(|| [LowPass::new(prog.filter, prog.filter_q); 2]),
                audible: false,
            })
            .collect();
        let mut s = Self {
            weights: vec![0.0; prog.layers.len()],
            scratch: vec![0.0; 2 * CONTROL_FRAMES],
            eqs: vec![BandEq::new(prog.sample_rate); prog.sets.len()],
            eq_gains: vec![None; prog.sets.len()],
            set_mix: vec![0.0; 2 * CONTROL_FRAMES * prog.sets.len()],
            layers,
            tau: 0.0,
            prog,
        };
        s.restart(rng);
        s
    }

    pub(crate) fn restart(&mut self, rng: &mut impl rand::Rng) {
        // One whole turn of the longest loop, in units of the clock.
        let span = self
            .prog
            .layers
            .iter()
            .map(|l| {
                l.loop_frames * if self.prog.pitch_follow { l.key } else { 1.0 } / l.rate_scale
            })
            .fold(0.0, f64::max);
        self.tau = unit(rng) * span;
        self.eqs.iter_mut().for_each(BandEq::stop);
        for (l, p) in self.layers.iter_mut().zip(&self.prog.layers) {
            l.reader = ClipReader::new(p.clip.clone());
            if p.free_running {
                l.reader.seek_loop(unit(rng) * p.loop_frames);
            }
            l.audible = false;
            if let Some(f) = &mut l.filter {
                f.iter_mut().for_each(LowPass::reset);
            }
        }
    }

    /// Crossfade weight of every layer for drive value `v` and axis value `a`.
    fn compute_weights(&mut self, v: f64, a: f64) {
        self.weights.iter_mut().for_each(|w| *w = 0.0);
        self.eq_gains.iter_mut().for_each(|g| *g = None);
        let prog = &*self.prog;
        let (s_lo, s_hi, s_t) = neighbours(prog.sets.iter().map(|s| s.key), a);
        let (g_lo, g_hi) = match &prog.axis {
            Some((_, law)) if s_lo != s_hi => law.gains(s_t),
            _ => (1.0, 0.0),
        };
        let pair = [(s_lo, g_lo), (s_hi, g_hi)];
        for &(si, sg) in &pair[..if s_lo == s_hi { 1 } else { 2 }] {
            if sg == 0.0 {
                continue;
            }
            let set = &prog.sets[si];
            // Validation refuses a set without layers; never index into one.
            if set.layers.is_empty() {
                continue;
            }
            let (lo, hi, t) = neighbours(set.layers.iter().map(|&i| prog.layers[i].key), v);
            if lo == hi {
                self.weights[set.layers[lo]] += sg;
            } else {
                let (a, b) = set.pairs[lo].gains(t);
                self.weights[set.layers[lo]] += sg * a;
                self.weights[set.layers[hi]] += sg * b;
                if let (Some(bands), super::program::PairLaw::Correlated(rho)) =
                    (&set.bands[lo], &set.pairs[lo])
                {
                    if t > 0.0 && t < 1.0 {
                        self.eq_gains[si] = Some(band_gains(*rho, bands, t));
                    }
                }
            }
        }
    }

    /// Render one control period (`out_l.len() == CONTROL_FRAMES`) into the outputs
    /// (added). `params` are the smoothed parameter values for this period.
    pub(crate) fn render(
        &mut self,
        params: &[f64],
        interp: &Interpolator,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        let frames = out_l.len();
        let v = params[self.prog.drive];
        let a = self.prog.axis.as_ref().map_or(0.0, |(p, _)| params[*p]);
        self.compute_weights(v, a);
        let tau_start = self.tau;
        // The shared clock runs at the drive value with pitch-follow (so that every
        // layer's phase is `tau / key`), else at one per frame.
        let speed = if self.prog.pitch_follow { v } else { 1.0 };
        self.tau += speed * frames as f64;
        let prog = Arc::clone(&self.prog);
        for (si, g) in self.eq_gains.iter().enumerate() {
            if g.is_some() {
                self.set_mix[si * 2 * CONTROL_FRAMES..][..2 * CONTROL_FRAMES].fill(0.0);
            } else {
                self.eqs[si].stop();
            }
        }
        for (i, lp) in prog.layers.iter().enumerate() {
            let (mut db, mut semis, mut cutoff) = (0.0, 0.0, f64::INFINITY);
            for r in prog.routes.iter().filter(|r| r.layers[i]) {
                let y = r.curve.eval(params[r.param]);
                match r.target {
                    RouteTarget::Gain => db += y,
                    RouteTarget::Pitch => semis += y,
                    RouteTarget::Cutoff => cutoff = cutoff.min(y),
                }
            }
            let g = (self.weights[i] * db_to_gain(db)) as f32 * lp.gain * prog.gain;
            let gains = if lp.clip.channel_count() == 1 {
                let angle = (lp.pan + 1.0) * std::f32::consts::FRAC_PI_4;
                [g * angle.cos(), g * angle.sin()]
            } else {
                [g * (1.0 - lp.pan).min(1.0), g * (1.0 + lp.pan).min(1.0)]
            };
            let follow = if prog.pitch_follow { v / lp.key } else { 1.0 };
            let clamped = follow.clamp(lp.rate_limits[0], lp.rate_limits[1]);
            let rate = clamped * (semis / 12.0).exp2() * lp.rate_scale;
            let state = &mut self.layers[i];
            let silent = g == 0.0 && state.reader.gain() == [0.0; 2];
            let locked = !lp.free_running && clamped == follow;
            if silent {
                state.audible = false;
                if !locked {
                    state.reader.skip(step_for(rate), frames);
                }
                continue;
            }
            let mut step = step_for(rate);
            if locked {
                let per_key = if prog.pitch_follow { lp.key } else { 1.0 };
                let phase = |tau: f64| lp.offset + tau / per_key * lp.rate_scale;
                if !state.audible {
                    state.reader.seek_loop(phase(tau_start));
                }
                // Steer the step so the reader lands on the locked phase at the end of
                // the period: no drift, ever, and no jumps (at most ±0.5 % pitch).
                let target = phase(self.tau).rem_euclid(lp.loop_frames);
                let err = wrap_half(
                    target - state.reader.position() - rate * frames as f64,
                    lp.loop_frames,
                );
                let correction = (err / frames as f64).clamp(-0.005 * rate, 0.005 * rate);
                step = step_for(rate + correction);
            }
            state.audible = true;
            // A crossfading set's layers mix into the set's buffer, equalised below.
            let (out_l, out_r): (&mut [f32], &mut [f32]) = if self.eq_gains[lp.set].is_some() {
                let (l, r) = self.set_mix[lp.set * 2 * CONTROL_FRAMES..][..2 * CONTROL_FRAMES]
                    .split_at_mut(CONTROL_FRAMES);
                (&mut l[..frames], &mut r[..frames])
            } else {
                (&mut *out_l, &mut *out_r)
            };
            match &mut state.filter {
                None => state.reader.render(interp, step, gains, out_l, out_r),
                Some(filters) => {
                    let (sl, sr) = self.scratch.split_at_mut(CONTROL_FRAMES);
                    let (sl, sr) = (&mut sl[..frames], &mut sr[..frames]);
                    sl.fill(0.0);
                    sr.fill(0.0);
                    state.reader.render(interp, step, gains, sl, sr);
                    for (f, buf) in filters.iter_mut().zip([&mut *sl, &mut *sr]) {
                        f.set_cutoff(cutoff.min(1e6) as f32, prog.sample_rate as f32);
                        f.process(buf);
                    }
                    out_l.iter_mut().zip(sl.iter()).for_each(|(o, s)| *o += s);
                    out_r.iter_mut().zip(sr.iter()).for_each(|(o, s)| *o += s);
                }
            }
        }
        for (si, g) in self.eq_gains.iter().enumerate() {
            if let Some(g) = g {
                let (l, r) = self.set_mix[si * 2 * CONTROL_FRAMES..][..2 * CONTROL_FRAMES]
                    .split_at_mut(CONTROL_FRAMES);
                let (l, r) = (&mut l[..frames], &mut r[..frames]);
                self.eqs[si].process(g, l, r);
                out_l.iter_mut().zip(l.iter()).for_each(|(o, s)| *o += s);
                out_r.iter_mut().zip(r.iter()).for_each(|(o, s)| *o += s);
            }
        }
    }
}

/// `x` wrapped into `(−len/2, len/2]`.
fn wrap_half(x: f64, len: f64) -> f64 {
    let y = x.rem_euclid(len);
    if y > len / 2.0 {
        y - len
    } else {
        y
    }
}

impl CrossfaderState {
    /// Let `frames` pass unheard (a virtual instance), in O(layers) whatever
    /// `frames`: the shared clock moves on at the drive value in `params`, so
    /// phase-locked layers re-seek to where they would be on their next audible
    /// period; free-running loops advance at their rate.
    pub(crate) fn advance(&mut self, params: &[f64], frames: u64) {
        let v = params[self.prog.drive];
        let speed = if self.prog.pitch_follow { v } else { 1.0 };
        self.tau += speed * frames as f64;
        self.eqs.iter_mut().for_each(BandEq::stop);
        for (state, lp) in self.layers.iter_mut().zip(&self.prog.layers) {
            state.audible = false;
            if lp.free_running {
                let follow = if self.prog.pitch_follow {
                    v / lp.key
                } else {
                    1.0
                };
                let rate = follow.clamp(lp.rate_limits[0], lp.rate_limits[1]) * lp.rate_scale;
                state.reader.skip(step_for(rate), frames as usize);
            }
        }
    }
}
