//! An instance: one playing copy of a program with its own parameters and random stream.

use rand::SeedableRng;

use crate::behavior::particles::Scheduler;
use crate::behavior::{Rng, RunningAlgorithm};
use crate::clip::CONTROL_FRAMES;
use crate::interp::Interpolator;
use crate::param::{ParamError, ParamSpec, Smoother};
use crate::program::{ParamId, Program, TriggerId};

/// Pending triggers an instance holds at most (a full queue refuses more).
pub const TRIGGER_QUEUE: usize = 64;

/// Parameter changes an instance holds for later frames (see
/// [`Instance::set_param_at`]); past it, a change coalesces with its parameter's last
/// queued one or applies from the next period.
pub const PARAM_QUEUE: usize = 64;

/// Why a trigger was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TriggerError {
    /// The intensity is NaN or infinite.
    #[error("trigger intensity {0} is not a finite number")]
    NotFinite(f64),
    /// [`TRIGGER_QUEUE`] triggers are already waiting.
    #[error("the trigger queue is full ({TRIGGER_QUEUE} pending)")]
    QueueFull,
}

/// A trigger waiting for its period.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PendingTrigger {
    at: u64,
    id: usize,
    intensity: f64,
}

/// A parameter change waiting for its frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PendingParam {
    at: u64,
    id: usize,
    value: f64,
}

#[derive(Debug, Clone)]
struct ParamState {
    name: std::sync::Arc<str>,
    spec: ParamSpec,
    smoother: Smoother,
}

/// One playing copy of a [`Program`].
///
/// [`process`](Self::process) and [`set_param`](Self::set_param) are real-time
/// safe: no allocation, locking, blocking or I/O. Output is the same whatever block
/// sizes `process` is called with: the instance renders whole control periods of
/// [`CONTROL_FRAMES`] and hands them out as asked; a parameter set between calls
/// takes effect at the next period boundary. Callers whose blocks are multiples of
/// [`CONTROL_FRAMES`] therefore see no added latency; [`set_param_at`](Self::set_param_at)
/// lands a change on its exact frame.
#[derive(Debug, Clone)]
pub struct Instance {
    params: Vec<ParamState>,
    values: Vec<f64>,
    state: Box<dyn RunningAlgorithm>,
    interp: Interpolator,
    sample_rate: f64,
    /// Planar stereo: left in `[..CONTROL_FRAMES]`, right after.
    period: Vec<f32>,
    /// Frames of `period` already handed out.
    served: usize,
    clock: u64,
    seed: u64,
    rng: Rng,
    triggers: Vec<PendingTrigger>,
    /// Parameter changes for frames inside later periods, in the order given.
    changes: Vec<PendingParam>,
    /// Per parameter, frames of the period being ticked already followed (0: none):
    /// scratch for splitting a smoothing tick at a change's frame.
    split: Vec<u32>,
    /// The instance has nothing left to play (a finished burst): periods are skipped.
    idle: bool,
}

impl Program {
    /// Start an instance with its own parameter values and random stream.
    pub fn instance(&self, seed: u64) -> Instance {
        Instance::new(self, seed)
    }
}

impl Instance {
    fn new(program: &Program, seed: u64) -> Self {
        let rate = program.options().sample_rate;
        let tick = CONTROL_FRAMES as f64 / rate;
        let params: Vec<ParamState> = program
            .params()
            .iter()
            .map(|(name, spec)| ParamState {
                name: name.as_str().into(),
                spec: spec.clone(),
                smoother: Smoother::new(
                    spec.default,
                    // Switches jump: a surface is gravel or metal, never between.
                    if spec.is_switch() {
                        0.0
                    } else {
                        spec.smoothing_ms * 1e-3
                    },
                    tick,
                    spec.max - spec.min,
                ),
            })
            .collect();
        let count = params.len();
        let mut rng = Rng::seed_from_u64(seed);
        let state = std::sync::Arc::clone(&program.algorithm).start(&mut rng);
        Self {
            values: params.iter().map(|p| p.spec.default).collect(),
            params,
            state,
            interp: program.interp,
            sample_rate: rate,
            period: vec![0.0; 2 * CONTROL_FRAMES],
            served: CONTROL_FRAMES,
            clock: 0,
            seed,
            rng,
            triggers: Vec::with_capacity(TRIGGER_QUEUE),
            changes: Vec::with_capacity(PARAM_QUEUE),
            split: vec![0; count],
            idle: false,
        }
    }

