//! `animaudio schema`: JSON Schemas for editors (taplo).

use std::process::ExitCode;

use anyhow::Result;
use clap::ValueEnum;

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum SchemaKind {
    /// Behaviour files (behaviors/*.toml).
    #[value(alias = "behavior")]
    Behaviour,
    /// Synthesis patches (samples/synth/*.toml).
    Patch,
    /// Platform profiles (platforms/*.toml).
    Platform,
    /// Scenes (scenes/*.toml).
    Scene,
}

pub(crate) const AFTER_HELP: &str = "\
Examples:
  animaudio schema behaviour > behaviors/behaviour.schema.json
  animaudio schema patch > samples/synth/patch.schema.json
  animaudio schema platform > platforms/platform.schema.json
  animaudio schema scene > scenes/scene.schema.json
then start a file with   #:schema ./behaviour.schema.json   and taplo (Even Better
TOML) completes and checks its fields.";

pub(crate) fn run(kind: SchemaKind) -> Result<ExitCode> {
    let schema = match kind {
        SchemaKind::Behaviour => animaudio::author::schema::behaviour(),
        SchemaKind::Patch => animaudio::author::schema::patch(),
        SchemaKind::Platform => animaudio::author::schema::platform(),
        SchemaKind::Scene => animaudio::author::schema::scene(),
    };
    println!("{}", serde_json::to_string_pretty(&schema)?);
    Ok(ExitCode::SUCCESS)
}
