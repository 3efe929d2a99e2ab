//! Virtual, then resumed, for flows and cycles: particles in flight (and a flow's
//! bed) move on while their instance is virtual, so that on resuming it sounds as
//! the same instance heard all along does, not as one held where it went quiet.
//! (The burst's case is `particles_move_on_while_their_instance_is_virtual`.)

use crate::util;

use animaudio::engine::{Engine, Event, StartOptions};
use animaudio::{CompileOptions, Program, Quality};

use super::settings;

const BLOCK: usize = 256;
/// Frames heard before the instance goes quiet, frames virtual, frames to resume
/// in (a voice choice is made every few blocks), frames compared after.
const HEARD: usize = 2048;
const QUIET: usize = 16_384;
const RESUME: usize = 512;
const AFTER: usize = 4096;

fn render(renderer: &mut animaudio::Renderer, frames: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; 2 * frames];
    for chunk in out.chunks_mut(2 * BLOCK) {
        renderer.process(chunk);
    }
    out
}

/// Error of `x` against `y`, in dB relative to `y`.
fn err_db(x: &[f32], y: &[f32]) -> f64 {
    let d: Vec<f32> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    util::db(util::rms(&d) / util::rms(y))
}

/// Clips a second long, longer than everything the tests render: noise for the
/// particles, a sine at a pitch that does not divide its loop for a bed (so where
/// it is in its loop is audible).
fn clips(dir: &util::TempDir) {
    for i in 0..3u64 {
        util::write_mono(
            &dir.path(&format!("long{i}.wav")),
            &util::noise(48_000, 11 + i, 0.3),
            48_000,
        );
    }
    util::write_mono(
        &dir.path("bed.wav"),
        &util::sine_loop(48_000, 331, 0.2),
        48_000,
    );
}

fn config() -> CompileOptions {
    CompileOptions {
        sample_rate: 48_000.0,
        quality: Quality::Game,
    }
}

/// Play `program` through the engine: `start` sets it going, after [`HEARD`] frames
/// `go_on` runs (no new particles from there on), then the instance is silenced
/// for [`QUIET`] frames (it becomes virtual) and brought back. Returns the [`AFTER`]
/// frames that follow the resume, and the same instance heard all along over the
/// same frames and over the frames where it went quiet.
fn resumed_and_heard(
    program: &Program,
    start: &dyn Fn(&mut animaudio::Instance),
    go_on: &dyn Fn(&mut animaudio::Instance),
    engine_start: &dyn Fn(&mut Engine, animaudio::engine::InstanceHandle),
    engine_go_on: &dyn Fn(&mut Engine, animaudio::engine::InstanceHandle),
) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let (mut engine, mut renderer) = Engine::new(settings());
    let id = engine.load(program.clone(), 0).unwrap();
    let h = engine
        .start(
            id,
            StartOptions {
                seed: Some(9),
                ..StartOptions::default()
            },
        )
        .unwrap();
    engine_start(&mut engine, h);
    render(&mut renderer, HEARD);
    engine_go_on(&mut engine, h);
    engine.set_gain(h, 0.0, 0.0).unwrap();
    let quiet = render(&mut renderer, QUIET);
    assert!(quiet[2 * 512..].iter().all(|&s| s == 0.0), "silenced");
    let events: Vec<_> = engine.update().collect();
    assert!(events.contains(&Event::Virtualised(h)), "{events:?}");
    engine.set_gain(h, 1.0, 0.0).unwrap();
    render(&mut renderer, RESUME);
    let after = render(&mut renderer, AFTER);
    assert!(engine.update().any(|e| e == Event::Resumed(h)));

    let mut all_along = program.instance(9);
    start(&mut all_along);
    let mut heard = util::render_blocks(&mut all_along, HEARD, BLOCK);
    go_on(&mut all_along);
    heard.extend(util::render_blocks(
        &mut all_along,
        QUIET + RESUME + AFTER,
        BLOCK,
    ));
    let in_place = heard[2 * (HEARD + QUIET + RESUME)..].to_vec();
    let held = heard[2 * (HEARD + RESUME)..2 * (HEARD + RESUME + AFTER)].to_vec();
    (after, in_place, held)
}

fn check(name: &str, after: &[f32], in_place: &[f32], held: &[f32]) {
    assert!(util::rms(in_place) > 1e-3, "{name}: silent where compared");
    let (e_place, e_held) = (err_db(after, in_place), err_db(after, held));
    println!("{name}: resumed vs heard all along {e_place:.1} dB; vs held where it went quiet {e_held:.1} dB");
    // The same samples but for rounding in the engine's gain (1 × …): far below
    // -60 dB. Held noise instead is uncorrelated: about +3 dB.
    assert!(
        e_place < -60.0,
        "{name}: did not move on in place: {e_place:.1} dB"
    );
    assert!(
        e_held > -10.0,
        "{name}: the negative control matches: {e_held:.1} dB"
    );
}

#[test]
fn a_flow_resumes_where_it_would_have_been() {
    let dir = util::TempDir::new("engine-resume-flow");
    clips(&dir);
    // 400 arrivals a second at intensity 1 fill the four particles within the first
    // block; at 0 there are none, so after `go_on` only the particles in flight and
    // the bed play, and those must move on while virtual.
    let toml = "algorithm = \"flow\"\nbank = \".\"\n\
                [parameters.intensity]\nmin = 0.0\nmax = 1.0\ndefault = 1.0\nsmoothing_ms = 0.0\n\
                [flow]\nmax_particles = 4\n\
                rate = { parameter = \"intensity\", curve = { to = [0.0, 400.0] } }\n\
                [flow.pool]\nclips = [\"long0\", \"long1\", \"long2\"]\n\
                [flow.bed]\ndrive = \"intensity\"\npitch_follow = false\n\
                [[flow.bed.layer]]\nclip = \"bed\"\nkey = 0.0\n";
    let program = util::compile(&dir, "flow", toml, &config());
    let p = program.param_id("intensity").unwrap();
    let (after, in_place, held) = resumed_and_heard(
        &program,
        &|_| {},
        &|i| i.set_param(p, 0.0).unwrap(),
        &|_, _| {},
        &|e, h| e.set_param(h, p, 0.0, 0.0).unwrap(),
    );
    check("flow", &after, &in_place, &held);
}

#[test]
fn a_cycle_resumes_where_it_would_have_been() {
    let dir = util::TempDir::new("engine-resume-cycle");
    clips(&dir);
    // Triggered steps only: two long particles in flight, none after.
    let toml = "algorithm = \"cycle\"\nbank = \".\"\n[cycle]\nmax_particles = 4\n\
                [[cycle.set]]\n[[cycle.set.side]]\nclips = [\"long0\", \"long1\"]\n\
                choice = \"shuffle\"\n";
    let program = util::compile(&dir, "cycle", toml, &config());
    let step = program.trigger_id("step").unwrap();
    let (after, in_place, held) = resumed_and_heard(
        &program,
        &|i| {
            i.trigger_at(step, 0, 1.0).unwrap();
            i.trigger_at(step, 700, 0.8).unwrap();
        },
        &|_| {},
        &|e, h| {
            e.trigger_at(h, step, 0, 1.0).unwrap();
            e.trigger_at(h, step, 700, 0.8).unwrap();
        },
        &|_, _| {},
    );
    check("cycle", &after, &in_place, &held);
}
