//! The control side: owns the compiled programs, prepares instances (allocation
//! happens here), and sends commands to the [`Renderer`].

use std::sync::Arc;

use rtrb::{Consumer, Producer, RingBuffer};

use crate::dsp::limiter::LimiterSettings;
use crate::param::ParamError;
use crate::program::{ParamId, Program, TriggerId};
use crate::scene::occlusion::Occlusion;
use crate::scene::{CompiledScene, EmitterId, Listener, SceneCommand, Vec3};

use super::command::{Command, CommandKind, Garbage, StopMode};
use super::event::{EngineStats, Event, InstanceHandle, SharedStats};
use super::renderer::Renderer;
use super::voices::{ParamRamp, Playing, Ramp};

/// Sizes fixed when the engine is built (everything the audio side needs is
/// preallocated from them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineSettings {
    /// Output sample rate in Hz; programs must be compiled for it.
    pub sample_rate: f64,
    /// Instances alive at once at most (real and virtual).
    pub max_instances: usize,
    /// Instances rendered at once at most (the voice cap); the rest are virtual.
    pub max_voices: usize,
    /// Commands waiting for the audio side at most; more are refused.
    pub command_capacity: usize,
    /// Events waiting for the control side at most; more are counted as dropped.
    pub event_capacity: usize,
    /// The output limiter over the mix (default −1 dBTP, on). Numbers out of range
    /// are clamped; check them with [`LimiterSettings::validate`].
    pub limiter: LimiterSettings,
}

impl Default for EngineSettings {
    fn default() -> Self {
        Self {
            sample_rate: 48_000.0,
            max_instances: 1024,
            max_voices: 256,
            command_capacity: 16_384,
            event_capacity: 4096,
            limiter: LimiterSettings::default(),
        }
    }
}

/// A program loaded into an [`Engine`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ProgramId(usize);

/// How to start an instance.
#[derive(Debug, Clone, PartialEq)]
pub struct StartOptions {
    /// Seed of its random stream (`None`: the engine's next seed).
    pub seed: Option<u64>,
    /// Linear gain (≥ 0).
    pub gain: f32,
    /// Fade-in time in seconds (0: none).
    pub fade_in_s: f64,
    /// Priority over the program's own (higher is kept real first).
    pub priority: Option<u8>,
    /// Initial parameter values (no smoothing from the default).
    pub params: Vec<(ParamId, f64)>,
}

impl Default for StartOptions {
    fn default() -> Self {
        Self {
            seed: None,
            gain: 1.0,
            fade_in_s: 0.0,
            priority: None,
            params: Vec::new(),
        }
    }
}

/// Why the engine refused a call. Nothing the game does blocks or panics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EngineError {
    /// The command ring is full (the audio side is not keeping up or not running).
    #[error("the command queue is full ({0} commands waiting)")]
    QueueFull(usize),
    /// The handle's instance has finished (or belongs to another engine).
    #[error("the instance has finished: its handle is stale")]
    StaleHandle,
    /// Every instance slot is in use.
    #[error("too many instances (at most {0}); stop some or raise max_instances")]
    TooManyInstances(usize),
    /// A program compiled for another sample rate.
    #[error("program {name} is compiled for {program} Hz, the engine runs at {engine} Hz")]
    SampleRate {
        /// The program.
        name: String,
        /// Its rate.
        program: f64,
        /// The engine's.
        engine: f64,
    },
    /// A value was refused (NaN or infinite, or a bad id).
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A gain, ramp or fade that is negative or not finite.
    #[error("{what} {value} must be a finite number ≥ 0")]
    Value {
        /// What it is.
        what: &'static str,
        /// The value.
        value: f64,
    },
}

#[derive(Debug, Clone, Copy)]
struct SlotMeta {
    generation: u32,
    live: bool,
    program: usize,
}

