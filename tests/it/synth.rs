//! The synthesis models, one module each, and the patch files that drive them.

mod alloc;
mod bird;
mod blast;
mod combustion;
mod contact;
mod friction;
mod mass_spring;
mod modal;
mod patch;
mod settings;
mod stability;
mod stochastic;
mod string;
mod wind;

use animaudio::synth::SynthContext;
use animaudio::Quality;

/// The sample rate every model is rendered at here.
const RATE: f64 = 48_000.0;

/// A synthesis context at [`RATE`].
fn ctx(quality: Quality, seconds: f64) -> SynthContext {
    SynthContext {
        sample_rate: RATE,
        quality,
        seconds,
    }
}
