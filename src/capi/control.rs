//! The control-thread entry points: engines, loading, instances, events.

use std::collections::VecDeque;
use std::ffi::c_char;
use std::panic::AssertUnwindSafe;
use std::path::Path;
use std::sync::atomic::{AtomicU32, Ordering};

use crate::behavior::Behavior;
use crate::engine::{
    Engine, EngineSettings, Event, InstanceHandle, ProgramId, StartOptions, StopMode,
};
use crate::program::{CompileOptions, ParamId, Program, TriggerId};
use crate::quality::Quality;

use super::bundle::OpenBundle;
use super::guard::{self, guard, out, Failure};
use super::renderer::AnimaudioRenderer;
use super::*;

/// The control side of an engine (opaque): owned by the control thread.
pub struct AnimaudioEngine {
    engine: Engine,
    /// Distinguishes this engine's program and bundle handles from another's
    /// (never 0).
    pub(super) tag: u32,
    /// Mixed into instance generations, so that another engine's (or a zeroed)
    /// instance handle does not match (its top bit is set: a real generation,
    /// counting a slot's reuses, never reaches it).
    key: u32,
    quality: Quality,
    programs: Vec<ProgramId>,
    /// Bundles opened, in handle order; `None` once closed (an index is never
    /// reused, so a closed bundle's handle stays stale).
    pub(super) bundles: Vec<Option<OpenBundle>>,
    /// Events received and not yet polled.
    events: VecDeque<Event>,
    /// A call panicked: every later call is refused.
    poisoned: bool,
}

/// Engines created so far, for their tags.
static ENGINES: AtomicU32 = AtomicU32::new(0);

/// Run an entry point's body on an engine: null and poisoned engines are refused,
/// and a panic poisons the engine.
///
/// # Safety
/// `engine` is null or a pointer from `animaudio_engine_create` not yet destroyed,
/// used by no other thread during the call.
pub(super) unsafe fn with_engine(
    engine: *mut AnimaudioEngine,
    body: impl FnOnce(&mut AnimaudioEngine) -> Result<(), Failure>,
) -> AnimaudioStatus {
    guard(|| {
        // SAFETY: null or a live engine used by this thread alone (the caller's
        // promise, stated in the header).
        let Some(e) = (unsafe { engine.as_mut() }) else {
            return Err(Failure::null("engine"));
        };
        if e.poisoned {
            return Err(Failure::new(
                ANIMAUDIO_ERROR_POISONED,
                "the engine panicked earlier and refuses every call: destroy it",
            ));
        }
        // Cleared again unless the body unwinds.
        e.poisoned = true;
        let result = body(e);
        e.poisoned = false;
        result
    })
}

impl AnimaudioEngine {
    fn program(&self, p: AnimaudioProgram) -> Result<ProgramId, Failure> {
        match self.programs.get(p.index as usize) {
            Some(&id) if p.generation == self.tag => Ok(id),
            _ => Err(Failure::stale("program")),
        }
    }

    fn instance(&self, h: AnimaudioInstance) -> InstanceHandle {
        InstanceHandle {
            slot: h.slot,
            generation: h.generation ^ self.key,
        }
    }

    fn c_instance(&self, h: InstanceHandle) -> AnimaudioInstance {
        AnimaudioInstance {
            slot: h.slot,
            generation: h.generation ^ self.key,
        }
    }

    /// The instance's program, checking that a parameter or trigger belongs to it.
    fn owner(&self, h: InstanceHandle, of: AnimaudioProgram) -> Result<ProgramId, Failure> {
        let id = self
            .engine
            .program_of(h)
            .map_err(|_| Failure::stale("instance"))?;
        if self.program(of)? != id {
            return Err(Failure::new(
                ANIMAUDIO_ERROR_WRONG_PROGRAM,
                format!(
                    "the id belongs to program {}, the instance plays {}",
                    self.engine.program(self.program(of)?).name(),
                    self.engine.program(id).name()
                ),
            ));
        }
        Ok(id)
    }

    fn param(&self, h: InstanceHandle, p: AnimaudioParam) -> Result<ParamId, Failure> {
        let id = self.owner(h, p.program)?;
        let n = self.engine.program(id).params().len();
        if (p.index as usize) < n {
            Ok(ParamId(p.index as usize))
        } else {
            Err(Failure::stale("parameter"))
        }
    }

