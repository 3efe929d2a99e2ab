//! The `animaudio` command line: a thin layer over the library. Each subcommand
//! lives in `cli/`; this file parses the arguments and maps errors to an exit code.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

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
    #[command(after_help = cli::examples::RENDER)]
    Render(cli::render::RenderArgs),
    /// Play a behaviour live through the sound card, changing parameters and firing
    /// triggers with typed commands (needs the `playback` feature).
    Play(cli::play::PlayArgs),
    /// Check behaviour and patch files; prints every problem with file, line and field.
    #[command(after_help = cli::examples::VALIDATE)]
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
    #[command(after_help = cli::examples::SYNTH)]
    Synth(cli::synth::SynthArgs),
    /// Pack behaviours and their clips into one bundle per platform: clips resampled
    /// to the platform's rate, encoded in its codecs (on every core), checked
    /// against its memory budget. Unchanged inputs rewrite nothing.
    #[command(after_help = cli::examples::EXPORT)]
    Export(cli::export::ExportArgs),
    /// Describe a WAV file (format, length, peak, RMS), a behaviour (parameters,
    /// layers and the clips they resolve to) or a patch (its settings with units).
    #[command(after_help = cli::examples::INSPECT)]
    Inspect {
        /// A .wav, behaviour .toml, patch .toml or bundle file.
        file: PathBuf,
        /// Also draw it as a PNG: a WAV's spectrogram over its waveform, or a
        /// crossfader's crossfade gain of every layer over the driving parameter
        /// (a panel per set).
        #[arg(long, value_name = "PNG")]
        png: Option<PathBuf>,
    },
    /// Write a new behaviour under behaviors/, built from a folder of clips (or a
    /// commented skeleton), or a new patch under samples/synth/.
    #[command(subcommand)]
    New(cli::new::NewCommand),
    /// Change a field of a behaviour or patch, keeping its comments and layout.
    ///
    /// An edit that would make the file invalid is refused with the validation's
    /// errors, and the file is left as it was; writes are atomic.
    Edit(cli::edit::EditArgs),
    /// Print the JSON Schema of behaviour or patch files, for editors (taplo).
    #[command(after_help = cli::schema::AFTER_HELP)]
    Schema {
        /// Which files.
        #[arg(value_enum)]
        kind: cli::schema::SchemaKind,
    },
    /// Print a shell completion script.
    #[command(after_help = cli::completions::AFTER_HELP)]
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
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
    // Rust ignores SIGPIPE, so a print to a closed pipe (`animaudio schema scene |
    // head`) panicked. With the default back, the process ends there, silently.
    #[cfg(unix)]
    // SAFETY: called first, before any thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => cli::render::run(&args),
        Command::Play(args) => cli::play::run(&args),
        Command::Validate { files } => cli::validate::run(&files),
        Command::Synth(args) => cli::synth::run(&args),
        Command::Export(args) => cli::export::run(&args),
        Command::Inspect { file, png: None } => cli::inspect::run(&file),
        Command::Inspect {
            file,
            png: Some(png),
        } => cli::png::inspect(&file, &png).and_then(|()| cli::inspect::run(&file)),
        Command::New(cmd) => cli::new::run(&cmd),
        Command::Edit(args) => cli::edit::run(&args),
        Command::Schema { kind } => cli::schema::run(kind),
        Command::Completions { shell } => cli::completions::run(shell, Cli::command()),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            ExitCode::FAILURE
        }
    }
}
