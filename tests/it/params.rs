//! Sample-accurate parameters: a change made with `set_param_at` starts its smoothing
//! on its exact frame (not at the next 64-frame period boundary), through an
//! `Instance` and through the `Engine`, in any block size.

use crate::fixtures;
use crate::util;
use crate::util::identical;

use animaudio::engine::{Engine, EngineSettings, StartOptions};
use animaudio::{LimiterSettings, ParamId, Program, Quality};

/// The fixture crossfader: `x` (0..1, 50 ms smoothing, default 0.5) drives a gain route.
fn crossfader(dir: &util::TempDir) -> (Program, ParamId) {
    let program = fixtures::programs(dir, Quality::Game)
        .into_iter()
        .find(|(n, _)| *n == "crossfader")
        .unwrap()
        .1;
    let x = program.param_id("x").unwrap();
    (program, x)
}

/// `x` after each of the first `periods` control periods, with `x` set to 1 at `frame`.
fn trajectory(program: &Program, x: ParamId, frame: u64, periods: usize) -> Vec<f64> {
    let mut inst = program.instance(3);
    inst.set_param_at(x, frame, 1.0).unwrap();
    let mut block = [0.0f32; 2 * 64];
    (0..periods)
        .map(|_| {
            inst.process(&mut block);
            inst.param(x)
        })
        .collect()
}

#[test]
fn a_change_starts_smoothing_on_its_exact_frame() {
    let dir = util::TempDir::new("params-exact");
    let (program, x) = crossfader(&dir);
    let tau_frames = 0.050 * 48_000.0;
    for offset in [0u64, 1, 17, 40, 63] {
        let at = 10 * 64 + offset;
        let got = trajectory(&program, x, at, 20);
        for (n, &v) in got.iter().enumerate() {
            // A period's value is the parameter at the period's end.
            let end = (n as u64 + 1) * 64;
            let want = if end <= at {
                0.5
            } else {
                1.0 - 0.5 * (-((end - at) as f64) / tau_frames).exp()
            };
            assert!(
                (v - want).abs() < 1e-9,
                "change at frame {at}: period {n} has x = {v}, the exponential from frame {at} gives {want}"
            );
        }
    }
    // The frame matters: 63 frames apart is not the same render any more.
    let render = |at: u64| {
        let mut inst = program.instance(3);
        inst.set_param_at(x, at, 1.0).unwrap();
        util::render_blocks(&mut inst, 64 * 20, 64)
    };
    assert!(!identical(&render(640), &render(703)));
}

#[test]
fn a_change_on_a_period_boundary_renders_as_before() {
    let dir = util::TempDir::new("params-boundary");
    let (program, x) = crossfader(&dir);
    // set_param between periods (what every caller did before set_param_at) and
    // set_param_at on the boundary give the same samples.
    let mut a = program.instance(5);
    let mut b = program.instance(5);
    b.set_param_at(x, 640, 0.9).unwrap();
    let mut first = util::render_blocks(&mut a, 640, 64);
    a.set_param(x, 0.9).unwrap();
    first.extend(util::render_blocks(&mut a, 640, 64));
    let second = util::render_blocks(&mut b, 1280, 64);
    assert!(identical(&first, &second));
}

#[test]
fn exact_changes_keep_block_size_independence_and_reset() {
    let dir = util::TempDir::new("params-blocks");
    let (program, x) = crossfader(&dir);
    let rpm = program.param_id("rpm").unwrap();
    util::check_block_invariance(&program, 9, 4800, &|inst| {
        // reset() keeps the last targets: start every render from the same values.
        inst.jump_param(x, 0.5).unwrap();
        inst.jump_param(rpm, 1000.0).unwrap();
        inst.set_param_at(x, 333, 1.0).unwrap();
        inst.set_param_at(rpm, 1000, 4000.0).unwrap();
        inst.set_param_at(x, 1001, 0.0).unwrap();
        inst.set_param_at(x, 1030, 0.7).unwrap();
    });
}

#[test]
fn the_engine_lands_a_change_on_its_frame() {
    let dir = util::TempDir::new("params-engine");
    let (program, x) = crossfader(&dir);
    let engine_render = |at: u64, block: usize| {
        // The limiter off: its lookahead delay would shift the mix against the instance.
        let (mut engine, mut renderer) = Engine::new(EngineSettings {
            limiter: LimiterSettings {
                enabled: false,
                ..LimiterSettings::default()
            },
            ..EngineSettings::default()
        });
        let id = engine.load(program.clone(), 0).unwrap();
        let h = engine
            .start(
                id,
                StartOptions {
                    seed: Some(11),
                    ..StartOptions::default()
                },
            )
            .unwrap();
        engine.set_param_at(h, x, 1.0, 0.0, at).unwrap();
        let mut out = vec![0.0f32; 2 * 64 * 30];
        for chunk in out.chunks_mut(2 * block) {
            renderer.process(chunk);
            engine.update().for_each(drop);
        }
        out
    };
    let mut inst = program.instance(11);
    inst.set_param_at(x, 650, 1.0).unwrap();
    let want = util::render_blocks(&mut inst, 64 * 30, 64);
    for block in [64, 100, 256] {
        assert!(
            identical(&engine_render(650, block), &want),
            "the engine in blocks of {block} frames is not the instance with the change at frame 650"
        );
    }
    assert!(!identical(&engine_render(640, 64), &want));
}