    fn trigger(&self, h: InstanceHandle, t: AnimaudioTrigger) -> Result<TriggerId, Failure> {
        let id = self.owner(h, t.program)?;
        let n = self.engine.program(id).triggers().len();
        if (t.index as usize) < n {
            Ok(TriggerId(t.index as usize))
        } else {
            Err(Failure::stale("trigger"))
        }
    }

    fn load(
        &mut self,
        behavior: Result<Behavior, crate::BehaviorError>,
        priority: u8,
        program: *mut AnimaudioProgram,
    ) -> Result<(), Failure> {
        // SAFETY: forwarded from the entry point's caller, who promises a
        // writable program.
        unsafe {
            self.add_program(priority, program, |options| {
                Ok(Program::compile(&behavior?, options)?)
            })
        }
    }

    /// Compile a program at the engine's rate and quality, load it and write its
    /// handle (behaviour files and bundles share this).
    ///
    /// # Safety
    /// `program` is null or writable for one `AnimaudioProgram`.
    pub(super) unsafe fn add_program(
        &mut self,
        priority: u8,
        program: *mut AnimaudioProgram,
        compile: impl FnOnce(&CompileOptions) -> Result<Program, Failure>,
    ) -> Result<(), Failure> {
        // SAFETY: the caller promises a writable program.
        let out = unsafe { out(program, "program") }?;
        if self.programs.len() >= u32::MAX as usize {
            return Err(Failure::new(
                ANIMAUDIO_ERROR_LENGTH,
                "too many programs loaded",
            ));
        }
        let options = CompileOptions {
            sample_rate: self.engine.settings().sample_rate,
            quality: self.quality,
        };
        let compiled = compile(&options)?;
        let id = self.engine.load(compiled, priority)?;
        out.write(AnimaudioProgram {
            index: self.programs.len() as u32,
            generation: self.tag,
        });
        self.programs.push(id);
        Ok(())
    }
}

/// The version of the library, as a NUL-terminated string ("0.1.0"); static.
/// Any thread.
#[no_mangle]
pub extern "C" fn animaudio_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// The interface version the library implements: `ANIMAUDIO_ABI_VERSION` of the
/// header it was built with. Any thread.
#[no_mangle]
pub extern "C" fn animaudio_abi_version() -> u32 {
    ANIMAUDIO_ABI_VERSION
}

/// The name of a status code ("ANIMAUDIO_ERROR_QUEUE_FULL"), as a static
/// NUL-terminated string; "unknown status" for a code that is not one. Any thread,
/// the audio thread included (it never allocates).
#[no_mangle]
pub extern "C" fn animaudio_status_name(status: AnimaudioStatus) -> *const c_char {
    let name = match status {
        ANIMAUDIO_OK => c"ANIMAUDIO_OK",
        ANIMAUDIO_ERROR_NULL_POINTER => c"ANIMAUDIO_ERROR_NULL_POINTER",
        ANIMAUDIO_ERROR_MISALIGNED => c"ANIMAUDIO_ERROR_MISALIGNED",
        ANIMAUDIO_ERROR_LENGTH => c"ANIMAUDIO_ERROR_LENGTH",
        ANIMAUDIO_ERROR_INVALID_ARGUMENT => c"ANIMAUDIO_ERROR_INVALID_ARGUMENT",
        ANIMAUDIO_ERROR_INVALID_VALUE => c"ANIMAUDIO_ERROR_INVALID_VALUE",
        ANIMAUDIO_ERROR_STALE_HANDLE => c"ANIMAUDIO_ERROR_STALE_HANDLE",
        ANIMAUDIO_ERROR_WRONG_PROGRAM => c"ANIMAUDIO_ERROR_WRONG_PROGRAM",
        ANIMAUDIO_ERROR_UNKNOWN_NAME => c"ANIMAUDIO_ERROR_UNKNOWN_NAME",
        ANIMAUDIO_ERROR_QUEUE_FULL => c"ANIMAUDIO_ERROR_QUEUE_FULL",
        ANIMAUDIO_ERROR_TOO_MANY_INSTANCES => c"ANIMAUDIO_ERROR_TOO_MANY_INSTANCES",
        ANIMAUDIO_ERROR_IO => c"ANIMAUDIO_ERROR_IO",
        ANIMAUDIO_ERROR_INVALID_BEHAVIOR => c"ANIMAUDIO_ERROR_INVALID_BEHAVIOR",
        ANIMAUDIO_ERROR_UNSUPPORTED => c"ANIMAUDIO_ERROR_UNSUPPORTED",
        ANIMAUDIO_ERROR_PANIC => c"ANIMAUDIO_ERROR_PANIC",
        ANIMAUDIO_ERROR_POISONED => c"ANIMAUDIO_ERROR_POISONED",
        ANIMAUDIO_ERROR_INVALID_BUNDLE => c"ANIMAUDIO_ERROR_INVALID_BUNDLE",
        ANIMAUDIO_ERROR_BUNDLE_VERSION => c"ANIMAUDIO_ERROR_BUNDLE_VERSION",
        _ => c"unknown status",
    };
    name.as_ptr()
}

