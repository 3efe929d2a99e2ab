//! animaudio's C interface (feature `capi`): the Rust `Engine` / `Renderer` split,
//! for C and C++ game engines.
//!
//! Build the libraries with
//! `cargo rustc --release --lib --no-default-features --features capi --crate-type staticlib,cdylib`
//! (target/release/libanimaudio.a and libanimaudio.so); link the static one with
//! the system libraries that `-- --print native-static-libs` lists (on Linux
//! `-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc`). The header,
//! `examples/c/animaudio.h`, is generated from this module by cbindgen; a test
//! fails when it is stale.
//!
//! THREADS. An engine has two sides. The `AnimaudioEngine` belongs to the control
//! (game) thread: every function taking one must be called from one thread at a
//! time (it may move between threads between calls); they allocate, compile and
//! read files, and return at once. The `AnimaudioRenderer` belongs to the audio
//! thread: `animaudio_render` never allocates, locks, blocks or does I/O, and may
//! run concurrently with the control thread's calls (the two sides share only
//! lock-free rings). Create both on the control thread, move the renderer to the
//! audio thread, and destroy each after the other side has stopped using it (in
//! either order; destroying the renderer frees the instances still playing, so do
//! it outside the audio callback).
//!
//! ERRORS. Every function that can fail returns an `AnimaudioStatus`: `ANIMAUDIO_OK`
//! (0) or an error code, and writes its results only on success. A failing control
//! call also leaves a message (UTF-8, naming file, line and field for a bad
//! behaviour) that `animaudio_last_error` returns on the same thread; the render
//! call only returns a code (`animaudio_status_name` names it). No Rust panic
//! crosses the interface: each entry point catches it and returns
//! `ANIMAUDIO_ERROR_PANIC` (a bug: please report it), and the engine or renderer
//! it happened in refuses further calls with `ANIMAUDIO_ERROR_POISONED`.
//!
//! HANDLES. Engines and renderers are opaque pointers. Programs (loaded
//! behaviours), instances, parameters and triggers are small value handles with
//! generations: a handle to a finished instance, one from another engine, or a
//! zeroed one is refused with an error code, never undefined behaviour. Null
//! pointers and out-of-range lengths are refused too. Strings are passed as a
//! pointer and a length in bytes (UTF-8, no terminating NUL needed), so C++'s
//! `std::string_view` passes straight through.
//!
//! LOADING. Behaviours load from a file or from memory (TOML text plus the
//! directory its relative `bank` is resolved against) and compile at the engine's
//! rate and quality. A bundle (what `animaudio export` writes for one platform)
//! opens from a file or from memory (`animaudio_open_bundle_file`,
//! `animaudio_open_bundle_memory`: checked byte for byte before anything is
//! trusted, then held by the engine) as an `AnimaudioBundle` handle; its
//! behaviours are listed by index (`animaudio_bundle_behavior_count`,
//! `animaudio_bundle_behavior_name`) and each loads into an ordinary program
//! (`animaudio_load_bundle_behavior`), its clips kept in their codec and decoded
//! as they play; from there instances, parameters and triggers work as for a
//! behaviour file. Scenes will load through functions of the same shape
//! (`animaudio_load_scene_file`, ...) returning their own handles.
//!
//! Parameters and triggers are looked up by name once (`animaudio_param_id`,
//! `animaudio_trigger_id`) and then used by id. Frames count the renderer's output
//! since it was created (`animaudio_frames_rendered`); driven with the same commands
//! at the same frames, the output is bit-identical to the Rust engine's.
#![deny(unsafe_op_in_unsafe_fn)]

mod bundle;
mod control;
mod guard;
mod renderer;

pub use bundle::*;
pub use control::*;
pub use renderer::*;

/// The result of a call: `ANIMAUDIO_OK` or one of the `ANIMAUDIO_ERROR_…` codes.
pub type AnimaudioStatus = i32;

