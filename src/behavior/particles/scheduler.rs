//! The running state of the particle machinery: pool draws, queued and sounding
//! particles, the particle cap and stealing. Allocated when an instance starts;
//! nothing here allocates afterwards.

use std::sync::Arc;

use super::{Choice, Particles, PoolProgram, ScaleTarget, Steal};
use crate::clip::VoiceBatch;
use crate::clip::CONTROL_FRAMES;
use crate::clip::{step_for, ClipReader};
use crate::dsp::filter::{FilterKind, LowPass};
use crate::dsp::random::unit;
use crate::interp::Interpolator;
#[cfg(test)]
thread_local! {
    /// Voice-periods mixed as part of a held run (`Scheduler::flush_deferred`), for
    /// the tests that prove block-wise rendering holds voices at all.
    pub(crate) static HELD_VOICE_PERIODS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

fn between(rng: &mut impl rand::Rng, r: [f64; 2]) -> f64 {
    if r[0] == r[1] {
        // Still draw, so that changing a range never shifts the rest of the stream.
        let _ = rng.next_u64();
        r[0]
    } else {
        r[0] + (r[1] - r[0]) * unit(rng)
    }
}

fn pick_cdf(cdf: &[f64], u: f64) -> usize {
    cdf.iter()
        .position(|&c| u < c)
        .unwrap_or(cdf.len().saturating_sub(1))
}

/// Zero every sample of `x` below 1e-30 in magnitude. A select rather than a
/// branch, over one slice at a time (not a chained iterator), so the loop
/// vectorises: as a branchy scalar loop over both channels it was half of a
/// particle period's cost at a thousand instances.
fn flush_tiny(x: &mut [f32]) {
    for v in x {
        *v = if v.abs() < 1e-30 { 0.0 } else { *v };
    }
}

/// Running state of one pool: what it played last and its bag.
#[derive(Debug, Clone)]
pub(crate) struct PoolState {
    /// Pool positions played most recently, newest first (`avoid_last` entries).
    recent: Vec<u32>,
    recent_len: usize,
    bag: Vec<u32>,
    bag_left: usize,
    last: Option<u32>,
}

impl PoolState {
    pub(crate) fn new(p: &PoolProgram) -> Self {
        Self {
            recent: vec![0; p.avoid_last.max(1)],
            recent_len: 0,
            bag: p.bag.clone(),
            bag_left: 0,
            last: None,
        }
    }

    pub(crate) fn reset(&mut self) {
        self.recent_len = 0;
        self.bag_left = 0;
        self.last = None;
    }

    /// Draw the next clip (a position in the pool). Real-time safe.
    pub(crate) fn draw(&mut self, p: &PoolProgram, rng: &mut impl rand::Rng) -> usize {
        let n = p.clips.len();
        let i = match p.choice {
            Choice::NoRepeat => {
                let u = unit(rng);
                self.last
                    .and_then(|l| p.next.next(l as usize, u))
                    .unwrap_or_else(|| pick_cdf(&p.first_cdf, u))
            }
            Choice::Shuffle => {
                if self.bag_left == 0 {
                    self.bag_left = self.bag.len();
                }
                // Draw one of the remaining entries, avoiding the last clip when it can.
                let mut k = (unit(rng) * self.bag_left as f64) as usize;
                if Some(self.bag[k]) == self.last && self.bag_left > 1 {
                    if let Some(j) = (0..self.bag_left).find(|&j| Some(self.bag[j]) != self.last) {
                        k = j;
                    }
                }
                let v = self.bag[k];
                self.bag.swap(k, self.bag_left - 1);
                self.bag_left -= 1;
                v as usize
            }
            Choice::AvoidLast => {
                let recent = &self.recent[..self.recent_len];
                let allowed = |j: usize| !recent.contains(&(j as u32)) && p.weights[j] > 0.0;
                let total: f64 = (0..n).filter(|&j| allowed(j)).map(|j| p.weights[j]).sum();
                let u = unit(rng) * total;
                let mut acc = 0.0;
                let mut pick = None;
                for j in (0..n).filter(|&j| allowed(j)) {
                    acc += p.weights[j];
                    pick = Some(j);
                    if u < acc {
                        break;
                    }
                }
                let pick = pick.unwrap_or_else(|| pick_cdf(&p.first_cdf, unit(rng)));
                let k = self.recent.len();
                self.recent.copy_within(0..k - 1, 1);
                self.recent[0] = pick as u32;
                self.recent_len = (self.recent_len + 1).min(k);
                pick
            }
        };
        self.last = Some(i as u32);
        i
    }
}

/// A particle decided but not yet started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pending {
    /// Absolute start frame.
    pub(crate) at: u64,
    pub(crate) clip: u32,
    pub(crate) gain: f32,
    pub(crate) pan: f32,
    pub(crate) step: u32,
    /// Hz; 0 for no filter.
    pub(crate) cutoff: f32,
    pub(crate) filter: FilterKind,
}

