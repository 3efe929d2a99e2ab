//! `animaudio synth`: a physical-modelling patch to WAV clips.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;

use animaudio::clip::Clip;
use animaudio::sink::{write_wav, SampleFormat};
use animaudio::synth::{Patch, Rendered, SynthOptions};

use super::args::QualityArg;

#[derive(clap::Args)]
pub(crate) struct SynthArgs {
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

pub(crate) fn run(a: &SynthArgs) -> Result<ExitCode> {
    let patch = Patch::load(&a.patch)?;
    let opts = SynthOptions {
        variations: a.variations,
        seed: a.seed,
        quality: a.quality.map(Into::into),
        model_level: false,
    };
    let stem = a
        .output
        .file_stem()
        .map_or_else(|| patch.name.clone(), |s| s.to_string_lossy().into_owned());
    // One take on its own is written under the output's name; more are named
    // beside it. Whether there are more is known once the first variation is done,
    // so the first variation's takes wait for the second (or the end).
    let several = opts.variations.unwrap_or(patch.file.variations) > 1;
    let mut held: Vec<Rendered> = Vec::new();
    let write = |t: &Rendered, single: bool| -> Result<()> {
        let name = if single {
            a.output.clone()
        } else {
            let tail = t.stem.strip_prefix(&patch.name).unwrap_or(&t.stem);
            a.output.with_file_name(format!("{stem}{tail}.wav"))
        };
        super::refuse_to_overwrite(&name, &a.patch)?;
        write_clip(&name, &t.clip)?;
        let peak = t.clip.peak();
        println!(
            "{}: {:.3} s, peak {:.2} dBFS",
            name.display(),
            t.clip.seconds(),
            20.0 * f64::from(peak.max(1e-10)).log10()
        );
        let clipped = t
            .clip
            .channels
            .iter()
            .flatten()
            .filter(|s| s.abs() > 32_767.0 / 32_768.0)
            .count();
        if clipped > 0 {
            eprintln!(
                "warning: {}: {clipped} of {} samples clipped in 16-bit PCM (peak {:.2} dBFS); set the patch's peak_db to normalise",
                name.display(),
                t.clip.channels.iter().map(Vec::len).sum::<usize>(),
                20.0 * f64::from(peak).log10()
            );
        }
        Ok(())
    };
    patch.render_each(&opts, &mut |t| -> Result<()> {
        if several {
            write(&t, false)
        } else {
            held.push(t);
            Ok(())
        }
    })?;
    let single = held.len() == 1;
    for t in &held {
        write(t, single)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Write a clip as 16-bit PCM (planar channels interleaved), atomically.
fn write_clip(path: &Path, clip: &Clip) -> Result<()> {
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
