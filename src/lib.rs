//! animaudio — animated audio for games: sounds that never repeat and react to
//! the game.
//!
//! A sound designer writes a *behaviour* (a TOML file: one of four algorithms —
//! crossfader, burst, flow, cycle — its clips, and how game parameters drive it).
//! The way through the library follows the data:
//!
//! 1. [`Behavior::load`] parses and validates a file; every problem is a
//!    [`Diagnostic`] naming the file, line and field.
//! 2. [`Program::compile`] loads its clips, converts them to the output rate and lays
//!    them out ([`CompileOptions`]: sample rate and [`Quality`] tier). A program is
//!    immutable and cheap to share.
//! 3. [`Program::instance`] starts an [`Instance`]: its own parameter values and
//!    seeded random stream. [`Instance::process`] renders interleaved stereo and never
//!    allocates, locks or blocks.
//! 4. In a game, an [`Engine`] on the game thread starts, stops and steers instances,
//!    and its [`Renderer`] mixes them on the audio thread (voice cap, virtual voices,
//!    sample-accurate triggers); they share only lock-free rings.
//! 5. Offline, [`render`] streams [`RenderOptions`] (automation, triggers, as a
//!    [`Scenario`]) block by block into a [`Sink`] — a WAV file
//!    ([`sink::WavFile`], written atomically) or memory; [`render_offline`] returns
//!    the samples in one call.
//!
//! ```no_run
//! use animaudio::{Behavior, CompileOptions, Program};
//!
//! let behavior = Behavior::load("behaviors/car_engine.toml")?;
//! let program = Program::compile(&behavior, &CompileOptions::default())?;
//! let mut car = program.instance(7);
//! let rpm = program.param_id("rpm")?;
//! car.set_param(rpm, 4500.0)?;
//! let mut block = vec![0.0f32; 2 * 256]; // 256 stereo frames, interleaved
//! car.process(&mut block);                // real-time safe: no allocation
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Banks are rendered by physical-modelling [`Patch`]es ([`synth`]). The crate's
//! layering and invariants are described in `ARCHITECTURE.md`.
//!
//! Authoring — new behaviours from a folder of clips, edits that keep a file's
//! comments, JSON Schemas, live reload — is in [`author`]; pictures of renders,
//! clips and crossfades in [`picture`].
//!
//! Features: `cli` (default; the `animaudio` binary's dependencies), `playback`
//! (live output through cpal), `schema` (JSON Schemas of behaviour and patch files,
//! schemars; the CLI turns it on), `internals` (kernels and model internals, for
//! the benchmarks and tests; not a stable API).
#![warn(missing_docs)]

/// Declares a module or re-export that is public with the `internals` feature
/// (benchmarks and tests reach the kernels, clip readers and model internals
/// through it) and crate-private otherwise, so the default API stays small.
macro_rules! internal {
    ($(#[$m:meta])* mod $name:ident;) => {
        #[cfg(feature = "internals")]
        $(#[$m])*
        pub mod $name;
        #[cfg(not(feature = "internals"))]
        #[allow(dead_code, unreachable_pub)]
        $(#[$m])*
        pub(crate) mod $name;
    };
    (use $($tree:tt)+) => {
        #[cfg(feature = "internals")]
        pub use $($tree)+
        #[cfg(not(feature = "internals"))]
        #[allow(unused_imports)]
        pub(crate) use $($tree)+
    };
}

pub mod author;
pub mod behavior;
pub mod bundle;
#[cfg(feature = "capi")]
pub mod capi;
pub mod clip;
pub mod codec;
mod diagnostic;
mod dsp;
pub mod engine;
pub mod export;
internal! { mod interp; }
mod parallel;
pub mod param;
pub mod picture;
pub mod platform;
#[cfg(feature = "playback")]
pub mod playback;
mod program;
mod quality;
mod render;
pub mod scene;
pub mod sink;
pub mod synth;

pub use behavior::{Behavior, BehaviorError};
pub use clip::{Bank, Clip, CONTROL_FRAMES};
pub use diagnostic::{read_source, Diagnostic, MAX_SOURCE_BYTES};
pub use dsp::filter::FilterKind;
pub use dsp::limiter::{Limiter, LimiterSettings, LimiterSettingsError};
pub use dsp::loudness::LoudnessMeter;
pub use engine::{
    Engine, EngineError, EngineSettings, Event, InstanceHandle, Renderer, StartOptions, StopMode,
};
pub use interp::Interpolation;
pub use param::{Automation, ParamError, ParamSpec};
pub use program::{CompileOptions, ParamId, Program, TriggerId};
pub use quality::Quality;
pub use render::{
    render, render_offline, render_with, Action, Cue, Instance, RenderError, RenderOptions,
    RenderSummary, Scenario, Sink, SinkError, Trigger, TriggerError, PARAM_QUEUE, TRIGGER_QUEUE,
};
pub use synth::{Patch, PatchError};
