//! Bursts: intensity drives count and energy, seeds vary the result, the same seed
//! repeats it bit for bit, and a finished burst reports it and goes quiet.

use crate::util::*;
use animaudio::{render_offline, CompileOptions, Program, Quality, RenderOptions, Trigger};

const RATE: u32 = 48_000;

fn config() -> CompileOptions {
    CompileOptions {
        sample_rate: f64::from(RATE),
        quality: Quality::Game,
    }
}

/// Debris: eight noise bursts of different lengths; a body and a delayed tail.
fn debris(dir: &TempDir) -> Program {
    for i in 0..8 {
        let n = 2000 + 700 * i;
        let decay: Vec<f32> = noise(n, i as u64 + 1, 0.5)
            .iter()
            .enumerate()
            .map(|(k, s)| s * (1.0 - k as f32 / n as f32))
            .collect();
        write_mono(&dir.path(&format!("d{i}.wav")), &decay, RATE);
    }
    write_mono(&dir.path("boom.wav"), &sine_loop(9600, 60, 0.4), RATE);
    write_mono(&dir.path("ring.wav"), &sine_loop(4800, 200, 0.1), RATE);
    let toml = r#"
algorithm = "burst"
bank = "."
[burst]
count = { from = [0.0, 1.0], to = [3.0, 40.0] }
duration_ms = { from = [0.0, 1.0], to = [150.0, 600.0] }
loudness_db = { from = [0.0, 1.0], to = [-12.0, 0.0] }
max_particles = 24
[burst.pool]
clips = ["d0", "d1", "d2", "d3", "d4", "d5", "d6", "d7"]
gain_db = [-9.0, 0.0]
pitch_semitones = [-3.0, 3.0]
pan = [-0.8, 0.8]
start_jitter_ms = [0.0, 5.0]
lowpass_hz = [3000.0, 16000.0]
[burst.body]
clips = ["boom"]
[burst.tail]
clips = ["ring"]
delay_ms = 200.0
"#;
    compile(dir, "debris", toml, &config())
}

fn render(p: &Program, seed: u64, triggers: &[(f64, f64)], seconds: f64) -> Vec<f32> {
    let opts = RenderOptions {
        seconds,
        seed,
        automation: Vec::new(),
        triggers: triggers
            .iter()
            .map(|&(s, i)| Trigger {
                name: None,
                seconds: s,
                intensity: i,
            })
            .collect(),
    };
    render_offline(p, &opts, &mut |_, _| {}).unwrap()
}

fn energy(x: &[f32]) -> f64 {
    x.iter().map(|&s| f64::from(s) * f64::from(s)).sum()
}

#[test]
fn higher_intensity_gives_more_particles_and_more_energy() {
    let dir = TempDir::new("intensity");
    let p = debris(&dir);
    let hit = p.trigger_id("hit").unwrap();
    let mut last = (0u64, 0.0f64);
    for intensity in [0.0, 0.3, 0.6, 1.0] {
        // Average over a few seeds: one burst is random by design.
        let (mut started, mut e) = (0, 0.0);
        for seed in 0..4 {
            let mut inst = p.instance(seed);
            inst.trigger_at(hit, 0, intensity).unwrap();
            let out = render_blocks(&mut inst, RATE as usize * 2, 256);
            started += inst.particle_counts().0;
            e += energy(&out);
        }
        println!("intensity {intensity}: {started} particles over 4 seeds, energy {e:.1}");
        assert!(
            started > last.0,
            "intensity {intensity}: {started} particles"
        );
        assert!(e > last.1, "intensity {intensity}: energy {e}");
        last = (started, e);
    }
}

