//! The real-time engine: determinism against the offline renderer, handles,
//! a full queue, stop modes, gains, and virtual instances.

use crate::fixtures;
use crate::util;
use crate::util::identical;

use animaudio::engine::{Engine, EngineError, EngineSettings, Event, StartOptions, StopMode};
use animaudio::{render_offline, LimiterSettings, Program, Quality, RenderOptions};

/// The tests' engine. The output limiter is off: these tests compare the mix with
/// instances rendered alone, sample for sample at the same frames, which the
/// limiter's lookahead delay would shift. The identity test below turns it on.
pub(super) fn settings() -> EngineSettings {
    EngineSettings {
        max_instances: 16,
        max_voices: 16,
        limiter: LimiterSettings {
            enabled: false,
            ..LimiterSettings::default()
        },
        ..EngineSettings::default()
    }
}

fn render(renderer: &mut animaudio::Renderer, frames: usize, block: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; 2 * frames];
    for chunk in out.chunks_mut(2 * block) {
        renderer.process(chunk);
    }
    out
}

/// Drive `program` through the engine with the commands `render_offline` applies,
/// at the same frames, in blocks of `block` frames. The output limiter's latency is
/// dropped from the front (the engine renders that much longer), as offline render
/// does, so the two line up.
fn through_engine(program: &Program, seconds: f64, seed: u64, block: usize) -> Vec<f32> {
    let rate = program.options().sample_rate;
    let (mut engine, mut renderer) = Engine::new(EngineSettings {
        limiter: LimiterSettings::default(),
        ..settings()
    });
    let latency = renderer.latency_frames();
    assert!(latency > 0, "the limiter is on by default");
    let total = (seconds * rate).round() as usize + latency;
    let fixtures::Started {
        handle: h,
        params: autos,
        triggers: trig,
    } = fixtures::start(&mut engine, program, seconds, seed);
    let mut out = vec![0.0f32; 2 * total];
    let mut done = 0u64;
    // The game sends each control period's commands before the renderer starts it
    // (a command for a period already begun takes effect from the next one).
    let (mut frame, mut next_trigger) = (0u64, 0usize);
    for chunk in out.chunks_mut(2 * block) {
        let end = done + (chunk.len() / 2) as u64;
        let horizon = end.next_multiple_of(64);
        while frame < horizon || (next_trigger < trig.len() && trig[next_trigger].0 < horizon) {
            if next_trigger < trig.len() && trig[next_trigger].0 < frame.min(horizon) {
                let (at, id, i) = trig[next_trigger];
                engine.trigger_at(h, id, at, i).unwrap();
                next_trigger += 1;
            } else if frame < horizon {
                for (p, a) in &autos {
                    engine
                        .set_param_at(h, *p, a.value_at(frame as f64 / rate, seconds), 0.0, frame)
                        .unwrap();
                }
                frame += 64;
            } else {
                break;
            }
        }
        renderer.process(chunk);
        done = end;
        engine.update().for_each(drop);
    }
    out.drain(..2 * latency);
    out
}

#[test]
fn the_engine_is_bit_identical_to_the_offline_render() {
    let dir = util::TempDir::new("engine-det");
    for (name, program) in fixtures::programs(&dir, Quality::Game) {
        let (automation, triggers) = fixtures::scenario(name);
        let opts = RenderOptions {
            seconds: 1.5,
            seed: 7,
            automation,
            triggers,
        };
        let want = render_offline(&program, &opts, &mut |_, _| {}).unwrap();
        assert!(
            util::rms(&want) > 1e-3,
            "{name}: the offline render is silent"
        );
        for block in [64, 240, 256, 37] {
            let got = through_engine(&program, 1.5, 7, block);
            assert!(
                identical(&got, &want),
                "{name}: blocks of {block} through the engine differ from render_offline"
            );
        }
    }
}

