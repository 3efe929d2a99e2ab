//! Sinks: where rendered audio goes. For now, WAV files.

mod wav;

pub use wav::{encode_wav, write_wav, SampleFormat, SinkError};
