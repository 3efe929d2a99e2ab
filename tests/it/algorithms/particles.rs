//! The particle scheduler shared by burst, flow and cycle: clip choice, onsets on
//! their sample, the voice cap and its fades, and bad input caught at compile time.

use crate::util::*;
use animaudio::{Behavior, CompileOptions, Quality};

const RATE: u32 = 8_000;

fn config() -> CompileOptions {
    CompileOptions {
        sample_rate: f64::from(RATE),
        quality: Quality::Draft,
    }
}

/// A mono click particle is panned centre: each channel gets `amp · cos(π/4)`.
fn clip_of(sample: f32, amps: &[f32]) -> usize {
    let a = sample / std::f32::consts::FRAC_1_SQRT_2;
    amps.iter()
        .position(|&x| (x - a).abs() < 1e-4)
        .unwrap_or_else(|| panic!("sample {sample} is no clip's click"))
}

#[test]
fn no_immediate_repeat_over_ten_thousand_events_and_weights_hold() {
    let dir = TempDir::new("norepeat");
    let amps = [0.1f32, 0.2, 0.3, 0.4];
    for (i, &a) in amps.iter().enumerate() {
        write_click(&dir.path(&format!("c{i}.wav")), a, RATE);
    }
    let weights = [1.0, 2.0, 3.0, 4.0];
    let clips: Vec<String> = weights
        .iter()
        .enumerate()
        .map(|(i, w)| format!("{{ clip = \"c{i}\", weight = {w} }}"))
        .collect();
    let toml = format!(
        "algorithm = \"cycle\"\nbank = \".\"\n[cycle]\nrate = 200.0\n[[cycle.set]]\n[[cycle.set.side]]\nclips = [{}]\n",
        clips.join(", ")
    );
    let p = compile(&dir, "b", &toml, &config());
    let mut inst = p.instance(11);
    // 10 000 events at 200 per second: 50 s, 40 frames apart.
    let out = render_blocks(&mut inst, 50 * RATE as usize, 512);
    let left = channel(&out, 0);
    let on = onsets(&left);
    assert_eq!(on.len(), 10_000, "one onset per event");
    let seq: Vec<usize> = on.iter().map(|&i| clip_of(left[i], &amps)).collect();
    let repeats = seq.windows(2).filter(|w| w[0] == w[1]).count();
    assert_eq!(repeats, 0, "immediate repeats in 10 000 events");
    let mut counts = [0usize; 4];
    seq.iter().for_each(|&c| counts[c] += 1);
    let total: f64 = weights.iter().sum();
    let chi2: f64 = counts
        .iter()
        .zip(&weights)
        .map(|(&o, w)| {
            let e = 10_000.0 * w / total;
            (o as f64 - e).powi(2) / e
        })
        .sum();
    // χ² with 3 degrees of freedom: p = 0.001 at 16.27.
    println!(
        "clip counts {counts:?} for weights {weights:?}: χ² = {chi2:.2} (p > 0.001 below 16.27)"
    );
    assert!(
        chi2 < 16.27,
        "counts {counts:?} do not follow the weights: χ² {chi2}"
    );
}

#[test]
fn shuffle_and_avoid_last_never_repeat_either() {
    let dir = TempDir::new("shuffle");
    let amps = [0.1f32, 0.2, 0.3, 0.4, 0.5];
    for (i, &a) in amps.iter().enumerate() {
        write_click(&dir.path(&format!("c{i}.wav")), a, RATE);
    }
    for (choice, window) in [("shuffle", 1), ("avoid-last", 3)] {
        let toml = format!(
            "algorithm = \"cycle\"\nbank = \".\"\n[cycle]\nrate = 100.0\n[[cycle.set]]\n[[cycle.set.side]]\n\
             clips = [\"c0\", \"c1\", \"c2\", \"c3\", \"c4\"]\nchoice = \"{choice}\"\navoid_last = 3\n"
        );
        let p = compile(&dir, choice, &toml, &config());
        let out = render_blocks(&mut p.instance(3), 20 * RATE as usize, 512);
        let left = channel(&out, 0);
        let seq: Vec<usize> = onsets(&left)
            .iter()
            .map(|&i| clip_of(left[i], &amps))
            .collect();
        assert_eq!(seq.len(), 2000);
        for (k, w) in seq.windows(window + 1).enumerate() {
            for a in 0..w.len() {
                for b in a + 1..w.len() {
                    assert_ne!(w[a], w[b], "{choice}: repeat within {window} at event {k}");
                }
            }
        }
        if choice == "shuffle" {
            // Each bag of five holds every clip once.
            for bag in seq.chunks(5) {
                let mut b = bag.to_vec();
                b.sort_unstable();
                assert_eq!(b, vec![0, 1, 2, 3, 4], "a bag {bag:?}");
            }
        }
    }
}