    /// Fire a trigger as soon as possible: at the first frame not yet rendered.
    /// `intensity` is clamped to `0..=1` (a burst's strength; for a hold trigger,
    /// above 0 presses and 0 releases). Real-time safe.
    ///
    /// # Errors
    /// [`TriggerError`] for a non-finite intensity or a full queue.
    pub fn trigger(&mut self, id: TriggerId, intensity: f64) -> Result<(), TriggerError> {
        let next = self.clock + (CONTROL_FRAMES - self.served) as u64;
        self.trigger_at(id, next, intensity)
    }

    /// Fire a trigger at absolute frame `frame` (counted from the first frame this
    /// instance rendered), sample-accurately. A frame already rendered fires at the
    /// next one that is not. Real-time safe.
    ///
    /// # Errors
    /// [`TriggerError`] for a non-finite intensity or a full queue.
    pub fn trigger_at(
        &mut self,
        id: TriggerId,
        frame: u64,
        intensity: f64,
    ) -> Result<(), TriggerError> {
        if !intensity.is_finite() {
            return Err(TriggerError::NotFinite(intensity));
        }
        if self.triggers.len() == TRIGGER_QUEUE {
            return Err(TriggerError::QueueFull);
        }
        self.triggers.push(PendingTrigger {
            at: frame,
            id: id.0,
            intensity: intensity.clamp(0.0, 1.0),
        });
        self.idle = false;
        Ok(())
    }

    /// Whether the instance has nothing more to play: a burst whose particles have
    /// all finished, with no trigger pending. It then costs nothing until the next
    /// trigger. Crossfaders and flows never finish; a cycle finishes when stopped
    /// and silent.
    pub fn is_finished(&self) -> bool {
        self.triggers.is_empty() && self.changes.is_empty() && self.state.is_finished()
    }

    /// Particles sounding now and not being stolen (never above the voice cap).
    pub fn live_particles(&self) -> usize {
        self.state.scheduler().map_or(0, Scheduler::live)
    }

    /// Particles sounding now, including stolen ones fading out.
    pub fn sounding_particles(&self) -> usize {
        self.state.scheduler().map_or(0, Scheduler::sounding)
    }

    /// Particles started, stolen and dropped (queue full) since the start or reset.
    pub fn particle_counts(&self) -> (u64, u64, u64) {
        self.state
            .scheduler()
            .map_or((0, 0, 0), |e| (e.started, e.stolen, e.dropped))
    }

    fn checked(&self, id: ParamId, value: f64) -> Result<f64, ParamError> {
        let p = &self.params[id.0];
        if value.is_finite() {
            Ok(p.spec.clamp(value))
        } else {
            Err(ParamError::NotFinite {
                name: p.name.clone(),
                value,
            })
        }
    }

    /// Set a parameter; it moves there smoothly (its smoothing time), from the next
    /// control period on. Out-of-range values are clamped.
    ///
    /// # Errors
    /// [`ParamError::NotFinite`] for NaN or infinite values (the parameter keeps its value).
    pub fn set_param(&mut self, id: ParamId, value: f64) -> Result<(), ParamError> {
        let v = self.checked(id, value)?;
        let p = &mut self.params[id.0].smoother;
        if p.target() != v {
            p.set_target(v);
            self.idle = false;
        }
        Ok(())
    }

    /// Set a parameter at absolute frame `frame` (counted from the first frame this
    /// instance rendered), sample-accurately: its smoothing starts at that frame, so
    /// the value at every later period boundary is the one a change made exactly
    /// there gives (within a period, algorithms ramp between boundary values as
    /// always). A frame already rendered means the next one that is not, as
    /// [`set_param`](Self::set_param). Real-time safe.
    ///
    /// At most [`PARAM_QUEUE`] changes wait for later periods; past that a change
    /// replaces its parameter's last queued one (taking its frame), or applies from
    /// the next period boundary if none is queued.
    ///
    /// # Errors
    /// As [`set_param`](Self::set_param).
    pub fn set_param_at(&mut self, id: ParamId, frame: u64, value: f64) -> Result<(), ParamError> {
        let v = self.checked(id, value)?;
        let next = self.clock + (CONTROL_FRAMES - self.served) as u64;
        if frame <= next {
            return self.set_param(id, v);
        }
        if self.changes.len() < PARAM_QUEUE {
            self.changes.push(PendingParam {
                at: frame,
                id: id.0,
                value: v,
            });
        } else if let Some(c) = self.changes.iter_mut().rev().find(|c| c.id == id.0) {
            c.value = v;
        } else {
            self.params[id.0].smoother.set_target(v);
        }
        self.idle = false;
        Ok(())
    }