pub(super) fn crossfader(dir: &util::TempDir) -> Program {
    fixtures::programs(dir, Quality::Draft)
        .into_iter()
        .find(|(n, _)| *n == "crossfader")
        .unwrap()
        .1
}

#[test]
fn finished_instances_make_their_handles_stale() {
    let dir = util::TempDir::new("engine-stale");
    let program = crossfader(&dir);
    let rpm = program.param_id("rpm").unwrap();
    let (mut engine, mut renderer) = Engine::new(EngineSettings {
        max_instances: 1,
        ..settings()
    });
    let id = engine.load(program, 0).unwrap();
    let a = engine.start(id, StartOptions::default()).unwrap();
    assert!(matches!(
        engine.start(id, StartOptions::default()),
        Err(EngineError::TooManyInstances(1))
    ));
    render(&mut renderer, 1024, 256);
    engine.stop(a, StopMode::Immediate).unwrap();
    let out = render(&mut renderer, 1024, 256);
    let events: Vec<_> = engine.update().collect();
    assert_eq!(events, vec![Event::Finished(a)]);
    assert!(
        out[2 * 512..].iter().all(|&s| s == 0.0),
        "silent after the declick"
    );
    assert_eq!(
        engine.set_param(a, rpm, 3000.0, 0.0),
        Err(EngineError::StaleHandle)
    );
    // The slot is reused under a new generation; the old handle stays stale.
    let b = engine.start(id, StartOptions::default()).unwrap();
    assert_ne!(a, b);
    assert_eq!(
        engine.stop(a, StopMode::Immediate),
        Err(EngineError::StaleHandle)
    );
    assert!(engine.set_param(b, rpm, 3000.0, 0.0).is_ok());
    assert!(matches!(
        engine.set_param(b, rpm, f64::NAN, 0.0),
        Err(EngineError::Param(_))
    ));
}

#[test]
fn a_full_queue_is_an_error_not_a_block() {
    let dir = util::TempDir::new("engine-full");
    let program = crossfader(&dir);
    let rpm = program.param_id("rpm").unwrap();
    let (mut engine, mut renderer) = Engine::new(EngineSettings {
        command_capacity: 100,
        ..settings()
    });
    let id = engine.load(program, 0).unwrap();
    let h = engine.start(id, StartOptions::default()).unwrap();
    let mut refused = 0;
    for i in 0..1000 {
        match engine.set_param(h, rpm, 1000.0 + f64::from(i), 0.0) {
            Ok(()) => {}
            Err(EngineError::QueueFull(100)) => refused += 1,
            Err(e) => panic!("{e}"),
        }
    }
    assert_eq!(refused, 901, "99 commands fit beside the start");
    assert_eq!(engine.stats().commands_refused, 901);
    render(&mut renderer, 256, 256);
    assert_eq!(engine.stats().commands_applied, 100);
    assert!(engine.set_param(h, rpm, 5000.0, 0.0).is_ok(), "room again");
}

#[test]
fn stop_modes_fade_declick_and_let_a_tail_play() {
    let dir = util::TempDir::new("engine-stop");
    let programs = fixtures::programs(&dir, Quality::Draft);
    let get = |n: &str| programs.iter().find(|(k, _)| *k == n).unwrap().1.clone();
    let (mut engine, mut renderer) = Engine::new(settings());
    let xf = engine.load(get("crossfader"), 0).unwrap();
    // A fade of 100 ms: the level falls smoothly to silence in 4800 frames.
    let h = engine.start(xf, StartOptions::default()).unwrap();
    render(&mut renderer, 4800, 256);
    engine.stop(h, StopMode::Fade(0.1)).unwrap();
    let out = render(&mut renderer, 9600, 256);
    let left = util::channel(&out, 0);
    let first = util::rms(&left[..960]);
    let late = util::rms(&left[3600..4560]);
    assert!(late < first * 0.4, "the fade falls: {first} → {late}");
    assert!(left[4800 + 256..].iter().all(|&s| s == 0.0));
    assert_eq!(
        engine.update().collect::<Vec<_>>(),
        vec![Event::Finished(h)]
    );

    // A held cycle stopped with a tail: released, its stop clip plays, then it ends.
    let cy = engine.load(get("cycle"), 0).unwrap();
    let program = engine.program(cy).clone();
    let fire = program.trigger_id("fire").unwrap();
    let h = engine.start(cy, StartOptions::default()).unwrap();
    engine.trigger(h, fire, 1.0).unwrap();
    render(&mut renderer, 24_000, 256);
    engine.stop(h, StopMode::Tail { max_s: 5.0 }).unwrap();
    let out = render(&mut renderer, 48_000, 256);
    let events: Vec<_> = engine.update().collect();
    assert_eq!(events, vec![Event::Finished(h)], "the tail ended by itself");
    let sounding = out.iter().rposition(|&s| s != 0.0).unwrap_or(0) / 2;
    assert!(
        sounding > 1000 && sounding < 24_000,
        "tail of {sounding} frames"
    );
}