#[test]
fn a_switch_value_is_named_by_its_own_name() {
    // `--param surface=metal` (and `surface=0:grass,2:metal`) must play metal's
    // set, the second value: a name stands for its own position, and a name the
    // switch does not have is refused with the ones it has.
    let dir = util::TempDir::new("switch-names");
    util::write_click(&dir.path("a.wav"), 0.5, 8_000);
    util::write_click(&dir.path("b.wav"), 0.5, 8_000);
    let toml = "algorithm = \"cycle\"\nbank = \".\"\n[parameters.surface]\nmin = 0.0\nmax = 2.0\n\
                default = 0.0\nvalues = [\"grass\", \"metal\", \"snow\"]\n[cycle]\nswitch = \"surface\"\n\
                [[cycle.set]]\nvalue = \"grass\"\n[[cycle.set.side]]\nclips = [\"a\"]\n\
                [[cycle.set]]\nvalue = \"metal\"\n[[cycle.set.side]]\nclips = [\"b\"]\n\
                [[cycle.set]]\nvalue = \"snow\"\n[[cycle.set.side]]\nclips = [\"a\"]\n";
    let config = animaudio::CompileOptions {
        sample_rate: 8_000.0,
        quality: Quality::Draft,
    };
    let p = util::compile(&dir, "steps", toml, &config);
    for (text, t, want) in [
        ("surface=metal", 0.0, 1.0),
        ("surface=snow", 5.0, 2.0),
        ("surface=0:grass,2:metal", 1.0, 0.0),
        ("surface=0:grass,2:metal", 3.0, 1.0),
        ("surface=0:snow,2:grass", 1.0, 2.0),
    ] {
        let (name, a) = p.parse_automation(text).unwrap();
        assert_eq!(name, "surface");
        assert_eq!(a.value_at(t, 10.0), want, "{text} at {t} s");
    }
    let e = p.parse_automation("surface=lava").unwrap_err().to_string();
    assert_eq!(
        e, "parameter surface: no value \"lava\" (values: grass, metal, snow)",
        "{e}"
    );
}

#[test]
fn optional_ranges_are_read_whole_or_refused() {
    // `lowpass_hz = [low, high]` is optional: given, it filters every particle
    // (a one-sample click through a 200 Hz low-pass at 8 kHz keeps under a sixth
    // of its peak); with three numbers it is refused by name, not cut to two.
    let dir = util::TempDir::new("optional-range");
    util::write_click(&dir.path("c.wav"), 0.5, 8_000);
    let toml = |lowpass: &str| {
        format!(
            "algorithm = \"burst\"\nbank = \".\"\n[burst]\n\
             count = {{ from = [0.0, 1.0], to = [1.0, 1.0] }}\n\
             duration_ms = {{ from = [0.0, 1.0], to = [0.0, 0.0] }}\nattack_ms = 0.0\n\
             [burst.pool]\nclips = [\"c\"]\n{lowpass}\n"
        )
    };
    let config = animaudio::CompileOptions {
        sample_rate: 8_000.0,
        quality: Quality::Draft,
    };
    let peak = |p: &Program| {
        let mut inst = p.instance(1);
        inst.trigger_at(p.trigger_id("hit").unwrap(), 0, 1.0)
            .unwrap();
        util::channel(&util::render_blocks(&mut inst, 256, 64), 0)
            .iter()
            .fold(0.0f32, |m, s| m.max(s.abs()))
    };
    let dry = peak(&util::compile(&dir, "dry", &toml(""), &config));
    let wet = peak(&util::compile(
        &dir,
        "wet",
        &toml("lowpass_hz = [200.0, 200.0]"),
        &config,
    ));
    println!("click peak: dry {dry:.4}, through 200 Hz {wet:.4}");
    assert!(dry > 0.3, "the click plays: {dry}");
    assert!(wet < dry / 6.0, "filtered peak {wet} of {dry}");
    let path = dir.path("three.toml");
    std::fs::write(&path, toml("lowpass_hz = [200.0, 300.0, 400.0]")).unwrap();
    let e = animaudio::Behavior::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("three.toml")
            && e.contains("lowpass_hz")
            && e.contains("an array of exactly two elements [low, high]"),
        "{e}"
    );
}
