//! The C path renders bit for bit what the Rust engine renders from the same
//! commands, for every algorithm (behaviours loaded from memory, blocks of 37
//! frames, parameter ramps, triggers at frames, gains and a tail stop).

use animaudio::capi::*;
use animaudio::engine::{Engine, EngineSettings, StartOptions, StopMode};
use animaudio::{CompileOptions, Program, Quality};

use super::ffi::{last_error, Pair};
use crate::fixtures;
use crate::util;

const BLOCK: usize = 37;
const BLOCKS: usize = 300;

/// One command, sent before the block it is listed with.
#[derive(Debug, Clone, Copy)]
enum Cmd {
    Param(f64, f64, u64),
    Trigger(usize, u64, f64),
    Gain(f32, f64),
    Master(f32, f64),
    Stop,
}

fn script(triggers: usize) -> Vec<(usize, Cmd)> {
    let mut s = Vec::new();
    for b in 0..BLOCKS {
        let at = (b * BLOCK) as u64;
        if b % 10 == 3 {
            s.push((
                b,
                Cmd::Param((b % 7) as f64 / 6.0, 0.01 * (b % 3) as f64, at + 5),
            ));
        }
        if triggers > 0 && b % 40 == 7 {
            s.push((
                b,
                Cmd::Trigger(b % triggers, at + 11, 0.25 + (b % 4) as f64 / 4.0),
            ));
        }
    }
    s.push((150, Cmd::Gain(0.5, 0.1)));
    s.push((170, Cmd::Master(0.8, 0.05)));
    s.push((220, Cmd::Stop));
    s.sort_by_key(|c| c.0);
    s
}

fn through_rust(dir: &util::TempDir, name: &str, toml: &str, quality: Quality) -> Vec<f32> {
    let config = CompileOptions {
        sample_rate: 48_000.0,
        quality,
    };
    rust_render(util::compile(dir, name, toml, &config))
}

/// The script played on `program` through the Rust engine at 48 kHz (the
/// behaviour has a parameter `x`; its triggers are fired in turn).
pub(super) fn rust_render(program: Program) -> Vec<f32> {
    let (mut engine, mut renderer) = Engine::new(EngineSettings {
        max_instances: 16,
        max_voices: 16,
        ..EngineSettings::default()
    });
    let x = program.param_id("x").unwrap();
    let triggers: Vec<_> = program
        .triggers()
        .iter()
        .map(|t| program.trigger_id(t).unwrap())
        .collect();
    let id = engine.load(program, 0).unwrap();
    let opts = StartOptions {
        seed: Some(11),
        params: vec![(x, 0.2)],
        ..StartOptions::default()
    };
    let h = engine.start(id, opts).unwrap();
    let script = script(triggers.len());
    let mut out = vec![0.0f32; 2 * BLOCK * BLOCKS];
    let mut next = 0;
    for (b, block) in out.chunks_mut(2 * BLOCK).enumerate() {
        while next < script.len() && script[next].0 == b {
            match script[next].1 {
                Cmd::Param(v, ramp, at) => engine.set_param_at(h, x, v, ramp, at).unwrap(),
                Cmd::Trigger(t, at, i) => engine.trigger_at(h, triggers[t], at, i).unwrap(),
                Cmd::Gain(g, ramp) => engine.set_gain(h, g, ramp).unwrap(),
                Cmd::Master(g, ramp) => engine.set_master_gain(g, ramp).unwrap(),
                Cmd::Stop => engine.stop(h, StopMode::Tail { max_s: 0.3 }).unwrap(),
            }
            next += 1;
        }
        renderer.process(block);
        engine.update().for_each(drop);
    }
    out
}

fn through_c(dir: &util::TempDir, toml: &str, quality: AnimaudioQuality) -> Vec<f32> {
    let pair = Pair::new(&AnimaudioSettings {
        quality,
        ..super::ffi::settings()
    });
    let base = dir.0.to_str().unwrap();
    let program = pair
        .load_memory(toml, base)
        .unwrap_or_else(|_| panic!("{}", last_error()));
    c_render(&pair, program)
}

/// The script of [`rust_render`] played on `program` through the C interface
/// (`pair` made with `super::ffi::settings()`, at some quality).
pub(super) fn c_render(pair: &Pair, program: AnimaudioProgram) -> Vec<f32> {
    let x = pair.param(program, "x").unwrap();
    let mut triggers = Vec::new();
    for name in ["hit", "fire", "step"] {
        if let Ok(t) = pair.trigger(program, name) {
            triggers.push((name, t));
        }
    }
    // The Rust side numbers triggers in the program's order: so does the index.
    triggers.sort_by_key(|t| t.1.index);
    let initial = [AnimaudioParamValue {
        param: x,
        value: 0.2,
    }];
    let opts = AnimaudioStartOptions {
        seed: 11,
        use_seed: 1,
        params: initial.as_ptr(),
        params_len: initial.len(),
        ..animaudio_start_options_default()
    };
    let h = pair.start(program, &opts).unwrap();
    let script = script(triggers.len());
    let mut out = vec![0.0f32; 2 * BLOCK * BLOCKS];
    let mut next = 0;
    for (b, block) in out.chunks_mut(2 * BLOCK).enumerate() {
        while next < script.len() && script[next].0 == b {
            // SAFETY: a live engine; every handle is passed by value.
            let s = unsafe {
                match script[next].1 {
                    Cmd::Param(v, ramp, at) => {
                        animaudio_set_param_at(pair.engine, h, x, v, ramp, at)
                    }
                    Cmd::Trigger(t, at, i) => {
                        animaudio_trigger_at(pair.engine, h, triggers[t].1, at, i)
                    }
                    Cmd::Gain(g, ramp) => animaudio_set_gain(pair.engine, h, g, ramp),
                    Cmd::Master(g, ramp) => animaudio_set_master_gain(pair.engine, g, ramp),
                    Cmd::Stop => animaudio_stop(pair.engine, h, ANIMAUDIO_STOP_TAIL, 0.3),
                }
            };
            assert_eq!(s, ANIMAUDIO_OK, "{}", last_error());
            next += 1;
        }
        assert_eq!(pair.render(block), ANIMAUDIO_OK);
        pair.events();
    }
    out
}

#[test]
fn the_c_path_renders_what_the_rust_engine_renders() {
    let dir = util::TempDir::new("capi-identity");
    fixtures::write_clips(&dir);
    for (quality, q) in [
        (Quality::Game, ANIMAUDIO_QUALITY_GAME),
        (Quality::Reference, ANIMAUDIO_QUALITY_REFERENCE),
    ] {
        for (name, toml) in fixtures::behaviours() {
            let rust = through_rust(&dir, name, &toml, quality);
            let c = through_c(&dir, &toml, q);
            assert!(rust.iter().any(|&s| s != 0.0), "{name}: silent");
            let first = rust
                .iter()
                .zip(&c)
                .position(|(a, b)| a.to_bits() != b.to_bits());
            assert_eq!(first, None, "{name} ({quality:?}): first differing sample");
        }
    }
}
