//! `animaudio inspect`: what a WAV, behaviour or patch file holds, and how loud it is
//! (integrated loudness, ITU-R BS.1770-4: of the WAV, of every clip the patch
//! renders, of a short render of the behaviour).

use std::path::Path;
use std::process::ExitCode;

use anyhow::Result;

use animaudio::clip::load_wav;
use animaudio::synth::{Patch, SynthOptions};
use animaudio::{
    render_offline, Behavior, CompileOptions, LoudnessMeter, Program, RenderOptions, Trigger,
};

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
        let planar: Vec<&[f32]> = clip.channels.iter().map(Vec::as_slice).collect();
        println!(
            "  loudness     {}",
            lufs(LoudnessMeter::integrated(&planar, clip.sample_rate))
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
        let patch = Patch::load(file)?;
        print!("{}", patch.describe());
        let mut each = Vec::new();
        for r in patch.render(&SynthOptions::default())? {
            let planar: Vec<&[f32]> = r.clip.channels.iter().map(Vec::as_slice).collect();
            if let Some(l) = LoudnessMeter::integrated(&planar, r.clip.sample_rate) {
                each.push(l);
            }
        }
        each.sort_by(f64::total_cmp);
        match (each.first(), each.last()) {
            (Some(lo), Some(hi)) => println!(
                "  loudness     {lo:.1} .. {hi:.1} LUFS over {} clip(s), median {:.1} (integrated, rendered)",
                each.len(),
                each[each.len() / 2]
            ),
            _ => println!("  loudness     silent"),
        }
        return Ok(ExitCode::SUCCESS);
    }
    let behavior = Behavior::load(file).map_err(behavior_error)?;
    let program =
        Program::compile(&behavior, &CompileOptions::default()).map_err(behavior_error)?;
    print!("{}", program.describe());
    println!("{}", behaviour_loudness(&program)?);
    Ok(ExitCode::SUCCESS)
}

/// How long a render `inspect` measures, seconds.
const RENDER_S: f64 = 10.0;

/// The integrated loudness of a render at the defaults (seed 0), the first trigger
/// (if any) fired at 0.1 s at intensity 1.
fn behaviour_loudness(program: &Program) -> Result<String> {
    let triggered = !program.triggers().is_empty();
    let opts = RenderOptions {
        seconds: RENDER_S,
        seed: 0,
        automation: Vec::new(),
        triggers: if triggered {
            vec![Trigger {
                name: None,
                seconds: 0.1,
                intensity: 1.0,
            }]
        } else {
            Vec::new()
        },
    };
    let out = render_offline(program, &opts, &mut |_, _| {})?;
    let left: Vec<f32> = out.iter().step_by(2).copied().collect();
    let right: Vec<f32> = out.iter().skip(1).step_by(2).copied().collect();
    let l = LoudnessMeter::integrated(&[&left, &right], program.options().sample_rate);
    Ok(format!(
        "loudness: {} ({RENDER_S} s at the defaults, seed 0{})",
        lufs(l),
        if triggered {
            ", the first trigger at 0.1 s, intensity 1"
        } else {
            ""
        }
    ))
}

fn lufs(l: Option<f64>) -> String {
    l.map_or_else(
        || "silent".to_owned(),
        |l| format!("{l:.1} LUFS (integrated, ITU-R BS.1770-4)"),
    )
}
