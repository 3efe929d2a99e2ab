//! The running scene: every emitter's instance and chain, the reverb bus and the
//! master, rendered in control periods of [`CONTROL_FRAMES`] on a grid fixed in
//! absolute time (so output does not depend on the caller's block sizes), and the
//! choice of which emitters are real and which are virtual.

use crate::clip::CONTROL_FRAMES;
use crate::program::{ParamId, TriggerId};
use crate::render::Instance;

use super::air::Air;
use super::compile::{Bind, CompiledScene, EmitterId, Uses};
use super::doppler::Doppler;
use super::file::{BindSource, EffectKind, EffectsFile};
use super::occlusion::{Occlusion, OcclusionFilter};
use super::pan;
use super::reverb::Reverb;
use super::space::{Listener, Motion, Vec3};

/// Below this gain at the listener (−80 dB) an emitter is inaudible and goes
/// virtual, as the engine's instances do.
pub const AUDIBLE_GAIN: f64 = 1e-4;

/// Periods between two choices of the real emitters (32 periods: 43 ms at
/// 48 kHz, the engine's own interval). Between choices a virtual emitter costs
/// nothing; an occlusion change brings the next choice forward.
const CHOOSE_EVERY: u32 = 32;

/// A change to a running scene, from the game (through `Engine::scene`) or an
/// offline render's automation. Applied at the next control period; a trigger
/// lands on its frame within it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum SceneCommand {
    /// Move or turn the listener.
    Listener(Listener),
    /// Put an emitter at `position`, moving at `velocity` from now on (its path,
    /// if it had one, is left for good).
    Move {
        /// The emitter.
        emitter: EmitterId,
        /// Where it is now, metres.
        position: Vec3,
        /// Its velocity, m/s.
        velocity: Vec3,
    },
    /// Set an emitter's occlusion (gain and low-pass), as the game's ray casts say.
    Occlude {
        /// The emitter.
        emitter: EmitterId,
        /// What stands in the way.
        occlusion: Occlusion,
    },
    /// Fire a trigger of an emitter's behaviour.
    Trigger {
        /// The emitter.
        emitter: EmitterId,
        /// The trigger (from the emitter's program).
        trigger: TriggerId,
        /// Intensity 0..=1.
        intensity: f64,
    },
    /// Set a parameter of an emitter's behaviour (smoothed as the behaviour says).
    SetParam {
        /// The emitter.
        emitter: EmitterId,
        /// The parameter (from the emitter's program).
        param: ParamId,
        /// Its value (clamped to the parameter's range).
        value: f64,
    },
}

impl SceneCommand {
    /// Whether every number is finite and the ranges hold (checked on the game
    /// side before the command is sent).
    pub fn is_valid(&self) -> bool {
        match self {
            SceneCommand::Listener(l) => {
                [l.position, l.forward, l.up, l.velocity]
                    .iter()
                    .all(|v| v.is_finite())
                    && l.forward.cross(l.up).length() > 0.0
            }
            SceneCommand::Move {
                position, velocity, ..
            } => position.is_finite() && velocity.is_finite(),
            SceneCommand::Occlude { occlusion, .. } => occlusion.problems().is_empty(),
            SceneCommand::Trigger { intensity, .. } => intensity.is_finite(),
            SceneCommand::SetParam { value, .. } => value.is_finite(),
        }
    }
}

/// How many emitters are rendered and how many are virtual.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SceneStats {
    /// Emitters rendered in the last period.
    pub real: usize,
    /// Emitters virtual in the last period.
    pub virtual_: usize,
}

#[derive(Debug, Clone)]
struct RunningEmitter {
    instance: Instance,
    uses: Uses,
    motion: Motion,
    /// Set by the game: at this position at this time, moving at this velocity;
    /// it replaces `motion` (which is kept, not freed on the audio thread).
    moved: Option<(Vec3, Vec3, f64)>,
    cursor: usize,
    /// Parameters and triggers its program has (commands naming others are ignored).
    param_count: usize,
    trigger_count: usize,
    priority: u8,
    gain: f64,
    send: f32,
    occlusion: Occlusion,
    binds: Vec<Bind>,
    triggers: Vec<(f64, TriggerId, f64)>,
    next_trigger: usize,
    /// 1: a point source (mono, panned); 2: a bed keeping its stereo.
    channels: usize,
    air: Option<Air>,
    occluder: Option<OcclusionFilter>,
    doppler: Option<Doppler>,
    /// Planar working buffers, a period each.
    buf: [Vec<f32>; 2],
    /// Gain and pan at the end of the last rendered period (ramps start there).
    g_now: f32,
    pan_now: [f32; 2],
    /// Estimated gain at the listener at the last choice.
    level: f64,
    is_virtual: bool,
    /// Chosen virtual: this period fades it out, then it stops rendering.
    leaving: bool,
    /// Frames owed to the instance from before it last went virtual.
    skip_debt: u64,
    /// Scene frame at which it went virtual (its frames since are owed too).
    virtual_since: u64,
}

