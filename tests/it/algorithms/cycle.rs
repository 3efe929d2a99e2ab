//! Cycles: the step rate tracks speed, a switch takes effect at the next event,
//! sides alternate, a held trigger's tail plays once on release, and block size
//! changes nothing.

use crate::util::*;
use animaudio::param::Automation;
use animaudio::{render_offline, CompileOptions, Program, Quality, RenderOptions, Trigger};

const RATE: u32 = 8_000;

fn config() -> CompileOptions {
    CompileOptions {
        sample_rate: f64::from(RATE),
        quality: Quality::Draft,
    }
}

/// The left-channel click amplitude of a centre-panned particle.
fn amp(sample: f32) -> f32 {
    ((sample / std::f32::consts::FRAC_1_SQRT_2) * 100.0).round() / 100.0
}

/// Footsteps: speed → 2 steps/s per unit; surface grass (0.1/0.2 left/right) or
/// metal (0.3/0.4).
fn footsteps(dir: &TempDir) -> Program {
    for (name, a) in [("gl", 0.1), ("gr", 0.2), ("ml", 0.3), ("mr", 0.4)] {
        write_click(&dir.path(&format!("{name}.wav")), a, RATE);
    }
    let toml = r#"
algorithm = "cycle"
bank = "."
[parameters.speed]
min = 0.0
max = 4.0
default = 0.0
smoothing_ms = 0.0
[parameters.surface]
min = 0.0
max = 1.0
default = 0.0
values = ["grass", "metal"]
[cycle]
rate = { parameter = "speed", curve = { from = [0.0, 4.0], to = [0.0, 8.0] } }
switch = "surface"
[[cycle.set]]
value = "grass"
[[cycle.set.side]]
clips = ["gl"]
[[cycle.set.side]]
clips = ["gr"]
[[cycle.set]]
value = "metal"
[[cycle.set.side]]
clips = ["ml"]
[[cycle.set.side]]
clips = ["mr"]
"#;
    compile(dir, "steps", toml, &config())
}

fn run(p: &Program, seconds: f64, automation: &[&str], triggers: &[&str]) -> Vec<f32> {
    let opts = RenderOptions {
        seconds,
        seed: 1,
        automation: automation
            .iter()
            .map(|a| p.parse_automation(a).unwrap())
            .collect(),
        triggers: triggers
            .iter()
            .map(|t| Trigger::parse(t).unwrap())
            .collect(),
    };
    render_offline(p, &opts, &mut |_, _| {}).unwrap()
}

#[test]
fn the_step_rate_tracks_speed() {
    let dir = TempDir::new("rate");
    let p = footsteps(&dir);
    for (speed, want) in [(0.5, 10.0), (1.0, 20.0), (3.0, 60.0)] {
        let out = run(&p, 10.0, &[&format!("speed={speed}")], &[]);
        let n = onsets(&channel(&out, 0)).len() as f64;
        println!("speed {speed}: {n} steps in 10 s");
        assert_eq!(n, want, "speed {speed}");
    }
    let out = run(&p, 10.0, &["speed=0"], &[]);
    assert!(
        out.iter().all(|&s| s == 0.0),
        "standing still makes no steps"
    );
    // Through a ramp the count follows the integral of the rate: 0.5 → 3.5 over
    // 10 s averages 2 units, 4 steps per second.
    let out = run(&p, 10.0, &["speed=0.5..3.5"], &[]);
    let n = onsets(&channel(&out, 0)).len() as f64;
    assert!(
        (n - 40.0).abs() <= 1.0,
        "{n} steps through the ramp, want 40"
    );
}

#[test]
fn sides_alternate_and_the_switch_takes_effect_at_the_next_event() {
    let dir = TempDir::new("switch");
    let p = footsteps(&dir);
    // 2 steps per second: events at 0, 0.5, 1.0 … s; metal from 1.2 s, by name.
    let out = run(&p, 3.0, &["speed=1", "surface=0:grass,1.2:metal"], &[]);
    let left = channel(&out, 0);
    let seq: Vec<(usize, f32)> = onsets(&left).iter().map(|&i| (i, amp(left[i]))).collect();
    let want = vec![
        (0, 0.1),
        (4000, 0.2),
        (8000, 0.1),
        (12_000, 0.4),
        (16_000, 0.3),
        (20_000, 0.4),
    ];
    assert_eq!(
        seq, want,
        "left/right alternate; metal from the first step after 1.2 s"
    );
    // A name the switch does not have is refused.
    let e = p.parse_automation("surface=lava").unwrap_err().to_string();
    assert!(e.contains("lava") && e.contains("grass, metal"), "{e}");
}

