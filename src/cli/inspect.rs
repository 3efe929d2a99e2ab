//! `animaudio inspect`: what a WAV, behaviour or patch file holds.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Result;

use animaudio::clip::load_wav;
use animaudio::synth::Patch;
use animaudio::{Behavior, CompileOptions, Program};

use super::{behavior_error, is_patch};

pub(crate) fn run(file: &Path) -> Result<ExitCode> {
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
    if super::is_bundle(file) {
        print!("{}", animaudio::bundle::Bundle::open(file)?.describe());
        return Ok(ExitCode::SUCCESS);
    }
    if animaudio::scene::Scene::is_scene_file(file) {
        // SCENE: what will be built, and what it costs.
        let scene = animaudio::scene::Scene::load(file)
            .and_then(|s| s.compile(&CompileOptions::default()))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        print!("{}", scene.describe());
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