    /// Set a parameter with no smoothing (for initial state, before rendering).
    ///
    /// # Errors
    /// As [`set_param`](Self::set_param).
    pub fn jump_param(&mut self, id: ParamId, value: f64) -> Result<(), ParamError> {
        let v = self.checked(id, value)?;
        self.params[id.0].smoother.jump(v);
        self.values[id.0] = v;
        self.idle = false;
        Ok(())
    }

    /// The smoothed value of a parameter in the last rendered period.
    pub fn param(&self, id: ParamId) -> f64 {
        self.values[id.0]
    }

    /// Frames rendered so far.
    pub fn frames_rendered(&self) -> u64 {
        self.clock
    }

    /// The instance's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Output sample rate in Hz.
    pub fn sample_rate(&self) -> f64 {
        self.sample_rate
    }

    /// Back to the state of a new instance with the same seed (parameters keep their
    /// targets and jump to them), so what follows repeats the first render exactly.
    /// Real-time safe.
    pub fn reset(&mut self) {
        for (p, v) in self.params.iter_mut().zip(&mut self.values) {
            let t = p.smoother.target();
            p.smoother.jump(t);
            *v = t;
        }
        self.rng = Rng::seed_from_u64(self.seed);
        self.state.reset(&mut self.rng);
        self.triggers.clear();
        self.changes.clear();
        self.idle = false;
        self.served = CONTROL_FRAMES;
        self.clock = 0;
    }

    /// The earliest queued parameter change due before frame `end` (the first queued
    /// among equals), taken off the queue.
    fn take_change(&mut self, end: u64) -> Option<PendingParam> {
        let mut best: Option<usize> = None;
        for (i, c) in self.changes.iter().enumerate() {
            if c.at < end && best.is_none_or(|b| c.at < self.changes[b].at) {
                best = Some(i);
            }
        }
        best.map(|b| self.changes.remove(b))
    }

    /// One smoothing tick for the period from `now`, with the changes queued inside
    /// it applied at their frames: each splits its parameter's tick there.
    fn tick_params_split(&mut self, now: u64) {
        let period = CONTROL_FRAMES as u32;
        while let Some(c) = self.take_change(now + u64::from(period)) {
            let at = (c.at.max(now) - now) as u32;
            let (p, done) = (&mut self.params[c.id].smoother, &mut self.split[c.id]);
            if at > *done {
                p.advance_part(f64::from(at - *done) / f64::from(period));
                *done = at;
            }
            p.set_target(c.value);
        }
        for ((p, v), done) in self
            .params
            .iter_mut()
            .zip(&mut self.values)
            .zip(&mut self.split)
        {
            *v = if *done == 0 {
                p.smoother.tick()
            } else {
                p.smoother
                    .finish_tick(f64::from(period - *done) / f64::from(period))
            };
            *done = 0;
        }
    }

    fn render_period(&mut self) {
        self.served = 0;
        self.period.fill(0.0);
        // The buffer leaves `self` for the call (a move of its pointer, no copy).
        let mut period = std::mem::take(&mut self.period);
        let (l, r) = period.split_at_mut(CONTROL_FRAMES);
        self.render_into(l, r, None);
        self.period = period;
    }

    /// Period `p` of a block of whole periods rendered into the caller's planar
    /// buffers `left` / `right` (zeroed by the caller), from a period boundary (see
    /// [`between_periods`](Self::between_periods)); the caller takes the frames
    /// from the block, so the clock moves past the period at once.
    /// [`end_block`](Self::end_block) follows the block's last period. Bit for bit
    /// the periods [`process`](Self::process) gives. Real-time safe.
    pub(crate) fn render_block_period(&mut self, left: &mut [f32], right: &mut [f32], p: usize) {
        debug_assert!(self.between_periods());
        self.render_into(left, right, Some(p));
        self.clock += CONTROL_FRAMES as u64;
    }

    /// The end of a block rendered by [`render_block_period`](Self::render_block_period):
    /// what the algorithm held back is added into it.
    pub(crate) fn end_block(&mut self, left: &mut [f32], right: &mut [f32]) {
        self.state.end_block(&self.interp, left, right);
    }