/// The control side of the engine: owned by the game thread.
///
/// Every call returns at once; a full command ring is an [`EngineError::QueueFull`].
/// Call [`update`](Self::update) regularly (once per game frame) to receive events
/// and to drop, here, the memory of instances that have finished.
pub struct Engine {
    commands: Producer<Command>,
    events: Consumer<Event>,
    garbage: Consumer<Garbage>,
    programs: Vec<(Arc<Program>, u8)>,
    slots: Vec<SlotMeta>,
    free: Vec<u32>,
    stats: Arc<SharedStats>,
    refused: u64,
    settings: EngineSettings,
    next_seed: u64,
    received: Vec<Event>,
}

impl std::fmt::Debug for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Engine")
            .field("settings", &self.settings)
            .field("programs", &self.programs.len())
            .finish_non_exhaustive()
    }
}

fn check(what: &'static str, value: f64) -> Result<f64, EngineError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(EngineError::Value { what, value })
    }
}

impl Engine {
    /// A new engine and its renderer (move the renderer to the audio thread).
    pub fn new(settings: EngineSettings) -> (Engine, Renderer) {
        let (ctx, crx) = RingBuffer::new(settings.command_capacity.max(1));
        let (etx, erx) = RingBuffer::new(settings.event_capacity.max(1));
        let slots = settings.max_instances.max(1);
        let (gtx, grx) = RingBuffer::new(slots);
        let stats = Arc::new(SharedStats::default());
        let renderer = Renderer::new(
            crx,
            etx,
            gtx,
            slots,
            settings.max_voices,
            settings.sample_rate,
            Arc::clone(&stats),
            &settings.limiter,
        );
        let engine = Engine {
            commands: ctx,
            events: erx,
            garbage: grx,
            programs: Vec::new(),
            slots: vec![
                SlotMeta {
                    generation: 0,
                    live: false,
                    program: 0,
                };
                slots
            ],
            free: (0..slots as u32).rev().collect(),
            stats,
            refused: 0,
            settings,
            next_seed: 1,
            received: Vec::with_capacity(settings.event_capacity),
        };
        (engine, renderer)
    }

    /// Load a compiled program with a priority (higher is kept real first when
    /// more instances play than the voice cap allows).
    ///
    /// # Errors
    /// [`EngineError::SampleRate`] if it was compiled for another rate.
    pub fn load(
        &mut self,
        program: impl Into<Arc<Program>>,
        priority: u8,
    ) -> Result<ProgramId, EngineError> {
        let program = program.into();
        let rate = program.options().sample_rate;
        if rate != self.settings.sample_rate {
            return Err(EngineError::SampleRate {
                name: program.name().to_owned(),
                program: rate,
                engine: self.settings.sample_rate,
            });
        }
        self.programs.push((program, priority));
        Ok(ProgramId(self.programs.len() - 1))
    }

    /// A loaded program (for its parameter and trigger ids).
    pub fn program(&self, id: ProgramId) -> &Program {
        &self.programs[id.0].0
    }

    /// The settings the engine was built with.
    pub fn settings(&self) -> &EngineSettings {
        &self.settings
    }

    /// Frames the renderer has produced so far (its clock; timestamps refer to it).
    pub fn frames_rendered(&self) -> u64 {
        self.stats.frames.load(std::sync::atomic::Ordering::Relaxed)
    }

    fn send(&mut self, at: u64, kind: CommandKind) -> Result<(), EngineError> {
        match self.commands.push(Command { at, kind }) {
            Ok(()) => Ok(()),
            Err(rtrb::PushError::Full(_)) => {
                self.refused += 1;
                Err(EngineError::QueueFull(self.settings.command_capacity))
            }
        }
    }

    fn live(&self, h: InstanceHandle) -> Result<&SlotMeta, EngineError> {
        match self.slots.get(h.slot as usize) {
            Some(m) if m.live && m.generation == h.generation => Ok(m),
            _ => Err(EngineError::StaleHandle),
        }
    }

