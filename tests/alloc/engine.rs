//! The engine's audio side never allocates: a counting global allocator watches
//! `Renderer::process` while every algorithm is started, swept, triggered,
//! virtualised by the voice cap, re-gained and stopped in every mode.

use crate::alloc_guard::allocations;

use animaudio::engine::{Engine, EngineSettings, Event, StartOptions, StopMode};
use animaudio::Quality;

use crate::fixtures;
use crate::util;

#[test]
fn the_renderer_never_allocates() {
    let dir = util::TempDir::new("engine-noalloc");
    for quality in [Quality::Draft, Quality::Game, Quality::Reference] {
        let programs = fixtures::programs(&dir, quality);
        let (mut engine, mut renderer) = Engine::new(EngineSettings {
            max_instances: 32,
            // Fewer voices than instances: the cap virtualises and resumes some.
            max_voices: 5,
            command_capacity: 4096,
            // A tiny event ring: overflowing it must not allocate either.
            event_capacity: 2,
            ..EngineSettings::default()
        });
        let mut loaded = Vec::new();
        for (i, (_, p)) in programs.iter().enumerate() {
            let id = engine.load(p.clone(), i as u8).unwrap();
            let x = p.param_id("x").unwrap();
            let switch = p.param_id("surface").unwrap();
            let triggers: Vec<_> = p
                .triggers()
                .iter()
                .map(|t| p.trigger_id(t).unwrap())
                .collect();
            loaded.push((id, x, switch, triggers));
        }
        let mut block = vec![0.0f32; 2 * 512];
        let mut total = 0;
        let mut handles = Vec::new();
        let (mut virtualised, mut resumed, mut finished) = (0, 0, 0);
        for round in 0..250u64 {
            // Control side (allocation allowed): start, sweep, trigger, stop.
            if round % 25 == 0 {
                for (k, (id, ..)) in loaded.iter().enumerate() {
                    let opts = StartOptions {
                        seed: Some(round + k as u64),
                        fade_in_s: 0.01 * (k % 2) as f64,
                        ..StartOptions::default()
                    };
                    if let Ok(h) = engine.start(*id, opts) {
                        handles.push((h, k));
                    }
                }
            }
            for (n, &(h, k)) in handles.iter().enumerate() {
                let (_, x, switch, triggers) = &loaded[k];
                let v = ((round + n as u64) % 37) as f64 / 36.0;
                let ramp = if round % 3 == 0 { 0.05 } else { 0.0 };
                let _ = engine.set_param(h, *x, v, ramp);
                let _ = engine.set_param(h, *switch, ((round / 30) % 2) as f64, 0.0);
                if round % 10 == n as u64 % 10 {
                    for (i, &t) in triggers.iter().enumerate() {
                        let at = engine.frames_rendered() + 300 + 17 * i as u64;
                        let _ = engine.trigger_at(h, t, at, ((round / 10) % 2) as f64);
                    }
                }
                if round % 7 == 0 {
                    let _ = engine.set_gain(h, [1.0, 0.0, 0.5][(round as usize + n) % 3], 0.02);
                }
            }
            if round % 50 == 49 {
                let _ = engine.set_master_gain(0.5 + 0.5 * ((round / 50) % 2) as f32, 0.1);
            }
            if round % 25 == 20 {
                let modes = [
                    StopMode::Immediate,
                    StopMode::Fade(0.05),
                    StopMode::Tail { max_s: 0.2 },
                    StopMode::Tail { max_s: 0.0 },
                ];
                for (n, (h, _)) in handles.drain(..).enumerate() {
                    let _ = engine.stop(h, modes[n % modes.len()]);
                }
            }
            // Audio side: must never allocate.
            let frames = [240, 1, 7, 64, 256, 512][round as usize % 6];
            total += allocations(|| renderer.process(&mut block[..2 * frames]));
            // Control side again: events, and dropping what the renderer is done with.
            for e in engine.update() {
                match e {
                    Event::Virtualised(_) => virtualised += 1,
                    Event::Resumed(_) => resumed += 1,
                    Event::Finished(_) => finished += 1,
                    _ => {}
                }
            }
        }
        let stats = engine.stats();
        assert_eq!(
            total, 0,
            "{quality:?}: the renderer allocated {total} times"
        );
        assert!(stats.commands_applied > 1500, "{stats:?}");
        assert!(
            virtualised > 0 && resumed > 0 && finished > 10,
            "virtualised {virtualised}, resumed {resumed}, finished {finished}"
        );
        assert!(
            stats.events_dropped > 0,
            "the tiny event ring overflowed: {stats:?}"
        );
    }
}
