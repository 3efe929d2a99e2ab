//! The stochastic particle model: collision rate follows the system energy, every
//! voice has its own generator, footsteps have the right length and brightness,
//! bubbles ring at their Minnaert pitch and rise, beds loop seamlessly, and bad
//! settings are refused.

use crate::alloc_guard::allocations;

use crate::util::{error_db, frequency, max_jump, peak, rms_frequency};
use animaudio::synth::stochastic::{Params, ParticleMode, Particles, Preset, Settings};
use animaudio::synth::{check_fields, Model, Patch, SynthOptions, SynthRng};
use animaudio::Quality;
use rand::SeedableRng;

use super::{ctx, RATE};

/// From the first to the last sample within 40 dB of the peak, in seconds.
fn duration_40db(x: &[f32]) -> f64 {
    let peak = peak(x);
    let loud = |s: &f32| s.abs() >= peak * 0.01;
    let first = x.iter().position(loud).unwrap_or(0);
    let last = x.iter().rposition(loud).unwrap_or(0);
    (last - first) as f64 / RATE
}

fn render_patch(path: &str, opts: &SynthOptions) -> Vec<Vec<f32>> {
    let patch = Patch::load(path).expect("patch loads");
    patch
        .render(opts)
        .expect("patch renders")
        .into_iter()
        .map(|r| r.clip.channels[0].clone())
        .collect()
}

#[test]
fn collision_rate_follows_system_energy() {
    let p = Params {
        rate_hz: 4000.0,
        system_t60_s: 0.6,
        pushes: 1,
        ..Params::preset(Preset::Gravel)
    };
    let mut rng = SynthRng::seed_from_u64(1);
    let mut sys = Particles::new(&p, &ctx(Quality::Draft, 0.6), &mut rng);
    let window = 4800; // 0.1 s
    let mut block = vec![0.0f32; window];
    let mut counts = Vec::new();
    let mut last = 0;
    for _ in 0..6 {
        sys.process(&mut block);
        counts.push(sys.collisions() - last);
        last = sys.collisions();
    }
    // E(t) = 10^(−3t/T60): expected collisions in [a, b) are rate·∫E.
    let k = 3.0 * std::f64::consts::LN_10 / p.system_t60_s;
    let expected: Vec<f64> = (0..6)
        .map(|i| {
            let (a, b) = (i as f64 * 0.1, (i + 1) as f64 * 0.1);
            p.rate_hz * ((-k * a).exp() - (-k * b).exp()) / k
        })
        .collect();
    println!("collisions per 0.1 s: {counts:?}");
    println!(
        "expected (rate·∫E):   {:?}",
        expected.iter().map(|e| e.round()).collect::<Vec<_>>()
    );
    for w in counts.windows(2) {
        assert!(
            w[1] < w[0],
            "collision counts must fall as energy decays: {counts:?}"
        );
    }
    for (c, e) in counts.iter().zip(&expected) {
        let err = (*c as f64 - e).abs() / e;
        // Poisson noise: ±3σ = 3/√e relative, plus the forced first collision.
        assert!(err < 3.0 / e.sqrt() + 0.02, "count {c} vs expected {e:.0}");
    }
}

#[test]
fn every_voice_has_its_own_generator() {
    let p = Params::preset(Preset::Gravel);
    let run = |seed: u64| {
        let mut rng = SynthRng::seed_from_u64(seed);
        let mut sys = Particles::new(&p, &ctx(Quality::Game, 0.3), &mut rng);
        let mut out = vec![0.0f32; 14_400];
        sys.process(&mut out);
        out
    };
    assert_eq!(run(7), run(7), "same seed, same output");
    assert_ne!(run(7), run(8), "another seed, another output");

    let opts = SynthOptions {
        quality: Some(Quality::Draft),
        ..SynthOptions::default()
    };
    let a = render_patch("samples/synth/step_gravel.toml", &opts);
    let b = render_patch("samples/synth/step_gravel.toml", &opts);
    assert_eq!(a, b, "a patch renders bit-identically");
    for i in 0..a.len() {
        for j in i + 1..a.len() {
            assert_ne!(a[i], a[j], "variations {i} and {j} must differ");
        }
    }
}