    /// Start an instance of a loaded program as soon as possible.
    ///
    /// # Errors
    /// [`EngineError`]: no free slot, a full queue, or a refused option.
    pub fn start(
        &mut self,
        id: ProgramId,
        opts: StartOptions,
    ) -> Result<InstanceHandle, EngineError> {
        self.start_at(id, opts, 0)
    }

    /// Start an instance at renderer frame `frame` (rounded up to the next control
    /// period boundary, where every instance starts).
    ///
    /// # Errors
    /// As [`start`](Self::start).
    pub fn start_at(
        &mut self,
        id: ProgramId,
        opts: StartOptions,
        frame: u64,
    ) -> Result<InstanceHandle, EngineError> {
        self.update_garbage();
        let gain = check("gain", f64::from(opts.gain))? as f32;
        let fade = check("fade-in time", opts.fade_in_s)?;
        let Some(&slot) = self.free.last() else {
            return Err(EngineError::TooManyInstances(self.slots.len()));
        };
        let (program, priority) = {
            let (p, pr) = &self.programs[id.0];
            (Arc::clone(p), opts.priority.unwrap_or(*pr))
        };
        let seed = opts.seed.unwrap_or_else(|| {
            self.next_seed = self.next_seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
            self.next_seed
        });
        let mut instance = program.instance(seed);
        let mut targets: Vec<f64> = program.params().iter().map(|(_, s)| s.default).collect();
        for &(p, v) in &opts.params {
            instance.jump_param(p, v)?;
            targets[p.0] = instance.param(p);
        }
        let (hold, never_finishes) = (program.hold_trigger(), program.never_finishes());
        let generation = self.slots[slot as usize].generation.wrapping_add(1);
        let handle = InstanceHandle { slot, generation };
        let fade_frames = (fade * self.settings.sample_rate).round() as u64;
        let mut env = Ramp::new(if fade_frames > 0 { 0.0 } else { 1.0 });
        env.set(1.0, fade_frames);
        let n = targets.len();
        let playing = Box::new(Playing {
            handle,
            instance,
            priority,
            hold,
            never_finishes,
            start: 0,
            skip_debt: 0,
            gain: Ramp::new(gain),
            env,
            stopping: None,
            targets,
            ramps: vec![
                ParamRamp {
                    from: 0.0,
                    to: 0.0,
                    start: 0,
                    frames: 0,
                    active: false,
                };
                n
            ],
            ramping: 0,
            level: 0.0,
            is_virtual: false,
            woke: true,
            dead: false,
        });
        self.send(frame, CommandKind::Start(playing))?;
        self.free.pop();
        self.slots[slot as usize] = SlotMeta {
            generation,
            live: true,
            program: id.0,
        };
        Ok(handle)
    }

    /// Stop an instance. Its handle stays valid until [`Event::Finished`].
    ///
    /// # Errors
    /// A stale handle, a bad fade time, or a full queue.
    pub fn stop(&mut self, h: InstanceHandle, mode: StopMode) -> Result<(), EngineError> {
        self.live(h)?;
        match mode {
            StopMode::Fade(s) => {
                check("fade time", s)?;
            }
            StopMode::Tail { max_s } => {
                check("tail time", max_s)?;
            }
            StopMode::Immediate => {}
        }
        self.send(0, CommandKind::Stop(h, mode))
    }

    /// Set a parameter as soon as possible; it moves there over `ramp_s` seconds
    /// (linearly, then through the parameter's own smoothing; 0 for the smoothing
    /// alone). Out-of-range values are clamped.
    ///
    /// # Errors
    /// A stale handle, a non-finite value, or a full queue.
    pub fn set_param(
        &mut self,
        h: InstanceHandle,
        param: ParamId,
        value: f64,
        ramp_s: f64,
    ) -> Result<(), EngineError> {
        self.set_param_at(h, param, value, ramp_s, 0)
    }

