//! A playing crossfader: the shared clock, one clip reader per layer, gains and
//! filters per period.

use std::sync::Arc;

use super::band_eq::BandEq;
use super::bands::BANDS;
use super::program::{db_to_gain, neighbours, CrossfaderProgram};
use super::settings::RouteTarget;
use crate::clip::{step_for, ClipReader, VoiceBatch, CONTROL_FRAMES};
use crate::dsp::filter::LowPass;
use crate::dsp::random::unit;
use crate::interp::Interpolator;

#[derive(Debug, Clone)]
struct LayerState {
    reader: ClipReader,
    filter: Option<[LowPass; 2]>,
    /// Equal-power pan of a mono layer, `[cos, sin]` of its pan angle: fixed, so
    /// computed once rather than every period.
    pan: [f32; 2],
    /// Whether the layer sounded in the previous period (else it re-syncs on entry).
    audible: bool,
    /// The last quiet advance's rate (its bits) and `step_for` of it: a rate-clamped
    /// layer holds its limit's rate period after period, so one `step_for` serves.
    /// Starts as (NaN, 0), which is what `step_for` gives NaN.
    quiet_step: (u64, u32),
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
    /// Each route's curve output this period: evaluated once, read by every layer it
    /// applies to (a route's value does not depend on the layer).
    route_values: Vec<f64>,
    /// Per route, the bits of the parameter value its curve was last evaluated
    /// at (`None` before the first period): an unmoved parameter reuses it.
    route_inputs: Vec<Option<u64>>,
    /// The bits of the drive and axis values `weights` and `eq_gains` were computed
    /// for: while neither moves (a settled engine) they stand.
    weights_for: Option<(u64, u64)>,
    /// The last `db_to_gain` computed, as (dB, gain), kept from period to period.
    last_db: Option<(f64, f64)>,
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
                pan: {
                    let angle = (l.pan + 1.0) * std::f32::consts::FRAC_PI_4;
                    [angle.cos(), angle.sin()]
                },
                audible: false,
                quiet_step: (f64::NAN.to_bits(), 0),
            })
            .collect();
        let mut s = Self {
            weights: vec![0.0; prog.layers.len()],
            route_values: vec![0.0; prog.routes.len()],
            route_inputs: vec![None; prog.routes.len()],
            weights_for: None,
            last_db: None,
            scratch: vec![0.0; 4 * CONTROL_FRAMES],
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
                if let Some(law) = &set.bands[lo] {
                    if t > 0.0 && t < 1.0 {
                        self.eq_gains[si] = Some(law.gains(t));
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
        // Weights, curves and gains are functions of the parameter values alone, so
        // values that did not move since the last period give the same results.
        let key = (v.to_bits(), a.to_bits());
        if self.weights_for != Some(key) {
            self.compute_weights(v, a);
            self.weights_for = Some(key);
        }
        let tau_start = self.tau;
        // The shared clock runs at the drive value with pitch-follow (so that every
        // layer's phase is `tau / key`), else at one per frame.
        let speed = if self.prog.pitch_follow { v } else { 1.0 };
        self.tau += speed * frames as f64;
        let prog = Arc::clone(&self.prog);
        for ((y, at), r) in self
            .route_values
            .iter_mut()
            .zip(&mut self.route_inputs)
            .zip(&prog.routes)
        {
            let x = params[r.param];
            if *at != Some(x.to_bits()) {
                *y = r.curve.eval(x);
                *at = Some(x.to_bits());
            }
        }
        // `db_to_gain` of the last layer's dB: layers sharing their gain routes (the
        // usual case) share one `powf`, with the same result.
        let mut last_db = self.last_db;
        let mut pending = Pending {
            count: 0,
            layers: [(0, 0.0, None); 2],
        };
        let rate_hz = prog.sample_rate as f32;
        // Unfiltered layers waiting for one kernel call, and the buffer they go to
        // (`Some(None)`: the outputs; `Some(Some(set))`: that set's mix).
        let mut batch = VoiceBatch::new();
        let mut batch_target: Option<Option<usize>> = None;
        let whole = frames == CONTROL_FRAMES;
        for (si, g) in self.eq_gains.iter().enumerate() {
            if g.is_some() {
                self.set_mix[si * 2 * CONTROL_FRAMES..][..2 * CONTROL_FRAMES].fill(0.0);
            } else {
                self.eqs[si].stop();
            }
        }
        for (i, lp) in prog.layers.iter().enumerate() {
            // A layer out of the crossfade and already at zero gain (most of them,
            // most periods: 2–4 of the car engine's 14 sound) is silent this period
            // whatever its routes say: validation keeps every gain finite (the gain
            // routes boost by at most +24 dB together, `gain_db` within −120..=24),
            // so its weight 0 makes its gain exactly 0. It skips the route sums, the
            // gain and the pan: a phase-locked one only forgets it sounded (it
            // re-syncs on entry), a free-running or rate-clamped one advances at its
            // rate. The same decisions and reader positions as the full path below,
            // which these layers would reach with `g == 0`
            // (`quiet_layers_take_the_full_paths_bits`).
            if !full_path_only()
                && self.weights[i] == 0.0
                && self.layers[i].reader.gain() == [0.0; 2]
            {
                let state = &mut self.layers[i];
                state.audible = false;
                let follow = if prog.pitch_follow { v / lp.key } else { 1.0 };
                let clamped = follow.clamp(lp.rate_limits[0], lp.rate_limits[1]);
                if lp.free_running || clamped != follow {
                    let semis = prog
                        .routes
                        .iter()
                        .zip(&self.route_values)
                        .filter(|(r, _)| r.layers[i] && r.target == RouteTarget::Pitch)
                        .fold(0.0, |s, (_, &y)| s + y);
                    let rate = pitched(clamped, semis, lp.rate_scale);
                    if state.quiet_step.0 != rate.to_bits() {
                        state.quiet_step = (rate.to_bits(), step_for(rate));
                    }
                    state.reader.skip(state.quiet_step.1, frames);
                }
                continue;
            }
            let (mut db, mut semis, mut cutoff) = (0.0, 0.0, f64::INFINITY);
            for (r, &y) in prog.routes.iter().zip(&self.route_values) {
                if !r.layers[i] {
                    continue;
                }
                match r.target {
                    RouteTarget::Gain => db += y,
                    RouteTarget::Pitch => semis += y,
                    RouteTarget::Cutoff => cutoff = cutoff.min(y),
                }
            }
            let state = &mut self.layers[i];
            let follow = if prog.pitch_follow { v / lp.key } else { 1.0 };
            let clamped = follow.clamp(lp.rate_limits[0], lp.rate_limits[1]);
            let locked = !lp.free_running && clamped == follow;
            let gain_of_db = match last_db {
                Some((d, g)) if d.to_bits() == db.to_bits() => g,
                _ => {
                    let g = db_to_gain(db);
                    last_db = Some((db, g));
                    g
                }
            };
            let g = (self.weights[i] * gain_of_db) as f32 * lp.gain * prog.gain;
            let gains = if lp.clip.channel_count() == 1 {
                let [c, s] = state.pan;
                [g * c, g * s]
            } else {
                [g * (1.0 - lp.pan).min(1.0), g * (1.0 + lp.pan).min(1.0)]
            };
            let rate = pitched(clamped, semis, lp.rate_scale);
            let silent = g == 0.0 && state.reader.gain() == [0.0; 2];
            if silent {
                state.audible = false;
                if !locked {
                    state.reader.skip(step_for(rate), frames);
                }
                continue;
            }
            // A locked layer's step is steered below; only the others play at `rate`.
            let mut step = if locked { 0 } else { step_for(rate) };
            if locked {
                let per_key = if prog.pitch_follow { lp.key } else { 1.0 };
                let phase = |tau: f64| lp.offset + tau / per_key * lp.rate_scale;
                if !state.audible {
                    state.reader.seek_loop(phase(tau_start));
                }
                // Steer the step so the reader lands on the locked phase at the end of
                // the period: no drift, ever, and no jumps (at most ±0.5 % pitch).
                let target = rem_euclid(phase(self.tau), lp.loop_frames);
                let err = wrap_half(
                    target - state.reader.position() - rate * frames as f64,
                    lp.loop_frames,
                );
                let correction = (err / frames as f64).clamp(-0.005 * rate, 0.005 * rate);
                step = step_for(rate + correction);
            }
            state.audible = true;
            // Where the layer goes: a crossfading set's layers into the set's
            // buffer (equalised below), the others into the outputs.
            let target = self.eq_gains[lp.set].is_some().then_some(lp.set);
            let filtered = self.layers[i].filter.is_some();
            // Earlier filtered layers reach their buffers before an unfiltered layer,
            // as they always have (after the batch's, which came before them), and
            // before a filtered one when both of their places are taken.
            if pending.count == 2 || (!filtered && pending.count > 0) {
                if let Some(t) = batch_target {
                    let (ol, or) = buffers(&mut self.set_mix, out_l, out_r, t, frames);
                    batch.flush(interp, ol, or);
                }
                pending.flush(
                    &mut self.layers,
                    &mut self.scratch,
                    &mut self.set_mix,
                    out_l,
                    out_r,
                    rate_hz,
                );
            }
            if !filtered {
                // The batch holds one buffer's voices: another buffer empties it.
                if let Some(t) = batch_target.filter(|&t| t != target) {
                    let (ol, or) = buffers(&mut self.set_mix, out_l, out_r, t, frames);
                    batch.flush(interp, ol, or);
                }
                batch_target = Some(target);
                let (ol, or) = buffers(&mut self.set_mix, out_l, out_r, target, frames);
                let reader = &mut self.layers[i].reader;
                match whole
                    .then(|| reader.period_voice(&lp.clip, step, gains))
                    .flatten()
                {
                    // A mono layer playing the whole period inside its loop (nearly
                    // always): it waits for one kernel call with the buffer's other
                    // such layers, which adds them in order ([`VoiceBatch`]).
                    Some(voice) => {
                        batch.push(voice, interp, ol, or);
                        reader.advance_period(step, gains);
                    }
                    None => {
                        batch.flush(interp, ol, or);
                        reader.render(interp, step, gains, ol, or);
                    }
                }
            } else {
                // Filtered: rendered now, filtered two at a time (two recursions
                // share each sample's wait) when flushed, then added in layer order.
                let slot =
                    &mut self.scratch[2 * pending.count * CONTROL_FRAMES..][..2 * CONTROL_FRAMES];
                let (sl, sr) = slot.split_at_mut(CONTROL_FRAMES);
                let (sl, sr) = (&mut sl[..frames], &mut sr[..frames]);
                sl.fill(0.0);
                sr.fill(0.0);
                self.layers[i].reader.render(interp, step, gains, sl, sr);
                pending.layers[pending.count] = (i, cutoff, target);
                pending.count += 1;
            }
        }
        self.last_db = last_db;
        if let Some(t) = batch_target {
            let (ol, or) = buffers(&mut self.set_mix, out_l, out_r, t, frames);
            batch.flush(interp, ol, or);
        }
        pending.flush(
            &mut self.layers,
            &mut self.scratch,
            &mut self.set_mix,
            out_l,
            out_r,
            rate_hz,
        );
        // Both sets of the second axis crossfading (the usual case between two
        // sets): their equalisers run side by side, the same sums in the same order.
        let mut crossfading = self
            .eq_gains
            .iter()
            .enumerate()
            .filter_map(|(si, g)| g.as_ref().map(|g| (si, g)));
        if let (Some((sa, ga)), Some((sb, gb)), None) =
            (crossfading.next(), crossfading.next(), crossfading.next())
        {
            // `sa < sb`: the sets in order, as the loop below adds them.
            let (eqs_a, eqs_b) = self.eqs.split_at_mut(sb);
            let (mix_a, mix_b) = self.set_mix.split_at_mut(sb * 2 * CONTROL_FRAMES);
            fn half(m: &mut [f32], frames: usize) -> (&mut [f32], &mut [f32]) {
                let (l, r) = m[..2 * CONTROL_FRAMES].split_at_mut(CONTROL_FRAMES);
                (&mut l[..frames], &mut r[..frames])
            }
            BandEq::process_two_into(
                [&mut eqs_a[sa], &mut eqs_b[0]],
                [ga, gb],
                [
                    half(&mut mix_a[sa * 2 * CONTROL_FRAMES..], frames),
                    half(mix_b, frames),
                ],
                out_l,
                out_r,
            );
            return;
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

/// The buffers a layer goes to: a crossfading set's mix (`Some(set)`), or the
/// outputs (`None`), `frames` long.
fn buffers<'a>(
    set_mix: &'a mut [f32],
    out_l: &'a mut [f32],
    out_r: &'a mut [f32],
    target: Option<usize>,
    frames: usize,
) -> (&'a mut [f32], &'a mut [f32]) {
    match target {
        Some(set) => {
            let (ml, mr) = set_mix[set * 2 * CONTROL_FRAMES..][..2 * CONTROL_FRAMES]
                .split_at_mut(CONTROL_FRAMES);
            (&mut ml[..frames], &mut mr[..frames])
        }
        None => (out_l, out_r),
    }
}

/// Filtered layers of a period rendered into the scratch slots but not yet filtered:
/// two are filtered together ([`LowPass::process_two_pairs`]), then each is added
/// to its buffer (the outputs, or its crossfading set's mix) in layer order, so
/// every sum is the one layer-by-layer rendering gives.
struct Pending {
    count: usize,
    /// (layer, cutoff in Hz, crossfading set or `None` for the outputs) per
    /// scratch slot.
    layers: [(usize, f64, Option<usize>); 2],
}

impl Pending {
    fn flush(
        &mut self,
        layers: &mut [LayerState],
        scratch: &mut [f32],
        set_mix: &mut [f32],
        out_l: &mut [f32],
        out_r: &mut [f32],
        rate_hz: f32,
    ) {
        let frames = out_l.len();
        let count = std::mem::take(&mut self.count);
        let [(a, _, _), (b, _, _)] = self.layers;
        let (s0, s1) = scratch.split_at_mut(2 * CONTROL_FRAMES);
        let (l0, r0) = s0.split_at_mut(CONTROL_FRAMES);
        let (l1, r1) = s1[..2 * CONTROL_FRAMES].split_at_mut(CONTROL_FRAMES);
        let (l0, r0, l1, r1) = (
            &mut l0[..frames],
            &mut r0[..frames],
            &mut l1[..frames],
            &mut r1[..frames],
        );
        tune(&self.layers[..count], layers, rate_hz);
        match count {
            1 => {
                let Some(fa) = layers[a].filter.as_mut() else {
                    return;
                };
                LowPass::process_pair(fa, l0, r0);
            }
            2 => {
                // Slots fill in layer order, so `a < b`.
                let (lo, hi) = layers.split_at_mut(b);
                let (Some(fa), Some(fb)) = (lo[a].filter.as_mut(), hi[0].filter.as_mut()) else {
                    return;
                };
                LowPass::process_two_pairs(fa, fb, [&mut *l0, &mut *r0, &mut *l1, &mut *r1]);
            }
            _ => return,
        }
        let slots: [(&[f32], &[f32]); 2] = [(l0, r0), (l1, r1)];
        for ((sl, sr), &(_, _, target)) in slots[..count].iter().zip(&self.layers) {
            let (ol, or) = match target {
                Some(set) => {
                    let (ml, mr) = set_mix[set * 2 * CONTROL_FRAMES..][..2 * CONTROL_FRAMES]
                        .split_at_mut(CONTROL_FRAMES);
                    (&mut ml[..frames], &mut mr[..frames])
                }
                None => (&mut *out_l, &mut *out_r),
            };
            ol.iter_mut().zip(sl.iter()).for_each(|(o, s)| *o += s);
            or.iter_mut().zip(sr.iter()).for_each(|(o, s)| *o += s);
        }
    }
}

/// Tune the filters of the waiting layers `slots` (layer, cutoff in Hz, target)
/// to their cutoffs this period. A layer's two filters are tuned once
/// ([`LowPass::tune_pair`]), and a layer at the previous one's cutoff (a cutoff
/// route over a set gives all its layers one) copies its coefficients: the same
/// bits as `set_cutoff` on each filter (one function of the same inputs), with one
/// `tan` where there were four.
fn tune(slots: &[(usize, f64, Option<usize>)], layers: &mut [LayerState], rate_hz: f32) {
    let mut previous: Option<(f32, [LowPass; 2])> = None;
    for &(i, cutoff, _) in slots {
        let Some(f) = layers[i].filter.as_mut() else {
            continue;
        };
        let fc = cutoff.min(1e6) as f32;
        let copied = previous.is_some_and(|(p, tuned)| {
            p.to_bits() == fc.to_bits()
                && f[0].copy_tuning(&tuned[0])
                && f[1].copy_tuning(&tuned[1])
        });
        if !copied {
            LowPass::tune_pair(f, fc, rate_hz);
        }
        previous = Some((fc, *f));
    }
}

/// A layer's playback rate: its clamped pitch-follow rate, shifted by its pitch
/// routes' `semis` and scaled to the output rate.
#[inline(always)]
fn pitched(clamped: f64, semis: f64, rate_scale: f64) -> f64 {
    // No pitch route (the usual case): 2^0 is exactly 1, without the call.
    let shift = if semis == 0.0 {
        1.0
    } else {
        (semis / 12.0).exp2()
    };
    clamped * shift * rate_scale
}

/// Whether quiet layers take the full path too (tests compare the two; always
/// false outside them).
#[cfg(not(test))]
#[inline(always)]
fn full_path_only() -> bool {
    false
}

#[cfg(test)]
thread_local! {
    static FULL_PATH_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

#[cfg(test)]
fn full_path_only() -> bool {
    FULL_PATH_ONLY.with(std::cell::Cell::get)
}

/// `x.rem_euclid(len)` bit for bit (`len` > 0), without the `fmod` call where
/// `x` > 0 and the CPU has FMA (a locked layer's phase, every period). `fmod` here
/// is a software loop whose time grows with `x / len`, so with the shared clock,
/// which only grows. `n = ⌊x / len⌋` may come out one off through the division's
/// rounding, so the candidate `x − n·len`, formed exactly by one fused
/// multiply-add when `n` is right (the remainder is then `fmod`'s, which is always
/// representable), is kept only inside `[0, len)`; a wrong `n` puts the exact value
/// at least `len` away from there, which no rounding brings back, and those take
/// `fmod`. (Hardware FMA, not `f64::mul_add`: on the baseline target that is a
/// call into a software fused multiply-add.)
#[inline]
fn rem_euclid(x: f64, len: f64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if x > 0.0 && crate::dsp::simd::Isa::detect() >= crate::dsp::simd::Isa::Avx2 {
        // Truncation is the floor for `x / len` ≥ 0; past `u64` it saturates, a
        // wrong `n` the range check below refuses.
        let n = (x / len) as u64 as f64;
        // SAFETY: `Isa::Avx2` is detected only where the CPU runs AVX2 and FMA.
        let r = unsafe { minus_product_plus(n, len, x) };
        if (0.0..len).contains(&r) {
            return r;
        }
    }
    x.rem_euclid(len)
}

/// `c − a·b` rounded once.
///
/// # Safety
/// The CPU must run FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
unsafe fn minus_product_plus(a: f64, b: f64, c: f64) -> f64 {
    use std::arch::x86_64::*;
    _mm_cvtsd_f64(_mm_fnmadd_sd(_mm_set_sd(a), _mm_set_sd(b), _mm_set_sd(c)))
}

/// `x` wrapped into `(−len/2, len/2]` (`len` > 0).
fn wrap_half(x: f64, len: f64) -> f64 {
    // `x.rem_euclid(len)`, without the `fmod` call where `|x| < len` (the usual
    // case: a period's phase error is a few frames): there `fmod` returns `x`
    // itself, so the result is `rem_euclid`'s bit for bit.
    let r = if x.abs() < len { x } else { x % len };
    let y = if r < 0.0 { r + len } else { r };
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dsp::filter::FilterKind;

    /// The car engine, and the car engine with a pitch route on its `on` set (so
    /// those layers run free), rendered with quiet layers skipping the full path and
    /// without: bit for bit the same. The automation holds the rpm low for a second
    /// (the upper layers out of the crossfade for ~750 periods, those keyed above
    /// 1600 rpm rate-clamped, so they advance while quiet), then sweeps it to the top
    /// and back (every layer enters, some after hundreds of quiet periods) while the
    /// load toggles (whole sets go quiet and come back).
    #[test]
    fn quiet_layers_take_the_full_paths_bits() {
        use crate::{Behavior, CompileOptions, Program, Quality};
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let path = root.join("behaviors/car_engine.toml");
        let text = std::fs::read_to_string(&path).expect("car_engine");
        let pitched = format!(
            "{text}\n[[crossfader.route]]\nparameter = \"load\"\ntarget = \"pitch\"\nset = \"on\"\n\
             curve = {{ shape = \"linear\", from = [0.0, 1.0], to = [0.0, 0.7] }}\n"
        );
        for (name, source) in [
            ("car_engine", text.as_str()),
            ("with a pitch route", &pitched),
        ] {
            let behavior = Behavior::parse(source, &path).expect("parses");
            let program = Program::compile(
                &behavior,
                &CompileOptions {
                    sample_rate: 48_000.0,
                    quality: Quality::Game,
                },
            )
            .expect("compiles");
            let (rpm, load) = (
                program.param_id("rpm").unwrap(),
                program.param_id("load").unwrap(),
            );
            let render = |full: bool| {
                FULL_PATH_ONLY.with(|f| f.set(full));
                let mut inst = program.instance(7);
                let mut out = Vec::new();
                let mut block = vec![0.0f32; 2 * 256];
                for b in 0..1000usize {
                    let r = match b {
                        0..=187 => 800.0,
                        188..=500 => 800.0 + (b - 188) as f64 * 20.0,
                        _ => 7000.0 - (b - 500) as f64 * 12.0,
                    };
                    inst.set_param(rpm, r).unwrap();
                    inst.set_param(load, if (b / 90) % 2 == 0 { 1.0 } else { 0.0 })
                        .unwrap();
                    inst.process(&mut block);
                    out.extend(block.iter().map(|s| s.to_bits()));
                }
                FULL_PATH_ONLY.with(|f| f.set(false));
                out
            };
            let (fast, full) = (render(false), render(true));
            assert!(
                full.iter().any(|&s| f32::from_bits(s).abs() > 1e-3),
                "{name}: sounds"
            );
            let first = fast.iter().zip(&full).position(|(a, b)| a != b);
            assert_eq!(first, None, "{name}: first differing sample");
        }
    }

    /// `rem_euclid` against `f64::rem_euclid`, bit for bit: phases from small to
    /// hours of clock, exact multiples of the loop and their neighbours (where the
    /// division rounds `n` one off), zeros, negatives, NaN and infinities.
    #[test]
    fn rem_euclid_is_fmods() {
        let mut xs = vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            5e-324,
            1e300,
            -3.5,
        ];
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        for len in [48_001.25f64, 1.0, 0.3, 96_000.0, 12_345.678_9] {
            for k in [1.0f64, 2.0, 3.0, 1e3, 1e6, 1e9, 1e12, 4503599627370496.0] {
                let x = k * len;
                xs.extend([x, x.next_up(), x.next_down(), x + 0.5, x - 0.5]);
            }
            for _ in 0..20_000 {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                let m = (seed >> 11) as f64 / (1u64 << 53) as f64;
                xs.push(m * len * 10f64.powi((seed % 14) as i32));
            }
            for &x in &xs {
                let (got, want) = (rem_euclid(x, len), x.rem_euclid(len));
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "{x} mod {len}: {got} vs {want}"
                );
            }
        }
    }

    /// `wrap_half` against its definition with `rem_euclid`, bit for bit, where the
    /// shortcut applies (`|x| < len`) and where it does not, at the edges.
    #[test]
    fn wrap_half_is_the_rem_euclid_form() {
        let reference = |x: f64, len: f64| {
            let y = x.rem_euclid(len);
            if y > len / 2.0 {
                y - len
            } else {
                y
            }
        };
        let len: f64 = 48_001.25;
        let mut xs = vec![
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            len,
            -len,
            2.0 * len,
            len / 2.0,
            -len / 2.0,
        ];
        xs.extend([
            len.next_down(),
            (-len).next_up(),
            f64::NAN,
            1e12 + 0.3,
            -7.5e9,
        ]);
        xs.extend((0..2000).map(|i| (f64::from(i) - 1000.0) * 97.123_456_789));
        for x in xs {
            let (got, want) = (wrap_half(x, len), reference(x, len));
            assert_eq!(got.to_bits(), want.to_bits(), "x = {x}: {got} vs {want}");
        }
    }

    /// Tuning the waiting layers once per cutoff gives every filter the
    /// coefficients `set_cutoff` gives it, whether the second layer shares the
    /// first one's cutoff (copied) or not (tuned), and a differently damped filter
    /// is never given another's coefficients.
    #[test]
    fn tuning_once_per_cutoff_is_set_cutoff_on_each_filter() {
        let clip = crate::clip::PlaybackClip::new(
            &crate::clip::Clip {
                name: "silence".into(),
                sample_rate: 48_000.0,
                channels: vec![vec![0.0; 256]],
                loop_points: None,
            },
            0,
        );
        let layer = |q: f32| LayerState {
            reader: ClipReader::new(clip.clone()),
            filter: Some([LowPass::new(FilterKind::Biquad, q); 2]),
            pan: [1.0, 0.0],
            audible: true,
            quiet_step: (f64::NAN.to_bits(), 0),
        };
        for (cuts, qs) in [
            ([1234.5, 1234.5], [0.707, 0.707]),
            ([1234.5, 4321.0], [0.707, 0.707]),
            ([1234.5, 1234.5], [0.707, 2.0]),
        ] {
            let mut layers = vec![layer(qs[0]), layer(qs[1])];
            let slots = [
                (0, f64::from(cuts[0]), None),
                (1, f64::from(cuts[1]), Some(0)),
            ];
            tune(&slots, &mut layers, 48_000.0);
            for (l, (&cut, &q)) in layers.iter().zip(cuts.iter().zip(&qs)) {
                let mut want = LowPass::new(FilterKind::Biquad, q);
                want.set_cutoff(cut, 48_000.0);
                let f = l.filter.expect("filtered");
                assert_eq!(f, [want; 2], "cutoffs {cuts:?}, q {qs:?}");
                assert_ne!(f[0], LowPass::new(FilterKind::Biquad, q), "tuned at all");
            }
        }
    }
}