    /// One period from `self.clock`: into `left` / `right` (zeroed) themselves, or
    /// into period `p` of them as a block.
    fn render_into(&mut self, left: &mut [f32], right: &mut [f32], block: Option<usize>) {
        let now = self.clock;
        if self.changes.is_empty() {
            for (p, v) in self.params.iter_mut().zip(&mut self.values) {
                *v = p.smoother.tick();
            }
        } else {
            self.tick_params_split(now);
        }
        let end = now + CONTROL_FRAMES as u64;
        if self.idle {
            // Finished (a burst whose particles have all played): nothing to do but
            // keep the clock, until a trigger or a parameter change wakes it.
            return;
        }
        self.state.begin_period(&self.values);
        // Deliver this period's triggers in time order (then in the order given).
        loop {
            let mut best: Option<usize> = None;
            for (i, t) in self.triggers.iter().enumerate() {
                if t.at < end && best.is_none_or(|b| t.at < self.triggers[b].at) {
                    best = Some(i);
                }
            }
            let Some(b) = best else { break };
            let t = self.triggers.remove(b);
            let at = t.at.max(now);
            self.state
                .trigger(t.id, at, now, t.intensity, &self.values, &mut self.rng);
        }
        match block {
            None => self.state.render_period(
                now,
                &self.values,
                &self.interp,
                &mut self.rng,
                left,
                right,
            ),
            Some(p) => self.state.render_block_period(
                now,
                &self.values,
                &self.interp,
                &mut self.rng,
                left,
                right,
                p,
            ),
        }
        self.idle = self.is_finished() && self.params.iter().all(|p| p.smoother.is_settled());
    }

    /// Render interleaved stereo into `out` (overwriting it); `out.len() / 2` frames.
    /// Real-time safe.
    pub fn process(&mut self, out: &mut [f32]) {
        let even = out.len() / 2 * 2;
        let mut rest = &mut out[..even];
        while !rest.is_empty() {
            if self.served == CONTROL_FRAMES {
                self.render_period();
            }
            let n = (CONTROL_FRAMES - self.served).min(rest.len() / 2);
            let (now, later) = rest.split_at_mut(2 * n);
            let l = &self.period[self.served..self.served + n];
            let r = &self.period[CONTROL_FRAMES + self.served..CONTROL_FRAMES + self.served + n];
            for ((frame, &a), &b) in now.chunks_exact_mut(2).zip(l).zip(r) {
                frame[0] = a;
                frame[1] = b;
            }
            self.served += n;
            self.clock += n as u64;
            rest = later;
        }
    }
}

// ───────────── engine support (src/engine): mixing without a copy ─────────────

/// The largest magnitude in `x` (0 for none). Eight independent lanes with a
/// compare-and-select the compiler vectorises: `f32::max`'s NaN rule keeps the loop
/// scalar, and a peak only ranks voices, so NaN needs no care here.
pub(crate) fn peak_of(x: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let chunks = x.chunks_exact(8);
    let tail = chunks.remainder();
    for c in chunks {
        for (a, &v) in acc.iter_mut().zip(c) {
            let v = v.abs();
            *a = if v > *a { v } else { *a };
        }
    }
    for (a, &v) in acc.iter_mut().zip(tail) {
        let v = v.abs();
        *a = if v > *a { v } else { *a };
    }
    acc.iter().fold(0.0, |m, &v| if v > m { v } else { m })
}

impl Instance {
    /// Where this instance's per-period data lives on the heap, as (address, bytes):
    /// its running algorithm's state, its period buffer and its parameters. The
    /// engine asks the CPU to fetch them an instance ahead (`Renderer::render_rest`):
    /// at a thousand instances, each one's state is out of cache by its next block.
    pub(crate) fn hot_data(&self) -> [(*const u8, usize); 3] {
        let state: *const dyn RunningAlgorithm = &*self.state;
        [
            (state.cast::<u8>(), 256),
            (
                self.period.as_ptr().cast(),
                std::mem::size_of_val(&self.period[..]),
            ),
            (
                self.params.as_ptr().cast(),
                std::mem::size_of_val(&self.params[..]),
            ),
        ]
    }

    /// Where the running algorithm's own per-period data lives (a particle
    /// scheduler's queue, order and slots): read from the state, so the engine
    /// asks for it one instance after [`hot_data`](Self::hot_data) fetched the
    /// state.
    pub(crate) fn algorithm_hot_data(&self) -> [(*const u8, usize); 3] {
        self.state.hot_data()
    }