/// A scene running: real-time safe from here on.
///
/// [`process`](Self::process), [`mix_into`](Self::mix_into) and
/// [`apply`](Self::apply) never allocate, lock or block; everything is allocated
/// by [`CompiledScene::start`] on the game thread.
#[derive(Debug, Clone)]
pub struct RunningScene {
    rate: f64,
    listener: Listener,
    effects: EffectsFile,
    emitters: Vec<RunningEmitter>,
    reverb: Option<Reverb>,
    send: Vec<f32>,
    /// Interleaved stereo of the current period.
    period: Vec<f32>,
    scratch: Vec<f32>,
    served: usize,
    clock: u64,
    master: f32,
    max_voices: usize,
    choose_in: u32,
    first: bool,
    order: Vec<u32>,
    /// The emitters visited each period (real, or fading out), from the last choice.
    active: Vec<u32>,
    stats: SceneStats,
}

impl CompiledScene {
    /// Start the scene: an instance per emitter (seeded from the file), and only
    /// the stages its chain holds; the reverb only if some emitter sends to it.
    /// Allocates (game thread).
    pub fn start(&self) -> RunningScene {
        let rate = self.rate;
        let n = CONTROL_FRAMES;
        let emitters: Vec<RunningEmitter> = self
            .emitters
            .iter()
            .map(|e| {
                let mut instance = e.program.instance(e.seed);
                for &(p, v) in &e.params {
                    let _ = instance.jump_param(p, v);
                }
                let motion = match &e.path {
                    Some(keys) => Motion::Path(keys.clone()),
                    None => Motion::Steady {
                        position: e.position,
                        velocity: e.velocity,
                        since_s: 0.0,
                    },
                };
                let has = |k| e.uses.has(k);
                RunningEmitter {
                    instance,
                    uses: e.uses,
                    motion,
                    moved: None,
                    cursor: 0,
                    param_count: e.program.params().len(),
                    trigger_count: e.program.triggers().len(),
                    priority: e.priority,
                    gain: e.gain,
                    send: e.send as f32,
                    occlusion: e.occlusion,
                    binds: e.binds.clone(),
                    triggers: e.triggers.clone(),
                    next_trigger: 0,
                    channels: if has(EffectKind::Pan) { 1 } else { 2 },
                    air: has(EffectKind::Air).then(|| Air::new(rate)),
                    occluder: has(EffectKind::Occlusion).then(|| OcclusionFilter::new(rate)),
                    doppler: has(EffectKind::Doppler).then(|| Doppler::new(rate)),
                    buf: [vec![0.0; n], vec![0.0; n]],
                    g_now: 0.0,
                    pan_now: [std::f32::consts::FRAC_1_SQRT_2; 2],
                    level: 1.0,
                    is_virtual: false,
                    leaving: false,
                    skip_debt: 0,
                    virtual_since: 0,
                }
            })
            .collect();
        let reverb = match (self.effects.reverb, self.uses(EffectKind::Reverb)) {
            (Some(s), true) => Some(Reverb::new(&s, rate)),
            _ => None,
        };
        let count = emitters.len();
        RunningScene {
            rate,
            listener: self.listener,
            effects: self.effects,
            emitters,
            reverb,
            send: vec![0.0; n],
            period: vec![0.0; 2 * n],
            scratch: vec![0.0; 2 * n],
            served: n,
            clock: 0,
            master: self.master_gain as f32,
            max_voices: self.max_voices,
            choose_in: 0,
            first: true,
            order: Vec::with_capacity(count),
            active: Vec::with_capacity(count),
            stats: SceneStats::default(),
        }
    }
}