/// The message of the last failing call on this thread (UTF-8, NUL-terminated; ""
/// when none has failed). The pointer stays valid until the next animaudio call on
/// this thread; copy the text to keep it. `animaudio_render` never sets it.
#[no_mangle]
pub extern "C" fn animaudio_last_error() -> *const c_char {
    std::panic::catch_unwind(guard::last_error).unwrap_or(c"".as_ptr())
}

/// The default settings: 48 kHz, 1024 instances, 256 voices, 16384 commands, 4096
/// events, game quality. Any thread.
#[no_mangle]
pub extern "C" fn animaudio_settings_default() -> AnimaudioSettings {
    let d = EngineSettings::default();
    AnimaudioSettings {
        sample_rate: d.sample_rate,
        max_instances: d.max_instances as u32,
        max_voices: d.max_voices as u32,
        command_capacity: d.command_capacity as u32,
        event_capacity: d.event_capacity as u32,
        quality: ANIMAUDIO_QUALITY_GAME,
    }
}

fn quality(q: AnimaudioQuality) -> Result<Quality, Failure> {
    match q {
        ANIMAUDIO_QUALITY_DRAFT => Ok(Quality::Draft),
        ANIMAUDIO_QUALITY_GAME => Ok(Quality::Game),
        ANIMAUDIO_QUALITY_REFERENCE => Ok(Quality::Reference),
        _ => Err(Failure::new(
            ANIMAUDIO_ERROR_INVALID_ARGUMENT,
            format!("quality {q} is not one of the ANIMAUDIO_QUALITY_ values"),
        )),
    }
}

fn within(what: &str, v: u32, hi: u32) -> Result<usize, Failure> {
    if (1..=hi).contains(&v) {
        Ok(v as usize)
    } else {
        Err(Failure::new(
            ANIMAUDIO_ERROR_INVALID_ARGUMENT,
            format!("{what} {v} is out of range (1 to {hi})"),
        ))
    }
}