#[derive(Debug, Clone)]
struct Slot {
    reader: ClipReader,
    /// The reader's clip, as an index into the program's clips (batched voices
    /// borrow their samples from the program, not from the reader they advance).
    clip: u32,
    active: bool,
    /// Target gains (left, right).
    gains: [f32; 2],
    /// Gain of the particle (for `quietest`).
    level: f32,
    step: u32,
    /// Offset in the current period where the particle starts (0 once running).
    start: usize,
    /// Fade-out gain decrement per frame, per channel; zero while not fading.
    fade_step: [f32; 2],
    /// Offset in the current period where the fade begins (0 once fading).
    fade_start: usize,
    born: u64,
    filter: Option<[ParticleFilter; 2]>,
    /// For a filtered mono clip: the reader renders the mono signal (its gains are
    /// `[level, 0]`), which is filtered once and then panned by these gains.
    mono_pan: Option<[f32; 2]>,
}

/// A particle's low-pass. Its cutoff is fixed for the particle's life, so the
/// one-pole runs four samples per step of its recursion (the look-ahead form
/// `y[n+k] = b^k·y[n] + Σ a·b^j·x[n+k−j]`): one dependent multiply-add per four
/// samples instead of one per sample, which is what made it the particles' hot spot.
#[derive(Debug, Clone, Copy)]
pub(super) enum ParticleFilter {
    OnePole { a: f32, y: f32 },
    Biquad(LowPass),
}

impl ParticleFilter {
    pub(super) fn new(kind: FilterKind, cutoff_hz: f32, sample_rate: f32) -> Self {
        match kind {
            FilterKind::OnePole => {
                let fc = cutoff_hz.clamp(10.0, 0.49 * sample_rate);
                let a = 1.0 - (-2.0 * std::f32::consts::PI * fc / sample_rate).exp();
                ParticleFilter::OnePole { a, y: 0.0 }
            }
            FilterKind::Biquad => {
                let mut f = LowPass::new(FilterKind::Biquad, std::f32::consts::FRAC_1_SQRT_2);
                f.set_cutoff(cutoff_hz, sample_rate);
                ParticleFilter::Biquad(f)
            }
        }
    }

    pub(super) fn process(&mut self, buf: &mut [f32]) {
        match self {
            ParticleFilter::Biquad(f) => f.process(buf),
            ParticleFilter::OnePole { a, y } => {
                let (a, b) = (*a, 1.0 - *a);
                let (b2, b3, b4) = (b * b, b * b * b, b * b * b * b);
                let mut y0 = *y;
                let mut chunks = buf.chunks_exact_mut(4);
                for c in &mut chunks {
                    let x1 = a * c[0];
                    let u2 = a * c[1] + b * x1;
                    let u3 = a * c[2] + b * u2;
                    let u4 = a * c[3] + b * u3;
                    c[0] = x1 + b * y0;
                    c[1] = u2 + b2 * y0;
                    c[2] = u3 + b3 * y0;
                    y0 = u4 + b4 * y0;
                    c[3] = y0;
                }
                for x in chunks.into_remainder() {
                    y0 = a * *x + b * y0;
                    *x = y0;
                }
                // Never let a silent tail reach denormals.
                *y = if y0.abs() < 1e-20 { 0.0 } else { y0 };
            }
        }
    }
}