    /// Whether the last period rendered has been handed out to its end: an instance
    /// that finishes mid-period may still have sound in the rest of it.
    pub(crate) fn between_periods(&self) -> bool {
        self.served == CONTROL_FRAMES
    }

    /// Render `out.len() / 2` frames and mix them into interleaved stereo `out`,
    /// scaled by a gain moving linearly from `g0` (before the first frame) to `g1`
    /// (at the last); `assign` overwrites instead of adding. Returns the peak of the
    /// unscaled frames if `want_peak`, else 0. Real-time safe. With `g0 == g1 == 1`
    /// and `assign`, the output is bit for bit that of [`process`](Self::process).
    pub(crate) fn mix_into(
        &mut self,
        out: &mut [f32],
        g0: f32,
        g1: f32,
        assign: bool,
        want_peak: bool,
    ) -> f32 {
        let frames = out.len() / 2;
        let dg = if g0 == g1 {
            0.0
        } else {
            (g1 - g0) / frames as f32
        };
        let mut peak = 0.0f32;
        let mut done = 0;
        while done < frames {
            if self.served == CONTROL_FRAMES {
                self.render_period();
            }
            let n = (CONTROL_FRAMES - self.served).min(frames - done);
            let (l, r) = self.period.split_at(CONTROL_FRAMES);
            let (l, r) = (
                &l[self.served..self.served + n],
                &r[self.served..self.served + n],
            );
            let o = &mut out[2 * done..2 * (done + n)];
            if want_peak {
                peak = peak.max(peak_of(l)).max(peak_of(r));
            }
            if dg == 0.0 {
                if assign {
                    for ((o, &a), &b) in o.chunks_exact_mut(2).zip(l).zip(r) {
                        o[0] = a * g0;
                        o[1] = b * g0;
                    }
                } else {
                    for ((o, &a), &b) in o.chunks_exact_mut(2).zip(l).zip(r) {
                        o[0] += a * g0;
                        o[1] += b * g0;
                    }
                }
            } else {
                for (k, ((o, &a), &b)) in o.chunks_exact_mut(2).zip(l).zip(r).enumerate() {
                    let g = g0 + dg * (done + k + 1) as f32;
                    if assign {
                        o[0] = a * g;
                        o[1] = b * g;
                    } else {
                        o[0] += a * g;
                        o[1] += b * g;
                    }
                }
            }
            self.served += n;
            self.clock += n as u64;
            done += n;
        }
        peak
    }

    /// Let up to `frames` frames pass without rendering them (a virtual instance),
    /// keeping to control periods: the rest of the current period, then whole
    /// periods. Returns the frames skipped (the caller carries the remainder).
    /// Real-time safe, and cheap whatever `frames`.
    ///
    /// The clock advances; parameters take a few smoothing steps, then stand at
    /// their targets; a crossfader's shared clock (and a flow's bed) moves on, so
    /// it resumes in place. Particles in flight move on through their clips as if
    /// heard (and end), particles already queued start in the skipped time and
    /// move on from there; no new ones are scheduled (an inaudible stream pauses),
    /// and triggers due in the skipped time fire on resuming.
    pub(crate) fn skip(&mut self, frames: u64) -> u64 {
        let mut skipped = 0;
        if self.served < CONTROL_FRAMES {
            let rest = (CONTROL_FRAMES - self.served) as u64;
            if rest > frames {
                return 0;
            }
            self.served = CONTROL_FRAMES;
            self.clock += rest;
            skipped = rest;
        }
        let periods = (frames - skipped) / CONTROL_FRAMES as u64;
        if periods == 0 {
            return skipped;
        }
        // Changes due in the skipped time take effect (unheard, a split tick is moot).
        while let Some(c) = self.take_change(self.clock + periods * CONTROL_FRAMES as u64) {
            self.params[c.id].smoother.set_target(c.value);
        }
        for (p, v) in self.params.iter_mut().zip(&mut self.values) {
            if periods > 4 {
                let t = p.smoother.target();
                p.smoother.jump(t);
                *v = t;
            } else {
                for _ in 0..periods {
                    *v = p.smoother.tick();
                }
            }
        }
        let n = periods * CONTROL_FRAMES as u64;
        self.state.skip(self.clock, &self.values, n);
        self.clock += n;
        skipped + n
    }
}