impl RunningEmitter {
    fn pose(&mut self, t: f64) -> (Vec3, Vec3) {
        match self.moved {
            Some((p, v, since)) => (p + v * (t - since), v),
            None => self.motion.at(t, &mut self.cursor),
        }
    }

    fn bind(&mut self, speed: f64, distance: f64) {
        for b in &self.binds {
            let x = match b.from {
                BindSource::Speed => speed,
                BindSource::Distance => distance,
            };
            let _ = self.instance.set_param(b.param, b.value(x));
        }
    }

    /// The instance's frame at scene frame `clock`, counting frames owed while
    /// virtual.
    fn next_frame(&self, clock: u64) -> u64 {
        let away = if self.is_virtual {
            clock - self.virtual_since
        } else {
            0
        };
        self.instance.frames_rendered() + self.skip_debt + away
    }

    /// Deliver the file's triggers due before scene frame `until`, each on its frame.
    fn deliver(&mut self, clock: u64, until: u64, rate: f64) {
        while let Some(&(at_s, id, intensity)) = self.triggers.get(self.next_trigger) {
            let at = (at_s * rate).round() as u64;
            if at >= until {
                break;
            }
            let frame = self.next_frame(clock) + at.saturating_sub(clock);
            let _ = self.instance.trigger_at(id, frame, intensity);
            self.next_trigger += 1;
        }
    }
}

impl RunningScene {
    /// Frames rendered so far.
    pub fn frames_rendered(&self) -> u64 {
        self.clock - (CONTROL_FRAMES - self.served) as u64
    }

    /// The listener now.
    pub fn listener(&self) -> Listener {
        self.listener
    }

    /// Real and virtual emitters in the last period.
    pub fn stats(&self) -> SceneStats {
        self.stats
    }

    /// Apply a command at the next period; a trigger or a parameter change `offset`
    /// frames into it.
    /// Commands naming an emitter the scene does not have are ignored.
    /// Real-time safe.
    pub fn apply(&mut self, command: SceneCommand, offset: u64) {
        let now_s = self.clock as f64 / self.rate;
        match command {
            SceneCommand::Listener(l) => self.listener = l,
            SceneCommand::Move {
                emitter,
                position,
                velocity,
            } => {
                if let Some(e) = self.emitters.get_mut(emitter.0) {
                    e.moved = Some((position, velocity, now_s));
                }
            }
            SceneCommand::Occlude { emitter, occlusion } => {
                if let Some(e) = self.emitters.get_mut(emitter.0) {
                    e.occlusion = occlusion;
                    self.choose_in = 0;
                }
            }
            SceneCommand::Trigger {
                emitter,
                trigger,
                intensity,
            } => {
                if let Some(e) = self.emitters.get_mut(emitter.0) {
                    if trigger.0 >= e.trigger_count {
                        return;
                    }
                    let at = e.next_frame(self.clock) + offset;
                    let _ = e.instance.trigger_at(trigger, at, intensity);
                }
            }
            SceneCommand::SetParam {
                emitter,
                param,
                value,
            } => {
                if let Some(e) = self.emitters.get_mut(emitter.0) {
                    if param.0 < e.param_count {
                        // On its frame, as a trigger; a virtual emitter is not
                        // rendered until it resumes, so it takes the value now.
                        let _ = if e.is_virtual {
                            e.instance.set_param(param, value)
                        } else {
                            let at = e.next_frame(self.clock) + offset;
                            e.instance.set_param_at(param, at, value)
                        };
                    }
                }
            }
        }
    }

    /// Render interleaved stereo into `out` (overwriting it). Real-time safe.
    pub fn process(&mut self, out: &mut [f32]) {
        out.fill(0.0);
        self.mix_into(out);
    }

    /// Render interleaved stereo and add it to `out`. Real-time safe.
    pub fn mix_into(&mut self, out: &mut [f32]) {
        let mut done = 0;
        let frames = out.len() / 2;
        while done < frames {
            if self.served == CONTROL_FRAMES {
                self.render_period();
            }
            let n = (CONTROL_FRAMES - self.served).min(frames - done);
            let src = &self.period[2 * self.served..2 * (self.served + n)];
            for (o, s) in out[2 * done..2 * (done + n)].iter_mut().zip(src) {
                *o += *s;
            }
            self.served += n;
            done += n;
        }
    }