#[test]
fn onsets_land_on_their_scheduled_samples() {
    let dir = TempDir::new("onsets");
    write_click(&dir.path("click.wav"), 0.5, RATE);
    // Triggered events: every step trigger's frame, exactly.
    let toml = "algorithm = \"cycle\"\nbank = \".\"\n[cycle]\n[[cycle.set]]\n[[cycle.set.side]]\nclips = [\"click\"]\n";
    let p = compile(&dir, "steps", toml, &config());
    let step = p.trigger_id("step").unwrap();
    let frames = [0u64, 1, 63, 64, 65, 1000, 5003, 7777, 12_345, 15_999];
    let mut inst = p.instance(1);
    for &f in &frames {
        inst.trigger_at(step, f, 1.0).unwrap();
    }
    let out = render_blocks(&mut inst, 16_000, 100);
    let got: Vec<u64> = onsets(&channel(&out, 0))
        .iter()
        .map(|&i| i as u64)
        .collect();
    assert_eq!(got, frames, "triggered onsets");
    // Rate-driven events: 4 per second at 8 kHz is one every 2000 frames, for a minute.
    let toml = "algorithm = \"cycle\"\nbank = \".\"\n[cycle]\nrate = 4.0\n[[cycle.set]]\n[[cycle.set.side]]\nclips = [\"click\"]\n";
    let p = compile(&dir, "rate", toml, &config());
    let out = render_blocks(&mut p.instance(1), 60 * RATE as usize, 333);
    let got = onsets(&channel(&out, 0));
    let want: Vec<usize> = (0..240).map(|k| k * 2000).collect();
    assert_eq!(got, want, "rate-driven onsets");
}

/// A cycle with two sides, hard left then hard right, of a long DC clip; cap 1.
fn steal_behaviour(dir: &TempDir, steal: &str) -> animaudio::Program {
    write_mono(&dir.path("dc.wav"), &vec![0.5; 4000], RATE);
    let toml = format!(
        "algorithm = \"cycle\"\nbank = \".\"\n[cycle]\nmax_particles = 1\nsteal = \"{steal}\"\nsteal_fade_ms = 20.0\n\
         [[cycle.set]]\n[[cycle.set.side]]\nclips = [\"dc\"]\npan = [-1.0, -1.0]\n\
         [[cycle.set.side]]\nclips = [\"dc\"]\npan = [1.0, 1.0]\n"
    );
    compile(dir, "steal", &toml, &config())
}

#[test]
fn a_stolen_particle_fades_out_no_faster_than_its_fade() {
    let dir = TempDir::new("steal");
    for steal in ["quietest", "oldest"] {
        let p = steal_behaviour(&dir, steal);
        let step = p.trigger_id("step").unwrap();
        let mut inst = p.instance(1);
        inst.trigger_at(step, 0, 1.0).unwrap();
        inst.trigger_at(step, 1000, 1.0).unwrap();
        let out = render_blocks(&mut inst, 3000, 64);
        let left = channel(&out, 0);
        let right = channel(&out, 1);
        // The left particle (gain 0.5 at pan −1) is cut at 1000 over 20 ms = 160 frames.
        let fade = 160.0;
        let allowed = 0.5 / fade * 1.001;
        let worst = max_jump(&left[1..]);
        assert!(worst <= allowed, "{steal}: step {worst} > {allowed}");
        assert!(
            left[1000] == 0.5 && left[1001] < 0.5,
            "{steal}: the fade starts at the steal: {:?}",
            &left[995..1003]
        );
        assert!(
            left[1000 + 160 + 64..].iter().all(|&s| s == 0.0),
            "{steal}: silent once faded"
        );
        assert_eq!(right[999], 0.0);
        assert_eq!(
            right[1000], 0.5,
            "{steal}: the new particle starts on its sample"
        );
        let (started, stolen, dropped) = inst.particle_counts();
        assert_eq!((started, stolen, dropped), (2, 1, 0));
    }
}