#[test]
fn footsteps_have_their_length_and_sand_is_darker_than_gravel() {
    let mut centroid = Vec::new();
    for path in [
        "samples/synth/step_gravel.toml",
        "samples/synth/step_sand.toml",
    ] {
        let clips = render_patch(path, &SynthOptions::default());
        assert_eq!(clips.len(), 8, "{path}: 8 variations");
        let durations: Vec<f64> = clips.iter().map(|c| duration_40db(c)).collect();
        let mean = clips.iter().map(|c| rms_frequency(c, RATE)).sum::<f64>() / clips.len() as f64;
        println!("{path}: durations (−40 dB) {durations:.2?} s, mean RMS frequency {mean:.0} Hz");
        for (c, d) in clips.iter().zip(&durations) {
            assert!(c.iter().all(|s| s.is_finite()));
            assert!((0.25..=0.6).contains(d), "{path}: a step lasts {d:.3} s");
        }
        centroid.push(mean);
    }
    assert!(
        centroid[1] < 0.7 * centroid[0],
        "sand ({:.0} Hz) must be clearly darker than gravel ({:.0} Hz)",
        centroid[1],
        centroid[0]
    );
}

#[test]
fn a_bubble_rings_at_its_minnaert_pitch_and_rises() {
    let p = Params {
        rate_hz: 0.0,
        sustain: 0.0,
        pushes: 1,
        bubbles: 1.0,
        bubble_radius_min_mm: 1.0,
        bubble_radius_max_mm: 1.0,
        modes: vec![ParticleMode {
            freq_hz: 1000.0,
            t60_s: 0.001,
            gain: 0.0,
        }],
        ..Params::preset(Preset::Rain)
    };
    let mut rng = SynthRng::seed_from_u64(3);
    let mut sys = Particles::new(&p, &ctx(Quality::Reference, 0.05), &mut rng);
    let mut out = vec![0.0f32; 2400];
    sys.process(&mut out);
    // Minnaert: f0 = 3.29/r; van den Doel: f(t) = f0·(1 + 0.1·d·t), d = 0.13 + 0.0072·r^−1.5.
    let r: f64 = 1e-3;
    let sigma = 0.1 * (0.13 + 0.0072 * r.powf(-1.5));
    let want = |t: f64| 3.29 / r * (1.0 + sigma * t);
    let early = frequency(&out[..240], RATE);
    let late = frequency(&out[960..1440], RATE);
    println!(
        "1 mm bubble: {early:.0} Hz over 0–5 ms (model {:.0}), {late:.0} Hz over 20–30 ms (model {:.0})",
        want(0.0025),
        want(0.025)
    );
    assert!(
        (early / want(0.0025) - 1.0).abs() < 0.02,
        "starts near 3.29 kHz: {early}"
    );
    assert!((late / want(0.025) - 1.0).abs() < 0.02, "and rises: {late}");
}

#[test]
fn rain_beds_loop_seamlessly() {
    for path in [
        "samples/synth/rain_bed_light.toml",
        "samples/synth/rain_bed_heavy.toml",
    ] {
        let patch = Patch::load(path).expect("loads");
        let opts = SynthOptions {
            quality: Some(Quality::Draft),
            ..SynthOptions::default()
        };
        let clip = &patch.render(&opts).expect("renders")[0].clip;
        let lp = clip.loop_points.expect("a bed is a loop");
        let c = &clip.channels[0][lp.start..lp.end];
        let seam = (c[0] - c[c.len() - 1]).abs();
        let within = max_jump(c);
        println!("{path}: seam step {seam:.4}, largest step within {within:.4}");
        assert!(seam <= within, "{path}: seam {seam} > within {within}");
        assert!(c.iter().all(|s| s.is_finite()));
    }
}

#[test]
fn bad_settings_are_refused_by_name() {
    let cases: Vec<(Settings, &str)> = vec![
        (
            Settings {
                rate_hz: Some(f64::NAN),
                ..Settings::default()
            },
            "rate_hz",
        ),
        (
            Settings {
                system_t60_s: Some(f64::INFINITY),
                ..Settings::default()
            },
            "system_t60_s",
        ),
        (
            Settings {
                jitter: Some(-0.1),
                ..Settings::default()
            },
            "jitter",
        ),
        (
            Settings {
                system_t60_s: Some(0.0),
                ..Settings::default()
            },
            "system_t60_s",
        ),
        (
            Settings {
                rate_hz: Some(1e12),
                ..Settings::default()
            },
            "rate_hz",
        ),
        (
            Settings {
                modes: Some(vec![ParticleMode {
                    freq_hz: f64::NAN,
                    t60_s: 0.01,
                    gain: 1.0,
                }]),
                ..Settings::default()
            },
            "modes[0].freq_hz",
        ),
        (
            Settings {
                modes: Some(vec![ParticleMode {
                    freq_hz: 1000.0,
                    t60_s: -1.0,
                    gain: 1.0,
                }]),
                ..Settings::default()
            },
            "modes[0].t60_s",
        ),
    ];
    for (s, field) in cases {
        let problems = check_fields(&s.fields());
        assert!(
            problems.iter().any(|p| p.field == field),
            "{field} must be refused: {problems:?}"
        );
    }
    assert!(check_fields(&Settings::default().fields()).is_empty());
    let inverted = Settings {
        bubble_radius_min_mm: Some(3.0),
        bubble_radius_max_mm: Some(1.0),
        ..Settings::default()
    };
    assert!(!inverted.check(&ctx(Quality::Game, 1.0)).is_empty());
}

