//! Flows: the arrival rate follows its parameter (before and after a ramp), a bed
//! crossfades beneath, the cost stays bounded, and block size changes nothing.

use crate::util::*;
use animaudio::param::Automation;
use animaudio::{render_offline, CompileOptions, Program, Quality, RenderOptions};

const RATE: u32 = 8_000;

fn config() -> CompileOptions {
    CompileOptions {
        sample_rate: f64::from(RATE),
        quality: Quality::Draft,
    }
}

fn drops(dir: &TempDir, bed: &str) -> Program {
    write_click(&dir.path("click.wav"), 0.5, RATE);
    write_mono(&dir.path("light.wav"), &noise(4000, 1, 0.05), RATE);
    write_mono(&dir.path("heavy.wav"), &noise(4000, 2, 0.2), RATE);
    let toml = format!(
        r#"
algorithm = "flow"
bank = "."
[parameters.intensity]
min = 0.0
max = 1.0
default = 0.0
smoothing_ms = 0.0
[flow]
rate = {{ parameter = "intensity", curve = {{ from = [0.0, 1.0], to = [10.0, 40.0] }} }}
max_particles = 8
[flow.pool]
clips = ["click"]
{bed}
"#
    );
    compile(dir, "rain", &toml, &config())
}

fn run(p: &Program, seconds: f64, automation: &str) -> Vec<f32> {
    let opts = RenderOptions {
        seconds,
        seed: 2,
        automation: vec![Automation::parse(automation).unwrap()],
        triggers: Vec::new(),
    };
    render_offline(p, &opts, &mut |_, _| {}).unwrap()
}

#[test]
fn onset_count_follows_the_rate_before_and_after_a_ramp() {
    let dir = TempDir::new("density");
    let p = drops(&dir, "");
    // 10 per second for a minute.
    let out = run(&p, 60.0, "intensity=0");
    let n = onsets(&channel(&out, 0)).len() as f64;
    println!("intensity 0 (10/s): {n} onsets in 60 s");
    assert!((n / 600.0 - 1.0).abs() < 0.1, "{n} onsets, want 600 ± 10 %");
    // Ramp to 40 per second over 5 s, then a minute at 40 per second.
    let out = run(&p, 70.0, "intensity=0:0,5:1");
    let left = channel(&out, 0);
    let after = onsets(&left[10 * RATE as usize..]).len() as f64;
    println!("after the ramp (40/s): {after} onsets in 60 s");
    assert!(
        (after / 2400.0 - 1.0).abs() < 0.1,
        "{after} onsets, want 2400 ± 10 %"
    );
    // During the ramp the rate averages 25 per second.
    let during = onsets(&left[..5 * RATE as usize]).len() as f64;
    assert!(
        (during / 125.0 - 1.0).abs() < 0.35,
        "{during} in the ramp, want ≈ 125"
    );
}

#[test]
fn the_bed_crossfades_beneath_the_particles() {
    let dir = TempDir::new("bed");
    let p = drops(
        &dir,
        r#"[flow.bed]
drive = "intensity"
pitch_follow = false
align = false
law = "equal-power"
[[flow.bed.layer]]
clip = "light"
key = 0.0
[[flow.bed.layer]]
clip = "heavy"
key = 1.0
"#,
    );
    // One second: the bed hands over to a second play of its loops after 1.2 s at
    // the earliest, at a random point, and the draft tier's linear interpolation
    // reads white noise up to 3 dB lower at a half-sample phase than on a sample.
    let quiet = rms(&channel(&run(&p, 1.0, "intensity=0"), 0));
    let loud = rms(&channel(&run(&p, 1.0, "intensity=1"), 0));
    println!("bed rms: light {quiet:.4}, heavy {loud:.4}");
    // Noise at ±0.05 vs ±0.2 (rms amp/√3), centre-panned (×0.707), plus drops;
    // read at a random phase through linear interpolation, which passes white
    // noise at √((1−d)² + d²) of its level: 0.71 to 1.
    let within = |x: f64, nominal: f64| (0.65..1.3).contains(&(x / nominal));
    assert!(
        within(quiet, 0.05 / 3f64.sqrt() * std::f64::consts::FRAC_1_SQRT_2),
        "light {quiet}"
    );
    assert!(
        within(loud, 0.2 / 3f64.sqrt() * std::f64::consts::FRAC_1_SQRT_2),
        "heavy {loud}"
    );
    let id = p.param_id("intensity").unwrap();
    check_block_invariance(&p, 6, 12_000, &|inst| {
        inst.jump_param(id, 0.4).unwrap();
    });
    let desc = p.describe();
    assert!(
        desc.contains("flow") && desc.contains("light") && desc.contains("heavy"),
        "{desc}"
    );
}