    /// The gain an emitter reaches the listener with, and whether it is in range.
    fn level(&self, e: &RunningEmitter, d: f64) -> (f64, bool) {
        let mut g = e.gain * f64::from(self.master);
        let mut in_range = true;
        if let (Some(s), true) = (self.effects.distance, e.uses.has(EffectKind::Distance)) {
            g *= s.gain(d);
            in_range = d <= s.max_m;
        }
        if e.uses.has(EffectKind::Occlusion) {
            g *= e.occlusion.gain();
        }
        (g, in_range)
    }

    /// Decide which emitters are real: in range, at least −80 dB at the listener,
    /// and within the voice cap (highest priority, then loudest, first).
    fn choose(&mut self, t: f64) {
        let lp = self.listener.position;
        let horizon = self.clock + (CHOOSE_EVERY as usize * CONTROL_FRAMES) as u64;
        self.order.clear();
        for i in 0..self.emitters.len() {
            let (pos, vel) = self.emitters[i].pose(t);
            let d = (pos - lp).length();
            let (g, in_range) = self.level(&self.emitters[i], d);
            let e = &mut self.emitters[i];
            e.level = g;
            if in_range && g >= AUDIBLE_GAIN {
                self.order.push(i as u32);
            }
            if e.is_virtual {
                // Its parameters follow the world while nobody hears it, its
                // triggers until the next choice are queued on their frames, and
                // its clock catches up in one cheap skip when it resumes.
                e.bind(vel.length(), d);
                e.deliver(self.clock, horizon, self.rate);
            }
        }
        if self.order.len() > self.max_voices {
            let em = &self.emitters;
            self.order
                .select_nth_unstable_by(self.max_voices, |&a, &b| {
                    let (a, b) = (&em[a as usize], &em[b as usize]);
                    b.priority
                        .cmp(&a.priority)
                        .then(b.level.total_cmp(&a.level))
                });
            self.order.truncate(self.max_voices);
        }
        // `order` now lists the emitters to be real; mark the rest.
        for e in &mut self.emitters {
            e.leaving = !e.is_virtual; // provisional: real ones not listed leave
        }
        for &i in &self.order {
            let e = &mut self.emitters[i as usize];
            e.leaving = false;
            if e.is_virtual {
                Self::resume(e, self.clock, &self.effects, &self.listener, t);
            }
        }
        if self.first {
            // At the start nothing is heard yet: inaudible emitters are virtual
            // at once (no fade), audible ones fade in over the first period.
            for e in &mut self.emitters {
                if e.leaving {
                    e.leaving = false;
                    e.is_virtual = true;
                    e.virtual_since = self.clock;
                }
            }
            self.first = false;
        }
        // Until the next choice only these are visited: the real ones and those
        // fading out. Virtual emitters cost nothing per period.
        self.active.clear();
        for (i, e) in self.emitters.iter().enumerate() {
            if !e.is_virtual {
                self.active.push(i as u32);
            }
        }
    }

    /// A virtual emitter becomes real: it fades in from silence, its filters
    /// forget, and the Doppler reader starts at the current ratio.
    fn resume(e: &mut RunningEmitter, clock: u64, fx: &EffectsFile, l: &Listener, t: f64) {
        e.skip_debt += clock - e.virtual_since;
        let s = e.instance.skip(e.skip_debt);
        e.skip_debt -= s;
        e.is_virtual = false;
        e.g_now = 0.0;
        let (pos, vel) = e.pose(t);
        e.pan_now = pan::gains(l, pos);
        if let (Some(d), Some(s)) = (&mut e.doppler, fx.doppler) {
            d.reset(s.ratio(pos, vel, l.position, l.velocity));
        }
        let dist = (pos - l.position).length();
        if let (Some(a), Some(s)) = (&mut e.air, fx.air) {
            a.reset(s.gains(dist));
        }
    }

