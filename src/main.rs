//! The `animaudio` command line: a thin layer over the library.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};

use animaudio::clip::load_wav;
use animaudio::sink::{write_wav, SampleFormat};
use animaudio::synth::{Patch, SynthOptions};
use animaudio::{
    render_offline, Behavior, BehaviorError, CompileOptions, Program, Quality, RenderOptions,
    Trigger,
};

mod cli_play;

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
    Render(RenderArgs),
    /// Play a behaviour live through the sound card, changing parameters and firing
    /// triggers with typed commands (needs the `playback` feature).
    Play(cli_play::PlayArgs),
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
    Synth(SynthArgs),
    /// Describe a WAV file (format, length, peak, RMS), a behaviour (parameters,
    /// layers and the clips they resolve to) or a patch (its settings with units).
    Inspect {
        /// A .wav, behaviour .toml or patch .toml file.
        file: PathBuf,
    },
}

#[derive(clap::Args)]
struct SynthArgs {
    /// The patch file (.toml, usually under samples/synth/).
    patch: PathBuf,
    /// Output WAV file; variations and takes are numbered and named beside it.
    #[arg(short, long)]
    output: PathBuf,
    /// Number of variations (default: the patch's `variations`).
    #[arg(long)]
    variations: Option<u32>,
    /// Seed of the variations (default: the patch's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Accuracy tier (default: the patch's `quality`).
    #[arg(long, value_enum)]
    quality: Option<QualityArg>,
}

#[derive(Clone, Copy, ValueEnum)]
enum QualityArg {
    /// Linear interpolation.
    Draft,
    /// Cubic Hermite interpolation.
    Game,
    /// Band-limited windowed sinc.
    Reference,
}