#[test]
fn a_dense_flow_is_bounded_by_its_cap() {
    let dir = TempDir::new("dense");
    write_mono(&dir.path("long.wav"), &noise(8000, 3, 0.1), RATE);
    let toml = "algorithm = \"flow\"\nbank = \".\"\n[flow]\nrate = 500.0\nmax_particles = 16\n\
                cluster_probability = 0.5\ncluster_size = [2, 4]\n[flow.pool]\nclips = [\"long\"]\n\
                gain_db = [-30.0, 0.0]\n";
    let p = compile(&dir, "dense", toml, &config());
    let mut inst = p.instance(1);
    let mut block = vec![0.0f32; 2 * 64];
    for _ in 0..2000 {
        inst.process(&mut block);
        assert!(inst.live_particles() <= 16);
        assert!(inst.sounding_particles() <= 32);
    }
    let (started, stolen, dropped) = inst.particle_counts();
    println!("500/s with clusters, cap 16: {started} started, {stolen} stolen, {dropped} dropped in 16 s");
    assert!(
        started > 8000 && stolen > 7000,
        "{started} started, {stolen} stolen"
    );
    assert_eq!(dropped, 0, "the queue is sized for the rate");
}

#[test]
fn block_size_does_not_change_a_flow() {
    let dir = TempDir::new("blocks");
    let p = drops(&dir, "");
    let id = p.param_id("intensity").unwrap();
    check_block_invariance(&p, 4, 20_000, &|inst| {
        inst.jump_param(id, 0.7).unwrap();
    });
}

/// A flow of one-sample clicks at `rate` per second with `[flow]` lines `extra`,
/// and no bed unless `bed` gives one.
fn clicks(dir: &TempDir, rate: f64, extra: &str, bed: &str) -> Program {
    write_click(&dir.path("click.wav"), 0.5, RATE);
    let toml = format!(
        "algorithm = \"flow\"\nbank = \".\"\n[parameters.intensity]\nmin = 0.0\nmax = 1.0\n\
         default = 0.0\n[flow]\nrate = {rate:?}\n{extra}\n[flow.pool]\nclips = [\"click\"]\n{bed}"
    );
    compile(dir, "clicks", &toml, &config())
}

#[test]
fn a_cluster_is_spread_over_cluster_spread_ms() {
    // Every arrival brings four more particles within 300 ms: five onsets an
    // arrival, apart (two on one frame are one onset). 2 arrivals a second for
    // 20 s is 40 ± 6 arrivals, so about 200 onsets; a cluster squeezed onto its
    // arrival's frame would leave one onset an arrival (about 40).
    let dir = TempDir::new("flow-cluster");
    let p = clicks(
        &dir,
        2.0,
        "cluster_probability = 1.0\ncluster_size = [4, 4]\ncluster_spread_ms = 300.0",
        "",
    );
    let out = run(&p, 20.0, "intensity=0");
    let on = onsets(&channel(&out, 0));
    let gaps: Vec<usize> = on.windows(2).map(|w| w[1] - w[0]).collect();
    let close = gaps.iter().filter(|&&g| g <= 2400).count();
    println!(
        "{} onsets in 20 s, {close} within 300 ms of the one before",
        on.len()
    );
    assert!(
        (120..=300).contains(&on.len()),
        "{} onsets in 20 s, want about 200 (five a cluster)",
        on.len()
    );
    assert!(
        close * 10 >= on.len() * 7,
        "{close} of {} onsets follow the one before within 300 ms",
        on.len()
    );
}