#[test]
fn master_and_instance_gains_scale_the_output() {
    let dir = util::TempDir::new("engine-gain");
    let program = crossfader(&dir);
    let mut outs = Vec::new();
    for (gain, master) in [(1.0, 1.0), (0.5, 1.0), (1.0, 0.25)] {
        let (mut engine, mut renderer) = Engine::new(settings());
        let id = engine.load(program.clone(), 0).unwrap();
        engine
            .start(
                id,
                StartOptions {
                    seed: Some(3),
                    gain,
                    ..StartOptions::default()
                },
            )
            .unwrap();
        engine.set_master_gain(master, 0.0).unwrap();
        outs.push(util::rms(&render(&mut renderer, 4800, 256)));
    }
    assert!((outs[1] / outs[0] - 0.5).abs() < 1e-4, "{outs:?}");
    assert!((outs[2] / outs[0] - 0.25).abs() < 1e-4, "{outs:?}");
}

#[test]
fn over_the_cap_the_lowest_priority_becomes_virtual_and_resumes_in_place() {
    let dir = util::TempDir::new("engine-virtual");
    let program = crossfader(&dir);
    let (mut engine, mut renderer) = Engine::new(EngineSettings {
        max_voices: 2,
        ..settings()
    });
    let id = engine.load(program.clone(), 5).unwrap();
    let start = |e: &mut Engine, seed, priority| {
        e.start(
            id,
            StartOptions {
                seed: Some(seed),
                priority: Some(priority),
                ..StartOptions::default()
            },
        )
        .unwrap()
    };
    let a = start(&mut engine, 1, 9);
    let b = start(&mut engine, 2, 8);
    let low = start(&mut engine, 3, 1);
    let mixed = render(&mut renderer, 4800, 256);
    assert_eq!(
        engine.update().collect::<Vec<_>>(),
        vec![Event::Virtualised(low)]
    );
    let s = engine.stats();
    assert_eq!((s.real, s.virtual_instances), (2, 1));
    // What is heard is exactly the two real instances.
    let mut ia = program.instance(1);
    let mut ib = program.instance(2);
    let want: Vec<f32> = util::render_blocks(&mut ia, 4800, 256)
        .iter()
        .zip(util::render_blocks(&mut ib, 4800, 256))
        .map(|(x, y)| x + y)
        .collect();
    assert!(identical(&mixed, &want));
    // Stop the real instances: once they have faded out, the virtual one resumes
    // in place: its clock ran on while it was virtual, so what it plays now is what
    // it would have played had it been rendered all along (its phase-locked layers
    // re-enter on the shared clock), not its first frames again.
    engine.stop(a, StopMode::Immediate).unwrap();
    engine.stop(b, StopMode::Immediate).unwrap();
    render(&mut renderer, 256, 256);
    let after = render(&mut renderer, 4096, 256);
    let events: Vec<_> = engine.update().collect();
    assert!(events.contains(&Event::Resumed(low)), "{events:?}");
    let mut il = program.instance(3);
    let all_along = util::render_blocks(&mut il, 5056 + 4096, 256);
    let in_place = &all_along[2 * 5056..];
    let err = |x: &[f32], y: &[f32]| {
        let d: Vec<f32> = x.iter().zip(y).map(|(a, b)| a - b).collect();
        util::db(util::rms(&d) / util::rms(y))
    };
    // Skip the first period (the re-entering layers ramp in from their old gains).
    let e_place = err(&after[128..], &in_place[128..]);
    let e_restart = err(
        &after[128..],
        &util::render_blocks(&mut program.instance(3), 4096, 256)[128..],
    );
    println!("resumed vs rendered all along: {e_place:.1} dB; vs restarted: {e_restart:.1} dB");
    assert!(e_place < -40.0, "resumed in place: error {e_place:.1} dB");
    assert!(e_restart > -10.0, "not restarted: {e_restart:.1} dB");
}