    /// As [`set_param`](Self::set_param), from the control period containing
    /// renderer frame `frame`. Commands are applied in the order sent: send them in
    /// time order.
    ///
    /// # Errors
    /// As [`set_param`](Self::set_param).
    pub fn set_param_at(
        &mut self,
        h: InstanceHandle,
        param: ParamId,
        value: f64,
        ramp_s: f64,
        frame: u64,
    ) -> Result<(), EngineError> {
        let meta = *self.live(h)?;
        let program = &self.programs[meta.program].0;
        let Some((name, spec)) = program.params().get(param.0) else {
            return Err(EngineError::StaleHandle);
        };
        if !value.is_finite() {
            return Err(ParamError::NotFinite {
                name: name.as_str().into(),
                value,
            }
            .into());
        }
        let value = spec.clamp(value);
        let ramp_frames = (check("ramp time", ramp_s)? * self.settings.sample_rate).round() as u64;
        self.send(
            frame,
            CommandKind::SetParam {
                handle: h,
                param,
                value,
                ramp_frames,
            },
        )
    }

    /// Fire a trigger as soon as possible.
    ///
    /// # Errors
    /// A stale handle, a non-finite intensity, or a full queue.
    pub fn trigger(
        &mut self,
        h: InstanceHandle,
        trigger: TriggerId,
        intensity: f64,
    ) -> Result<(), EngineError> {
        self.trigger_at(h, trigger, 0, intensity)
    }

    /// Fire a trigger at renderer frame `frame`, sample-accurately (a frame already
    /// rendered fires at once). Intensity is clamped to 0..=1.
    ///
    /// # Errors
    /// As [`trigger`](Self::trigger).
    pub fn trigger_at(
        &mut self,
        h: InstanceHandle,
        trigger: TriggerId,
        frame: u64,
        intensity: f64,
    ) -> Result<(), EngineError> {
        self.live(h)?;
        let intensity = check("intensity", intensity)?.min(1.0);
        self.send(
            frame,
            CommandKind::Trigger {
                handle: h,
                trigger,
                intensity,
            },
        )
    }

    // ───────────── scenes (src/scene): a level's emitters and effects ─────────────

    /// Play a scene, replacing the one playing (which is handed back and dropped
    /// here, in [`update`](Self::update)). The scene is started here (allocation
    /// on the game thread) and starts at the next control period.
    ///
    /// The scene's master bus mixes into the engine's, which ends in the output
    /// limiter.
    ///
    /// # Errors
    /// [`EngineError::SampleRate`] if it was compiled for another rate; a full queue.
    pub fn play_scene(&mut self, scene: &CompiledScene) -> Result<(), EngineError> {
        if scene.sample_rate() != self.settings.sample_rate {
            return Err(EngineError::SampleRate {
                name: scene.name().to_owned(),
                program: scene.sample_rate(),
                engine: self.settings.sample_rate,
            });
        }
        self.update_garbage();
        self.send(0, CommandKind::PlayScene(Box::new(scene.start())))
    }

    /// Steer the playing scene as soon as possible: move the listener or an
    /// emitter, set occlusion, fire a trigger, set a parameter.
    ///
    /// # Errors
    /// [`EngineError::Value`] for a non-finite number or an occlusion out of range;
    /// a full queue.
    pub fn scene(&mut self, command: SceneCommand) -> Result<(), EngineError> {
        self.scene_at(command, 0)
    }

    /// As [`scene`](Self::scene), in the control period containing renderer frame
    /// `frame`: a trigger or a parameter change on that very frame (when it is queued
    /// before that period begins); moves, the listener and occlusion at the period's
    /// start, smoothed by the effects over the period.
    ///
    /// # Errors
    /// As [`scene`](Self::scene).
    pub fn scene_at(&mut self, command: SceneCommand, frame: u64) -> Result<(), EngineError> {
        if !command.is_valid() {
            return Err(EngineError::Value {
                what: "scene command value",
                value: f64::NAN,
            });
        }
        self.send(frame, CommandKind::Scene(command))
    }

