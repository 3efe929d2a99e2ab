//! A bundle as the clip source of a compile.
//!
//! Clips are decoded here, when a behaviour is compiled (on the game thread), into
//! the same f32 layout a bank gives; the audio path then plays them exactly as it
//! plays a bank's. (Decoding in the audio path from the compressed payload, so that
//! only the compressed bytes stay in memory, is not built yet: see ARCHITECTURE.md.)

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use super::BundledClip;
use crate::behavior::compile::{ClipLoadError, ClipStore, ClipUse};
use crate::clip::Clip;
use crate::codec::{decode_all, CodecExtra, Encoded};

pub(super) struct BundleClips {
    pub(super) path: PathBuf,
    pub(super) clips: Arc<[BundledClip]>,
    pub(super) data: Arc<[u8]>,
    pub(super) index: BTreeMap<String, usize>,
}

impl ClipStore for BundleClips {
    fn load(&self, name: &str, how: ClipUse, rate: f64) -> Result<(Clip, bool), ClipLoadError> {
        let key = how.key(name);
        let missing = |message: String| ClipLoadError {
            field: "clip",
            message,
            help: None,
        };
        let Some(&i) = self.index.get(&key) else {
            return Err(missing(format!(
                "{}: the bundle has no clip {key:?} (export the behaviour again)",
                self.path.display()
            )));
        };
        let c = &self.clips[i];
        // Validated at open; an error here means the bundle changed under us.
        let extra = CodecExtra::from_bytes(c.codec, c.channels, &c.extra)
            .map_err(|e| missing(format!("{}: clip {key:?}: {e}", self.path.display())))?;
        let enc = Encoded {
            codec: c.codec,
            channels: c.channels,
            rate: c.rate,
            frames: c.frames,
            loop_points: c.loop_points,
            data: self.data[c.offset as usize..(c.offset + c.length) as usize].to_vec(),
            extra,
        };
        let clip = Clip {
            name: name.to_owned(),
            sample_rate: c.exact_rate,
            channels: decode_all(&enc),
            loop_points: c.loop_points,
        };
        // Exported for this very rate: the source was resampled to it already.
        Ok((clip, f64::from(c.rate) == rate))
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