    fn render_period(&mut self) {
        let n = CONTROL_FRAMES;
        let t0 = self.clock as f64 / self.rate;
        let t1 = (self.clock + n as u64) as f64 / self.rate;
        self.period.fill(0.0);
        if self.choose_in == 0 {
            self.choose(t0);
            self.choose_in = CHOOSE_EVERY;
        }
        self.choose_in -= 1;
        let has_reverb = self.reverb.is_some();
        if has_reverb {
            self.send.fill(0.0);
        }
        let end = self.clock + n as u64;
        let listener = self.listener;
        let fx = self.effects;
        let mut real = 0;
        for &i in &self.active {
            let e = &mut self.emitters[i as usize];
            if e.is_virtual {
                continue;
            }
            // Triggers of the file due in this period, on their frame.
            e.deliver(self.clock, end, self.rate);
            real += 1;
            let (pos, vel) = e.pose(t1);
            let d = (pos - listener.position).length();
            e.bind(vel.length(), d);
            // Gain at the end of the period.
            let mut g = e.gain;
            if let (Some(s), true) = (fx.distance, e.uses.has(EffectKind::Distance)) {
                g *= s.gain(d);
            }
            if e.uses.has(EffectKind::Occlusion) {
                g *= e.occlusion.gain();
            }
            let g = if e.leaving { 0.0 } else { g as f32 };
            // The behaviour's output, through Doppler if the chain holds it.
            let ch = e.channels;
            match (&mut e.doppler, fx.doppler) {
                (Some(dp), Some(s)) => {
                    dp.set_target(s.ratio(pos, vel, listener.position, listener.velocity));
                    dp.render(&mut e.instance, ch, &mut e.buf, n);
                }
                _ => {
                    e.instance.process(&mut self.scratch);
                    let [b0, b1] = &mut e.buf;
                    for (k, f) in self.scratch.chunks_exact(2).enumerate() {
                        if ch == 1 {
                            b0[k] = 0.5 * (f[0] + f[1]);
                        } else {
                            b0[k] = f[0];
                            b1[k] = f[1];
                        }
                    }
                }
            }
            if let (Some(a), Some(s)) = (&mut e.air, fx.air) {
                let to = s.gains(d);
                for c in 0..ch {
                    a.process(c, &mut e.buf[c], to, c + 1 == ch);
                }
            }
            if let Some(o) = &mut e.occluder {
                o.set_cutoff(e.occlusion.cutoff_hz);
                for c in 0..ch {
                    o.process(c, &mut e.buf[c]);
                }
            }
            // Gain (and pan) ramps over the period, into the master and the send.
            let g0 = e.g_now;
            let dg = (g - g0) / n as f32;
            if ch == 1 {
                let p1 = pan::gains(&listener, pos);
                let p0 = e.pan_now;
                let dp = [(p1[0] - p0[0]) / n as f32, (p1[1] - p0[1]) / n as f32];
                for (k, (o, &x)) in self.period.chunks_exact_mut(2).zip(&e.buf[0]).enumerate() {
                    let kf = (k + 1) as f32;
                    let gx = x * (g0 + dg * kf);
                    o[0] += gx * (p0[0] + dp[0] * kf);
                    o[1] += gx * (p0[1] + dp[1] * kf);
                }
                e.pan_now = p1;
            } else {
                for (k, (o, (&l, &r))) in self
                    .period
                    .chunks_exact_mut(2)
                    .zip(e.buf[0].iter().zip(&e.buf[1]))
                    .enumerate()
                {
                    let gk = g0 + dg * (k + 1) as f32;
                    o[0] += l * gk;
                    o[1] += r * gk;
                }
            }
            if has_reverb && e.uses.has(EffectKind::Reverb) {
                let s0 = g0 * e.send;
                let ds = dg * e.send;
                let scale = if ch == 1 { 1.0 } else { 0.5 };
                for k in 0..n {
                    let x = if ch == 1 {
                        e.buf[0][k]
                    } else {
                        e.buf[0][k] + e.buf[1][k]
                    };
                    self.send[k] += scale * x * (s0 + ds * (k + 1) as f32);
                }
            }
            e.g_now = g;
            if e.leaving {
                e.leaving = false;
                e.is_virtual = true;
                e.virtual_since = end;
            }
        }
        if let Some(r) = &mut self.reverb {
            r.process(&self.send, &mut self.period);
        }
        if self.master != 1.0 {
            for s in &mut self.period {
                *s *= self.master;
            }
        }
        // The master bus ends in the output limiter: offline in `scene::render`,
        // live at the end of the engine's `Renderer::process`.
        self.stats = SceneStats {
            real,
            virtual_: self.emitters.len() - real,
        };
        self.served = 0;
        self.clock = end;
    }
}