/// Success.
pub const ANIMAUDIO_OK: AnimaudioStatus = 0;
/// A required pointer (an object, a buffer, a string, an out-parameter) was null.
pub const ANIMAUDIO_ERROR_NULL_POINTER: AnimaudioStatus = 1;
/// A buffer not aligned for its element type (`float` for render).
pub const ANIMAUDIO_ERROR_MISALIGNED: AnimaudioStatus = 2;
/// A length or count out of range (a frame count whose buffer size overflows, a
/// settings size, too many items, a bundle's behaviour index).
pub const ANIMAUDIO_ERROR_LENGTH: AnimaudioStatus = 3;
/// An argument that is not valid: a string that is not UTF-8, an unknown mode or
/// quality, a setting or priority out of range.
pub const ANIMAUDIO_ERROR_INVALID_ARGUMENT: AnimaudioStatus = 4;
/// A number refused: NaN or infinite, or negative where it must be ≥ 0 (gains,
/// ramp, fade and tail times, intensities).
pub const ANIMAUDIO_ERROR_INVALID_VALUE: AnimaudioStatus = 5;
/// The instance has finished (after `ANIMAUDIO_EVENT_FINISHED`), or the handle was
/// never issued by this engine: the program, instance, parameter or trigger handle
/// is stale.
pub const ANIMAUDIO_ERROR_STALE_HANDLE: AnimaudioStatus = 6;
/// A parameter or trigger id used with an instance of another program.
pub const ANIMAUDIO_ERROR_WRONG_PROGRAM: AnimaudioStatus = 7;
/// No parameter or trigger of that name in the program, or no behaviour of that
/// name in the bundle (the message lists those that exist).
pub const ANIMAUDIO_ERROR_UNKNOWN_NAME: AnimaudioStatus = 8;
/// The command ring is full: the audio side is not keeping up (or not running).
/// Nothing was sent; try again after the renderer has run.
pub const ANIMAUDIO_ERROR_QUEUE_FULL: AnimaudioStatus = 9;
/// Every instance slot is in use (`max_instances`).
pub const ANIMAUDIO_ERROR_TOO_MANY_INSTANCES: AnimaudioStatus = 10;
/// A file could not be read.
pub const ANIMAUDIO_ERROR_IO: AnimaudioStatus = 11;
/// A behaviour that does not parse, validate or compile (a missing or corrupt
/// clip included); the message names each problem's file, line and field.
pub const ANIMAUDIO_ERROR_INVALID_BEHAVIOR: AnimaudioStatus = 12;
/// Not supported by this build (reserved: scenes before they exist).
pub const ANIMAUDIO_ERROR_UNSUPPORTED: AnimaudioStatus = 13;
/// A panic inside animaudio was caught (a bug): the object it happened in is
/// poisoned.
pub const ANIMAUDIO_ERROR_PANIC: AnimaudioStatus = 14;
/// The engine or renderer panicked earlier and refuses every call; destroy it.
pub const ANIMAUDIO_ERROR_POISONED: AnimaudioStatus = 15;
/// Not a bundle, or a damaged one: truncated, a checksum (CRC-32) that does not
/// match, a field out of range. The message names the bundle (its path, or the
/// name given for one in memory) and the part that is wrong.
pub const ANIMAUDIO_ERROR_INVALID_BUNDLE: AnimaudioStatus = 16;
/// A bundle of a format version this library does not read (the message gives
/// both versions): export it again with this version of animaudio.
pub const ANIMAUDIO_ERROR_BUNDLE_VERSION: AnimaudioStatus = 17;

/// The version of the interface described by this header. Compare it with
/// `animaudio_abi_version()` when loading the shared library. Version 2 added
/// bundles (`animaudio_open_bundle_file` and the functions after it); version 3
/// `animaudio_bundle_close` and `animaudio_load_bundle_behavior_with` (clips
/// decoded up front).
pub const ANIMAUDIO_ABI_VERSION: u32 = 3;

/// An interpolation quality tier (one of the `ANIMAUDIO_QUALITY_…` values).
pub type AnimaudioQuality = u32;
/// Linear interpolation: previews and low-end platforms.
pub const ANIMAUDIO_QUALITY_DRAFT: AnimaudioQuality = 0;
/// Cubic Hermite: the default for games.
pub const ANIMAUDIO_QUALITY_GAME: AnimaudioQuality = 1;
/// Band-limited windowed sinc: offline renders and reference comparisons.
pub const ANIMAUDIO_QUALITY_REFERENCE: AnimaudioQuality = 2;

/// How a program loaded from a bundle keeps its clips (one of the
/// `ANIMAUDIO_DECODING_…` values).
pub type AnimaudioDecoding = u32;
/// In their codec, as in the bundle (shared, not copied), decoded in the audio
/// path as they play: memory about the bundle's clip bytes.
pub const ANIMAUDIO_DECODING_STREAMING: AnimaudioDecoding = 0;
/// Decoded to 32-bit float when the program loads: the same output bit for bit,
/// without the decoding on the audio thread (a burst's overlapping particles each
/// decode their own copy when streamed), at four bytes per sample.
pub const ANIMAUDIO_DECODING_UP_FRONT: AnimaudioDecoding = 1;

/// How an instance stops (one of the `ANIMAUDIO_STOP_…` values).
pub type AnimaudioStopMode = u32;
/// At once, with a 5 ms declick ramp (`seconds` is ignored).
pub const ANIMAUDIO_STOP_IMMEDIATE: AnimaudioStopMode = 0;
/// Over a linear fade of `seconds`.
pub const ANIMAUDIO_STOP_FADE: AnimaudioStopMode = 1;
/// Let it finish by itself (a held cycle plays its stop clip, a burst plays out
/// its particles); behaviours that never finish fade over `seconds`, and anything
/// still playing after `seconds` is faded out over the declick time.
pub const ANIMAUDIO_STOP_TAIL: AnimaudioStopMode = 2;

