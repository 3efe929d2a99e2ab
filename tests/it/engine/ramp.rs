//! The engine's ramps, heard: `set_param` over a ramp time moves the parameter as
//! a linear automation of the same span would (the offline renderer is the
//! reference), `set_gain` over a ramp time scales the output along a straight line
//! frame by frame (no steps: no zipper), and both give bit-identical output
//! whatever the caller's block sizes.

use crate::util;
use crate::util::identical;

use animaudio::engine::{Engine, StartOptions};
use animaudio::param::Automation;
use animaudio::{render_offline, Program, RenderOptions, Renderer};

use super::{crossfader, settings};

/// Frames rendered before the ramps are sent, a multiple of every block size used
/// here (and of the 64-frame control period), so the commands reach the renderer
/// at the same frame whatever the blocks.
const LEAD: usize = 4800;
/// Frames rendered in all.
const TOTAL: usize = 28_800;
const BLOCKS: [usize; 5] = [32, 64, 160, 480, 4800];

fn render(renderer: &mut Renderer, frames: usize, block: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; 2 * frames];
    for chunk in out.chunks_mut(2 * block) {
        renderer.process(chunk);
    }
    out
}

/// What the ramps do, sent after [`LEAD`] frames.
#[derive(Clone, Copy)]
struct Ramps {
    /// `x` to this value over this many seconds.
    x: Option<(f64, f64)>,
    /// The instance gain to this value over this many seconds.
    gain: Option<(f32, f64)>,
    /// The master gain to this value over this many seconds.
    master: Option<(f32, f64)>,
}

/// The crossfader through the engine: started with `x` at 0, [`LEAD`] frames, then
/// `ramps`, in blocks of `block` frames.
fn through_engine(program: &Program, ramps: Ramps, block: usize) -> Vec<f32> {
    let (mut engine, mut renderer) = Engine::new(settings());
    let id = engine.load(program.clone(), 0).unwrap();
    let x = program.param_id("x").unwrap();
    let h = engine
        .start(
            id,
            StartOptions {
                seed: Some(3),
                params: vec![(x, 0.0)],
                ..StartOptions::default()
            },
        )
        .unwrap();
    let mut out = render(&mut renderer, LEAD, block);
    engine.update().for_each(drop);
    if let Some((value, s)) = ramps.x {
        engine.set_param(h, x, value, s).unwrap();
    }
    if let Some((gain, s)) = ramps.gain {
        engine.set_gain(h, gain, s).unwrap();
    }
    if let Some((gain, s)) = ramps.master {
        engine.set_master_gain(gain, s).unwrap();
    }
    out.extend(render(&mut renderer, TOTAL - LEAD, block));
    out
}

#[test]
fn a_parameter_ramp_moves_as_the_same_linear_automation_does() {
    let dir = util::TempDir::new("engine-ramp-param");
    let program = crossfader(&dir);
    let rate = program.options().sample_rate;
    let (lead_s, ramp_s) = (LEAD as f64 / rate, 0.25);
    let got = through_engine(
        &program,
        Ramps {
            x: Some((1.0, ramp_s)),
            gain: None,
            master: None,
        },
        64,
    );
    // The reference: x held at 0, then a straight line to 1 over the ramp, per
    // control period through the parameter's smoothing, as the offline renderer
    // applies automation.
    let opts = RenderOptions {
        seconds: TOTAL as f64 / rate,
        seed: 3,
        automation: vec![(
            "x".to_owned(),
            Automation::Breakpoints(vec![(0.0, 0.0), (lead_s, 0.0), (lead_s + ramp_s, 1.0)]),
        )],
        triggers: vec![],
    };
    let want = render_offline(&program, &opts, &mut |_, _| {}).unwrap();
    let err = util::error_db(&got, &want);
    println!("set_param ramp against the linear automation: error {err:.1} dB");
    // The two compute the line's value each period in a different order of
    // operations (rounding in the last place of an f64); anything audible would
    // be above -100 dB.
    assert!(err < -100.0, "error {err:.1} dB against the automation");

    // What a listener hears: x routes to the gain from -12 dB to 0 dB, so the level
    // rises 12 dB over the ramp (the layers' own level moves a little: 0.5 dB).
    let level = |from_s: f64| {
        let a = (from_s * rate) as usize;
        util::db(util::rms(&got[2 * a..2 * (a + 960)]))
    };
    let before = level(lead_s - 0.03);
    let after = level(lead_s + ramp_s + 0.1);
    println!("level before {before:.2} dB, after {after:.2} dB");
    assert!((after - before - 12.0).abs() < 0.5, "{before} -> {after}");
}

