//! Clips — pieces of audio as f32 frames — and banks, the named sets they live in.
//!
//! A clip is loaded from a WAV file (`wav`; `wav_encode` writes them), converted to
//! the output rate
//! (`resample`) and, at compile time, laid out with guard samples for the
//! interpolators (`playback`).

mod bank;
#[cfg_attr(not(feature = "internals"), allow(dead_code))]
mod encoded;
pub(crate) mod playback;
#[cfg_attr(not(feature = "internals"), allow(dead_code))]
mod reader;
mod resample;
mod wav;
mod wav_encode;

pub use bank::Bank;
// Defined below `clip`, in `codec`, which plays loops too; a clip's loop is this type.
pub use crate::codec::LoopPoints;
internal! { use playback::{Padded, PlaybackClip, Region}; }
internal! { use reader::{step_for, ClipReader}; }
internal! { use encoded::{EncodedClip, SEEK_EVERY}; }
pub(crate) use reader::VoiceBatch;
internal! { use resample::resample; }
pub use wav::{
    load_wav, read_wav, WavError, MAX_FLOAT_SAMPLE, MAX_WAV_BYTES, MAX_WAV_RATE, MIN_WAV_RATE,
};
pub use wav_encode::{encode_wav, SampleFormat, WavEncoder};

/// Frames per control period. Parameters are smoothed, curves evaluated and gains
/// ramped once per period, on a grid fixed in absolute time — which is what makes
/// output independent of the block sizes a caller asks for. Clip readers render
/// at most one period at a time.
pub const CONTROL_FRAMES: usize = 64;

/// One piece of audio: planar f32 channels at a sample rate, with optional loop points.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// Name, usually the file stem (`on_3000` for `on_3000.wav`).
    pub name: String,
    /// Rate of the content in Hz. After resampling this is the *exact* rate the
    /// content now has (e.g. 48000.4 when a loop was stretched to a whole number of
    /// frames), so that pitch computations stay exact.
    pub sample_rate: f64,
    /// One `Vec` per channel, all of the same non-zero length. Mono or stereo.
    pub channels: Vec<Vec<f32>>,
    /// Loop region, from the behaviour file or the WAV `smpl` chunk.
    pub loop_points: Option<LoopPoints>,
}

impl Clip {
    /// Number of frames (samples per channel).
    pub fn frames(&self) -> usize {
        self.channels.first().map_or(0, Vec::len)
    }

    /// Length in seconds.
    pub fn seconds(&self) -> f64 {
        self.frames() as f64 / self.sample_rate
    }

    /// The channels interleaved frame by frame (`L R L R …` for stereo).
    pub fn interleaved(&self) -> Vec<f32> {
        let n = self.channels.len();
        let mut out = vec![0.0; n * self.frames()];
        for (c, ch) in self.channels.iter().enumerate() {
            for (i, &s) in ch.iter().enumerate() {
                out[i * n + c] = s;
            }
        }
        out
    }

    /// Largest absolute sample value over all channels.
    pub fn peak(&self) -> f32 {
        self.channels
            .iter()
            .flatten()
            .fold(0.0f32, |m, &s| m.max(s.abs()))
    }

    /// Root-mean-square level over all channels.
    pub fn rms(&self) -> f32 {
        let n: usize = self.channels.iter().map(Vec::len).sum();
        if n == 0 {
            return 0.0;
        }
        let sum: f64 = self
            .channels
            .iter()
            .flatten()
            .map(|&s| f64::from(s) * f64::from(s))
            .sum();
        (sum / n as f64).sqrt() as f32
    }
}