fn gun(dir: &TempDir) -> Program {
    write_click(&dir.path("shot.wav"), 0.5, RATE);
    write_click(&dir.path("shot2.wav"), 0.6, RATE);
    write_click(&dir.path("tail.wav"), 0.9, RATE);
    write_click(&dir.path("cock.wav"), 0.2, RATE);
    let toml = r#"
algorithm = "cycle"
bank = "."
[cycle]
rate = 10.0
hold = "fire"
accent_every = 0
[[cycle.set]]
[[cycle.set.side]]
clips = ["shot", "shot2"]
[cycle.start]
clips = ["cock"]
[cycle.stop]
clips = ["tail"]
delay_ms = 1.0
"#;
    compile(dir, "gun", toml, &config())
}

#[test]
fn a_held_trigger_fires_at_the_rate_and_its_tail_plays_once_on_release() {
    let dir = TempDir::new("gun");
    let p = gun(&dir);
    assert_eq!(p.triggers(), ["step", "fire"]);
    let out = run(&p, 3.0, &[], &["fire@0.25", "fire@0.8:0", "fire@0.9:0"]);
    let left = channel(&out, 0);
    let seq: Vec<(usize, f32)> = onsets(&left).iter().map(|&i| (i, amp(left[i]))).collect();
    // Press at 2000: the start clip and a shot at once (they add), then a shot every
    // 800 frames until the release at 6400; the tail 8 frames (1 ms) after it.
    let (first, rest) = seq.split_first().unwrap();
    assert_eq!(first.0, 2000);
    assert!((first.1 - 0.2 - 0.5).abs() < 0.02 || (first.1 - 0.2 - 0.6).abs() < 0.02);
    let shots: Vec<usize> = rest.iter().filter(|s| s.1 < 0.8).map(|s| s.0).collect();
    assert_eq!(
        shots,
        vec![2800, 3600, 4400, 5200, 6000],
        "shots at 10 per second"
    );
    let tails: Vec<usize> = seq.iter().filter(|s| s.1 == 0.9).map(|s| s.0).collect();
    assert_eq!(
        tails,
        vec![6408],
        "one tail, on release (a second release is ignored)"
    );
    // Shots never repeat the same variation twice in a row.
    let variations: Vec<f32> = rest.iter().filter(|s| s.1 < 0.8).map(|s| s.1).collect();
    assert!(
        variations.windows(2).all(|w| w[0] != w[1]),
        "{variations:?}"
    );
}

#[test]
fn block_size_does_not_change_a_cycle() {
    let dir = TempDir::new("blocks");
    let p = gun(&dir);
    let fire = p.trigger_id("fire").unwrap();
    let step = p.trigger_id("step").unwrap();
    check_block_invariance(&p, 2, 20_000, &|inst| {
        inst.trigger_at(fire, 1234, 1.0).unwrap();
        inst.trigger_at(step, 3001, 1.0).unwrap();
        inst.trigger_at(fire, 9999, 0.0).unwrap();
    });
    let dir = TempDir::new("blocks2");
    let p = footsteps(&dir);
    let speed = p.param_id("speed").unwrap();
    let surface = p.param_id("surface").unwrap();
    check_block_invariance(&p, 2, 20_000, &|inst| {
        inst.jump_param(speed, 2.7).unwrap();
        inst.jump_param(surface, 1.0).unwrap();
    });
}

#[test]
fn breakpoints_of_a_switch_hold_instead_of_ramping() {
    let dir = TempDir::new("steps");
    let p = footsteps(&dir);
    let (_, a) = p.parse_automation("surface=0:grass,4:metal").unwrap();
    assert_eq!(a, Automation::Steps(vec![(0.0, 0.0), (4.0, 1.0)]));
    assert_eq!(a.value_at(3.99, 10.0), 0.0);
    assert_eq!(a.value_at(4.0, 10.0), 1.0);
    assert!(p.parse_automation("surface=grass..metal").is_err());
}

#[test]
fn the_cli_takes_switch_names_and_refuses_unknown_ones() {
    let dir = TempDir::new("cli");
    footsteps(&dir);
    let behaviour = dir.path("steps.toml");
    let run = |args: &[&str]| {
        let out = dir.path("o.wav");
        let mut v = vec![
            "render",
            behaviour.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--seconds",
            "3",
            "--rate",
            "8000",
        ];
        v.extend_from_slice(args);
        let o = animaudio(&v);
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (ok, err) = run(&["--param", "speed=1", "--param", "surface=0:grass,1.2:metal"]);
    assert!(ok, "{err}");
    let (ok, err) = run(&["--param", "surface=gravel"]);
    assert!(
        !ok && err.contains("no value \"gravel\"") && err.contains("grass, metal"),
        "{err}"
    );
    let (ok, err) = run(&["--trigger", "step@0.5", "--trigger", "step@1"]);
    assert!(ok, "{err}");
}

/// What `inspect` prints of a cycle names how it is driven: its rate and the
/// parameter behind it, and the switch that chooses the set.
#[test]
fn inspect_says_what_drives_a_cycle() {
    let dir = TempDir::new("cycle-describe");
    let text = footsteps(&dir).describe();
    assert!(text.contains("algorithm: cycle, rate"), "{text}");
    assert!(text.contains("speed"), "{text}");
    assert!(text.contains("switch: surface chooses the set"), "{text}");
}