/// What an event reports (one of the `ANIMAUDIO_EVENT_…` values).
pub type AnimaudioEventKind = u32;
/// The instance finished (stopped and faded, or its tail played out); its handle
/// is now stale.
pub const ANIMAUDIO_EVENT_FINISHED: AnimaudioEventKind = 1;
/// Over the voice cap, or inaudible: the instance became virtual (it keeps its
/// clock and costs almost nothing).
pub const ANIMAUDIO_EVENT_VIRTUALISED: AnimaudioEventKind = 2;
/// A virtual instance is real again; it resumes where it was.
pub const ANIMAUDIO_EVENT_RESUMED: AnimaudioEventKind = 3;
/// A trigger could not be delivered (its instance's trigger queue was full).
pub const ANIMAUDIO_EVENT_TRIGGER_REFUSED: AnimaudioEventKind = 4;

/// Sizes and rates fixed when an engine is created. Start from
/// `animaudio_settings_default()` and change what you need.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimaudioSettings {
    /// Output sample rate in Hz (8000 to 384000); behaviours compile for it.
    pub sample_rate: f64,
    /// Instances alive at once at most, real and virtual (1 to 65536).
    pub max_instances: u32,
    /// Instances rendered at once at most (the voice cap; 1 to 65536, and at most
    /// `max_instances` are used); the rest are virtual.
    pub max_voices: u32,
    /// Commands waiting for the audio side at most (1 to 1048576); more are
    /// refused with `ANIMAUDIO_ERROR_QUEUE_FULL`.
    pub command_capacity: u32,
    /// Events waiting for the control side at most (1 to 1048576); more are
    /// counted as dropped.
    pub event_capacity: u32,
    /// The interpolation quality behaviours compile at (an `ANIMAUDIO_QUALITY_…`).
    pub quality: AnimaudioQuality,
}

/// A behaviour loaded into an engine. Programs stay loaded while the engine lives;
/// the generation ties the handle to its engine (a zeroed handle or another
/// engine's is refused).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AnimaudioProgram {
    /// Which program of the engine.
    pub index: u32,
    /// Checked on every use; never 0 for a valid handle.
    pub generation: u32,
}

/// A playing instance. The generation makes the handle stale once the instance has
/// finished (`ANIMAUDIO_EVENT_FINISHED`), even after its slot is reused; it is also
/// keyed to its engine, so that another engine refuses it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AnimaudioInstance {
    /// The engine's instance slot.
    pub slot: u32,
    /// Checked on every use; never 0 for a valid handle.
    pub generation: u32,
}

/// A bundle opened into an engine. Bundles stay open until closed
/// (`animaudio_bundle_close`) or the engine is destroyed; the generation ties the
/// handle to its engine (a zeroed handle, another engine's or a closed bundle's is
/// refused).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AnimaudioBundle {
    /// Which bundle of the engine.
    pub index: u32,
    /// Checked on every use; never 0 for a valid handle.
    pub generation: u32,
}

/// A parameter of a program, looked up once by name with `animaudio_param_id`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AnimaudioParam {
    /// The program it belongs to (instances of other programs refuse it).
    pub program: AnimaudioProgram,
    /// Its index within the program.
    pub index: u32,
}

/// A trigger of a program, looked up once by name with `animaudio_trigger_id`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AnimaudioTrigger {
    /// The program it belongs to (instances of other programs refuse it).
    pub program: AnimaudioProgram,
    /// Its index within the program.
    pub index: u32,
}

/// A parameter's initial value, for `AnimaudioStartOptions`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimaudioParamValue {
    /// The parameter (of the program being started).
    pub param: AnimaudioParam,
    /// Its value (clamped to its range; no smoothing from the default).
    pub value: f64,
}

/// How to start an instance. Start from `animaudio_start_options_default()`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimaudioStartOptions {
    /// Seed of the instance's random stream, used when `use_seed` is not 0.
    pub seed: u64,
    /// Not 0: use `seed`; 0: the engine's next seed.
    pub use_seed: u32,
    /// Linear gain (≥ 0).
    pub gain: f32,
    /// Fade-in time in seconds (0: none).
    pub fade_in_s: f64,
    /// Priority 0 to 255 over the program's own (higher is kept real first); -1
    /// keeps the program's.
    pub priority: i32,
    /// Initial parameter values (`params_len` of them; may be null when 0).
    pub params: *const AnimaudioParamValue,
    /// How many initial values `params` points to.
    pub params_len: usize,
}

/// One event from the audio side.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AnimaudioEvent {
    /// What happened (an `ANIMAUDIO_EVENT_…`).
    pub kind: AnimaudioEventKind,
    /// To which instance.
    pub instance: AnimaudioInstance,
}

/// A snapshot of an engine's counters.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AnimaudioStats {
    /// Blocks the renderer has processed.
    pub blocks: u64,
    /// Frames the renderer has produced (its clock).
    pub frames: u64,
    /// Commands the renderer has applied.
    pub commands_applied: u64,
    /// Commands refused because the command ring was full.
    pub commands_refused: u64,
    /// Events lost because the event ring was full.
    pub events_dropped: u64,
    /// Instances rendered in the last block.
    pub real: u64,
    /// Virtual instances in the last block.
    pub virtual_instances: u64,
    /// Finished instances waiting for room on the return ring.
    pub garbage_waiting: u64,
}