/// Periods `from..until` of a block (counted in periods from the block's start) in
/// which every sounding particle plays steadily: nothing starts, ends, fades or
/// wraps, so the render order is fixed and each voice can be mixed over all of them
/// in one kernel call when the run ends.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Deferred {
    from: usize,
    until: usize,
}

/// Per-instance particle state: the particle slots and the queue of scheduled particles.
#[derive(Debug, Clone)]
pub(crate) struct Scheduler {
    prog: Arc<Particles>,
    slots: Vec<Slot>,
    /// Indices of the active slots (render order).
    order: Vec<u16>,
    /// Indices of the inactive slots.
    free: Vec<u16>,
    queue: Vec<Pending>,
    live: usize,
    born: u64,
    scratch: Vec<f32>,
    /// Periods of the current block whose steady voices wait to be mixed in one
    /// call each (`render_block_period`).
    deferred: Option<Deferred>,
    /// Particles dropped because the queue was full.
    pub(crate) dropped: u64,
    /// Particles started so far.
    pub(crate) started: u64,
    /// Particles stolen so far.
    pub(crate) stolen: u64,
}

impl Scheduler {
    pub(crate) fn new(prog: Arc<Particles>) -> Self {
        let silent = Arc::clone(&prog.clips[0].clip);
        // Twice the cap: every live particle may have a stolen one fading beside it.
        let slots: Vec<Slot> = (0..2 * prog.cap)
            .map(|_| Slot {
                reader: ClipReader::new(Arc::clone(&silent)),
                clip: 0,
                active: false,
                gains: [0.0; 2],
                level: 0.0,
                step: 0,
                start: 0,
                fade_step: [0.0; 2],
                fade_start: 0,
                born: 0,
                filter: None,
                mono_pan: None,
            })
            .collect();
        let n = slots.len();
        Self {
            queue: Vec::with_capacity(prog.queue),
            scratch: vec![0.0; 2 * CONTROL_FRAMES],
            order: Vec::with_capacity(n),
            free: (0..n as u16).rev().collect(),
            slots,
            live: 0,
            born: 0,
            deferred: None,
            dropped: 0,
            started: 0,
            stolen: 0,
            prog,
        }
    }

    pub(crate) fn reset(&mut self) {
        for s in &mut self.slots {
            s.active = false;
        }
        self.order.clear();
        self.free.clear();
        self.free.extend((0..self.slots.len() as u16).rev());
        self.queue.clear();
        self.deferred = None;
        self.live = 0;
        self.born = 0;
        self.dropped = 0;
        self.started = 0;
        self.stolen = 0;
    }

    /// Whether nothing is sounding or scheduled.
    pub(crate) fn is_idle(&self) -> bool {
        self.queue.is_empty() && self.order.is_empty()
    }

    /// Particles sounding and not being faded out (never more than the cap).
    pub(crate) fn live(&self) -> usize {
        self.live
    }

    /// Particles sounding, fading ones included.
    pub(crate) fn sounding(&self) -> usize {
        self.order.len()
    }

    /// What a period reads first, as (address, bytes): the queue, the render
    /// order, and the slots (the lowest first: free slots are taken lowest first,
    /// so the sounding ones gather there), for `RunningAlgorithm::hot_data`.
    pub(crate) fn hot_data(&self) -> [(*const u8, usize); 3] {
        let slots = (self.order.len() + 1).min(self.slots.len());
        [
            (
                self.queue.as_ptr().cast(),
                std::mem::size_of_val(&self.queue[..]).min(128),
            ),
            (
                self.order.as_ptr().cast(),
                std::mem::size_of_val(&self.order[..]),
            ),
            (
                self.slots.as_ptr().cast(),
                std::mem::size_of::<Slot>() * slots,
            ),
        ]
    }