#[test]
fn concurrent_particles_never_exceed_the_cap() {
    let dir = TempDir::new("cap");
    write_mono(&dir.path("long.wav"), &noise(4000, 1, 0.3), RATE);
    write_mono(&dir.path("short.wav"), &noise(400, 2, 0.3), RATE);
    let toml = "algorithm = \"burst\"\nbank = \".\"\n[burst]\nmax_particles = 12\ncount = { to = [0.0, 300.0] }\n\
                duration_ms = { to = [800.0, 800.0] }\n\
                [burst.pool]\nclips = [\"long\", \"short\"]\ngain_db = [-20.0, 0.0]\n";
    let p = compile(&dir, "cap", toml, &config());
    let hit = p.trigger_id("hit").unwrap();
    let mut inst = p.instance(5);
    inst.trigger_at(hit, 0, 1.0).unwrap();
    let mut block = vec![0.0f32; 2 * 64];
    let (mut most_live, mut most_sounding) = (0, 0);
    for _ in 0..400 {
        inst.process(&mut block);
        most_live = most_live.max(inst.live_particles());
        most_sounding = most_sounding.max(inst.sounding_particles());
        assert!(
            inst.live_particles() <= 12,
            "{} live",
            inst.live_particles()
        );
    }
    let (started, stolen, dropped) = inst.particle_counts();
    println!("cap 12: {started} started, {stolen} stolen, {dropped} dropped, at most {most_live} live / {most_sounding} sounding");
    assert_eq!(started, 300);
    assert!(stolen > 100, "the cap was exercised: {stolen} stolen");
    assert_eq!(most_live, 12);
    assert!(most_sounding <= 24, "fading particles are bounded too");
    assert!(inst.is_finished());
}

/// Load and compile `toml`; return the diagnostics' text.
fn errors(dir: &TempDir, name: &str, toml: &str) -> Vec<String> {
    let path = dir.path(&format!("{name}.toml"));
    std::fs::write(&path, toml).unwrap();
    match Behavior::load(&path) {
        Err(e) => e.diagnostics(),
        Ok(b) => match animaudio::Program::compile(&b, &config()) {
            Err(e) => e.diagnostics(),
            Ok(_) => Vec::new(),
        },
    }
    .iter()
    .map(|d| {
        assert!(d.line.is_some(), "no line in {d}");
        d.to_string()
    })
    .collect()
}

