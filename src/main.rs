//! The `animaudio` command line: a thin layer over the library. Each subcommand
//! lives in `cli/`; this file parses the arguments and maps errors to an exit code.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

#[derive(Parser)]
#[command(
    name = "animaudio",
    version,
    about = "Animated audio for games: render, check and inspect behaviours"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a behaviour to a WAV file, deterministically under a seed.
    Render(cli::render::RenderArgs),
    /// Play a behaviour live through the sound card, changing parameters and firing
    /// triggers with typed commands (needs the `playback` feature).
    Play(cli::play::PlayArgs),
    /// Check behaviour and patch files; prints every problem with file, line and field.
    Validate {
        /// Behaviour or patch files (.toml).
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Render a physical-modelling patch to WAV clips.
    ///
    /// With --variations N (or the patch's own `variations`), writes N related but
    /// distinct clips next to OUTPUT: clip_01.wav … clip_NN.wav. Models that render
    /// a set (the engine's RPM × load loops) add the take's name: clip_on_3000.wav.
    Synth(cli::synth::SynthArgs),
    /// Describe a WAV file (format, length, peak, RMS), a behaviour (parameters,
    /// layers and the clips they resolve to) or a patch (its settings with units).
    Inspect {
        /// A .wav, behaviour .toml or patch .toml file.
        file: PathBuf,
    },
}

/// An error and its causes, `: `-separated, leaving out a cause whose text the
/// message already holds (our errors print their source after the file name, and
/// anyhow's chain would print it again).
fn message(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text = format!("{text}: {c}");
        }
    }
    text
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => cli::render::run(&args),
        Command::Play(args) => cli::play::run(&args),
        Command::Validate { files } => cli::validate::run(&files),
        Command::Synth(args) => cli::synth::run(&args),
        Command::Inspect { file } => cli::inspect::run(&file),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            ExitCode::FAILURE
        }
    }
}