#[test]
fn inaudible_instances_are_virtual_and_cost_nothing() {
    let dir = util::TempDir::new("engine-inaudible");
    let program = crossfader(&dir);
    let (mut engine, mut renderer) = Engine::new(settings());
    let id = engine.load(program, 0).unwrap();
    let h = engine
        .start(
            id,
            StartOptions {
                gain: 0.0,
                ..StartOptions::default()
            },
        )
        .unwrap();
    let out = render(&mut renderer, 2048, 256);
    assert!(out.iter().all(|&s| s == 0.0));
    assert_eq!(
        engine.update().collect::<Vec<_>>(),
        vec![Event::Virtualised(h)]
    );
    engine.set_gain(h, 1.0, 0.01).unwrap();
    let out = render(&mut renderer, 2048, 256);
    assert!(util::rms(&out) > 0.01);
    assert_eq!(engine.update().collect::<Vec<_>>(), vec![Event::Resumed(h)]);
}

#[test]
fn tails_end_in_exact_silence_without_denormals() {
    let dir = util::TempDir::new("engine-denormal");
    for (name, program) in fixtures::programs(&dir, Quality::Game) {
        let (mut engine, mut renderer) = Engine::new(settings());
        let id = engine.load(program.clone(), 0).unwrap();
        let h = engine.start(id, StartOptions::default()).unwrap();
        for t in program.triggers() {
            engine
                .trigger(h, program.trigger_id(t).unwrap(), 1.0)
                .unwrap();
        }
        let mut out = render(&mut renderer, 24_000, 256);
        engine.stop(h, StopMode::Tail { max_s: 0.5 }).unwrap();
        out.extend(render(&mut renderer, 96_000, 256));
        let events: Vec<_> = engine.update().collect();
        assert!(events.contains(&Event::Finished(h)), "{name}: {events:?}");
        let subnormal = out.iter().filter(|s| s.is_subnormal()).count();
        assert_eq!(subnormal, 0, "{name}: {subnormal} denormal samples");
        let last = out.iter().rposition(|&s| s != 0.0).unwrap_or(0) / 2;
        assert!(
            last < 24_000 + 24_000 + 512,
            "{name}: sound until frame {last}"
        );
        assert!(
            out[..2 * 24_000].iter().any(|&s| s != 0.0),
            "{name}: silent"
        );
    }
}

