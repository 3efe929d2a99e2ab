//! A playing scene never allocates on the audio side: the renderer mixes a scene
//! with every effect and algorithm while the game moves the listener and the
//! emitters (in and out of range, so they go virtual and resume), occludes them,
//! fires triggers, sets parameters and replaces the scene.

use animaudio::engine::{Engine, EngineSettings};
use animaudio::scene::{occlusion::Occlusion, Listener, Scene, SceneCommand, Vec3};
use animaudio::CompileOptions;

use crate::alloc_guard::allocations;
use crate::fixtures;
use crate::util;

const SCENE: &str = r#"
[effects.distance]
max_m = 40.0
[effects.air]
[effects.occlusion]
[effects.doppler]
[effects.pan]
[effects.reverb]
[master]
max_voices = 3
[[emitter]]
name = "drone"
behaviour = "crossfader.toml"
effects = ["doppler", "distance", "air", "occlusion", "pan", "reverb"]
path = [[0.0, -60.0, 0.0, -4.0], [4.0, 60.0, 0.0, -4.0]]
[[emitter.bind]]
from = "speed"
param = "rpm"
range = [0.0, 40.0]
to = [1000.0, 3000.0]
[[emitter]]
name = "burst"
behaviour = "burst.toml"
effects = ["distance", "occlusion", "pan", "reverb"]
position = [3.0, 0.0, 2.0]
[[emitter.trigger]]
at_s = 0.3
[[emitter]]
name = "bed"
behaviour = "flow.toml"
effects = ["doppler", "air", "reverb"]
velocity = [2.0, 0.0, 0.0]
[[emitter]]
name = "steps"
behaviour = "cycle.toml"
effects = ["distance", "pan"]
position = [-2.0, 0.0, 0.0]
[[emitter.trigger]]
at_s = 0.1
name = "fire"
"#;

#[test]
fn a_playing_scene_never_allocates() {
    let dir = util::TempDir::new("scene-noalloc");
    fixtures::write_clips(&dir);
    for (name, toml) in fixtures::behaviours() {
        std::fs::write(dir.path(&format!("{name}.toml")), toml).unwrap();
    }
    std::fs::write(dir.path("s.toml"), SCENE).unwrap();
    let scene = Scene::load(dir.path("s.toml"))
        .unwrap()
        .compile(&CompileOptions::default())
        .unwrap();
    let (mut engine, mut renderer) = Engine::new(EngineSettings {
        command_capacity: 4096,
        ..EngineSettings::default()
    });
    engine.play_scene(&scene).unwrap();
    let ids: Vec<_> = scene
        .emitter_names()
        .map(|n| scene.emitter_id(n).unwrap())
        .collect();
    let mut block = vec![0.0f32; 2 * 512];
    let mut total = 0;
    let mut heard = false;
    for round in 0..400u64 {
        // Game side (allocation allowed).
        let t = round as f64 * 0.01;
        let _ = engine.set_listener(Listener {
            position: Vec3::new(t.sin(), 0.0, 0.0),
            forward: Vec3::new(t.sin(), 0.0, -1.0),
            ..Listener::default()
        });
        let e = ids[round as usize % ids.len()];
        // In range and far out of it in turn: virtual and back.
        let far = if (round / 40) % 2 == 0 { 3.0 } else { 400.0 };
        let _ = engine.move_emitter(e, Vec3::new(far, 0.0, -1.0), Vec3::new(-10.0, 0.0, 0.0));
        let _ = engine.set_occlusion(
            e,
            Occlusion {
                gain_db: -((round % 13) as f64),
                cutoff_hz: 300.0 + 100.0 * (round % 50) as f64,
            },
        );
        let p = scene.program(e);
        if let Some(name) = p.triggers().first() {
            let _ = engine.scene_at(
                SceneCommand::Trigger {
                    emitter: e,
                    trigger: p.trigger_id(name).unwrap(),
                    intensity: 1.0,
                },
                engine.frames_rendered() + 100,
            );
        }
        if let Some((name, _)) = p.params().first() {
            let _ = engine.scene(SceneCommand::SetParam {
                emitter: e,
                param: p.param_id(name).unwrap(),
                value: 0.3,
            });
        }
        if round == 200 {
            engine.play_scene(&scene).unwrap();
        }
        // Audio side: must never allocate.
        let frames = [240, 1, 7, 64, 256, 512][round as usize % 6];
        total += allocations(|| renderer.process(&mut block[..2 * frames]));
        heard |= block[..2 * frames].iter().any(|&s| s != 0.0);
        let _ = engine.update();
    }
    assert_eq!(
        total, 0,
        "the renderer allocated {total} times with a scene"
    );
    assert!(heard, "the scene was silent");
}
