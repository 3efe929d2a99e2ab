//! The wind model: brightness and level rise with speed, gusts modulate it, the
//! whoosh peaks at the pass and sweeps down, beds loop seamlessly, bad settings are
//! refused, and renders are deterministic.

use crate::alloc_guard::allocations;

use crate::util::{error_db, max_jump, rms, rms_frequency};
use animaudio::synth::wind::{Gust, Kind, Settings};
use animaudio::synth::{check_fields, Model, Patch, SynthOptions, SynthRng};
use animaudio::Quality;
use rand::SeedableRng;

use super::{ctx, RATE};

fn render(s: &Settings, quality: Quality, seconds: f64, seed: u64) -> Vec<f32> {
    let c = ctx(quality, seconds);
    let mut rng = SynthRng::seed_from_u64(seed);
    let take = s.render(&c, &mut rng).expect("renders");
    take[0].clip.channels[0].clone()
}

fn steady(speed: f64) -> Settings {
    Settings {
        speed_mps: speed,
        gust: Gust {
            depth: 0.0,
            period_s: 1.0,
        },
        ..Settings::default()
    }
}

#[test]
fn brightness_and_level_rise_with_speed() {
    let mut last = (0.0, 0.0);
    for speed in [3.0, 8.0, 20.0] {
        let x = render(&steady(speed), Quality::Game, 0.5, 1);
        let (level, bright) = (rms(&x), rms_frequency(&x, RATE));
        println!("wind at {speed} m/s: RMS {level:.4}, RMS frequency {bright:.0} Hz");
        assert!(x.iter().all(|s| s.is_finite()));
        assert!(level > 1.5 * last.0, "level rises with speed");
        assert!(bright > 1.2 * last.1, "brightness rises with speed");
        last = (level, bright);
    }
}

#[test]
fn gusts_modulate_the_level() {
    let spread = |depth: f64| {
        let s = Settings {
            gust: Gust {
                depth,
                period_s: 0.5,
            },
            ..Settings::default()
        };
        let x = render(&s, Quality::Game, 3.0, 2);
        let env: Vec<f64> = x.chunks(2400).map(rms).collect();
        let mean = env.iter().sum::<f64>() / env.len() as f64;
        let var = env.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / env.len() as f64;
        var.sqrt() / mean
    };
    let (calm, gusty) = (spread(0.0), spread(0.6));
    println!(
        "envelope variation (std/mean of 50 ms RMS): steady {calm:.3}, gusts 0.6 → {gusty:.3}"
    );
    assert!(gusty > 3.0 * calm, "gusts must be heard: {calm} vs {gusty}");
}

#[test]
fn a_whoosh_peaks_at_the_pass_and_sweeps_down() {
    let s = Settings {
        kind: Kind::Whoosh,
        gust: Gust {
            depth: 0.0,
            period_s: 1.0,
        },
        whistles: Vec::new(),
        ..Settings::default()
    };
    let x = render(&s, Quality::Reference, 1.0, 3);
    let env: Vec<f64> = x.chunks(2400).map(rms).collect();
    let loudest = env
        .iter()
        .enumerate()
        .fold((0, 0.0), |m, (i, &e)| if e > m.1 { (i, e) } else { m })
        .0;
    let t_peak = (loudest as f64 + 0.5) * 0.05;
    // Equal speeds either side of the pass (±0.1 s): only Doppler tells them apart.
    let at = |t: f64| &x[((t - 0.05) * RATE) as usize..((t + 0.05) * RATE) as usize];
    let (before, after) = (
        rms_frequency(at(s.pass.time_s - 0.1), RATE),
        rms_frequency(at(s.pass.time_s + 0.1), RATE),
    );
    println!("whoosh: loudest at {t_peak:.3} s (pass at {} s); RMS frequency {before:.0} Hz before, {after:.0} Hz after", s.pass.time_s);
    assert!(
        (t_peak - s.pass.time_s).abs() <= 0.05,
        "loudest at the pass"
    );
    assert!(env[loudest] > 10.0 * env[0], "rises from quiet");
    assert!(
        before > 1.05 * after,
        "Doppler: higher approaching than receding"
    );
}