/// Only a cycle has a trigger that is held: a burst stopped with a tail releases
/// nothing, so it fires no second burst. The burst has ended (1 s of silence after
/// one trigger) when it is stopped; everything after the stop is exact silence and
/// the instance finishes.
#[test]
fn a_burst_stopped_with_a_tail_fires_nothing_more() {
    let dir = util::TempDir::new("engine-burst-tail");
    let programs = fixtures::programs(&dir, Quality::Game);
    let program = &programs.iter().find(|(n, _)| *n == "burst").unwrap().1;
    let (mut engine, mut renderer) = Engine::new(settings());
    let id = engine.load(program.clone(), 0).unwrap();
    let h = engine.start(id, StartOptions::default()).unwrap();
    let t = program.triggers()[0].clone();
    engine
        .trigger(h, program.trigger_id(&t).unwrap(), 1.0)
        .unwrap();
    let burst = render(&mut renderer, 96_000, 256);
    let heard = burst.iter().rposition(|&s| s != 0.0).unwrap_or(0) / 2;
    assert!(
        heard > 0 && heard < 48_000,
        "the burst sounds, then ends: {heard}"
    );
    engine.stop(h, StopMode::Tail { max_s: 2.0 }).unwrap();
    let tail = render(&mut renderer, 96_000, 256);
    let loud = tail.iter().filter(|&&s| s != 0.0).count();
    assert_eq!(loud, 0, "{loud} samples sound after the stop");
    assert!(engine.update().any(|e| e == Event::Finished(h)));
}

/// A particle sounding when its instance goes virtual moves on through its clip
/// meanwhile: on resuming, it plays what it would have played had it been heard
/// all along, not where it was when it went quiet.
#[test]
fn particles_move_on_while_their_instance_is_virtual() {
    let dir = util::TempDir::new("engine-virtual-particles");
    util::write_mono(&dir.path("long.wav"), &util::noise(48_000, 7, 0.3), 48_000);
    let toml = "algorithm = \"burst\"\nbank = \".\"\n[burst]\n\
                count = { to = [1.0, 1.0] }\nduration_ms = { to = [0.0, 0.0] }\n\
                [burst.pool]\nclips = [\"long\"]\n";
    let config = animaudio::CompileOptions {
        sample_rate: 48_000.0,
        quality: Quality::Game,
    };
    let program = util::compile(&dir, "one", toml, &config);
    let hit = program.trigger_id("hit").unwrap();
    let (mut engine, mut renderer) = Engine::new(settings());
    let id = engine.load(program.clone(), 0).unwrap();
    let h = engine
        .start(
            id,
            StartOptions {
                seed: Some(4),
                ..StartOptions::default()
            },
        )
        .unwrap();
    engine.trigger_at(h, hit, 0, 1.0).unwrap();
    render(&mut renderer, 4096, 256);
    engine.set_gain(h, 0.0, 0.0).unwrap();
    let quiet = render(&mut renderer, 16384, 256);
    assert!(quiet[2 * 512..].iter().all(|&s| s == 0.0));
    let events: Vec<_> = engine.update().collect();
    assert!(events.contains(&Event::Virtualised(h)), "{events:?}");
    engine.set_gain(h, 1.0, 0.0).unwrap();
    render(&mut renderer, 512, 256);
    let after = render(&mut renderer, 4096, 256);
    assert!(engine.update().any(|e| e == Event::Resumed(h)));
    // The same particle heard all along, and the one held where it went quiet.
    let mut all_along = program.instance(4);
    all_along.trigger_at(hit, 0, 1.0).unwrap();
    let heard = util::render_blocks(&mut all_along, 4096 + 16384 + 512 + 4096, 256);
    let in_place = &heard[2 * (4096 + 16384 + 512)..];
    let held = &heard[2 * (4096 + 512)..2 * (4096 + 512 + 4096)];
    let err = |x: &[f32], y: &[f32]| {
        let d: Vec<f32> = x.iter().zip(y).map(|(a, b)| a - b).collect();
        util::db(util::rms(&d) / util::rms(y))
    };
    let (e_place, e_held) = (err(&after, in_place), err(&after, held));
    println!("resumed vs heard all along: {e_place:.1} dB; vs held: {e_held:.1} dB");
    assert!(e_place < -60.0, "moved on in place: {e_place:.1} dB");
    assert!(e_held > -10.0, "not held: {e_held:.1} dB");
}

mod mix;
mod ramp;
mod rank;
mod resume;
mod timing;