/// Create an engine: its control side (`*engine`, for this thread) and its
/// renderer (`*renderer`, to move to the audio thread). `settings` may be null for
/// the defaults. Control thread.
///
/// Returns `ANIMAUDIO_ERROR_INVALID_ARGUMENT` for settings out of range (the
/// message says which), `ANIMAUDIO_ERROR_NULL_POINTER` for a null out-parameter.
///
/// # Safety
/// `settings` is null or points to an `AnimaudioSettings`; `engine` and `renderer`
/// point to writable pointers.
#[no_mangle]
pub unsafe extern "C" fn animaudio_engine_create(
    settings: *const AnimaudioSettings,
    engine: *mut *mut AnimaudioEngine,
    renderer: *mut *mut AnimaudioRenderer,
) -> AnimaudioStatus {
    guard(|| {
        // SAFETY: `engine` is writable when not null (the caller's promise).
        let engine_out = unsafe { guard::out(engine, "engine") }?;
        // SAFETY: `renderer` is writable when not null (the caller's promise).
        let renderer_out = unsafe { guard::out(renderer, "renderer") }?;
        // SAFETY: null or a readable `AnimaudioSettings` (the caller's promise);
        // `read_unaligned` asks nothing of its alignment.
        let s = match unsafe { settings.as_ref() } {
            Some(_) => unsafe { settings.read_unaligned() },
            None => animaudio_settings_default(),
        };
        if !(8_000.0..=384_000.0).contains(&s.sample_rate) {
            return Err(Failure::new(
                ANIMAUDIO_ERROR_INVALID_ARGUMENT,
                format!(
                    "sample rate {} Hz is out of range (8000 to 384000)",
                    s.sample_rate
                ),
            ));
        }
        let settings = EngineSettings {
            sample_rate: s.sample_rate,
            max_instances: within("max_instances", s.max_instances, 65_536)?,
            max_voices: within("max_voices", s.max_voices, 65_536)?.min(s.max_instances as usize),
            command_capacity: within("command_capacity", s.command_capacity, 1 << 20)?,
            event_capacity: within("event_capacity", s.event_capacity, 1 << 20)?,
            // The output limiter at its defaults (−1 dBTP); not yet settable from C.
            ..EngineSettings::default()
        };
        let quality = quality(s.quality)?;
        let (e, r) = Engine::new(settings);
        let tag = ENGINES
            .fetch_add(1, Ordering::Relaxed)
            .wrapping_add(1)
            .max(1);
        let e = Box::new(AnimaudioEngine {
            engine: e,
            tag,
            key: tag.wrapping_mul(0x9E37_79B9) | 0x8000_0000,
            quality,
            programs: Vec::new(),
            bundles: Vec::new(),
            events: VecDeque::with_capacity(settings.event_capacity),
            poisoned: false,
        });
        engine_out.write(Box::into_raw(e));
        renderer_out.write(AnimaudioRenderer::boxed(r));
        Ok(())
    })
}

/// Destroy an engine's control side (null is ignored). Programs and instances
/// still playing stay with the renderer until it is destroyed. Control thread.
///
/// # Safety
/// `engine` is null or from `animaudio_engine_create`, not yet destroyed; it is
/// not used again.
#[no_mangle]
pub unsafe extern "C" fn animaudio_engine_destroy(engine: *mut AnimaudioEngine) {
    if engine.is_null() {
        return;
    }
    // SAFETY: created by `Box::into_raw` in `animaudio_engine_create` and, by the
    // caller's promise, not destroyed before nor used after.
    let boxed = unsafe { Box::from_raw(engine) };
    let _ = std::panic::catch_unwind(AssertUnwindSafe(move || drop(boxed)));
}

