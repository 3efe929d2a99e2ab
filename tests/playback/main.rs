//! The real output path: play through cpal into ALSA's `file` plugin (no sound
//! card needed: docs/headless-audio.md says how) and compare the capture with the
//! offline render of the same commands; mono, four-channel and integer devices, a
//! failing device, and no allocation on the callback thread (`devices.rs`). Needs `--features playback` (and
//! libasound2-dev): `cargo test --features playback --test playback`.
//!
//! A binary of its own, not a module of `tests/it`: it sets process-wide environment
//! variables (`XDG_CONFIG_HOME`, `CPAL_CAPTURE`) for ALSA, which would race with the
//! other tests reading the environment (temporary directories, spawned commands).

#[cfg(feature = "playback")]
#[path = "../alloc_guard/mod.rs"]
mod alloc_guard;
#[cfg(feature = "playback")]
mod devices;
#[cfg(feature = "playback")]
#[path = "../it/fixtures.rs"]
mod fixtures;
#[cfg(feature = "playback")]
mod live;
#[cfg(feature = "playback")]
#[path = "../it/util.rs"]
mod util;

/// `animaudio ARGS` with ALSA's configuration under `config_home` (its
/// `alsa/asoundrc`) and the file plugin's capture going to `capture`; standard input,
/// output and error piped (input left open: `play` reads commands from it).
#[cfg(feature = "playback")]
fn animaudio_command(
    args: &[&str],
    config_home: &std::path::Path,
    capture: impl AsRef<std::ffi::OsStr>,
) -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_animaudio"));
    c.args(args)
        .env("XDG_CONFIG_HOME", config_home)
        .env("CPAL_CAPTURE", capture)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    c
}

/// Without the feature the live tests are not built: say so as an ignored test
/// rather than a binary that reports "0 passed".
#[cfg(not(feature = "playback"))]
#[test]
#[ignore = "needs the playback feature: cargo test --features playback --test playback \
            (and libasound2-dev; docs/headless-audio.md)"]
fn live_output_needs_the_playback_feature() {}
