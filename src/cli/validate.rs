//! `animaudio validate`: every problem of behaviour and patch files, with file,
//! line and field.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use animaudio::synth::Patch;
use animaudio::{Behavior, CompileOptions, Program};

use super::is_patch;

pub(crate) fn run(files: &[PathBuf]) -> Result<ExitCode> {
    let mut bad = 0;
    for f in files {
        let result = if animaudio::scene::Scene::is_scene_file(f) {
            // SCENE: the file and every behaviour it names.
            animaudio::scene::Scene::load(f)
                .and_then(|s| s.compile(&CompileOptions::default()).map(|_| ()))
                .map_err(|e| e.diagnostics())
        } else if is_patch(f) {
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
