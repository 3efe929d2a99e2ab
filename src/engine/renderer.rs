//! The audio side: drains commands, renders the real instances, mixes them, and
//! sends events and finished instances back.

use std::sync::atomic::Ordering;
use std::sync::Arc;

use rtrb::{Consumer, Producer};

use crate::clip::CONTROL_FRAMES;
use crate::dsp::limiter::{Limiter, LimiterSettings};
use crate::render::peak_of;
use crate::scene::RunningScene;

use super::command::{Command, CommandKind, Garbage, StopMode};
use super::event::{Event, InstanceHandle, SharedStats};
use super::voices::{choose, ParamRamp, Playing, Ramp, Stopping};
use super::DECLICK_S;

/// The audio side of an [`Engine`](super::Engine): owned by the audio thread.
///
/// [`process`](Self::process) is real-time safe: it never allocates, locks, blocks
/// or does I/O (a test runs every algorithm through it under a counting allocator).
/// Faults become events and counters, never errors or panics.
pub struct Renderer {
    commands: Consumer<Command>,
    events: Producer<Event>,
    garbage: Producer<Garbage>,
    slots: Vec<Option<Box<Playing>>>,
    /// Slots rendered this block, and slots virtual this block.
    real: Vec<u32>,
    virt: Vec<u32>,
    clock: u64,
    master: Ramp,
    cap: usize,
    sample_rate: f64,
    stats: Arc<SharedStats>,
    /// Some finished instance is waiting for room on the return ring.
    dead: bool,
    /// Blocks until the next choice of real and virtual instances.
    choose_in: u32,
    /// Frames virtual instances have not been advanced by yet.
    virtual_pending: u64,
    /// The lowest priority among the real instances (`u8::MAX` with none).
    lowest_real: u8,
    /// The playing scene, and one replaced but not yet handed back (the return
    /// ring was full).
    scene: Option<Box<RunningScene>>,
    retired_scene: Option<Box<RunningScene>>,
    /// The output limiter: the last stage of every block.
    limiter: Limiter,
    /// Planar stereo for one instance's periods of a block (`render_block`):
    /// left in `[..BLOCK_FRAMES]`, right after. One buffer for every instance, so
    /// it stays in cache.
    block: Vec<f32>,
}

/// Periods an instance renders in one go in `render_block` (a longer block goes
/// in pieces of this many).
const BLOCK_PERIODS: usize = 8;
const BLOCK_FRAMES: usize = BLOCK_PERIODS * CONTROL_FRAMES;

/// Blocks between two choices of the real instances (about 43 ms at 256 frames and
/// 48 kHz). Starts, stops, triggers and gain changes bring the next choice forward
/// to the following block. Between choices virtual instances cost nothing.
const CHOOSE_EVERY: u32 = 8;

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("clock", &self.clock)
            .field("cap", &self.cap)
            .finish_non_exhaustive()
    }
}

/// Ask the CPU to bring `bytes` from `at` into cache (a hint: no effect on what
/// the program computes, and never a fault, whatever the address).
#[inline]
fn prefetch(at: *const u8, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    for line in (0..bytes).step_by(64) {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // SAFETY: a prefetch reads nothing the program sees and cannot fault, so
        // any address is sound; `wrapping_add` forms it without claiming it is in
        // bounds. SSE, which has it, is part of every x86_64 CPU.
        #[allow(unused_unsafe)]
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(at.wrapping_add(line).cast())
        };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (at, bytes);
}