#[test]
fn a_gain_ramp_is_a_straight_line_frame_by_frame() {
    let dir = util::TempDir::new("engine-ramp-gain");
    let program = crossfader(&dir);
    let rate = program.options().sample_rate;
    let ramp_s = 0.1;
    let ramp = (ramp_s * rate) as usize;
    let plain = through_engine(
        &program,
        Ramps {
            x: None,
            gain: None,
            master: None,
        },
        64,
    );
    let ramped = through_engine(
        &program,
        Ramps {
            x: None,
            gain: Some((0.25, ramp_s)),
            master: None,
        },
        64,
    );
    assert!(identical(&plain[..2 * LEAD], &ramped[..2 * LEAD]));
    // The gain at each frame is the ratio of the two renders (where the signal is
    // loud enough for the ratio to be exact to f32).
    let mut worst = 0.0f64;
    let mut largest_step = 0.0f64;
    let mut last: Option<(usize, f64)> = None;
    for n in LEAD..TOTAL {
        let (p, r) = (f64::from(plain[2 * n]), f64::from(ramped[2 * n]));
        if p.abs() < 1e-2 {
            continue;
        }
        let g = r / p;
        let t = ((n - LEAD + 1) as f64 / ramp as f64).min(1.0);
        let line = 1.0 - 0.75 * t;
        worst = worst.max((g - line).abs());
        if let Some((m, h)) = last {
            largest_step = largest_step.max((g - h).abs() / (n - m) as f64);
        }
        last = Some((n, g));
    }
    println!(
        "gain ramp 1 -> 0.25 over {ramp} frames: worst distance from the line {worst:.1e}, \
         largest change per frame {largest_step:.2e} (the line's is {:.2e})",
        0.75 / ramp as f64
    );
    // f32 arithmetic on gains near 1: a few ulps, far below one frame's step
    // (1.6e-4); a gain stepped once per 64-frame period would be 64 steps off.
    assert!(worst < 1e-5, "the gain leaves the line by {worst:.1e}");
    assert!(
        largest_step < 1.1 * 0.75 / ramp as f64,
        "the gain jumps by {largest_step:.2e} in a frame: zipper"
    );
}

#[test]
fn parameter_ramps_are_bit_identical_across_block_sizes() {
    let dir = util::TempDir::new("engine-ramp-blocks");
    let program = crossfader(&dir);
    let ramps = Ramps {
        x: Some((1.0, 0.2)),
        gain: None,
        master: None,
    };
    let want = through_engine(&program, ramps, 64);
    let plain = through_engine(
        &program,
        Ramps {
            x: None,
            gain: None,
            master: None,
        },
        64,
    );
    assert!(!identical(&want, &plain), "the ramp changes the output");
    for block in BLOCKS {
        let got = through_engine(&program, ramps, block);
        assert!(
            identical(&got, &want),
            "blocks of {block} with a parameter ramp differ from blocks of 64"
        );
    }
}

/// Blocks of every size against blocks of 64 with `ramps`, which must change the
/// output.
fn assert_identical_across_blocks(program: &Program, ramps: Ramps, what: &str) {
    let want = through_engine(program, ramps, 64);
    let plain = through_engine(
        program,
        Ramps {
            x: ramps.x,
            gain: None,
            master: None,
        },
        64,
    );
    assert!(
        !identical(&want, &plain),
        "the {what} ramp changes the output"
    );
    for block in BLOCKS {
        let got = through_engine(program, ramps, block);
        let err = util::error_db(&got, &want);
        println!("{what} ramp, blocks of {block} against blocks of 64: error {err:.1} dB");
        assert!(
            identical(&got, &want),
            "blocks of {block} with a {what} ramp differ from blocks of 64 by {err:.1} dB"
        );
    }
}

// Found by this test (issue 17): a gain ramp was advanced and interpolated per
// rendered segment in f32, so blocks that split a 64-frame period (32, 160, 480)
// differed from blocks of 64 by -88 dB.
#[test]
fn gain_ramps_are_bit_identical_across_block_sizes() {
    let dir = util::TempDir::new("engine-ramp-gain-blocks");
    let program = crossfader(&dir);
    let ramps = Ramps {
        x: Some((1.0, 0.2)),
        gain: Some((0.3, 0.15)),
        master: None,
    };
    assert_identical_across_blocks(&program, ramps, "gain");
}

#[test]
fn master_gain_ramps_are_bit_identical_across_block_sizes() {
    let dir = util::TempDir::new("engine-ramp-master-blocks");
    let program = crossfader(&dir);
    let ramps = Ramps {
        x: Some((1.0, 0.2)),
        gain: None,
        master: Some((0.4, 0.15)),
    };
    assert_identical_across_blocks(&program, ramps, "master gain");
}

#[test]
fn gain_and_master_ramps_together_are_bit_identical_across_block_sizes() {
    let dir = util::TempDir::new("engine-ramp-both-blocks");
    let program = crossfader(&dir);
    // Ramps of lengths that end mid-period (0.1234 s is 5923.2 frames at 48 kHz).
    let ramps = Ramps {
        x: None,
        gain: Some((0.5, 0.1234)),
        master: Some((0.2, 0.0777)),
    };
    assert_identical_across_blocks(&program, ramps, "gain and master");
}
