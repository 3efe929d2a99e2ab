//! Over the voice cap, instances of equal priority and gain are ranked by how loud
//! they have sounded (the held peak of their output): the one heard is the louder.
//! A peak that reads 0 ranks every such instance alike, and then the slot order
//! decides, so a quiet sound started first would mask a loud one started after.

use crate::util;

use animaudio::engine::{Engine, EngineSettings, StartOptions};

use super::{crossfader, settings};

/// RMS of the last 0.1 s after 0.2 s in blocks of 256 frames, the fixture
/// crossfader started once per `x` (its route `x` → gain spans −12 to 0 dB), at
/// equal priority and gain, with room for one voice.
fn heard(program: &animaudio::Program, xs: &[f64]) -> f64 {
    let x = program.param_id("x").unwrap();
    let (mut engine, mut renderer) = Engine::new(EngineSettings {
        max_voices: 1,
        ..settings()
    });
    let id = engine.load(program.clone(), 0).unwrap();
    for (k, &v) in xs.iter().enumerate() {
        engine
            .start(
                id,
                StartOptions {
                    seed: Some(k as u64 + 1),
                    params: vec![(x, v)],
                    ..StartOptions::default()
                },
            )
            .unwrap();
    }
    let mut out = vec![0.0f32; 2 * 14_400];
    for chunk in out.chunks_mut(2 * 256) {
        renderer.process(chunk);
    }
    let s = engine.stats();
    assert_eq!((s.real, s.virtual_instances), (1, xs.len() as u64 - 1));
    util::rms(&out[2 * 9_600..])
}

#[test]
fn at_equal_priority_and_gain_the_louder_instance_is_the_one_heard() {
    let dir = util::TempDir::new("engine-rank");
    let program = crossfader(&dir);
    let (loud, quiet) = (heard(&program, &[1.0]), heard(&program, &[0.0]));
    let apart = util::db(loud / quiet);
    assert!(
        (apart - 12.0).abs() < 1.0,
        "the fixture's route: {apart:.1} dB"
    );
    // Either start order: the quiet one is the one made virtual.
    for xs in [[0.0, 1.0], [1.0, 0.0]] {
        let got = util::db(heard(&program, &xs) / loud);
        assert!(
            got.abs() < 0.5,
            "started at x = {xs:?}: {got:+.1} dB from the loud one alone"
        );
    }
}
