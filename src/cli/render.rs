//! `animaudio render`: a behaviour to a WAV file, streamed block by block.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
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
    /// A scene's emitter path: NAME.position=T:X,Y,Z;T:X,Y,Z;... (seconds,
    /// metres), replacing the file's motion for that emitter. Repeatable.
    #[arg(long = "emitter", value_name = "NAME.position=T:X,Y,Z;...")]
    emitters: Vec<String>,
}

pub(crate) fn run(a: &RenderArgs) -> Result<ExitCode> {
    if a.scenario.is_scene() {
        return render_scene(a);
    }
    if !a.emitters.is_empty() {
        anyhow::bail!("--emitter: only a scene has emitters");
    }
    let triggers = a.scenario.parse_triggers()?;
    let untriggered = triggers.is_empty();
    for (t, text) in triggers.iter().zip(&a.scenario.triggers) {
        if t.seconds >= a.seconds {
            eprintln!(
                "warning: --trigger {text}: at or after the end of the render ({} s): it never fires",
                a.seconds
            );
        }
    }
    let limiter = a.scenario.limiter()?;
    let program = a.scenario.compile(a.rate)?;
    let opts = a.scenario.options(&program, a.seconds, triggers)?;
    // Refuse bad options before a file is created for them.
    Scenario::new(&program, &opts)?;
    let format = match a.format {
        FormatArg::Pcm16 => SampleFormat::Pcm16,
        FormatArg::Float32 => SampleFormat::Float32,
    };
    super::refuse_to_overwrite(&a.output, &a.scenario.behaviour)?;
    if let Some(png) = &a.png {
        super::png::check_target(png, &[&a.output, &a.scenario.behaviour])?;
    }
    let mut file = WavFile::create(&a.output, 2, a.rate, format)?;
    let mut sink = Peak {
        inner: &mut file,
        peak: 0.0,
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
    if sink.peak < SILENCE {
        eprintln!("{}", silence_warning(a, &program, untriggered));
    }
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

/// Below −100 dBFS: what a 16-bit file stores as (nearly) all zeros.
const SILENCE: f32 = 1e-5;

/// The warning for a render that came out silent, with the likeliest reason: a
/// behaviour with triggers rendered without `--trigger` (a burst sounds only when
/// triggered; a cycle also runs from its rate parameter, so this is a hint).
fn silence_warning(a: &RenderArgs, program: &animaudio::Program, untriggered: bool) -> String {
    let file = a.scenario.behaviour.display();
    match program.triggers().first() {
        Some(first) if untriggered => format!(
            "warning: {file}: the render is silent, and no --trigger was given (its \
             triggers: {}; for example --trigger {first}@0.1)",
            program.triggers().join(", ")
        ),
        _ => format!("warning: {file}: the render is silent (peak below -100 dBFS)"),
    }
}

/// A sink that passes everything on and keeps the peak magnitude written.
struct Peak<'a> {
    inner: &'a mut dyn animaudio::Sink,
    peak: f32,
}

impl animaudio::Sink for Peak<'_> {
    fn write(&mut self, interleaved: &[f32]) -> Result<(), animaudio::SinkError> {
        self.peak = interleaved.iter().fold(self.peak, |m, s| m.max(s.abs()));
        self.inner.write(interleaved)
    }

    fn finish(&mut self) -> Result<(), animaudio::SinkError> {
        self.inner.finish()
    }
}

// ───────────── SCENE: `render scenes/street.toml -o out.wav` ─────────────

fn render_scene(a: &RenderArgs) -> Result<ExitCode> {
    use animaudio::scene::{EmitterPath, SceneRenderOptions};
    if !a.scenario.triggers.is_empty() {
        anyhow::bail!("--trigger: a scene's triggers are in its file ([[emitter.trigger]])");
    }
    if a.png.is_some() {
        anyhow::bail!("--png: pictures are drawn for behaviours, not scenes");
    }
    let paths = a
        .emitters
        .iter()
        .map(|e| EmitterPath::parse(e).map_err(anyhow::Error::msg))
        .collect::<Result<Vec<_>>>()
        .context("--emitter")?;
    let options = animaudio::CompileOptions {
        sample_rate: f64::from(a.rate),
        quality: a.scenario.quality.into(),
    };
    let scene = a.scenario.compile_scene(&options)?;
    let automation = a
        .scenario
        .params
        .iter()
        .map(|p| scene.parse_param(p))
        .collect::<Result<Vec<_>, _>>()
        .context("--param")?;
    // --ceiling / --no-limiter override the scene's [master.limiter] when given.
    let flags = a.scenario.limiter()?;
    let limiter = (flags != animaudio::LimiterSettings::default()).then_some(flags);
    let opts = SceneRenderOptions {
        seconds: a.seconds,
        paths,
        automation,
        limiter,
    };
    // Refuse bad options before a file is created for them.
    animaudio::scene::render(
        &scene,
        &SceneRenderOptions {
            seconds: 1.0 / f64::from(a.rate),
            ..opts.clone()
        },
        &mut Vec::new(),
        &mut |_, _| {},
    )?;
    let format = match a.format {
        FormatArg::Pcm16 => SampleFormat::Pcm16,
        FormatArg::Float32 => SampleFormat::Float32,
    };
    super::refuse_to_overwrite(&a.output, &a.scenario.behaviour)?;
    let mut sink = WavFile::create(&a.output, 2, a.rate, format)?;
    let summary = animaudio::scene::render(&scene, &opts, &mut sink, &mut |_, _| {})?;
    if summary.clipped_samples > 0 {
        eprintln!(
            "limiter off: {} samples clipped (over full scale)",
            summary.clipped_samples
        );
    }
    Ok(ExitCode::SUCCESS)
}
