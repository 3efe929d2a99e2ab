//! `animaudio render`: a behaviour to a WAV file, streamed block by block.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::ValueEnum;

use animaudio::sink::{SampleFormat, WavFile};
use animaudio::{render_with, Scenario};

use super::args::ScenarioArgs;

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum FormatArg {
    /// 16-bit PCM.
    Pcm16,
    /// 32-bit float.
    Float32,
}

#[derive(clap::Args)]
pub(crate) struct RenderArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output WAV file (written atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// Length in seconds (at least one frame, at most 86400).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    seconds: f64,
    /// Output sample rate in Hz.
    #[arg(long, default_value_t = 48_000)]
    rate: u32,
    /// Sample format of the WAV.
    #[arg(long, value_enum, default_value = "pcm16")]
    format: FormatArg,
    /// Also draw the render: spectrogram, waveform, a lane per --param (its range
    /// bottom to top) and a red mark at each --trigger, as a PNG.
    #[arg(long, value_name = "PNG")]
    png: Option<PathBuf>,
}

pub(crate) fn run(a: &RenderArgs) -> Result<ExitCode> {
    let triggers = a.scenario.parse_triggers()?;
    let limiter = a.scenario.limiter()?;
    let program = a.scenario.compile(a.rate)?;
    let opts = a.scenario.options(&program, a.seconds, triggers)?;
    // Refuse bad options before a file is created for them.
    Scenario::new(&program, &opts)?;
    let format = match a.format {
        FormatArg::Pcm16 => SampleFormat::Pcm16,
        FormatArg::Float32 => SampleFormat::Float32,
    };
    let mut sink = WavFile::create(&a.output, 2, a.rate, format)?;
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
    let mut progress = |done, _| {
        if let Some(b) = &bar {
            b.set_position(done);
        }
    };
    let mut picture = None;
    let result = match &a.png {
        None => render_with(&program, &opts, &limiter, &mut sink, &mut progress),
        Some(_) => {
            let mut p = animaudio::picture::Picturing {
                inner: &mut sink,
                picture: animaudio::picture::RenderPicture::new(&program, &opts, a.rate, 1200),
            };
            let r = render_with(&program, &opts, &limiter, &mut p, &mut progress);
            picture = Some(p.picture);
            r
        }
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let summary = result?;
    if !limiter.enabled {
        // Off, nothing keeps the mix under full scale: say what a 16-bit file clipped.
        println!(
            "limiter off: {} samples clipped (over full scale)",
            summary.clipped_samples
        );
    }
    if let (Some(path), Some(p)) = (&a.png, picture) {
        super::png::write(path, &p.image())?;
    }
    Ok(ExitCode::SUCCESS)
}