impl From<QualityArg> for Quality {
    fn from(q: QualityArg) -> Self {
        match q {
            QualityArg::Draft => Quality::Draft,
            QualityArg::Game => Quality::Game,
            QualityArg::Reference => Quality::Reference,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    /// 16-bit PCM.
    Pcm16,
    /// 32-bit float.
    Float32,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// The behaviour file.
    behaviour: PathBuf,
    /// Output WAV file (written atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// Length in seconds.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Output sample rate in Hz.
    #[arg(long, default_value_t = 48_000)]
    rate: u32,
    /// Seed of the random stream.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Parameter automation: NAME=V (constant), NAME=A..B (ramp over the render)
    /// or NAME=T:V,T:V,... (breakpoints, T in seconds). Switch parameters take
    /// their value names: surface=gravel or surface=0:gravel,4:metal. Repeatable.
    #[arg(long = "param", value_name = "NAME=SPEC")]
    params: Vec<String>,
    /// Fire a trigger: [NAME@]SECONDS[:INTENSITY] (default: the behaviour's first
    /// trigger, intensity 1; intensity 0 releases a hold trigger). Repeatable.
    #[arg(long = "trigger", value_name = "[NAME@]S[:I]")]
    triggers: Vec<String>,
    /// Interpolation quality.
    #[arg(long, value_enum, default_value = "game")]
    quality: QualityArg,
    /// Sample format of the WAV.
    #[arg(long, value_enum, default_value = "pcm16")]
    format: FormatArg,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(&args),
        Command::Play(args) => cli_play::run(&args),
        Command::Validate { files } => validate(&files),
        Command::Synth(args) => synth(&args),
        Command::Inspect { file } => inspect(&file),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Print a behaviour error's diagnostics one per line, or pass other errors on.
fn behavior_error(e: BehaviorError) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

fn render(a: &RenderArgs) -> Result<ExitCode> {
    let triggers = a
        .triggers
        .iter()
        .map(|t| Trigger::parse(t).map_err(anyhow::Error::msg))
        .collect::<Result<Vec<_>>>()
        .context("--trigger")?;
    let behavior = Behavior::load(&a.behaviour).map_err(behavior_error)?;
    let config = CompileOptions {
        sample_rate: f64::from(a.rate),
        quality: a.quality.into(),
    };
    let program = Program::compile(&behavior, &config).map_err(behavior_error)?;
    let automation = a
        .params
        .iter()
        .map(|p| program.parse_automation(p))
        .collect::<Result<Vec<_>, _>>()
        .context("--param")?;
    let opts = RenderOptions {
        seconds: a.seconds,
        seed: a.seed,
        automation,
        triggers,
    };
    // A bar only where someone watches, and only for renders long enough to wait on.
    let bar = (std::io::stderr().is_terminal() && a.seconds >= 30.0).then(|| {
        let b = indicatif::ProgressBar::new((a.seconds * f64::from(a.rate)) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} rendering [{bar:40}] {percent}% {eta}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        b
    });
    let samples = render_offline(&program, &opts, &mut |done, _| {
        if let Some(b) = &bar {
            b.set_position(done);
        }
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let format = match a.format {
        FormatArg::Pcm16 => SampleFormat::Pcm16,
        FormatArg::Float32 => SampleFormat::Float32,
    };
    write_wav(&a.output, &samples, 2, a.rate, format)?;
    Ok(ExitCode::SUCCESS)
}

fn synth(a: &SynthArgs) -> Result<ExitCode> {
    let patch = Patch::load(&a.patch)?;
    let opts = SynthOptions {
        variations: a.variations,
        seed: a.seed,
        quality: a.quality.map(Into::into),
        model_level: false,
    };
    let takes = patch.render(&opts)?;
    let stem = a
        .output
        .file_stem()
        .map_or_else(|| patch.name.clone(), |s| s.to_string_lossy().into_owned());
    let single = takes.len() == 1;
    for t in &takes {
        // The output names the clip; the patch's own name is replaced by the stem.
        let name = if single {
            a.output.clone()
        } else {
            let tail = t.stem.strip_prefix(&patch.name).unwrap_or(&t.stem);
            a.output.with_file_name(format!("{stem}{tail}.wav"))
        };
        write_clip(&name, &t.clip)?;
        println!(
            "{}: {:.3} s, peak {:.2} dBFS",
            name.display(),
            t.clip.seconds(),
            20.0 * f64::from(t.clip.peak().max(1e-10)).log10()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Write a clip as 16-bit PCM (planar channels interleaved), atomically.
fn write_clip(path: &Path, clip: &animaudio::clip::Clip) -> Result<()> {
    let samples = clip.interleaved();
    write_wav(
        path,
        &samples,
        clip.channels.len() as u16,
        clip.sample_rate.round() as u32,
        SampleFormat::Pcm16,
    )?;
    Ok(())
}

/// Whether a TOML file is a patch (it names a `model`) rather than a behaviour.
fn is_patch(file: &Path) -> bool {
    std::fs::read_to_string(file)
        .ok()
        .and_then(|s| s.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("model") && !t.contains_key("algorithm"))
}

fn validate(files: &[PathBuf]) -> Result<ExitCode> {
    let mut bad = 0;
    for f in files {
        let result = if is_patch(f) {
            Patch::load(f).map(|_| ()).map_err(|e| e.diagnostics())
        } else {
            Behavior::load(f)
                .and_then(|b| Program::compile(&b, &CompileOptions::default()).map(|_| ()))
                .map_err(|e| e.diagnostics())
        };
        match result {
            Ok(()) => println!("{}: ok", f.display()),
            Err(diagnostics) => {
                bad += 1;
                for d in diagnostics {
                    eprintln!("{d}");
                }
            }
        }
    }
    if bad > 0 {
        eprintln!("{bad} of {} file(s) have errors", files.len());
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

fn inspect(file: &Path) -> Result<ExitCode> {
    let is_wav = file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("wav"));
    if is_wav {
        let clip = load_wav(file)?;
        if let Ok(r) = hound::WavReader::open(file) {
            let s = r.spec();
            println!(
                "{}: WAV, {:?} {}-bit",
                file.display(),
                s.sample_format,
                s.bits_per_sample
            );
        } else {
            println!("{}: WAV", file.display());
        }
        println!("  channels     {}", clip.channels.len());
        println!("  sample rate  {} Hz", clip.sample_rate);
        println!(
            "  length       {} frames ({:.3} s)",
            clip.frames(),
            clip.seconds()
        );
        let db = |x: f32| 20.0 * f64::from(x.max(1e-10)).log10();
        println!(
            "  peak         {:.4} ({:.2} dBFS)",
            clip.peak(),
            db(clip.peak())
        );
        println!(
            "  RMS          {:.4} ({:.2} dBFS)",
            clip.rms(),
            db(clip.rms())
        );
        match clip.loop_points {
            Some(l) => println!("  loop         {}..{} ({} frames)", l.start, l.end, l.len()),
            None => println!("  loop         none"),
        }
        return Ok(ExitCode::SUCCESS);
    }
    if is_patch(file) {
        print!("{}", Patch::load(file)?.describe());
        return Ok(ExitCode::SUCCESS);
    }
    let behavior = Behavior::load(file).map_err(behavior_error)?;
    let program =
        Program::compile(&behavior, &CompileOptions::default()).map_err(behavior_error)?;
    print!("{}", program.describe());
    Ok(ExitCode::SUCCESS)
}