    /// Draw a particle from `pool` for an event at absolute frame `at` and queue it.
    /// `params` are the current parameter values; `gain_db` is added to the
    /// particle's own. Real-time safe: a full queue drops the particle (counted).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn schedule(
        &mut self,
        pool: &PoolProgram,
        state: &mut PoolState,
        at: u64,
        gain_db: f64,
        params: &[f64],
        rng: &mut impl rand::Rng,
    ) {
        let i = state.draw(pool, rng);
        let (mut db, mut semis, mut pan_k, mut jit_k, mut cut_k) = (gain_db, 0.0, 1.0, 1.0, 1.0);
        for (t, p, c) in &pool.scale {
            let y = c.eval(params[*p]);
            match t {
                ScaleTarget::Gain => db += y,
                ScaleTarget::Pitch => semis += y,
                ScaleTarget::Pan => pan_k *= y,
                ScaleTarget::Jitter => jit_k *= y,
                ScaleTarget::Cutoff => cut_k *= y,
            }
        }
        db += between(rng, pool.gain_db);
        semis += between(rng, pool.pitch);
        let pan = (between(rng, pool.pan) * pan_k).clamp(-1.0, 1.0);
        let delay = pool.delay + between(rng, pool.jitter) * jit_k;
        let cutoff = pool.lowpass.map_or(0.0, |lp| between(rng, lp) * cut_k);
        let clip = pool.clips[i];
        let rate = self.prog.clips[clip as usize].rate_scale * (semis / 12.0).exp2();
        if self.queue.len() == self.queue.capacity() {
            self.dropped += 1;
            return;
        }
        self.queue.push(Pending {
            at: at + delay.round().max(0.0) as u64,
            clip,
            gain: 10f64.powf(db / 20.0) as f32,
            pan: pan as f32,
            step: step_for(rate),
            // A cutoff near Nyquist filters nothing: skip the filter.
            cutoff: if cutoff >= 0.45 * self.prog.sample_rate {
                0.0
            } else {
                cutoff.max(0.0) as f32
            },
            filter: pool.filter,
        });
    }

    /// Start a queued particle now, at `offset` frames into the current period.
    /// Start a particle `offset` frames into the period; returns its slot (None if
    /// it was dropped).
    fn start(&mut self, p: Pending, offset: usize) -> Option<usize> {
        // The victim fades from the new particle's own sample on.
        let prog = Arc::clone(&self.prog);
        if self.live >= prog.cap {
            // Steal: pick the victim among live particles, fade it out.
            let slots = &self.slots;
            let victim = self
                .order
                .iter()
                .map(|&i| i as usize)
                .filter(|&i| slots[i].fade_step == [0.0; 2])
                .min_by(|&a, &b| {
                    let (a, b) = (&slots[a], &slots[b]);
                    match prog.steal {
                        Steal::Quietest => a.level.total_cmp(&b.level).then(a.born.cmp(&b.born)),
                        Steal::Oldest => a.born.cmp(&b.born),
                    }
                });
            if let Some(v) = victim {
                let s = &mut self.slots[v];
                let fade = prog.fade as f32;
                s.fade_step = [
                    (s.gains[0] / fade).max(f32::MIN_POSITIVE),
                    (s.gains[1] / fade).max(f32::MIN_POSITIVE),
                ];
                s.fade_start = offset;
                self.live -= 1;
                self.stolen += 1;
            }
        }
        let free = match self.free.pop() {
            Some(i) => {
                self.order.push(i);
                i as usize
            }
            None => {
                // Every slot holds a live or fading particle: cut the fading one
                // nearest its end (the quietest now).
                let slots = &self.slots;
                match self
                    .order
                    .iter()
                    .map(|&i| i as usize)
                    .filter(|&i| slots[i].fade_step != [0.0; 2])
                    .min_by(|&a, &b| {
                        let (a, b) = (slots[a].reader.gain(), slots[b].reader.gain());
                        (a[0] + a[1]).total_cmp(&(b[0] + b[1]))
                    }) {
                    Some(i) => i,
                    None => {
                        self.dropped += 1;
                        return None;
                    }
                }
            }
        };
        let pc = &prog.clips[p.clip as usize];
        let g = p.gain;
        let mono = pc.clip.channel_count() == 1;
        let pan = if mono {
            let angle = (p.pan + 1.0) * std::f32::consts::FRAC_PI_4;
            // (cos π/2 is −4e-8 in f32: a hard pan must leave the other side silent.)
            [angle.cos().max(0.0), angle.sin().max(0.0)]
        } else {
            [(1.0 - p.pan).min(1.0), (1.0 + p.pan).min(1.0)]
        };
        let filtered = p.cutoff > 0.0;
        let gains = if filtered && mono {
            [g, 0.0]
        } else {
            [g * pan[0], g * pan[1]]
        };
        let s = &mut self.slots[free];
        s.reader = ClipReader::new(Arc::clone(&pc.clip));
        s.clip = p.clip;
        s.reader.set_gain(gains);
        s.active = true;
        s.gains = gains;
        s.level = g;
        s.step = p.step;
        s.start = offset;
        s.fade_step = [0.0; 2];
        s.fade_start = 0;
        s.born = self.born;
        s.mono_pan = (filtered && mono).then_some(pan);
        s.filter = filtered.then(|| {
            let f = ParticleFilter::new(p.filter, p.cutoff, prog.sample_rate as f32);
            [f; 2]
        });
        self.born += 1;
        self.live += 1;
        self.started += 1;
        Some(free)
    }

    /// Advance `[now, now + frames)` without a sound (a virtual instance): every
    /// particle moves on by the frames it would have played, particles that end in
    /// the span are released, and particles due in the span start and move on
    /// from their own start. No new particles are scheduled by the caller, so an
    /// inaudible stream pauses rather than piling up. Real-time safe.
    pub(crate) fn skip(&mut self, now: u64, frames: u64) {
        let end = now + frames;
        for &i in &self.order {
            let s = &mut self.slots[i as usize];
            s.start = 0;
            s.reader.skip(s.step, frames as usize);
        }
        loop {
            let mut best: Option<usize> = None;
            for (i, p) in self.queue.iter().enumerate() {
                if p.at < end && best.is_none_or(|b| p.at < self.queue[b].at) {
                    best = Some(i);
                }
            }
            let Some(b) = best else { break };
            let p = self.queue.remove(b);
            let played = end - p.at.max(now);
            if let Some(i) = self.start(p, 0) {
                let s = &mut self.slots[i];
                s.reader.skip(s.step, played as usize);
            }
        }
        let mut k = 0;
        while k < self.order.len() {
            let i = self.order[k] as usize;
            let s = &mut self.slots[i];
            if s.reader.is_finished() {
                if s.fade_step == [0.0; 2] {
                    self.live -= 1;
                }
                s.active = false;
                self.order.swap_remove(k);
                self.free.push(i as u16);
            } else {
                k += 1;
            }
        }
    }

    /// Start every queued particle due before `now + frames` and render the period
    /// `[now, now + frames)` into the outputs (added). Real-time safe.
    pub(crate) fn render_period(
        &mut self,
        now: u64,
        interp: &Interpolator,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        self.render_block_period(now, interp, out_l, out_r, 0);
    }

    /// Whether a queued particle is due before frame `end`.
    fn any_due(&self, end: u64) -> bool {
        self.queue.iter().any(|p| p.at < end)
    }

    /// [`render_period`](Self::render_period) for period `p` of a block of whole
    /// periods (`block_l[p·64 ..]`, the block starting `p` periods before `now`),
    /// added into the block's planar buffers; [`end_block`](Self::end_block) must
    /// follow the block's last period. While every sounding particle plays steadily
    /// (no start, end, fade, filter or wrap), its periods are not mixed one by one:
    /// each voice is mixed over the whole run in one kernel call when the run ends
    /// (a particle due, the first voice about to wrap or end, or the block's end).
    /// The render order does not change inside such a run, so every frame sums the
    /// same voices in the same order as period by period: the same bits (positions
    /// are exact fixed point, the held gains' slope is 0). Real-time safe.
    pub(crate) fn render_block_period(
        &mut self,
        now: u64,
        interp: &Interpolator,
        block_l: &mut [f32],
        block_r: &mut [f32],
        p: usize,
    ) {
        let lo = p * CONTROL_FRAMES;
        let hi = (lo + CONTROL_FRAMES).min(block_l.len());
        let frames = hi - lo;
        let end = now + frames as u64;
        if let Some(d) = self.deferred {
            if p < d.until && !self.any_due(end) {
                return;
            }
            self.flush_deferred(interp, block_l, block_r, p);
        }
        // Start due particles in time order (then queue order), so stealing is
        // decided as it would be sample by sample.
        loop {
            let mut best: Option<usize> = None;
            for (i, p) in self.queue.iter().enumerate() {
                if p.at < end && best.is_none_or(|b| p.at < self.queue[b].at) {
                    best = Some(i);
                }
            }
            let Some(b) = best else { break };
            let p = self.queue.remove(b);
            let offset = p.at.saturating_sub(now) as usize;
            self.start(p, offset);
        }
        let periods = block_l.len() / CONTROL_FRAMES;
        if frames == CONTROL_FRAMES
            && block_l.len().is_multiple_of(CONTROL_FRAMES)
            && p + 2 <= periods
            && !self.order.is_empty()
        {
            // Hold the steady voices for as many periods as all of them allow.
            let slots = &self.slots;
            let held = self.order.iter().fold(periods - p, |n, &i| {
                let s = &slots[i as usize];
                if n == 0 || s.start != 0 || s.fade_step != [0.0; 2] || s.filter.is_some() {
                    0
                } else {
                    n.min(s.reader.steady_periods(s.step, s.gains, n))
                }
            });
            if held >= 2 {
                self.deferred = Some(Deferred {
                    from: p,
                    until: p + held,
                });
                return;
            }
        }
        let (out_l, out_r) = (&mut block_l[lo..hi], &mut block_r[lo..hi]);
        if self.order.is_empty() {
            // Nothing sounds (a cycle between steps, a burst between triggers: a
            // large share of periods at a thousand instances). Skip setting up the
            // batch (a copy of its sixteen empty voices) but keep the flush, which
            // also reads what the caller put in the outputs (a flow's bed), so the
            // bits are those of the full path with no particle.
            flush_tiny(out_l);
            flush_tiny(out_r);
            return;
        }
        let Self {
            prog,
            slots,
            order,
            free,
            live,
            scratch,
            ..
        } = self;
        // Steady particles playing the whole period wait in `batch` for one kernel
        // call; it is flushed before anything else adds into the outputs, so every
        // particle is still added in `order`, as one `render` after another would.
        let mut batch = VoiceBatch::new();
        let whole = frames == CONTROL_FRAMES;
        let mut k = 0;
        while k < order.len() {
            let i = order[k] as usize;
            let s = &mut slots[i];
            let start = s.start.min(frames);
            s.start = 0;
            let fading = s.fade_step != [0.0; 2];
            if !fading && s.filter.is_none() {
                // The common case: a steady, unfiltered particle.
                let g = s.gains;
                let clip = &prog.clips[s.clip as usize].clip;
                match (whole && start == 0)
                    .then(|| s.reader.period_voice(clip, s.step, g))
                    .flatten()
                {
                    Some(v) => {
                        batch.push(v, interp, out_l, out_r);
                        s.reader.advance_period(s.step, g);
                    }
                    None => {
                        batch.flush(interp, out_l, out_r);
                        s.reader.render(
                            interp,
                            s.step,
                            g,
                            &mut out_l[start..],
                            &mut out_r[start..],
                        );
                    }
                }
            } else {
                batch.flush(interp, out_l, out_r);
                Self::render_slow(s, scratch, start, interp, out_l, out_r);
            }
            let done = s.reader.is_finished() || (fading && s.reader.gain() == [0.0; 2]);
            if done {
                if !fading {
                    *live -= 1;
                }
                s.active = false;
                order.swap_remove(k);
                free.push(i as u16);
            } else {
                k += 1;
            }
        }
        batch.flush(interp, out_l, out_r);
        // A very quiet particle (a late one in a burst's tapered tail) fading or
        // ringing out in its filter can leave subnormal samples: flush them, as
        // the filters flush their state.
        flush_tiny(out_l);
        flush_tiny(out_r);
    }

    /// The end of a block (after its last [`render_block_period`](Self::render_block_period)):
    /// voices still held are mixed. Real-time safe.
    pub(crate) fn end_block(
        &mut self,
        interp: &Interpolator,
        block_l: &mut [f32],
        block_r: &mut [f32],
    ) {
        if let Some(d) = self.deferred {
            self.flush_deferred(interp, block_l, block_r, d.until);
        }
    }

    /// Mix the held voices over the block's periods from the run's first to `to`
    /// (exclusive), each in one call and in render order, then flush tiny samples
    /// there as each period would have. No voice ends or wraps in a run, so the
    /// order stays as it is.
    fn flush_deferred(
        &mut self,
        interp: &Interpolator,
        block_l: &mut [f32],
        block_r: &mut [f32],
        to: usize,
    ) {
        let Some(d) = self.deferred.take() else {
            return;
        };
        let (lo, hi) = (d.from * CONTROL_FRAMES, to * CONTROL_FRAMES);
        if hi <= lo {
            return;
        }
        #[cfg(test)]
        HELD_VOICE_PERIODS.with(|c| c.set(c.get() + ((to - d.from) * self.order.len()) as u64));
        let (out_l, out_r) = (&mut block_l[lo..hi], &mut block_r[lo..hi]);
        for &i in &self.order {
            let s = &mut self.slots[i as usize];
            debug_assert!(s.reader.steady_periods(s.step, s.gains, to - d.from) == to - d.from);
            s.reader.render(interp, s.step, s.gains, out_l, out_r);
        }
        flush_tiny(out_l);
        flush_tiny(out_r);
    }

    /// Render a fading or filtered particle: up to two segments (steady until the
    /// fade starts, then the fade), each through the filter when it has one.
    fn render_slow(
        s: &mut Slot,
        scratch: &mut [f32],
        start: usize,
        interp: &Interpolator,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        let frames = out_l.len();
        // Up to two segments: steady until the fade starts, then the fade.
        let fading = s.fade_step != [0.0; 2];
        let split = if fading {
            s.fade_start.clamp(start, frames)
        } else {
            frames
        };
        for (lo, hi, fade) in [(start, split, false), (split, frames, true)] {
            if hi <= lo || (fade && !fading) {
                continue;
            }
            let n = hi - lo;
            let target = if fade {
                let g = s.reader.gain();
                [
                    (g[0] - s.fade_step[0] * n as f32).max(0.0),
                    (g[1] - s.fade_step[1] * n as f32).max(0.0),
                ]
            } else {
                s.reader.gain()
            };
            match &mut s.filter {
                None => s.reader.render(
                    interp,
                    s.step,
                    target,
                    &mut out_l[lo..hi],
                    &mut out_r[lo..hi],
                ),
                Some(filters) => {
                    let (sl, sr) = scratch.split_at_mut(CONTROL_FRAMES);
                    let (sl, sr) = (&mut sl[..n], &mut sr[..n]);
                    sl.fill(0.0);
                    if s.mono_pan.is_some() {
                        s.reader.render_mono(interp, s.step, target[0], sl);
                    } else {
                        sr.fill(0.0);
                        s.reader.render(interp, s.step, target, sl, sr);
                    }
                    filters[0].process(sl);
                    match s.mono_pan {
                        Some([pl, pr]) => {
                            for ((ol, or), x) in out_l[lo..hi]
                                .iter_mut()
                                .zip(out_r[lo..hi].iter_mut())
                                .zip(sl.iter())
                            {
                                *ol += pl * x;
                                *or += pr * x;
                            }
                        }
                        None => {
                            filters[1].process(sr);
                            out_l[lo..hi]
                                .iter_mut()
                                .zip(sl.iter())
                                .for_each(|(o, x)| *o += x);
                            out_r[lo..hi]
                                .iter_mut()
                                .zip(sr.iter())
                                .for_each(|(o, x)| *o += x);
                        }
                    }
                }
            }
        }
        s.fade_start = 0;
    }
}
