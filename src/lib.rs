//! animaudio — animated audio for games.
#![warn(missing_docs)]

pub mod clip;
mod dsp;
pub mod interp;
