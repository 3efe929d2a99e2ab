//! The real-time engine: the game thread owns an [`Engine`], the audio thread owns
//! its [`Renderer`], and they talk only through bounded lock-free rings.
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use animaudio::engine::{Engine, EngineSettings, StartOptions, StopMode};
//! # let dir = std::env::temp_dir().join(format!("animaudio-doc-engine-{}", std::process::id()));
//! # std::fs::create_dir_all(&dir)?;
//! # let spec = hound::WavSpec { channels: 1, sample_rate: 48_000, bits_per_sample: 32,
//! #     sample_format: hound::SampleFormat::Float };
//! # let mut w = hound::WavWriter::create(dir.join("hum.wav"), spec)?;
//! # for n in 0..4800 { w.write_sample((n as f32 * 0.1309).sin() * 0.3)?; }
//! # w.finalize()?;
//! # std::fs::write(dir.join("hum.toml"), "algorithm = \"crossfader\"\nbank = \".\"\n\
//! #     [parameters.rpm]\nmin = 500.0\nmax = 8000.0\ndefault = 1000.0\n\
//! #     [crossfader]\ndrive = \"rpm\"\n[[crossfader.layer]]\nclip = \"hum\"\nkey = 1000.0\n")?;
//! # let path = dir.join("hum.toml");
//! use animaudio::{Behavior, CompileOptions, Program};
//!
//! let program = Program::compile(&Behavior::load(&path)?, &CompileOptions::default())?;
//! let (mut engine, mut renderer) = Engine::new(EngineSettings::default());
//! let car = engine.load(program, 10)?; // priority 10
//! let rpm = engine.program(car).param_id("rpm")?;
//!
//! // Game thread:
//! let h = engine.start(car, StartOptions::default())?;
//! engine.set_param(h, rpm, 4500.0, 0.25)?; // ramp over 250 ms
//!
//! // Audio thread (here the same one): real-time safe, never allocates.
//! let mut block = vec![0.0f32; 2 * 256];
//! renderer.process(&mut block);
//!
//! // Game thread, once per frame: events back, and memory to drop.
//! for event in engine.update() { println!("{event:?}"); }
//! engine.stop(h, StopMode::Fade(0.5))?;
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok(()) }
//! ```

mod command;
mod control;
mod event;
mod renderer;
mod voices;

pub use command::StopMode;
pub use control::{Engine, EngineError, EngineSettings, ProgramId, StartOptions};
pub use event::{EngineStats, Event, InstanceHandle};
pub use renderer::Renderer;
pub use voices::AUDIBLE_GAIN;

/// Length of the declick ramp of [`StopMode::Immediate`], in seconds.
pub const DECLICK_S: f64 = 0.005;
