//! Scenes: each effect against its formula or a measured quantity, the virtual
//! emitters, block-size invariance and determinism, the engine's scene commands,
//! and bad scene files.

mod air;
mod cli;
mod distance;
mod doppler;
mod errors;
mod invariance;
mod occlusion;
mod virtual_;

use animaudio::scene::{render, CompiledScene, Scene, SceneRenderOptions};
use animaudio::CompileOptions;

use crate::util::{self, TempDir};

/// A 1 kHz tone, looped seamlessly (100 cycles in 4800 frames at 48 kHz), as a
/// crossfader at its key (pitch ratio 1): `tone.toml` in `dir`.
pub fn write_tone(dir: &TempDir) {
    util::write_mono(
        &dir.path("tone.wav"),
        &util::sine_loop(4800, 100, 0.5),
        48_000,
    );
    std::fs::write(
        dir.path("tone.toml"),
        "algorithm = \"crossfader\"\nbank = \".\"\n\
         [parameters.rpm]\nmin = 500.0\nmax = 8000.0\ndefault = 1000.0\n\
         [crossfader]\ndrive = \"rpm\"\nalign = false\n\
         [[crossfader.layer]]\nclip = \"tone\"\nkey = 1000.0\n",
    )
    .unwrap();
}

/// Write the fixture behaviours (every algorithm) and their clips into `dir`.
pub fn write_fixtures(dir: &TempDir) {
    crate::fixtures::write_clips(dir);
    for (name, toml) in crate::fixtures::behaviours() {
        std::fs::write(dir.path(&format!("{name}.toml")), toml).unwrap();
    }
}

/// Write `text` as `NAME.toml` in `dir`, load and compile it at 48 kHz.
pub fn compile(dir: &TempDir, name: &str, text: &str) -> CompiledScene {
    let path = dir.path(&format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    scene
        .compile(&CompileOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Render `seconds` of a compiled scene into memory.
pub fn render_s(scene: &CompiledScene, seconds: f64) -> Vec<f32> {
    let mut out = Vec::new();
    render(
        scene,
        &SceneRenderOptions::seconds(seconds),
        &mut out,
        &mut |_, _| {},
    )
    .unwrap();
    out
}

/// Left plus right over two: a point source's signal back.
pub fn mono(x: &[f32]) -> Vec<f32> {
    x.chunks_exact(2).map(|f| 0.5 * (f[0] + f[1])).collect()
}