#[test]
fn bad_input_is_a_located_error_at_compile_time() {
    let dir = TempDir::new("bad");
    write_click(&dir.path("a.wav"), 0.5, RATE);
    write_click(&dir.path("b.wav"), 0.5, RATE);
    let flow = |pool: &str, rate: &str| {
        format!(
            "algorithm = \"flow\"\nbank = \".\"\n[parameters.x]\nmin = 0.0\nmax = 1.0\ndefault = 0.5\n\
             [flow]\nrate = {rate}\n[flow.pool]\n{pool}\n"
        )
    };
    let cases: Vec<(&str, String, &str)> = vec![
        ("empty", flow("clips = []", "5.0"), "flow.pool.clips: the clip pool is empty"),
        (
            "negative",
            flow("clips = [{ clip = \"a\", weight = -1.0 }, \"b\"]", "5.0"),
            "flow.pool.clips[0]: weight -1 must be a finite number ≥ 0",
        ),
        (
            "zero",
            flow(
                "clips = [{ clip = \"a\", weight = 0.0 }, { clip = \"b\", weight = 0 }]",
                "5.0",
            ),
            "flow.pool.clips: all weights are zero",
        ),
        ("nan", flow("clips = [\"a\"]", "nan"), "flow.rate: NaN is not a finite number"),
        (
            "below",
            flow("clips = [\"a\"]", "-2.0"),
            "flow.rate: rate -2 must be within 0..=10000",
        ),
        (
            "curve",
            flow(
                "clips = [\"a\"]",
                "{ parameter = \"x\", curve = { to = [-1.0, 3.0] } }",
            ),
            "flow.rate.curve: a rate curve must stay within 0..=10000",
        ),
        (
            "unknown",
            flow("clips = [\"a\", \"nope\"]", "5.0"),
            "flow.pool.clips[1]:",
        ),
        (
            "switch",
            "algorithm = \"cycle\"\nbank = \".\"\n[parameters.surface]\nmin = 0.0\nmax = 1.0\ndefault = 0.0\n\
             values = [\"grass\", \"metal\"]\n[cycle]\nswitch = \"surface\"\n\
             [[cycle.set]]\nvalue = \"grass\"\n[[cycle.set.side]]\nclips = [\"a\"]\n\
             [[cycle.set]]\nvalue = \"lava\"\n[[cycle.set.side]]\nclips = [\"b\"]\n"
                .to_owned(),
            "cycle.set[1].value: switch \"surface\" has no value \"lava\"",
        ),
    ];
    for (name, toml, want) in cases {
        let errs = errors(&dir, name, &toml);
        assert!(
            errs.iter().any(|e| e.contains(want)),
            "{name}: want {want:?} in {errs:#?}"
        );
        assert!(
            errs.iter().all(|e| e.contains(&format!("{name}.toml:"))),
            "{name}: file and line in {errs:?}"
        );
    }
}

#[test]
fn a_particle_low_pass_darkens_and_keeps_the_pan() {
    let dir = TempDir::new("lowpass");
    write_mono(&dir.path("n.wav"), &noise(4000, 7, 0.5), RATE);
    let render = |extra: &str| {
        let toml = format!(
            "algorithm = \"cycle\"\nbank = \".\"\n[cycle]\n[[cycle.set]]\n[[cycle.set.side]]\n\
             clips = [\"n\"]\npan = [-0.5, -0.5]\n{extra}"
        );
        let p = compile(&dir, "lp", &toml, &config());
        let mut inst = p.instance(1);
        inst.trigger_at(p.trigger_id("step").unwrap(), 0, 1.0)
            .unwrap();
        render_blocks(&mut inst, 4000, 64)
    };
    // Brightness: RMS of the first difference relative to the RMS.
    let bright = |x: &[f32]| {
        let d: Vec<f32> = x.windows(2).map(|w| w[1] - w[0]).collect();
        rms(&d) / rms(x)
    };
    let dry = render("");
    let wet = render("lowpass_hz = [300.0, 300.0]\n");
    let biquad = render("lowpass_hz = [300.0, 300.0]\nfilter = \"biquad\"\n");
    let near_nyquist = render("lowpass_hz = [3900.0, 3900.0]\n");
    let (l, r) = (channel(&dry, 0), channel(&dry, 1));
    let (wl, wr) = (channel(&wet, 0), channel(&wet, 1));
    println!(
        "brightness dry {:.3}, one-pole 300 Hz {:.3}, biquad {:.3}",
        bright(&l),
        bright(&wl),
        bright(&channel(&biquad, 0))
    );
    assert!(bright(&wl) < 0.5 * bright(&l), "the one-pole darkens");
    assert!(
        bright(&channel(&biquad, 0)) < bright(&wl),
        "12 dB/oct darker still"
    );
    // The pan survives the mono filter: same left/right balance.
    let balance = |a: &[f32], b: &[f32]| rms(a) / rms(b);
    assert!((balance(&wl, &wr) - balance(&l, &r)).abs() < 1e-3);
    assert_eq!(near_nyquist, dry, "a cutoff near Nyquist is not filtered");
}

