//! Many instances mixed in blocks longer than a control period: the renderer may
//! render each instance over the whole rest of a block in one visit when no
//! command falls in it, so the sum of every frame, the gain ramps, an instance
//! fading out and ending mid-block, and commands between blocks must all come out
//! bit for bit as in blocks of one frame.

use crate::fixtures;
use crate::util;
use crate::util::identical;

use animaudio::engine::{Engine, EngineSettings, InstanceHandle, StartOptions, StopMode};
use animaudio::{Program, Quality};

use super::settings;

/// Frames rendered in all.
const TOTAL: u64 = 14_400;

/// What the game sends, and when (renderer frame; every run cuts a block there).
#[derive(Clone, Copy)]
enum Cue {
    /// `x` of instance `i` to `v` over `s` seconds.
    Param(usize, f64, f64),
    /// Fire instance `i`'s first trigger, stamped for frame `at`.
    Trigger(usize, u64),
    /// Instance `i`'s gain to `g` over `s` seconds.
    Gain(usize, f32, f64),
    /// The master gain to `g` over `s` seconds.
    Master(f32, f64),
    /// Stop instance `i`.
    Stop(usize, StopMode),
}

/// Eight instances (two of each fixture behaviour) started before the first block,
/// then `cues`, in blocks of `block` frames cut at each cue's frame.
fn mix(programs: &[(&str, Program)], cues: &[(u64, Cue)], block: u64) -> Vec<f32> {
    let (mut engine, mut renderer) = Engine::new(EngineSettings {
        max_instances: 8,
        max_voices: 8,
        ..settings()
    });
    let mut handles: Vec<(InstanceHandle, &Program)> = Vec::new();
    for k in 0..8 {
        let program = &programs[k % programs.len()].1;
        let id = engine.load(program.clone(), 0).unwrap();
        let x = program.param_id("x").unwrap();
        let h = engine
            .start(
                id,
                StartOptions {
                    seed: Some(k as u64 + 11),
                    gain: 0.3 + 0.1 * k as f32,
                    params: vec![(x, 0.2 + 0.1 * k as f64)],
                    ..StartOptions::default()
                },
            )
            .unwrap();
        handles.push((h, program));
    }
    let mut out = vec![0.0f32; 2 * TOTAL as usize];
    let (mut clock, mut next) = (0u64, 0usize);
    while clock < TOTAL {
        while next < cues.len() && cues[next].0 == clock {
            let send = |e: &mut Engine, cue: Cue| match cue {
                Cue::Param(i, v, s) => {
                    let (h, p) = handles[i];
                    e.set_param(h, p.param_id("x").unwrap(), v, s)
                }
                Cue::Trigger(i, at) => {
                    let (h, p) = handles[i];
                    let t = p.trigger_id(&p.triggers()[0]).unwrap();
                    e.trigger_at(h, t, at, 1.0)
                }
                Cue::Gain(i, g, s) => e.set_gain(handles[i].0, g, s),
                Cue::Master(g, s) => e.set_master_gain(g, s),
                Cue::Stop(i, mode) => e.stop(handles[i].0, mode),
            };
            send(&mut engine, cues[next].1).unwrap();
            next += 1;
        }
        let until = cues.get(next).map_or(TOTAL, |c| c.0);
        let n = block.min(until - clock);
        renderer.process(&mut out[2 * clock as usize..2 * (clock + n) as usize]);
        clock += n;
        engine.update().for_each(drop);
    }
    out
}

#[test]
fn many_instances_mix_bit_identically_in_any_block_size() {
    let dir = util::TempDir::new("engine-mix-blocks");
    let programs = fixtures::programs(&dir, Quality::Game);
    let burst = programs.iter().position(|(n, _)| *n == "burst").unwrap();
    let cycle = programs.iter().position(|(n, _)| *n == "cycle").unwrap();
    // Frames off the 64-frame grid and off every block size below, so commands
    // land mid-period and mid-block.
    let cues = [
        (1280, Cue::Trigger(burst, 1301)),
        (1280, Cue::Trigger(burst + 4, 1337)),
        (1920, Cue::Trigger(cycle, 1990)),
        (2500, Cue::Param(0, 1.0, 0.05)),
        (3001, Cue::Gain(2, 0.05, 0.04)),
        (3001, Cue::Master(0.5, 0.1)),
        (4417, Cue::Stop(0, StopMode::Fade(0.013))),
        (5000, Cue::Stop(3, StopMode::Tail { max_s: 5.0 })),
        (6133, Cue::Stop(5, StopMode::Immediate)),
        (7000, Cue::Gain(6, 1.5, 0.0)),
        (8800, Cue::Master(1.0, 0.02)),
        (9003, Cue::Param(7, 0.0, 0.1)),
    ];
    let want = mix(&programs, &cues, 1);
    assert!(util::rms(&want) > 1e-3, "the mix is silent");
    // The stops are heard (an instance ending mid-block is what the one-visit
    // rendering must get right), so the comparison below covers them.
    let unstopped: Vec<_> = cues
        .iter()
        .copied()
        .filter(|(_, c)| !matches!(c, Cue::Stop(..)))
        .collect();
    let kept = mix(&programs, &unstopped, 64);
    let first_stop = 2 * 4417;
    assert!(identical(&kept[..first_stop], &want[..first_stop]));
    assert!(
        !identical(&kept[first_stop..], &want[first_stop..]),
        "the stops change nothing"
    );
    for block in [7, 64, 100, 256, 512, 4096] {
        let got = mix(&programs, &cues, block);
        assert!(
            identical(&got, &want),
            "blocks of {block} differ from blocks of one frame"
        );
    }
}
