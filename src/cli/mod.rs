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

/// Whether a file is a bundle (it starts with the bundle magic). Only a regular
/// file is opened: opening a FIFO blocks until something writes to it.
pub(crate) fn is_bundle(file: &Path) -> bool {
    use std::io::Read as _;
    let mut magic = [0u8; 4];
    std::fs::metadata(file).is_ok_and(|m| m.is_file())
        && std::fs::File::open(file)
            .and_then(|mut f| f.read_exact(&mut magic))
            .is_ok_and(|()| magic == animaudio::bundle::MAGIC)
}

/// Whether a TOML file is a patch (it names a `model`) rather than a behaviour.
pub(crate) fn is_patch(file: &Path) -> bool {
    animaudio::read_source(file)
        .ok()
        .and_then(|s| s.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("model") && !t.contains_key("algorithm"))
}

/// Refuse to write a WAV to `output` when that would destroy the user's work: the
/// `input` file itself (`render rain.toml -o rain.toml` replaced the behaviour with
/// audio), or another of animaudio's inputs — a TOML file (behaviour, patch, scene,
/// platform profile) or a bundle. Any other existing file is replaced, atomically,
/// as asked.
pub(crate) fn refuse_to_overwrite(output: &Path, input: &Path) -> anyhow::Result<()> {
    if same_file(output, input) {
        anyhow::bail!(
            "{}: the output is the input file itself, which writing would destroy: \
             choose another -o",
            output.display()
        );
    }
    let toml = output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    if std::fs::metadata(output).is_ok_and(|m| m.is_file()) && (toml || is_bundle(output)) {
        let what = if toml { "a TOML file" } else { "a bundle" };
        anyhow::bail!(
            "{}: exists and is {what}, not audio: not overwritten (choose another -o)",
            output.display()
        );
    }
    Ok(())
}

/// Whether two paths name one file (through links, `..` and hard links).
pub(crate) fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        ma.dev() == mb.dev() && ma.ino() == mb.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        matches!(
            (std::fs::canonicalize(a), std::fs::canonicalize(b)),
            (Ok(x), Ok(y)) if x == y
        )
    }
}