    /// Move and turn the listener.
    ///
    /// # Errors
    /// As [`scene`](Self::scene).
    pub fn set_listener(&mut self, listener: Listener) -> Result<(), EngineError> {
        self.scene(SceneCommand::Listener(listener))
    }

    /// Put an emitter at `position` moving at `velocity` (m/s, for Doppler and
    /// for where it is next).
    ///
    /// # Errors
    /// As [`scene`](Self::scene).
    pub fn move_emitter(
        &mut self,
        emitter: EmitterId,
        position: Vec3,
        velocity: Vec3,
    ) -> Result<(), EngineError> {
        self.scene(SceneCommand::Move {
            emitter,
            position,
            velocity,
        })
    }

    /// Set an emitter's occlusion (gain and low-pass cutoff).
    ///
    /// # Errors
    /// As [`scene`](Self::scene).
    pub fn set_occlusion(
        &mut self,
        emitter: EmitterId,
        occlusion: Occlusion,
    ) -> Result<(), EngineError> {
        self.scene(SceneCommand::Occlude { emitter, occlusion })
    }

    /// Set an instance's linear gain, over `ramp_s` seconds.
    ///
    /// # Errors
    /// A stale handle, a bad value, or a full queue.
    pub fn set_gain(
        &mut self,
        h: InstanceHandle,
        gain: f32,
        ramp_s: f64,
    ) -> Result<(), EngineError> {
        self.live(h)?;
        let gain = check("gain", f64::from(gain))? as f32;
        let ramp_frames = (check("ramp time", ramp_s)? * self.settings.sample_rate).round() as u64;
        self.send(
            0,
            CommandKind::SetGain {
                handle: h,
                gain,
                ramp_frames,
            },
        )
    }

    /// Set the master gain (linear), over `ramp_s` seconds.
    ///
    /// # Errors
    /// A bad value, or a full queue.
    pub fn set_master_gain(&mut self, gain: f32, ramp_s: f64) -> Result<(), EngineError> {
        let gain = check("gain", f64::from(gain))? as f32;
        let ramp_frames = (check("ramp time", ramp_s)? * self.settings.sample_rate).round() as u64;
        self.send(0, CommandKind::SetMaster { gain, ramp_frames })
    }

    /// The program an instance plays, while it is alive (to check that a parameter
    /// or trigger id belongs to it).
    ///
    /// # Errors
    /// [`EngineError::StaleHandle`] once the instance has finished.
    pub fn program_of(&self, h: InstanceHandle) -> Result<ProgramId, EngineError> {
        self.live(h).map(|m| ProgramId(m.program))
    }

    /// Whether the handle's instance is still alive (not yet reported finished).
    pub fn is_alive(&self, h: InstanceHandle) -> bool {
        self.live(h).is_ok()
    }

    fn update_garbage(&mut self) {
        while let Ok(g) = self.garbage.pop() {
            let Some(h) = g.handle() else {
                drop(g); // a replaced scene, dropped here
                continue;
            };
            if let Some(m) = self.slots.get_mut(h.slot as usize) {
                if m.generation == h.generation && m.live {
                    m.live = false;
                    self.free.push(h.slot);
                }
            }
            drop(g); // here, on the control side
        }
    }

    /// Receive the audio side's events and drop, here, what it is done with.
    /// Call it once per game frame.
    pub fn update(&mut self) -> std::vec::Drain<'_, Event> {
        self.update_garbage();
        self.received.clear();
        while let Ok(e) = self.events.pop() {
            self.received.push(e);
        }
        self.received.drain(..)
    }

    /// The engine's counters.
    pub fn stats(&self) -> EngineStats {
        self.stats.snapshot(self.refused)
    }
}
