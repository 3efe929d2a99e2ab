//! `animaudio play` built without the `playback` feature explains how to get it.
#![cfg(not(feature = "playback"))]

use std::process::Command;

#[test]
fn play_without_the_feature_says_how_to_enable_it() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = Command::new(env!("CARGO_BIN_EXE_animaudio"))
        .args(["play", &format!("{root}/behaviors/car_engine.toml")])
        .output()
        .expect("run animaudio");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--features playback"), "{err}");
    assert!(err.contains("libasound2-dev"), "{err}");
}

#[test]
fn play_help_lists_the_typed_commands() {
    let out = Command::new(env!("CARGO_BIN_EXE_animaudio"))
        .args(["play", "--help"])
        .output()
        .expect("run animaudio");
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    for word in [
        "NAME VALUE",
        "trigger [NAME] [INTENSITY]",
        "release",
        "gain DB",
        "quit",
    ] {
        assert!(help.contains(word), "{word} missing from:\n{help}");
    }
}