#[test]
fn the_forest_wind_bed_loops_seamlessly() {
    let patch = Patch::load("samples/synth/forest_wind.toml").expect("loads");
    let opts = SynthOptions {
        quality: Some(Quality::Draft),
        ..SynthOptions::default()
    };
    let clip = &patch.render(&opts).expect("renders")[0].clip;
    let lp = clip.loop_points.expect("a bed is a loop");
    let c = &clip.channels[0][lp.start..lp.end];
    let seam = (c[0] - c[c.len() - 1]).abs();
    let within = max_jump(c);
    println!(
        "forest wind: {} s loop, seam step {seam:.4}, largest step within {within:.4}",
        c.len() as f64 / RATE
    );
    assert!(seam <= within, "seam {seam} > within {within}");
}

#[test]
fn renders_are_deterministic_and_seeds_differ() {
    let s = Settings::default();
    let a = render(&s, Quality::Draft, 0.2, 9);
    assert_eq!(a, render(&s, Quality::Draft, 0.2, 9));
    assert_ne!(a, render(&s, Quality::Draft, 0.2, 10));
}

#[test]
fn bad_settings_are_refused_by_name() {
    let mut cases = vec![
        (
            Settings {
                speed_mps: f64::NAN,
                ..Settings::default()
            },
            "speed_mps",
        ),
        (
            Settings {
                speed_mps: -3.0,
                ..Settings::default()
            },
            "speed_mps",
        ),
        (
            Settings {
                q: 0.0,
                ..Settings::default()
            },
            "q",
        ),
        (
            Settings {
                hz_per_mps: f64::INFINITY,
                ..Settings::default()
            },
            "hz_per_mps",
        ),
        (
            Settings {
                gust: Gust {
                    depth: 2.0,
                    period_s: 1.0,
                },
                ..Settings::default()
            },
            "gust.depth",
        ),
    ];
    let mut s = Settings::default();
    s.pass.distance_m = 0.0;
    cases.push((s, "pass.distance_m"));
    let mut s = Settings::default();
    s.whistles[0].diameter_mm = f64::NAN;
    cases.push((s, "whistles[0].diameter_mm"));
    for (s, field) in cases {
        let problems = check_fields(&s.fields());
        assert!(
            problems.iter().any(|p| p.field == field),
            "{field}: {problems:?}"
        );
    }
    assert!(check_fields(&Settings::default().fields()).is_empty());
}

#[test]
fn tiers_draw_the_same_numbers_and_approach_the_reference() {
    let s = Settings::default();
    let run = |q: Quality| {
        let t = std::time::Instant::now();
        let x = render(&s, q, 0.5, 4);
        (x, t.elapsed().as_secs_f64() * 1e9 / (0.5 * RATE))
    };
    let (reference, ns_ref) = run(Quality::Reference);
    let (game, ns_game) = run(Quality::Game);
    let (draft, ns_draft) = run(Quality::Draft);
    let (eg, ed) = (error_db(&game, &reference), error_db(&draft, &reference));
    println!("wind tiers: draft {ed:.1} dB {ns_draft:.0} ns/sample, game {eg:.1} dB {ns_game:.0} ns/sample, reference {ns_ref:.0} ns/sample");
    assert!(
        eg < -20.0,
        "game follows the reference sample by sample: {eg} dB"
    );
    assert!(eg < ed, "game is closer than draft");
}

#[test]
fn output_is_block_size_invariant_and_process_never_allocates() {
    use animaudio::synth::wind::WindState;
    let s = Settings {
        kind: Kind::Whoosh,
        ..Settings::default()
    };
    let c = ctx(Quality::Game, 0.5);
    let render = |block: usize| {
        let mut rng = SynthRng::seed_from_u64(6);
        let mut voice = WindState::new(&s, &c, &mut rng);
        let mut out = vec![0.0f32; 24_000];
        let n = allocations(|| {
            for b in out.chunks_mut(block) {
                voice.process(b);
            }
        });
        (out, n)
    };
    let (reference, _) = render(512);
    for block in [1, 7, 64, 512] {
        let (x, n) = render(block);
        assert_eq!(x, reference, "blocks of {block}");
        assert_eq!(n, 0, "blocks of {block}: process allocated");
    }
}
