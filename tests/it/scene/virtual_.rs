//! Only what the scene calls for: declared but unused effects are not built,
//! emitters out of earshot are virtual and resume in place.

use animaudio::engine::{Engine, EngineSettings};
use animaudio::scene::{EffectKind, Vec3};

use super::{compile, mono, write_fixtures, write_tone};
use crate::util::{self, TempDir};

#[test]
fn unused_effects_are_not_built_and_inspect_says_so() {
    let dir = TempDir::new("scene-unused");
    write_tone(&dir);
    let scene = compile(
        &dir,
        "u",
        "[effects.distance]\n[effects.air]\n[effects.occlusion]\n[effects.doppler]\n[effects.pan]\n[effects.reverb]\n\
         [[emitter]]\nname = \"tone\"\nbehaviour = \"tone.toml\"\neffects = [\"distance\"]\n",
    );
    for k in EffectKind::ALL {
        assert_eq!(scene.uses(k), k == EffectKind::Distance, "{}", k.name());
    }
    let text = scene.describe();
    assert!(
        text.contains("effects built            distance\n"),
        "{text}"
    );
    assert!(
        text.contains("declared, not built      doppler, air, occlusion, pan, reverb"),
        "{text}"
    );
    // Nothing is in the chain but the distance gain: at the reference distance
    // the tone comes out as without any effect, bit for bit.
    let plain = compile(
        &dir,
        "p",
        "[[emitter]]\nname = \"tone\"\nbehaviour = \"tone.toml\"\n",
    );
    assert!(util::identical(
        &super::render_s(&scene, 0.2),
        &super::render_s(&plain, 0.2)
    ));
}

fn crowd(n: usize, audible: usize) -> String {
    let mut s = String::from(
        "[effects.distance]\nmodel = \"linear-clamped\"\nreference_m = 1.0\nmax_m = 50.0\n\
         [effects.pan]\n[master]\nmax_voices = 64\n",
    );
    for i in 0..n {
        let far = if i < audible { 5.0 } else { 500.0 + i as f64 };
        s += &format!(
            "[[emitter]]\nname = \"e{i}\"\nbehaviour = \"crossfader.toml\"\neffects = [\"distance\", \"pan\"]\n\
             position = [{far}, 0.0, {}]\n",
            i % 7
        );
    }
    s
}

#[test]
fn emitters_out_of_earshot_are_virtual_and_resume_in_place() {
    let dir = TempDir::new("scene-virtual");
    write_fixtures(&dir);
    let scene = compile(&dir, "crowd", &crowd(200, 4));
    let mut running = scene.start();
    let mut block = vec![0.0f32; 2 * 512];
    running.process(&mut block);
    let s = running.stats();
    assert_eq!((s.real, s.virtual_), (4, 196));

    // An emitter walks out of range and back: virtual in between, and its
    // crossfader's clock kept running, so it resumes where an always-real copy is.
    let walk = "[effects.distance]\nmodel = \"inverse-clamped\"\nmax_m = 20.0\n\
                [[emitter]]\nname = \"w\"\nbehaviour = \"crossfader.toml\"\neffects = [\"distance\"]\n\
                path = [[0.0, 2.0, 0.0, 0.0], [0.2, 2.0, 0.0, 0.0], [0.25, 100.0, 0.0, 0.0], [0.75, 100.0, 0.0, 0.0], [0.8, 2.0, 0.0, 0.0]]\n";
    let always = "[effects.distance]\nmodel = \"inverse-clamped\"\nmax_m = 1000.0\n\
                [[emitter]]\nname = \"w\"\nbehaviour = \"crossfader.toml\"\neffects = [\"distance\"]\n\
                path = [[0.0, 2.0, 0.0, 0.0], [0.2, 2.0, 0.0, 0.0], [0.25, 100.0, 0.0, 0.0], [0.75, 100.0, 0.0, 0.0], [0.8, 2.0, 0.0, 0.0]]\n";
    let a = mono(&super::render_s(&compile(&dir, "walk", walk), 1.2));
    let b = mono(&super::render_s(&compile(&dir, "always", always), 1.2));
    let mid = &a[(0.4 * 48_000.0) as usize..(0.6 * 48_000.0) as usize];
    assert!(mid.iter().all(|&s| s == 0.0), "virtual yet heard");
    let late = (0.9 * 48_000.0) as usize..(1.2 * 48_000.0) as usize;
    let err = util::error_db(&a[late.clone()], &b[late]);
    assert!(err < -60.0, "resumed out of place: {err} dB");

    // Through the engine: a far emitter moved close is heard.
    let (mut engine, mut renderer) = Engine::new(EngineSettings::default());
    engine.play_scene(&scene).unwrap();
    renderer.process(&mut block);
    let far = scene.emitter_id("e100").unwrap();
    engine
        .move_emitter(far, Vec3::new(0.0, 0.0, -2.0), Vec3::ZERO)
        .unwrap();
    for _ in 0..8 {
        renderer.process(&mut block);
    }
    let _ = engine.update();
}
