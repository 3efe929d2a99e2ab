//! animaudio — animated audio for games.
//!
//! A sound designer writes a *behaviour* (a TOML file: an algorithm, its clips and
//! how game parameters drive it); the engine compiles it into a [`Program`] and
//! renders [`Instance`]s of it that never repeat exactly and react to the game.
//!
//! ```no_run
//! use animaudio::{Behavior, CompileOptions, Program};
//!
//! let behavior = Behavior::load("behaviors/car_engine.toml")?;
//! let program = Program::compile(&behavior, &CompileOptions::default())?;
//! let mut engine = program.instance(7);
//! let rpm = program.param_id("rpm")?;
//! engine.set_param(rpm, 4500.0)?;
//! let mut block = vec![0.0f32; 2 * 256]; // 256 stereo frames, interleaved
//! engine.process(&mut block);             // real-time safe: no allocation
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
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

pub mod behavior;
pub mod clip;
mod diagnostic;
mod dsp;
pub mod engine;
internal! { mod interp; }
pub mod param;
#[cfg(feature = "playback")]
pub mod playback;
mod program;
mod quality;
mod render;
pub mod sink;
pub mod synth;

pub use behavior::{Behavior, BehaviorError};
pub use clip::{Bank, Clip, CONTROL_FRAMES};
pub use diagnostic::Diagnostic;
pub use dsp::filter::FilterKind;
pub use engine::{
    Engine, EngineError, EngineSettings, Event, InstanceHandle, Renderer, StartOptions, StopMode,
};
pub use interp::Interpolation;
pub use param::{Automation, ParamError, ParamSpec};
pub use program::{CompileOptions, ParamId, Program, TriggerId};
pub use quality::Quality;
pub use render::{
    render_offline, Instance, RenderError, RenderOptions, Trigger, TriggerError, TRIGGER_QUEUE,
};
pub use synth::{Patch, PatchError};
