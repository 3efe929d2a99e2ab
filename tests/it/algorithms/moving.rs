//! Block-size independence while parameters move: every algorithm of the shared
//! fixtures, its triggers, and `x` (which drives each) changed three times during
//! the render at frames no block size lines up with. The parameter smoothing runs
//! across blocks of 1, 7, 64 and 512 frames alike; the render with moves must differ
//! from the one without, so the smoothing is heard.

use crate::fixtures;
use crate::util::{check_block_invariance_moving, Move, TempDir};

use animaudio::Quality;

fn moving(algorithm: &str) {
    let dir = TempDir::new("moving-blocks");
    for (name, program) in fixtures::programs(&dir, Quality::Game) {
        if name != algorithm {
            continue;
        }
        let rate = program.options().sample_rate;
        let x = program.param_id("x").unwrap();
        let (_, triggers) = fixtures::scenario(name);
        let frames = 20_000;
        let triggers: Vec<_> = triggers
            .iter()
            .map(|t| {
                let id = program.trigger_id(t.name.as_deref().unwrap()).unwrap();
                (id, (t.seconds * rate).round() as u64, t.intensity)
            })
            .filter(|t| t.1 < frames as u64)
            .collect();
        // A cycle and a flow run by themselves; the burst needs its hit.
        let moves = [(1_501, 0.9), (4_099, 0.1), (9_003, 0.8)].map(|(at, value)| Move {
            at,
            param: x,
            value,
        });
        println!("{name}: {} triggers, {} moves", triggers.len(), moves.len());
        check_block_invariance_moving(
            &program,
            5,
            frames,
            &|inst| {
                inst.jump_param(x, 0.3).unwrap();
                for &(id, at, i) in &triggers {
                    inst.trigger_at(id, at, i).unwrap();
                }
            },
            &moves,
        );
    }
}

#[test]
fn a_burst_with_moving_parameters_is_block_size_independent() {
    moving("burst");
}

#[test]
fn a_flow_with_moving_parameters_is_block_size_independent() {
    moving("flow");
}

#[test]
fn a_cycle_with_moving_parameters_is_block_size_independent() {
    moving("cycle");
}

#[test]
fn a_crossfader_with_moving_parameters_is_block_size_independent() {
    moving("crossfader");
}
