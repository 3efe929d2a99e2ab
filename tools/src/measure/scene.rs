//! The scene effects' cost for the accuracy report. No effect has quality tiers
//! (Doppler always reads through one cubic reader, the reverb always runs eight
//! lines), so each is one figure: thread-CPU ns per emitter-frame that the effect
//! adds to a scene of [`EMITTERS`] audible car-engine emitters, measured as in
//! `bench_scene` part 1 (runs with and without the effect interleaved, medians).

use std::hint::black_box;
use std::path::{Path, PathBuf};

use animaudio::scene::{CompiledScene, EffectKind, Scene};
use animaudio::CompileOptions;

use super::thread_cpu;

const RATE: f64 = 48_000.0;
/// Audible emitters in each measured scene.
pub const EMITTERS: usize = 16;
/// Frames per `RunningScene::process` call.
pub const BLOCK: usize = 512;

const DECLARE: &str = "[effects.distance]\nmax_m = 500.0\n[effects.air]\n[effects.occlusion]\n\
                       [effects.doppler]\n[effects.pan]\n[effects.reverb]\n";

/// One effect's cost.
pub struct EffectCost {
    pub effect: &'static str,
    /// Added thread-CPU ns per emitter-frame (median of scene-with minus scene-without).
    pub added_ns: f64,
    /// Median of (with / without).
    pub ratio: f64,
}

/// What the runs measured, for the report's method line.
pub struct Run {
    pub seconds: f64,
    pub reps: usize,
    /// ns per emitter-frame of the scene without effects (behaviour and mix).
    pub base_ns: f64,
    pub costs: Vec<EffectCost>,
}

fn scene_text(behaviour: &Path, chain: &str) -> String {
    let mut s = format!("{DECLARE}[master]\nmax_voices = 1024\n");
    for i in 0..EMITTERS {
        let x = 3.0 + (i % 5) as f64;
        s += &format!(
            "[[emitter]]\nname = \"e{i}\"\nbehaviour = {:?}\neffects = [{chain}]\n\
             path = [[0.0, {x}, 0.0, -2.0], [30.0, {}, 0.0, -2.0]]\n\
             occlusion = {{ cutoff_hz = 2000.0 }}\nparams = {{ rpm = {} }}\n",
            behaviour.display(),
            x - 60.0,
            1500 + 200 * (i % 10)
        );
    }
    s
}

fn compile(dir: &Path, name: &str, text: &str) -> Result<CompiledScene, String> {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    Scene::load(&path)
        .and_then(|s| s.compile(&CompileOptions::default()))
        .map_err(|e| e.to_string())
}

/// Thread-CPU seconds to render `seconds` of the scene.
fn once(scene: &CompiledScene, seconds: f64) -> f64 {
    let mut block = vec![0.0f32; 2 * BLOCK];
    let mut running = scene.start();
    let t = thread_cpu();
    for _ in 0..(seconds * RATE) as usize / BLOCK {
        running.process(&mut block);
        black_box(&block);
    }
    thread_cpu() - t
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Every effect in `EffectKind::ALL`, alone, against no effect.
pub fn measure(root: &Path, quick: bool) -> Result<Run, String> {
    let (seconds, reps) = if quick { (0.25, 3) } else { (2.0, 7) };
    let behaviour: PathBuf = root
        .join("behaviors/car_engine.toml")
        .canonicalize()
        .map_err(|e| format!("behaviors/car_engine.toml: {e}"))?;
    let dir = std::env::temp_dir().join(format!("animaudio-report-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let result = (|| {
        let frames = EMITTERS as f64 * seconds * RATE;
        let none = compile(&dir, "none", &scene_text(&behaviour, ""))?;
        let mut base = Vec::new();
        let mut costs = Vec::new();
        for kind in EffectKind::ALL {
            let with = compile(
                &dir,
                kind.name(),
                &scene_text(&behaviour, &format!("{:?}", kind.name())),
            )?;
            let (mut added, mut ratio) = (Vec::new(), Vec::new());
            for _ in 0..reps {
                let a = once(&none, seconds);
                let b = once(&with, seconds);
                base.push(a / frames * 1e9);
                added.push((b - a) / frames * 1e9);
                ratio.push(b / a);
            }
            costs.push(EffectCost {
                effect: kind.name(),
                added_ns: median(added),
                ratio: median(ratio),
            });
        }
        Ok(Run {
            seconds,
            reps,
            base_ns: median(base),
            costs,
        })
    })();
    let _ = std::fs::remove_dir_all(&dir);
    result
}