/// Load a behaviour file (`path`, `path_len` bytes), compile it at the engine's
/// rate and quality, and write its handle to `*program`. `priority` (higher is
/// kept real first under the voice cap) is the default for its instances.
/// Control thread; reads files and allocates.
///
/// Returns `ANIMAUDIO_ERROR_IO` if the file cannot be read,
/// `ANIMAUDIO_ERROR_INVALID_BEHAVIOR` with every problem's file, line and field in
/// the message if it does not validate or its clips do not load.
///
/// # Safety
/// `engine` as for every control call; `path` points to `path_len` readable bytes;
/// `program` to a writable `AnimaudioProgram`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_load_behavior_file(
    engine: *mut AnimaudioEngine,
    path: *const c_char,
    path_len: usize,
    priority: u8,
    program: *mut AnimaudioProgram,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `path` points to `path_len` readable bytes (the caller's promise).
        let path = unsafe { guard::path(path, path_len, "path") }?;
        e.load(Behavior::load(path), priority, program)
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Load a behaviour from memory: TOML text (`toml`, `toml_len` bytes) and the
/// directory its relative `bank` is resolved against (`base_dir`, `base_dir_len`
/// bytes; messages name the text `BASE_DIR/<memory>`). Otherwise as
/// `animaudio_load_behavior_file`. Control thread.
///
/// # Safety
/// As `animaudio_load_behavior_file`, for both strings.
#[no_mangle]
pub unsafe extern "C" fn animaudio_load_behavior_memory(
    engine: *mut AnimaudioEngine,
    toml: *const c_char,
    toml_len: usize,
    base_dir: *const c_char,
    base_dir_len: usize,
    priority: u8,
    program: *mut AnimaudioProgram,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `toml` points to `toml_len` readable bytes (the caller's promise).
        let source = unsafe { guard::text(toml, toml_len, "toml") }?;
        // SAFETY: `base_dir` points to `base_dir_len` readable bytes (the caller's promise).
        let dir = unsafe { guard::path(base_dir, base_dir_len, "base_dir") }?;
        let behavior = Behavior::parse(source, &Path::new(&dir).join("<memory>"));
        e.load(behavior, priority, program)
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Look up a program's parameter by name (`name_len` bytes) and write its id to
/// `*param`. Returns `ANIMAUDIO_ERROR_UNKNOWN_NAME` (the message lists the names
/// there are) if it has none of that name. Control thread.
///
/// # Safety
/// `engine` as for every control call; `name` points to `name_len` readable bytes;
/// `param` to a writable `AnimaudioParam`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_param_id(
    engine: *mut AnimaudioEngine,
    program: AnimaudioProgram,
    name: *const c_char,
    name_len: usize,
    param: *mut AnimaudioParam,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `param` is writable when not null (the caller's promise).
        let out = unsafe { guard::out(param, "param") }?;
        // SAFETY: `name` points to `name_len` readable bytes (the caller's promise).
        let name = unsafe { guard::text(name, name_len, "name") }?;
        let id = e.engine.program(e.program(program)?).param_id(name)?;
        out.write(AnimaudioParam {
            program,
            index: id.0 as u32,
        });
        Ok(())
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Look up a program's trigger by name (a burst's `hit`, a cycle's `step`) and
/// write its id to `*trigger`. As `animaudio_param_id`. Control thread.
///
/// # Safety
/// As `animaudio_param_id`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_trigger_id(
    engine: *mut AnimaudioEngine,
    program: AnimaudioProgram,
    name: *const c_char,
    name_len: usize,
    trigger: *mut AnimaudioTrigger,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `trigger` is writable when not null (the caller's promise).
        let out = unsafe { guard::out(trigger, "trigger") }?;
        // SAFETY: `name` points to `name_len` readable bytes (the caller's promise).
        let name = unsafe { guard::text(name, name_len, "name") }?;
        let id = e.engine.program(e.program(program)?).trigger_id(name)?;
        out.write(AnimaudioTrigger {
            program,
            index: id.0 as u32,
        });
        Ok(())
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// The default start options: the engine's next seed, unit gain, no fade-in, the
/// program's priority, no initial values. Any thread.
#[no_mangle]
pub extern "C" fn animaudio_start_options_default() -> AnimaudioStartOptions {
    AnimaudioStartOptions {
        seed: 0,
        use_seed: 0,
        gain: 1.0,
        fade_in_s: 0.0,
        priority: -1,
        params: std::ptr::null(),
        params_len: 0,
    }
}

/// Start an instance of a program as soon as possible and write its handle to
/// `*instance`; `options` may be null for the defaults. The instance is prepared
/// (allocated) here, on the control thread. Control thread.
///
/// Returns `ANIMAUDIO_ERROR_TOO_MANY_INSTANCES`, `ANIMAUDIO_ERROR_QUEUE_FULL`,
/// `ANIMAUDIO_ERROR_INVALID_VALUE` (gain, fade) or `ANIMAUDIO_ERROR_STALE_HANDLE`.
///
/// # Safety
/// `engine` as for every control call; `options` is null or points to an
/// `AnimaudioStartOptions` whose `params` points to `params_len` values;
/// `instance` points to a writable `AnimaudioInstance`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_start(
    engine: *mut AnimaudioEngine,
    program: AnimaudioProgram,
    options: *const AnimaudioStartOptions,
    instance: *mut AnimaudioInstance,
) -> AnimaudioStatus {
    // SAFETY: the caller's promises, as stated above.
    unsafe { animaudio_start_at(engine, program, options, 0, instance) }
}

/// As `animaudio_start`, at renderer frame `frame` (rounded up to the next
/// 64-frame control period, where every instance starts; 0 or a past frame: as
/// soon as possible). Control thread.
///
/// # Safety
/// As `animaudio_start`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_start_at(
    engine: *mut AnimaudioEngine,
    program: AnimaudioProgram,
    options: *const AnimaudioStartOptions,
    frame: u64,
    instance: *mut AnimaudioInstance,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `instance` is writable when not null (the caller's promise).
        let out = unsafe { guard::out(instance, "instance") }?;
        let id = e.program(program)?;
        // SAFETY: null or a readable `AnimaudioStartOptions` (the caller's
        // promise); `read_unaligned` asks nothing of its alignment.
        let o = match unsafe { options.as_ref() } {
            Some(_) => unsafe { options.read_unaligned() },
            None => animaudio_start_options_default(),
        };
        let priority = match o.priority {
            p if p < 0 => None,
            p => Some(u8::try_from(p).map_err(|_| {
                Failure::new(
                    ANIMAUDIO_ERROR_INVALID_ARGUMENT,
                    format!("priority {p} is out of range (0 to 255, or -1)"),
                )
            })?),
        };
        let values: &[AnimaudioParamValue] = if o.params_len == 0 {
            &[]
        } else if o.params.is_null() {
            return Err(Failure::null("options.params"));
        } else if !o.params.is_aligned() {
            return Err(Failure::new(
                ANIMAUDIO_ERROR_MISALIGNED,
                "options.params is not aligned",
            ));
        } else if o.params_len > 1 << 16 {
            return Err(Failure::new(
                ANIMAUDIO_ERROR_LENGTH,
                format!("{} initial values is too many", o.params_len),
            ));
        } else {
            // SAFETY: non-null, aligned, and (the caller's promise) pointing
            // to `params_len` values; the length is small enough not to
            // overflow.
            unsafe { std::slice::from_raw_parts(o.params, o.params_len) }
        };
        let count = e.engine.program(id).params().len();
        let mut params = Vec::with_capacity(values.len());
        for v in values {
            if e.program(v.param.program)? != id {
                return Err(Failure::new(
                    ANIMAUDIO_ERROR_WRONG_PROGRAM,
                    "an initial value's parameter belongs to another program",
                ));
            }
            if v.param.index as usize >= count {
                return Err(Failure::stale("parameter"));
            }
            params.push((ParamId(v.param.index as usize), v.value));
        }
        let opts = StartOptions {
            seed: (o.use_seed != 0).then_some(o.seed),
            gain: o.gain,
            fade_in_s: o.fade_in_s,
            priority,
            params,
        };
        let h = e.engine.start_at(id, opts, frame)?;
        out.write(e.c_instance(h));
        Ok(())
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Stop an instance (`mode` an `ANIMAUDIO_STOP_…`, `seconds` its fade or longest
/// tail). Its handle stays valid until `ANIMAUDIO_EVENT_FINISHED`. Control thread.
///
/// # Safety
/// `engine` as for every control call.
#[no_mangle]
pub unsafe extern "C" fn animaudio_stop(
    engine: *mut AnimaudioEngine,
    instance: AnimaudioInstance,
    mode: AnimaudioStopMode,
    seconds: f64,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        let mode = match mode {
            ANIMAUDIO_STOP_IMMEDIATE => StopMode::Immediate,
            ANIMAUDIO_STOP_FADE => StopMode::Fade(seconds),
            ANIMAUDIO_STOP_TAIL => StopMode::Tail { max_s: seconds },
            m => {
                return Err(Failure::new(
                    ANIMAUDIO_ERROR_INVALID_ARGUMENT,
                    format!("stop mode {m} is not one of the ANIMAUDIO_STOP_ values"),
                ))
            }
        };
        Ok(e.engine.stop(e.instance(instance), mode)?)
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Set a parameter as soon as possible; it moves there over `ramp_s` seconds
/// (linearly, then through the parameter's own smoothing; 0 for the smoothing
/// alone). Out-of-range values are clamped; NaN or infinite ones refused
/// (`ANIMAUDIO_ERROR_INVALID_VALUE`). Control thread.
///
/// # Safety
/// `engine` as for every control call.
#[no_mangle]
pub unsafe extern "C" fn animaudio_set_param(
    engine: *mut AnimaudioEngine,
    instance: AnimaudioInstance,
    param: AnimaudioParam,
    value: f64,
    ramp_s: f64,
) -> AnimaudioStatus {
    // SAFETY: the caller's promise, as stated above.
    unsafe { animaudio_set_param_at(engine, instance, param, value, ramp_s, 0) }
}

/// As `animaudio_set_param`, from the control period containing renderer frame
/// `frame`. Commands apply in the order sent: send them in time order. Control
/// thread.
///
/// # Safety
/// `engine` as for every control call.
#[no_mangle]
pub unsafe extern "C" fn animaudio_set_param_at(
    engine: *mut AnimaudioEngine,
    instance: AnimaudioInstance,
    param: AnimaudioParam,
    value: f64,
    ramp_s: f64,
    frame: u64,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        let h = e.instance(instance);
        let p = e.param(h, param)?;
        Ok(e.engine.set_param_at(h, p, value, ramp_s, frame)?)
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Fire a trigger as soon as possible, with an intensity (clamped to 0..1).
/// Control thread.
///
/// # Safety
/// `engine` as for every control call.
#[no_mangle]
pub unsafe extern "C" fn animaudio_trigger(
    engine: *mut AnimaudioEngine,
    instance: AnimaudioInstance,
    trigger: AnimaudioTrigger,
    intensity: f64,
) -> AnimaudioStatus {
    // SAFETY: the caller's promise, as stated above.
    unsafe { animaudio_trigger_at(engine, instance, trigger, 0, intensity) }
}

/// Fire a trigger at renderer frame `frame`, sample-accurately if it arrives
/// before the 64-frame control period it falls in begins (a frame already
/// rendered fires at once). Control thread.
///
/// # Safety
/// `engine` as for every control call.
#[no_mangle]
pub unsafe extern "C" fn animaudio_trigger_at(
    engine: *mut AnimaudioEngine,
    instance: AnimaudioInstance,
    trigger: AnimaudioTrigger,
    frame: u64,
    intensity: f64,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        let h = e.instance(instance);
        let t = e.trigger(h, trigger)?;
        Ok(e.engine.trigger_at(h, t, frame, intensity)?)
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Set an instance's linear gain (≥ 0), over `ramp_s` seconds. Control thread.
///
/// # Safety
/// `engine` as for every control call.
#[no_mangle]
pub unsafe extern "C" fn animaudio_set_gain(
    engine: *mut AnimaudioEngine,
    instance: AnimaudioInstance,
    gain: f32,
    ramp_s: f64,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        let h = e.instance(instance);
        Ok(e.engine.set_gain(h, gain, ramp_s)?)
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Set the master gain (linear, ≥ 0), over `ramp_s` seconds. Control thread.
///
/// # Safety
/// `engine` as for every control call.
#[no_mangle]
pub unsafe extern "C" fn animaudio_set_master_gain(
    engine: *mut AnimaudioEngine,
    gain: f32,
    ramp_s: f64,
) -> AnimaudioStatus {
    // SAFETY: the caller's promise, as stated above.
    unsafe { with_engine(engine, |e| Ok(e.engine.set_master_gain(gain, ramp_s)?)) }
}

/// Whether an instance is still alive (not yet reported finished): 1 or 0 (0 for a
/// null engine). Control thread.
///
/// # Safety
/// `engine` as for every control call.
#[no_mangle]
pub unsafe extern "C" fn animaudio_is_alive(
    engine: *mut AnimaudioEngine,
    instance: AnimaudioInstance,
) -> i32 {
    let mut alive = false;
    // SAFETY: the caller's promise, as stated above.
    let _ = unsafe {
        with_engine(engine, |e| {
            alive = e.engine.is_alive(e.instance(instance));
            Ok(())
        })
    };
    i32::from(alive)
}

/// Receive the audio side's events, drop here the memory of finished instances,
/// and copy up to `capacity` events to `out`, writing how many to `*count`. Events
/// that do not fit wait for the next call: call it until `*count < capacity`.
/// Call it once per game frame. Control thread.
///
/// # Safety
/// `engine` as for every control call; `out` points to `capacity` writable
/// `AnimaudioEvent`s (may be null when `capacity` is 0); `count` to a writable
/// `size_t`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_poll_events(
    engine: *mut AnimaudioEngine,
    out: *mut AnimaudioEvent,
    capacity: usize,
    count: *mut usize,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `count` is writable when not null (the caller's promise).
        let count = unsafe { guard::out(count, "count") }?;
        let out: &mut [std::mem::MaybeUninit<AnimaudioEvent>] = if capacity == 0 {
            &mut []
        } else if out.is_null() {
            return Err(Failure::null("out"));
        } else if !out.is_aligned() {
            return Err(Failure::new(
                ANIMAUDIO_ERROR_MISALIGNED,
                "out is not aligned",
            ));
        } else if capacity > isize::MAX as usize / std::mem::size_of::<AnimaudioEvent>() {
            return Err(Failure::new(
                ANIMAUDIO_ERROR_LENGTH,
                "capacity is out of range",
            ));
        } else {
            // SAFETY: non-null, aligned, `capacity` writable events (the
            // caller's promise) of a size that does not overflow.
            unsafe { std::slice::from_raw_parts_mut(out.cast(), capacity) }
        };
        e.events.extend(e.engine.update());
        let n = out.len().min(e.events.len());
        let key = e.key;
        for (slot, event) in out.iter_mut().zip(e.events.drain(..n)) {
            let (kind, h) = match event {
                Event::Finished(h) => (ANIMAUDIO_EVENT_FINISHED, h),
                Event::Virtualised(h) => (ANIMAUDIO_EVENT_VIRTUALISED, h),
                Event::Resumed(h) => (ANIMAUDIO_EVENT_RESUMED, h),
                Event::TriggerRefused(h) => (ANIMAUDIO_EVENT_TRIGGER_REFUSED, h),
            };
            slot.write(AnimaudioEvent {
                kind,
                instance: AnimaudioInstance {
                    slot: h.slot,
                    generation: h.generation ^ key,
                },
            });
        }
        count.write(n);
        Ok(())
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Write the frames the renderer has produced so far (the clock that frame
/// arguments refer to) to `*frames`. Control thread.
///
/// # Safety
/// `engine` as for every control call; `frames` points to a writable `uint64_t`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_frames_rendered(
    engine: *mut AnimaudioEngine,
    frames: *mut u64,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `frames` is writable when not null (the caller's promise).
        unsafe { out(frames, "frames") }?.write(e.engine.frames_rendered());
        Ok(())
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Write a snapshot of the engine's counters to `*stats`. Control thread.
///
/// # Safety
/// `engine` as for every control call; `stats` points to a writable
/// `AnimaudioStats`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_stats(
    engine: *mut AnimaudioEngine,
    stats: *mut AnimaudioStats,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        let s = e.engine.stats();
        // SAFETY: `stats` is writable when not null (the caller's promise).
        unsafe { out(stats, "stats") }?.write(AnimaudioStats {
            blocks: s.blocks,
            frames: s.frames,
            commands_applied: s.commands_applied,
            commands_refused: s.commands_refused,
            events_dropped: s.events_dropped,
            real: s.real,
            virtual_instances: s.virtual_instances,
            garbage_waiting: s.garbage_waiting,
        });
        Ok(())
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CStr;

    #[test]
    fn a_panic_becomes_a_code_and_poisons_the_engine() {
        let (mut e, mut r) = (std::ptr::null_mut(), std::ptr::null_mut());
        // SAFETY: valid out-pointers; the engine is live until destroyed below.
        unsafe {
            assert_eq!(
                animaudio_engine_create(std::ptr::null(), &mut e, &mut r),
                ANIMAUDIO_OK
            );
            let s = with_engine(e, |_| panic!("a bug"));
            assert_eq!(s, ANIMAUDIO_ERROR_PANIC);
            let message = CStr::from_ptr(animaudio_last_error()).to_str().unwrap();
            assert!(message.contains("a bug"), "{message}");
            assert_eq!(
                animaudio_set_master_gain(e, 1.0, 0.0),
                ANIMAUDIO_ERROR_POISONED
            );
            animaudio_engine_destroy(e);
            animaudio_renderer_destroy(r);
        }
    }
}