#[test]
fn the_demo_behaviours_validate_and_compile_once_their_banks_exist() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for name in [
        "explosion",
        "glass_shatter",
        "rain",
        "forest",
        "footsteps",
        "machine_gun",
    ] {
        let b = Behavior::load(root.join(format!("behaviors/{name}.toml")))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        // The banks are synthesised by the patches; where one is present, compile.
        match animaudio::Program::compile(&b, &CompileOptions::default()) {
            Ok(p) => assert!(p.describe().contains("algorithm:"), "{name}"),
            Err(e) => {
                let text = e.to_string();
                assert!(
                    text.lines().all(|l| l.contains("not found")),
                    "{name}: only missing clips may stop it: {text}"
                );
                println!("{name}: bank not synthesised yet, validated only");
            }
        }
    }
}

#[test]
fn weights_are_relative_at_any_scale() {
    // Weights only say how often each clip plays relative to the others; any
    // finite weights ≥ 0 with a positive sum are accepted, so a pool weighted
    // 1e200 : 1e200 (or 1e-200 : 1e-200) must still start on either clip about
    // half the time. The first clip of an instance is drawn from the weights
    // alone (no last clip yet): 200 instances, each clip first in 60..=140 of
    // them (a fair coin's 200 tosses stay within 5.6 σ of 100).
    let amps = [0.2f32, 0.4];
    for scale in ["1e200", "1e-200"] {
        let dir = TempDir::new("weight-scale");
        for (i, &a) in amps.iter().enumerate() {
            write_click(&dir.path(&format!("c{i}.wav")), a, RATE);
        }
        let toml = format!(
            "algorithm = \"burst\"\nbank = \".\"\n[burst]\n\
             count = {{ from = [0.0, 1.0], to = [1.0, 1.0] }}\n\
             duration_ms = {{ from = [0.0, 1.0], to = [0.0, 0.0] }}\nattack_ms = 0.0\n\
             [burst.pool]\nclips = [{{ clip = \"c0\", weight = {scale} }}, {{ clip = \"c1\", weight = {scale} }}]\n"
        );
        let p = compile(&dir, "scaled", &toml, &config());
        let hit = p.trigger_id("hit").unwrap();
        let mut firsts = [0usize; 2];
        for seed in 0..200 {
            let mut inst = p.instance(seed);
            inst.trigger_at(hit, 0, 1.0).unwrap();
            let left = channel(&render_blocks(&mut inst, 64, 64), 0);
            let on = onsets(&left);
            assert_eq!(on.len(), 1, "weights {scale}, seed {seed}: one particle");
            firsts[clip_of(left[on[0]], &amps)] += 1;
        }
        println!("weights {scale} : {scale}: first clips {firsts:?} of 200");
        assert!(
            firsts.iter().all(|&n| (60..=140).contains(&n)),
            "weights {scale} : {scale}: first clips {firsts:?} of 200, want each about 100"
        );
    }
}

#[test]
fn a_pools_delay_and_start_jitter_add_up() {
    // A burst of one click at frame 0: its pool's `delay_ms` and
    // `start_jitter_ms` (here a fixed [j, j]) both push the onset later, by
    // their sum (8 frames a ms at 8 kHz).
    let dir = TempDir::new("delay-jitter");
    write_click(&dir.path("c.wav"), 0.5, RATE);
    for (delay, jitter, want) in [(100.0, 0.0, 800), (0.0, 50.0, 400), (100.0, 50.0, 1200)] {
        let toml = format!(
            "algorithm = \"burst\"\nbank = \".\"\n[burst]\n\
             count = {{ from = [0.0, 1.0], to = [1.0, 1.0] }}\n\
             duration_ms = {{ from = [0.0, 1.0], to = [0.0, 0.0] }}\nattack_ms = 0.0\n\
             [burst.pool]\nclips = [\"c\"]\ndelay_ms = {delay:?}\nstart_jitter_ms = [{jitter:?}, {jitter:?}]\n"
        );
        let p = compile(&dir, "delayed", &toml, &config());
        let mut inst = p.instance(1);
        inst.trigger_at(p.trigger_id("hit").unwrap(), 0, 1.0)
            .unwrap();
        let on = onsets(&channel(&render_blocks(&mut inst, 2000, 64), 0));
        assert_eq!(
            on,
            vec![want],
            "delay {delay} ms, jitter {jitter} ms: onsets {on:?}, want frame {want}"
        );
    }
}
