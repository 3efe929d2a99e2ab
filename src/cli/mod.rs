//! The subcommands, one file each; `args` holds what `render` and `play` share.

pub(crate) mod args;
pub(crate) mod completions;
pub(crate) mod edit;
pub(crate) mod examples;
pub(crate) mod export;
pub(crate) mod inspect;
pub(crate) mod new;
pub(crate) mod play;
pub(crate) mod png;
#[cfg(feature = "playback")]
pub(crate) mod reload;
pub(crate) mod render;
pub(crate) mod schema;
pub(crate) mod synth;
pub(crate) mod validate;

use std::path::Path;

use animaudio::BehaviorError;

/// A behaviour error's message: its diagnostics, one per line.
pub(crate) fn behavior_error(e: BehaviorError) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// Whether a file is a bundle (it starts with the bundle magic).
pub(crate) fn is_bundle(file: &Path) -> bool {
    use std::io::Read as _;
    let mut magic = [0u8; 4];
    std::fs::File::open(file)
        .and_then(|mut f| f.read_exact(&mut magic))
        .is_ok_and(|()| magic == animaudio::bundle::MAGIC)
}

/// Whether a TOML file is a patch (it names a `model`) rather than a behaviour.
pub(crate) fn is_patch(file: &Path) -> bool {
    std::fs::read_to_string(file)
        .ok()
        .and_then(|s| s.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("model") && !t.contains_key("algorithm"))
}