#[test]
fn a_cluster_size_range_is_refused_past_its_ends_and_taken_up_to_them() {
    let dir = TempDir::new("flow-cluster-size");
    let load = |name: &str, size: &str| -> Vec<String> {
        write_click(&dir.path("click.wav"), 0.5, RATE);
        let path = dir.path(&format!("{name}.toml"));
        std::fs::write(
            &path,
            format!(
                "algorithm = \"flow\"\nbank = \".\"\n[flow]\nrate = 5.0\ncluster_probability = 0.5\n\
                 cluster_size = {size}\n[flow.pool]\nclips = [\"click\"]\n"
            ),
        )
        .unwrap();
        refusals(&path, &config())
    };
    let errs = load("reversed", "[3, 2]");
    assert!(
        errs.iter().any(|e| e.contains("reversed.toml:")
            && e.contains("flow.cluster_size: must satisfy min ≤ max ≤ 64")),
        "{errs:#?}"
    );
    let errs = load("equal", "[2, 2]");
    assert!(errs.is_empty(), "a fixed cluster size of 2: {errs:#?}");
    // The top of the range is 64 extra particles: 64 is taken, 65 is not.
    let errs = load("top", "[1, 64]");
    assert!(errs.is_empty(), "up to 64 extra particles: {errs:#?}");
    let errs = load("past", "[1, 65]");
    assert!(
        errs.iter().any(|e| e.contains("past.toml:")
            && e.contains("flow.cluster_size: must satisfy min ≤ max ≤ 64")),
        "{errs:#?}"
    );
}

#[test]
fn the_bed_hands_over_without_a_click() {
    // A bed of a slow sine (20 Hz at 8 kHz: at most 0.016 of its amplitude from
    // one sample to the next) and no particles. The handover between its two
    // plays (every 1.2–2.8 s, 0.5 s long) is an equal-power fade that ends with
    // the incoming play at full gain and the outgoing at none: no step anywhere.
    // One that stopped short would drop the outgoing play at once, a step of up
    // to the sine's amplitude.
    let dir = TempDir::new("flow-handover");
    write_mono(&dir.path("lo.wav"), &sine_loop(8000, 20, 0.4), RATE);
    write_mono(&dir.path("hi.wav"), &sine_loop(8000, 20, 0.4), RATE);
    let p = clicks(
        &dir,
        0.0,
        "",
        "[flow.bed]\ndrive = \"intensity\"\npitch_follow = false\nalign = false\n\
         law = \"equal-power\"\n[[flow.bed.layer]]\nclip = \"lo\"\nkey = 0.0\n\
         [[flow.bed.layer]]\nclip = \"hi\"\nkey = 1.0\n",
    );
    for seed in 0..4 {
        let opts = RenderOptions {
            seconds: 8.0,
            seed,
            automation: vec![Automation::parse("intensity=0").unwrap()],
            triggers: Vec::new(),
        };
        let left = channel(&render_offline(&p, &opts, &mut |_, _| {}).unwrap(), 0);
        let jump = left
            .windows(2)
            .skip(64)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0f32, f32::max);
        println!("seed {seed}: rms {:.3}, largest step {jump:.4}", rms(&left));
        assert!(rms(&left) > 0.1, "seed {seed}: the bed plays");
        // The sine's own slope (0.4 · 0.707 · 2π/400 = 0.0044), twice that
        // where the two plays sum mid-handover, with room for interpolation.
        assert!(jump < 0.02, "seed {seed}: a step of {jump} in the bed");
    }
}
