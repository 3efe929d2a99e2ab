//! Sinks: where rendered audio goes. A WAV file ([`WavFile`], written atomically
//! and block by block) and memory (`Vec<f32>`) implement [`Sink`]; live output
//! (module `playback`) pulls from the engine instead, for the reasons given on
//! [`Sink`]'s module.

mod wav;

pub use crate::clip::{encode_wav, SampleFormat};
pub use crate::render::{Sink, SinkError};
pub use wav::{write_wav, WavFile};
