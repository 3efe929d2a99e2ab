//! When commands sent between blocks take effect: an instance starts on the next
//! control-period boundary (the renderer's own grid, whatever the block size),
//! while a gain set "as soon as possible" applies from the very next block, even
//! mid-period.

use crate::util;
use crate::util::identical;

use animaudio::engine::{Engine, StartOptions};

use super::{crossfader, settings};

/// Blocks that do not line up with the 64-frame control period.
const ODD: usize = 37;

fn start(engine: &mut Engine, program: &animaudio::Program) -> animaudio::engine::InstanceHandle {
    let id = engine.load(program.clone(), 0).unwrap();
    engine
        .start(
            id,
            StartOptions {
                seed: Some(2),
                ..StartOptions::default()
            },
        )
        .unwrap()
}

#[test]
fn an_instance_started_mid_period_begins_on_the_next_boundary() {
    let dir = util::TempDir::new("engine-timing-start");
    let program = crossfader(&dir);
    let frames = 64 * 100;
    // Started after 37 frames of blocks of 37, and after 64 frames of blocks of 64:
    // both begin at frame 64.
    let run = |block: usize, first: usize| {
        let (mut engine, mut renderer) = Engine::new(settings());
        let mut out = vec![0.0f32; 2 * frames];
        renderer.process(&mut out[..2 * first]);
        start(&mut engine, &program);
        for chunk in out[2 * first..].chunks_mut(2 * block) {
            renderer.process(chunk);
        }
        out
    };
    let on_grid = run(64, 64);
    let odd = run(ODD, ODD);
    assert!(on_grid[..2 * 64].iter().all(|&s| s == 0.0));
    assert!(util::rms(&on_grid) > 1e-3, "it plays");
    assert!(
        identical(&odd, &on_grid),
        "started between blocks of {ODD}, it is not on the 64-frame grid"
    );
}

#[test]
fn a_gain_set_between_blocks_applies_from_the_next_block() {
    let dir = util::TempDir::new("engine-timing-gain");
    let program = crossfader(&dir);
    let (mut engine, mut renderer) = Engine::new(settings());
    let h = start(&mut engine, &program);
    let mut out = vec![0.0f32; 2 * 64 * 20];
    renderer.process(&mut out[..2 * 64 * 10]);
    renderer.process(&mut out[2 * 640..2 * (640 + ODD)]);
    assert!(util::rms(&out[2 * 640..2 * (640 + ODD)]) > 1e-3, "it plays");
    // Mid-period (frame 677): silenced from that very frame, not from 704.
    engine.set_gain(h, 0.0, 0.0).unwrap();
    renderer.process(&mut out[2 * (640 + ODD)..]);
    assert!(
        out[2 * (640 + ODD)..].iter().all(|&s| s == 0.0),
        "the gain waited for the next control period"
    );
}