#[test]
fn tiers_draw_the_same_numbers_and_approach_the_reference() {
    let s = Settings {
        preset: Preset::Gravel,
        ..Settings::default()
    };
    let run = |q: Quality| {
        let mut rng = SynthRng::seed_from_u64(4);
        let t = std::time::Instant::now();
        let x = s.render(&ctx(q, 0.5), &mut rng).expect("renders")[0]
            .clip
            .channels[0]
            .clone();
        (x, t.elapsed().as_secs_f64() * 1e9 / (0.5 * RATE))
    };
    let (reference, ns_ref) = run(Quality::Reference);
    let (game, ns_game) = run(Quality::Game);
    let (draft, ns_draft) = run(Quality::Draft);
    let (eg, ed) = (error_db(&game, &reference), error_db(&draft, &reference));
    println!("gravel tiers: draft {ed:.1} dB {ns_draft:.0} ns/sample, game {eg:.1} dB {ns_game:.0} ns/sample, reference {ns_ref:.0} ns/sample");
    assert!(
        eg < -6.0,
        "game follows the reference sample by sample: {eg} dB"
    );
    assert!(eg < ed, "game is closer than draft");
}

#[test]
fn output_is_block_size_invariant_and_process_never_allocates() {
    let p = Params::preset(Preset::Rain);
    let render = |block: usize| {
        let mut rng = SynthRng::seed_from_u64(6);
        let mut sys = Particles::new(&p, &ctx(Quality::Reference, 0.25), &mut rng);
        let mut out = vec![0.0f32; 12_000];
        let n = allocations(|| {
            for b in out.chunks_mut(block) {
                sys.process(b);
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

/// The shaker preset (Cook's maraca): four equal shakes a quarter second apart, each
/// a burst of bead collisions that dies away before the next, through one gourd
/// resonance near 3.2 kHz. (The other presets are pinned byte for byte by the banks
/// they make, `banks::committed_banks_match_their_patches`; no bank uses this one.)
#[test]
fn the_shaker_shakes_four_times_through_its_gourd() {
    let p = Params::preset(Preset::Shaker);
    let mut rng = SynthRng::seed_from_u64(3);
    let mut sys = Particles::new(&p, &ctx(Quality::Game, 1.25), &mut rng);
    let mut y = vec![0.0f32; (1.25 * RATE) as usize];
    for block in y.chunks_mut(256) {
        sys.process(block);
    }
    let quarter = (0.25 * RATE) as usize;
    let energy = |x: &[f32]| x.iter().map(|&s| f64::from(s).powi(2)).sum::<f64>();
    let shakes: Vec<f64> = y.chunks(quarter).map(energy).collect();
    let db: Vec<f64> = shakes
        .iter()
        .map(|e| 10.0 * (e / shakes[0]).log10())
        .collect();
    // Within a shake: its first 50 ms against its last 50 ms (it dies away).
    let within: Vec<f64> = y
        .chunks(quarter)
        .take(4)
        .map(|c| 10.0 * (energy(&c[..2400]) / energy(&c[c.len() - 2400..])).log10())
        .collect();
    let centre = rms_frequency(&y[..4 * quarter], RATE);
    println!("shakes (dB re the first) {db:.1?}, first vs last 50 ms of each {within:.0?} dB, RMS frequency {centre:.0} Hz");
    assert!(
        db[1..4].iter().all(|d| d.abs() < 3.0),
        "four equal shakes: {db:?}"
    );
    assert!(db[4] < -40.0, "then silence: {db:?}");
    assert!(
        within.iter().all(|&w| w > 20.0),
        "each shake dies away: {within:?}"
    );
    assert!((2500.0..4000.0).contains(&centre), "the gourd: {centre} Hz");
}