#[test]
fn seeds_differ_and_the_same_seed_is_bit_identical() {
    let dir = TempDir::new("seeds");
    let p = debris(&dir);
    let a = render(&p, 7, &[(0.1, 0.8), (1.0, 0.5)], 2.0);
    let b = render(&p, 7, &[(0.1, 0.8), (1.0, 0.5)], 2.0);
    let c = render(&p, 8, &[(0.1, 0.8), (1.0, 0.5)], 2.0);
    assert!(identical(&a, &b));
    let diff = a.iter().zip(&c).filter(|(x, y)| x != y).count();
    assert!(
        diff > a.len() / 10,
        "another seed sounds different ({diff} samples)"
    );
    // Two triggers of one instance differ from each other too.
    let first = &a[2 * 4800..2 * 48_000];
    let second = &a[2 * 48_000..2 * 91_200];
    let sounding = first.iter().filter(|&&x| x != 0.0).count();
    let same = first
        .iter()
        .zip(second)
        .filter(|(x, y)| x == y && **x != 0.0)
        .count();
    assert!(
        sounding > first.len() / 2 && same < sounding / 100,
        "two triggers sounded alike"
    );
}

#[test]
fn a_burst_finishes_and_then_costs_nothing() {
    let dir = TempDir::new("finish");
    let p = debris(&dir);
    let hit = p.trigger_id("hit").unwrap();
    let mut inst = p.instance(3);
    assert!(inst.is_finished(), "nothing to play before a trigger");
    inst.trigger_at(hit, 100, 1.0).unwrap();
    assert!(!inst.is_finished(), "a pending trigger is work to do");
    let mut block = vec![0.0f32; 2 * 64];
    let mut periods = 0;
    while !inst.is_finished() {
        inst.process(&mut block);
        periods += 1;
        assert!(periods < 48_000, "never finished");
    }
    println!("finished after {:.3} s", periods as f64 * 64.0 / 48_000.0);
    assert_eq!(inst.sounding_particles(), 0);
    let started = inst.particle_counts().0;
    let mut rest = vec![1.0f32; 2 * 48_000];
    inst.process(&mut rest);
    assert!(rest.iter().all(|&s| s == 0.0), "silence after the end");
    assert_eq!(inst.particle_counts().0, started);
    // And it wakes up for the next trigger.
    inst.trigger(hit, 0.5).unwrap();
    inst.process(&mut rest);
    assert!(rest.iter().any(|&s| s != 0.0));
}

#[test]
fn block_size_does_not_change_a_burst() {
    let dir = TempDir::new("blocks");
    let p = debris(&dir);
    let hit = p.trigger_id("hit").unwrap();
    check_block_invariance(&p, 9, 30_000, &|inst| {
        inst.trigger_at(hit, 37, 0.9).unwrap();
        inst.trigger_at(hit, 12_345, 0.4).unwrap();
    });
}

#[test]
fn the_cli_fires_triggers_byte_identically_under_a_seed() {
    let dir = TempDir::new("cli");
    debris(&dir);
    let behaviour = dir.path("debris.toml");
    let render = |out: &str, seed: &str, triggers: &[&str]| {
        let out = dir.path(out);
        let mut args = vec![
            "render",
            behaviour.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--seconds",
            "2",
            "--seed",
            seed,
        ];
        for t in triggers {
            args.extend(["--trigger", t]);
        }
        let o = animaudio(&args);
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
            out,
        )
    };
    let (ok, err, a) = render("a.wav", "1", &["0.1:0.9", "hit@1.2:0.3"]);
    assert!(ok, "{err}");
    let (_, _, b) = render("b.wav", "1", &["0.1:0.9", "hit@1.2:0.3"]);
    let (_, _, c) = render("c.wav", "2", &["0.1:0.9", "hit@1.2:0.3"]);
    let (a, b, c) = (
        std::fs::read(a).unwrap(),
        std::fs::read(b).unwrap(),
        std::fs::read(c).unwrap(),
    );
    assert_eq!(a, b, "same seed, byte-identical WAV");
    assert_ne!(a, c, "another seed, another burst");
    let (ok, err, _) = render("d.wav", "1", &["boom@0.1"]);
    assert!(
        !ok && err.contains("no trigger named \"boom\"") && err.contains("hit"),
        "{err}"
    );
    let (ok, err, _) = render("e.wav", "1", &["0.1:7"]);
    assert!(
        !ok && err.contains("intensity must be within 0..=1"),
        "{err}"
    );
}

