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

pub mod behavior;
pub mod clip;
pub mod diagnostic;
mod dsp;
pub mod engine;
pub mod interp;
pub mod param;
#[cfg(feature = "playback")]
pub mod playback;
mod program;
mod quality;
pub mod render;
pub mod sink;
pub mod synth;

pub use behavior::{Behavior, BehaviorError, Diagnostic};
pub use clip::CONTROL_FRAMES;
pub use dsp::filter::FilterKind;
pub use engine::{
    Engine, EngineError, EngineSettings, InstanceHandle, Renderer, StartOptions, StopMode,
};
pub use interp::Interpolation;
pub use program::{CompileOptions, ParamId, Program, TriggerId};
pub use quality::Quality;
pub use render::{
    render, render_offline, Instance, RenderOptions, Scenario, Sink, SinkError, Trigger,
    TriggerError,
};
