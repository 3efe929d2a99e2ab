//! A bundle as the clip source of a compile.
//!
//! By default a clip stays encoded: the program holds its payload (shared with the
//! bundle, not copied) and a seek table, and the audio path decodes it as it plays
//! (`clip::EncodedClip`), at the ratio of the clip's rate to the output rate — no
//! resampling at compile time. [`ClipDecoding`] asks for the clips decoded to f32
//! at compile time instead: the same output bit for bit, more memory, less CPU.
//!
//! A loop asked for with a seam crossfade (`loop_crossfade_ms`) is decoded up
//! front: the exporter encodes the loop as the bank holds it, and the crossfade is
//! baked into f32 frames at compile time as it is for a bank.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use super::{BundledClip, ClipDecoding};
use crate::behavior::compile::{ClipLoadError, ClipStore, ClipUse};
use crate::clip::{Clip, EncodedClip, PlaybackClip};
use crate::codec::CodecExtra;

pub(super) struct BundleClips {
    pub(super) path: PathBuf,
    pub(super) clips: Arc<[BundledClip]>,
    pub(super) data: Arc<[u8]>,
    pub(super) index: BTreeMap<String, usize>,
    pub(super) decoding: ClipDecoding,
}

fn problem(message: String) -> ClipLoadError {
    ClipLoadError {
        field: "clip",
        message,
        help: None,
    }
}

impl BundleClips {
    /// The clip `name` used as `how`, as an encoded clip (its seek table built).
    fn encoded(
        &self,
        name: &str,
        how: ClipUse,
    ) -> Result<(&BundledClip, EncodedClip), ClipLoadError> {
        let key = how.key(name);
        let Some(&i) = self.index.get(&key) else {
            return Err(problem(format!(
                "{}: the bundle has no clip {key:?} (export the behaviour again)",
                self.path.display()
            )));
        };
        let c = &self.clips[i];
        // Validated at open; an error here means the bundle changed under us.
        let bad = |e: crate::codec::CodecError| {
            problem(format!("{}: clip {key:?}: {e}", self.path.display()))
        };
        let extra = CodecExtra::from_bytes(c.codec, c.channels, &c.extra).map_err(bad)?;
        let enc = EncodedClip::new(
            self.data.clone(),
            c.offset as usize..(c.offset + c.length) as usize,
            c.codec,
            c.channels,
            c.frames,
            c.loop_points,
            &extra,
        )
        .map_err(bad)?;
        Ok((c, enc))
    }
}

impl ClipStore for BundleClips {
    fn load(&self, name: &str, how: ClipUse, rate: f64) -> Result<(Clip, bool), ClipLoadError> {
        let (c, enc) = self.encoded(name, how)?;
        let clip = enc.to_clip(name, c.exact_rate);
        // Played at the rate ratio unless asked to resample like a bank's clip; a
        // clip exported for this very rate was resampled from its source already.
        let converted = match self.decoding {
            ClipDecoding::UpFrontResampled => f64::from(c.rate) == rate,
            _ => true,
        };
        Ok((clip, converted))
    }

    fn load_playback(
        &self,
        name: &str,
        how: ClipUse,
        _rate: f64,
        xf_frames: usize,
    ) -> Option<Result<(Arc<PlaybackClip>, String), ClipLoadError>> {
        if self.decoding != ClipDecoding::Streaming || xf_frames > 0 {
            return None;
        }
        Some(self.encoded(name, how).map(|(c, enc)| {
            let describe = format!(
                "← {} ({}, {} ch, {} Hz, {} frames, decoded as it plays)",
                self.path.display(),
                c.codec.name(),
                c.channels,
                c.exact_rate,
                c.frames
            );
            (PlaybackClip::encoded(name, c.exact_rate, enc), describe)
        }))
    }

    fn describe(&self, name: &str, clip: &Clip) -> String {
        let codec = self
            .index
            .iter()
            .find(|(k, _)| k.split('@').next() == Some(name))
            .map_or("?", |(_, &i)| self.clips[i].codec.name());
        format!(
            "← {} ({codec}, {} ch, {} Hz, {} frames)",
            self.path.display(),
            clip.channels.len(),
            clip.sample_rate,
            clip.frames()
        )
    }
}