impl Renderer {
    // Called once, by `Engine::new`, with everything it built for the audio side.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        commands: Consumer<Command>,
        events: Producer<Event>,
        garbage: Producer<Garbage>,
        slots: usize,
        cap: usize,
        sample_rate: f64,
        stats: Arc<SharedStats>,
        limiter: &LimiterSettings,
    ) -> Self {
        Self {
            commands,
            events,
            garbage,
            slots: (0..slots).map(|_| None).collect(),
            real: Vec::with_capacity(slots),
            virt: Vec::with_capacity(slots),
            clock: 0,
            master: Ramp::new(1.0),
            cap,
            sample_rate,
            stats,
            dead: false,
            choose_in: 0,
            virtual_pending: 0,
            lowest_real: u8::MAX,
            scene: None,
            retired_scene: None,
            limiter: Limiter::new(sample_rate, 2, limiter),
            block: vec![0.0; 2 * BLOCK_FRAMES],
        }
    }

    /// Frames rendered so far: the clock that command timestamps refer to.
    pub fn frames_rendered(&self) -> u64 {
        self.clock
    }

    /// Output sample rate in Hz.
    pub fn sample_rate(&self) -> f64 {
        self.sample_rate
    }

    /// Frames by which the output lags the mix: the output limiter's lookahead (0
    /// with the limiter off). A command stamped for frame `f` is heard at output
    /// frame `f + latency_frames()`.
    pub fn latency_frames(&self) -> usize {
        self.limiter.latency_frames()
    }

    /// Output samples so far over full scale (what a fixed-point device clips);
    /// stays 0 with the limiter on.
    pub fn clipped_samples(&self) -> u64 {
        self.limiter.clipped_samples()
    }

    /// Render interleaved stereo into `out` (overwriting it), `out.len() / 2` frames,
    /// any block size. Real-time safe.
    pub fn process(&mut self, out: &mut [f32]) {
        out.fill(0.0);
        let frames = (out.len() / 2) as u64;
        if self.dead {
            self.return_dead();
        }
        let mut done = 0u64;
        let mut first = true;
        while done < frames {
            let seg_start = self.clock;
            let into_period = seg_start % CONTROL_FRAMES as u64;
            let n = (CONTROL_FRAMES as u64 - into_period).min(frames - done);
            self.drain(seg_start);
            if first && self.choose_in == 0 {
                self.choose_in = CHOOSE_EVERY;
                self.advance_virtual();
                let stats = &self.stats;
                let events = &mut self.events;
                choose(
                    &mut self.slots,
                    &mut self.real,
                    &mut self.virt,
                    self.cap,
                    self.master.reach(),
                    |h, v| {
                        let e = if v {
                            Event::Virtualised(h)
                        } else {
                            Event::Resumed(h)
                        };
                        if events.push(e).is_err() {
                            stats.events_dropped.fetch_add(1, Ordering::Relaxed);
                        }
                    },
                );
                self.lowest_real = self
                    .real
                    .iter()
                    .filter_map(|&i| self.slots[i as usize].as_ref().map(|p| p.priority))
                    .min()
                    .unwrap_or(u8::MAX);
            }
            first = false;
            let lo = 2 * done as usize;
            if self.quiet_until(seg_start + (frames - done)) {
                // No command falls in the rest of the block, so nothing but
                // rendering changes an instance before it ends: each instance
                // renders all of it in one visit, while its state is in cache,
                // rather than once per period among a thousand others.
                let rest = &mut out[lo..];
                self.render_rest(seg_start, rest, done == 0);
                self.finish_segment(rest);
                self.clock += frames - done;
                break;
            }
            let seg = &mut out[lo..lo + 2 * n as usize];
            self.render_segment(seg_start, n, seg, done == 0);
            self.finish_segment(seg);
            self.clock += n;
            done += n;
        }
        // --- Output limiter (issue 12, item 7): last, over the whole mix. ---
        self.limiter.process(out);
        // ---
        self.virtual_pending += frames;
        self.choose_in = self.choose_in.saturating_sub(1);
        if self.dead {
            self.return_dead();
        }
        self.stats
            .real
            .store(self.real.len() as u64, Ordering::Relaxed);
        self.stats
            .virtual_
            .store(self.virt.len() as u64, Ordering::Relaxed);
        self.stats.blocks.fetch_add(1, Ordering::Relaxed);
        self.stats.frames.store(self.clock, Ordering::Relaxed);
    }

    /// After the instances: the scene mixes in, then the master gain applies.
    fn finish_segment(&mut self, seg: &mut [f32]) {
        if let Some(scene) = &mut self.scene {
            scene.mix_into(seg);
        }
        // Master gain: while it ramps, each frame's gain from the ramp's own frame
        // count, as for an instance's (block-size independent).
        if self.master.is_moving() {
            for (k, f) in (1..).zip(seg.chunks_exact_mut(2)) {
                let g = self.master.ahead(k);
                f[0] *= g;
                f[1] *= g;
            }
            self.master.advance((seg.len() / 2) as u64);
        } else if self.master.value != 1.0 {
            let g = self.master.value;
            for f in seg.chunks_exact_mut(2) {
                f[0] *= g;
                f[1] *= g;
            }
        }
    }

    /// Whether no queued command is due before renderer frame `end`: `drain` would
    /// apply nothing at any period start before it. The ring is drained in order,
    /// so the first command decides.
    fn quiet_until(&self, end: u64) -> bool {
        let period = CONTROL_FRAMES as u64;
        let last = end - 1;
        let horizon = (last / period + 1) * period;
        match self.commands.peek() {
            Ok(c) => c.at >= horizon,
            Err(_) => true,
        }
    }

    fn event(&mut self, e: Event) {
        if self.events.push(e).is_err() {
            self.stats.events_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Apply every command due before the end of the control period containing
    /// `seg_start`: instances render whole periods, so a trigger must reach them
    /// before the period it falls in begins.
    fn drain(&mut self, seg_start: u64) {
        let period = CONTROL_FRAMES as u64;
        let aligned = seg_start.is_multiple_of(period);
        let horizon = (seg_start / period + 1) * period;
        let mut applied = 0;
        while let Ok(c) = self.commands.peek() {
            if c.at >= horizon || (!aligned && c.kind.is_start()) {
                break;
            }
            let Ok(c) = self.commands.pop() else { break };
            self.apply(c, seg_start);
            applied += 1;
        }
        if applied > 0 {
            self.stats.commands.fetch_add(applied, Ordering::Relaxed);
        }
    }

    fn find(&mut self, h: InstanceHandle) -> Option<&mut Playing> {
        match self.slots.get_mut(h.slot as usize) {
            Some(Some(p)) if p.handle == h && !p.dead => Some(p),
            _ => None,
        }
    }

    fn frames(&self, seconds: f64) -> u64 {
        (seconds.max(0.0) * self.sample_rate).round() as u64
    }

    fn apply(&mut self, c: Command, now: u64) {
        let at = c.at.max(now);
        // What can change which instances should be real brings the choice forward.
        if matches!(
            c.kind,
            CommandKind::Start(_)
                | CommandKind::Stop(..)
                | CommandKind::SetGain { .. }
                | CommandKind::SetMaster { .. }
        ) {
            self.choose_in = 0;
        }
        match c.kind {
            CommandKind::Start(mut p) => {
                let slot = p.handle.slot as usize;
                p.start = now;
                match self.slots.get_mut(slot) {
                    Some(s @ None) => {
                        *s = Some(p);
                        // Real until the next block's choice.
                        if self.real.len() < self.real.capacity() {
                            self.real.push(slot as u32);
                        }
                    }
                    // Cannot happen (the control side only reuses returned slots);
                    // hand it straight back rather than drop it here.
                    _ => {
                        if let Err(rtrb::PushError::Full(g)) =
                            self.garbage.push(Garbage::Finished(p))
                        {
                            std::mem::forget(g);
                        }
                    }
                }
            }
            CommandKind::Stop(h, mode) => {
                let declick = self.frames(DECLICK_S);
                let frames = match mode {
                    StopMode::Fade(s) => Some(self.frames(s).max(1)),
                    StopMode::Immediate => Some(declick.max(1)),
                    StopMode::Tail { .. } => None,
                };
                let tail = match mode {
                    StopMode::Tail { max_s } => self.frames(max_s),
                    _ => 0,
                };
                let Some(p) = self.find(h) else { return };
                match frames {
                    Some(f) => {
                        p.env.set(0.0, f);
                        p.stopping = Some(Stopping::Fading);
                    }
                    None if p.never_finishes => {
                        p.env.set(0.0, tail.max(1));
                        p.stopping = Some(Stopping::Fading);
                    }
                    None => {
                        if let Some(hold) = p.hold {
                            let _ = p.instance.trigger(hold, 0.0);
                        }
                        p.stopping = Some(Stopping::Tail {
                            deadline: now + tail,
                        });
                    }
                }
            }
            CommandKind::SetParam {
                handle,
                param,
                value,
                ramp_frames,
            } => {
                let Some(p) = self.find(handle) else { return };
                let i = param.0;
                if i >= p.targets.len() {
                    return;
                }
                if p.ramps[i].active {
                    p.ramps[i].active = false;
                    p.ramping -= 1;
                }
                if ramp_frames == 0 {
                    // On its exact frame, as a trigger (a virtual instance: on resuming).
                    let frame =
                        p.instance.frames_rendered() + if p.is_virtual { 0 } else { at - now };
                    let _ = p.instance.set_param_at(param, frame, value);
                } else {
                    p.ramps[i] = ParamRamp {
                        from: p.targets[i],
                        to: value,
                        start: at,
                        frames: ramp_frames,
                        active: true,
                    };
                    p.ramping += 1;
                }
                p.targets[i] = value;
            }
            CommandKind::Trigger {
                handle,
                trigger,
                intensity,
            } => {
                let Some(p) = self.find(handle) else { return };
                if p.stopping.is_some() {
                    return;
                }
                // The instance's clock at `now` is its frames rendered (it did not
                // move while virtual); a virtual one hears the trigger on resuming.
                let frame = if p.is_virtual {
                    p.instance.frames_rendered()
                } else {
                    p.instance.frames_rendered() + (at - now)
                };
                let refused = p.instance.trigger_at(trigger, frame, intensity).is_err();
                p.woke = true;
                // A triggered virtual instance is heard at once if it can win a voice.
                let priority = p.priority;
                let virt = p.is_virtual;
                if virt && (self.real.len() < self.cap || priority >= self.lowest_real) {
                    self.choose_in = 0;
                }
                if refused {
                    self.event(Event::TriggerRefused(handle));
                }
            }
            CommandKind::SetGain {
                handle,
                gain,
                ramp_frames,
            } => {
                if let Some(p) = self.find(handle) {
                    p.gain.set(gain, ramp_frames);
                }
            }
            CommandKind::SetMaster { gain, ramp_frames } => self.master.set(gain, ramp_frames),
            // ── scenes ──
            CommandKind::PlayScene(scene) => {
                if let Some(old) = self.scene.replace(scene) {
                    self.retire_scene(old);
                }
            }
            CommandKind::Scene(command) => {
                // The scene renders whole periods: at a period's start a trigger
                // lands on its frame; mid-period, at the next frame not rendered.
                let offset = if now.is_multiple_of(CONTROL_FRAMES as u64) {
                    at - now
                } else {
                    0
                };
                if let Some(scene) = &mut self.scene {
                    scene.apply(command, offset);
                }
            }
        }
    }

    /// Render and mix the real instances over `n` frames from renderer frame `now`
    /// (at most one control period). `measure`: update their loudness estimates
    /// (once per block).
    fn render_segment(&mut self, now: u64, n: u64, out: &mut [f32], measure: bool) {
        let declick = self.frames(DECLICK_S).max(1);
        let mut written = false;
        for j in 0..self.real.len() {
            let Some(p) = self.slots[self.real[j] as usize].as_deref_mut() else {
                continue;
            };
            if p.dead || p.is_virtual {
                continue;
            }
            Self::mix_voice(p, now, out, !written, measure);
            written = true;
            if Self::ends(p, now + n, declick) {
                p.dead = true;
                self.dead = true;
                // A voice is free: a virtual instance may take it at once.
                self.choose_in = 0;
            }
        }
    }

    /// The rest of a block in which no command applies, from renderer frame `now`:
    /// instance by instance, each over every segment of `out` in turn. Bit for bit
    /// what `render_segment` gives segment by segment: each frame sums the same
    /// voices in the same order, and the first voice to reach a segment writes it.
    fn render_rest(&mut self, now: u64, out: &mut [f32], measure: bool) {
        let declick = self.frames(DECLICK_S).max(1);
        let period = CONTROL_FRAMES as u64;
        let frames = (out.len() / 2) as u64;
        // Frames some earlier voice has written: a voice that ends is not rendered
        // after its segment, so what each voice writes is a prefix of `out`.
        let mut covered = 0u64;
        for j in 0..self.real.len() {
            // Fetch ahead, one link of each voice's chain of pointers per voice:
            // the slot three voices on, what the one after next points to (its
            // slot was fetched a voice ago), and what the next one's algorithm
            // state points to (the state was fetched a voice ago). Each voice takes
            // microseconds, so the memory is there when it is reached.
            let ahead = |d: usize| {
                self.real
                    .get(j + d)
                    .and_then(|&k| self.slots[k as usize].as_deref())
            };
            if let Some(p) = ahead(3) {
                prefetch(std::ptr::from_ref(p).cast(), std::mem::size_of::<Playing>());
            }
            if let Some(p) = ahead(2) {
                for (at, bytes) in p.instance.hot_data() {
                    prefetch(at, bytes.min(1024));
                }
            }
            if let Some(p) = ahead(1) {
                for (at, bytes) in p.instance.algorithm_hot_data() {
                    prefetch(at, bytes.min(1024));
                }
            }
            let Some(p) = self.slots[self.real[j] as usize].as_deref_mut() else {
                continue;
            };
            if p.dead || p.is_virtual {
                continue;
            }
            if p.stopping.is_none()
                && now.is_multiple_of(period)
                && frames.is_multiple_of(period)
                && p.instance.between_periods()
            {
                // Whole periods and nothing that can end the voice inside them.
                Self::render_block(p, now, out, covered, measure, &mut self.block);
                covered = frames;
                continue;
            }
            let mut done = 0u64;
            while done < frames {
                let at = now + done;
                let n = (period - at % period).min(frames - done);
                let seg = &mut out[2 * done as usize..2 * (done + n) as usize];
                Self::mix_voice(p, at, seg, done >= covered, measure && done == 0);
                done += n;
                if Self::ends(p, at + n, declick) {
                    p.dead = true;
                    self.dead = true;
                    self.choose_in = 0;
                    break;
                }
            }
            covered = covered.max(done);
        }
    }

    /// One voice over `out` (whole periods from renderer frame `now`, which is on
    /// the period grid) for a voice that is not stopping, so nothing ends it
    /// inside: the instance renders up to `BLOCK_PERIODS` periods into `block`
    /// (its parameter ramps applied at each period's start, as `mix_voice` would),
    /// then they are mixed period by period as `mix_voice` mixes them. Bit for bit
    /// what `mix_voice` gives per period, in fewer kernel calls: a particle playing
    /// steadily is mixed over all the periods at once (`Instance::render_block_period`).
    /// Frames before `covered` are added to, the rest written.
    fn render_block(
        p: &mut Playing,
        now: u64,
        out: &mut [f32],
        covered: u64,
        measure: bool,
        block: &mut [f32],
    ) {
        let period = CONTROL_FRAMES as u64;
        let frames = (out.len() / 2) as u64;
        let mut done = 0u64;
        while done < frames {
            let n = (frames - done).min(BLOCK_FRAMES as u64);
            let periods = (n / period) as usize;
            let (bl, br) = block.split_at_mut(BLOCK_FRAMES);
            let (bl, br) = (&mut bl[..n as usize], &mut br[..n as usize]);
            bl.fill(0.0);
            br.fill(0.0);
            for k in 0..periods {
                p.apply_ramps(now + done + k as u64 * period);
                p.instance.render_block_period(bl, br, k);
            }
            p.instance.end_block(bl, br);
            for k in 0..periods {
                let at = done + k as u64 * period;
                let c = k * CONTROL_FRAMES;
                let seg = &mut out[2 * at as usize..2 * (at + period) as usize];
                let (l, r) = (&bl[c..c + CONTROL_FRAMES], &br[c..c + CONTROL_FRAMES]);
                Self::mix_period(p, l, r, seg, at >= covered, measure && at == 0);
            }
            done += n;
        }
    }

    /// Mix one rendered period (planar `l` / `r`) into interleaved `out`, scaled by
    /// the voice's gain and fade: `mix_voice`'s mixing, the same operations.
    fn mix_period(
        p: &mut Playing,
        l: &[f32],
        r: &[f32],
        out: &mut [f32],
        assign: bool,
        measure: bool,
    ) {
        let n = l.len() as u64;
        let frames = out.chunks_exact_mut(2).zip(l).zip(r);
        if p.gain.is_moving() || p.env.is_moving() {
            for (k, ((o, &a), &b)) in (1..).zip(frames) {
                let g = p.gain.ahead(k) * p.env.ahead(k);
                if assign {
                    o[0] = a * g;
                    o[1] = b * g;
                } else {
                    o[0] += a * g;
                    o[1] += b * g;
                }
            }
            p.gain.advance(n);
            p.env.advance(n);
        } else {
            let g = p.gain.value * p.env.value;
            if assign {
                for ((o, &a), &b) in frames {
                    o[0] = a * g;
                    o[1] = b * g;
                }
            } else {
                for ((o, &a), &b) in frames {
                    o[0] += a * g;
                    o[1] += b * g;
                }
            }
        }
        if measure {
            hold_level(p, peak_of(l).max(peak_of(r)), n);
        }
    }

    /// One voice over one segment (at most a control period) from renderer frame
    /// `now`, written into `out` if `assign`, else added.
    fn mix_voice(p: &mut Playing, now: u64, out: &mut [f32], assign: bool, measure: bool) {
        let n = (out.len() / 2) as u64;
        if now.is_multiple_of(CONTROL_FRAMES as u64) {
            p.apply_ramps(now);
        }
        // The first voice is written, not added to zero: a lone voice at unit
        // gain comes out bit for bit (−0.0 included).
        let peak = if p.gain.is_moving() || p.env.is_moving() {
            // A gain ramp: each frame's gain from the ramps' own frame counts
            // (`Ramp::ahead`), never interpolated across this segment, whose
            // length depends on the caller's blocks. The voice renders unscaled
            // into `dry` (a segment is at most one control period), then scales
            // frame by frame as `mix_into` would.
            let mut dry = [0.0f32; 2 * CONTROL_FRAMES];
            let dry = &mut dry[..out.len()];
            let peak = p.instance.mix_into(dry, 1.0, 1.0, true, measure);
            let frames = out.chunks_exact_mut(2).zip(dry.chunks_exact(2));
            for (k, (o, d)) in (1..).zip(frames) {
                let g = p.gain.ahead(k) * p.env.ahead(k);
                if assign {
                    o[0] = d[0] * g;
                    o[1] = d[1] * g;
                } else {
                    o[0] += d[0] * g;
                    o[1] += d[1] * g;
                }
            }
            p.gain.advance(n);
            p.env.advance(n);
            peak
        } else {
            let g = p.gain.value * p.env.value;
            p.instance.mix_into(out, g, g, assign, measure)
        };
        if measure {
            hold_level(p, peak, n);
        }
    }

    /// Virtual instances, before each choice: their clock, gains, ramps and stops
    /// catch up.
    fn advance_virtual(&mut self) {
        let frames = std::mem::take(&mut self.virtual_pending);
        let declick = self.frames(DECLICK_S).max(1);
        let now = self.clock;
        for j in 0..self.virt.len() {
            let Some(p) = self.slots[self.virt[j] as usize].as_deref_mut() else {
                continue;
            };
            if p.dead {
                continue;
            }
            p.apply_ramps(now);
            p.gain.advance(frames);
            p.env.advance(frames);
            p.skip_debt += frames;
            let skipped = p.instance.skip(p.skip_debt);
            p.skip_debt -= skipped;
            if Self::ends(p, now, declick) {
                p.dead = true;
                self.dead = true;
            }
        }
    }

    /// Whether a stopping instance has ended by renderer frame `end`.
    fn ends(p: &mut Playing, end: u64, declick: u64) -> bool {
        match p.stopping {
            None => false,
            Some(Stopping::Fading) => !p.env.is_moving() && p.env.value == 0.0,
            Some(Stopping::Tail { deadline }) => {
                // Finished, and its last period heard to the end: ended at a
                // segment's end mid-period, the rest of that period would be cut
                // off, by an amount that depends on the caller's blocks.
                if p.is_virtual || (p.instance.is_finished() && p.instance.between_periods()) {
                    true
                } else {
                    if end >= deadline {
                        p.env.set(0.0, declick);
                        p.stopping = Some(Stopping::Fading);
                    }
                    false
                }
            }
        }
    }

    /// Hand a replaced scene back to be dropped on the control side; if the ring
    /// is full it waits (never dropped here), and a later block retries.
    fn retire_scene(&mut self, old: Box<RunningScene>) {
        let waiting = self.retired_scene.take();
        for s in [waiting, Some(old)].into_iter().flatten() {
            match self.garbage.push(Garbage::Scene(s)) {
                Ok(()) => {}
                Err(rtrb::PushError::Full(Garbage::Scene(s))) => {
                    if self.retired_scene.is_none() {
                        self.retired_scene = Some(s);
                    } else {
                        // Two scenes waiting on a full ring: the game replaced
                        // scenes faster than it called update(); keep the memory
                        // rather than free it on the audio thread.
                        std::mem::forget(s);
                    }
                }
                Err(rtrb::PushError::Full(g)) => std::mem::forget(g),
            }
        }
        self.dead |= self.retired_scene.is_some();
    }

    /// Hand finished instances back to the control side (those that fit).
    fn return_dead(&mut self) {
        let mut waiting = 0;
        for i in 0..self.slots.len() {
            if !self.slots[i].as_ref().is_some_and(|p| p.dead) {
                continue;
            }
            let Some(p) = self.slots[i].take() else {
                continue;
            };
            let h = p.handle;
            match self.garbage.push(Garbage::Finished(p)) {
                Ok(()) => self.event(Event::Finished(h)),
                Err(rtrb::PushError::Full(Garbage::Finished(p))) => {
                    self.slots[i] = Some(p);
                    waiting += 1;
                }
                // Cannot happen: what was pushed is an instance.
                Err(rtrb::PushError::Full(g)) => std::mem::forget(g),
            }
        }
        if let Some(s) = self.retired_scene.take() {
            if let Err(rtrb::PushError::Full(Garbage::Scene(s))) =
                self.garbage.push(Garbage::Scene(s))
            {
                self.retired_scene = Some(s);
                waiting += 1;
            }
        }
        self.dead = waiting > 0;
        self.stats.garbage_waiting.store(waiting, Ordering::Relaxed);
    }
}

/// A voice's held level after a segment of `n` frames that peaked at `peak`: the
/// peak, or the level held before, decaying by about 60 dB a second.
fn hold_level(p: &mut Playing, peak: f32, n: u64) {
    let decay = (1.0 - 0.0014 * n as f32).max(0.0);
    p.level = peak.max(p.level * decay);
    p.woke = false;
}