/// A burst of one-sample clicks at 8 kHz (`Draft`: a click stays one sample), with
/// `[burst]` lines `extra`; the trigger fires at frame 0.
fn clicks(dir: &TempDir, name: &str, extra: &str) -> Program {
    write_click(&dir.path("c.wav"), 0.5, 8_000);
    let toml = format!(
        "algorithm = \"burst\"\nbank = \".\"\n[burst]\n{extra}\nmax_particles = 64\n\
         [burst.pool]\nclips = [\"c\"]\n"
    );
    let config = CompileOptions {
        sample_rate: 8_000.0,
        quality: Quality::Draft,
    };
    compile(dir, name, &toml, &config)
}

#[test]
fn the_attack_spreads_a_bursts_onsets_over_attack_ms() {
    // With no duration (uniform, 0 ms) every particle lands in the attack's
    // rise: evenly over 0..attack_ms after the trigger. 40 particles over 400 ms
    // (3200 frames): the earliest well before 100 ms, the latest well after
    // 300 ms, none past 400 ms (the chance that 40 uniform draws all miss the
    // last quarter is 0.75⁴⁰ ≈ 1e-5).
    let dir = TempDir::new("burst-attack");
    let p = clicks(
        &dir,
        "attack",
        "count = { from = [0.0, 1.0], to = [40.0, 40.0] }\n\
         duration_ms = { from = [0.0, 1.0], to = [0.0, 0.0] }\nenvelope = \"uniform\"\nattack_ms = 400.0",
    );
    for seed in 0..4 {
        let mut inst = p.instance(seed);
        inst.trigger_at(p.trigger_id("hit").unwrap(), 0, 1.0)
            .unwrap();
        let out = render_blocks(&mut inst, 8_000, 256);
        let on = onsets(&channel(&out, 0));
        println!(
            "seed {seed}: {} onsets, {:?}..{:?} frames",
            on.len(),
            on.first(),
            on.last()
        );
        // Two particles on one frame sound as one onset.
        assert!(on.len() >= 30, "seed {seed}: {} onsets of 40", on.len());
        assert!(on[0] < 800, "seed {seed}: first onset at frame {}", on[0]);
        let last = *on.last().unwrap();
        assert!(
            (2400..=3200).contains(&last),
            "seed {seed}: last onset at frame {last}, want 300..=400 ms (2400..=3200)"
        );
    }
}

#[test]
fn count_and_duration_curves_are_refused_past_either_end_of_their_range() {
    // One curve past the top of its range, the other below the bottom: each is
    // named on its own (a curve need not leave both ends to be wrong).
    let dir = TempDir::new("burst-ranges");
    write_click(&dir.path("c.wav"), 0.5, 8_000);
    let behaviour = |count: &str, duration: &str| {
        format!(
            "algorithm = \"burst\"\nbank = \".\"\n[burst]\ncount = {count}\nduration_ms = {duration}\n\
             [burst.pool]\nclips = [\"c\"]\n"
        )
    };
    let ok = "{ from = [0.0, 1.0], to = [1.0, 10.0] }";
    let cases = [
        (
            "high",
            behaviour("{ from = [0.0, 1.0], to = [1.0, 2000.0] }", ok),
            "burst.count: must stay within 0..=1000",
        ),
        (
            "low",
            behaviour(ok, "{ from = [0.0, 1.0], to = [-10.0, 100.0] }"),
            "burst.duration_ms: must stay within 0..=60000",
        ),
    ];
    for (name, toml, want) in cases {
        let path = dir.path(&format!("{name}.toml"));
        std::fs::write(&path, toml).unwrap();
        let errs = refusals(&path, &config());
        assert!(
            errs.iter()
                .any(|e| e.contains(want) && e.contains(&format!("{name}.toml:"))),
            "{name}: want {want:?} in {errs:#?}"
        );
    }
}

#[test]
fn inspect_says_what_a_burst_does() {
    // `animaudio inspect` prints the burst's algorithm line: its trigger, the
    // particle count and duration across intensity, the envelope and attack.
    let dir = TempDir::new("burst-describe");
    let p = clicks(
        &dir,
        "describe",
        "count = { from = [0.0, 1.0], to = [3.0, 40.0] }\nattack_ms = 20.0",
    );
    let desc = p.describe();
    assert!(
        desc.contains("algorithm: burst on trigger \"hit\": 3..40 particles")
            && desc.contains("attack 20 ms"),
        "{desc}"
    );
}
