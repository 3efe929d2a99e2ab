//! The friction model: the contact never injects energy (passivity) even at extreme
//! stiffness and normal force, it never emits NaN, it sounds while it rubs and falls
//! silent after, and bad settings are refused.

use crate::util::{db, error_db, rms};

use crate::alloc_guard::allocations;

use animaudio::synth::friction::{FrictionState, Motion, Settings, PASSIVITY_TOLERANCE};
use animaudio::synth::{check_fields, Model, SynthRng};
use animaudio::Quality;
use rand::SeedableRng;

use super::ctx;

fn run(s: &Settings, quality: Quality, seconds: f64) -> (FrictionState, Vec<f32>) {
    let c = ctx(quality, seconds);
    let mut rng = SynthRng::seed_from_u64(5);
    let mut voice = FrictionState::new(s, &c, &mut rng);
    let mut out = vec![0.0f32; c.frames()];
    for block in out.chunks_mut(256) {
        voice.process(block);
    }
    (voice, out)
}

#[test]
fn scrape_contact_is_passive_at_extreme_settings() {
    // (normal force N, bristle stiffness N/m, hand spring N/m, mass kg)
    let cases = [
        (3.0, 1e5, 3e3, 0.05),
        (1e7, 1e13, 1e10, 0.05),
        (1e7, 1.0, 1.0, 1e-4),
        (0.0, 1e13, 1e10, 1e-4),
        (1e7, 1e13, 1.0, 100.0),
        (500.0, 1e9, 1e6, 1e-4),
    ];
    for (n, k0, kd, m) in cases {
        let s = Settings {
            normal_force_n: n,
            bristle_stiffness_n_per_m: k0,
            drive_stiffness_n_per_m: kd,
            mass_kg: m,
            speed_mps: 2.0,
            roughness_mm: 0.5,
            ..Settings::default()
        };
        for q in [Quality::Draft, Quality::Reference] {
            let (voice, out) = run(&s, q, 0.1);
            let p = voice.passivity();
            println!(
                "scrape N={n:e} σ0={k0:e} kd={kd:e} m={m:e} {q:?}: worst excess {:.1e}, work {:.3e} J, dissipated {:.3e} J, corrections {}",
                p.worst_excess, p.work_j, p.dissipated_j, p.corrections
            );
            assert!(out.iter().all(|x| x.is_finite()), "no NaN/inf");
            assert!(voice.body_energy().is_finite());
            assert!(
                p.worst_excess <= PASSIVITY_TOLERANCE,
                "a step gained energy: {p:?}"
            );
            assert_eq!(p.corrections, 0);
            assert!(p.dissipated_j >= 0.0 && p.work_j.is_finite());
        }
    }
}

#[test]
fn rolling_contact_is_passive_from_soft_to_rigid() {
    for kc in [1e3, 1e7, 1e10, 1e13] {
        for (n, m) in [(0.0, 0.03), (1e7, 1e-4), (0.0, 100.0)] {
            let s = Settings {
                motion: Motion::Roll,
                contact_stiffness_n_per_m: kc,
                normal_force_n: n,
                mass_kg: m,
                speed_mps: 3.0,
                roughness_mm: 0.2,
                ..Settings::default()
            };
            let (voice, out) = run(&s, Quality::Draft, 0.1);
            let p = voice.passivity();
            println!(
                "roll kc={kc:e} N={n:e} m={m:e}: worst excess {:.1e}, work {:.3e} J, dissipated {:.3e} J",
                p.worst_excess, p.work_j, p.dissipated_j
            );
            assert!(out.iter().all(|x| x.is_finite()), "no NaN/inf");
            assert!(
                p.worst_excess <= PASSIVITY_TOLERANCE,
                "a step gained energy: {p:?}"
            );
            assert_eq!(p.corrections, 0);
        }
    }
}

#[test]
fn a_scrape_sounds_while_it_moves_and_the_body_falls_silent_after() {
    let s = Settings {
        fade_s: 0.05,
        ..Settings::default()
    };
    // 0.4 s of scraping, then the hand stops (fade at the end of the take).
    let (voice, out) = run(&s, Quality::Game, 0.4);
    let moving = rms(&out[4800..14_400]);
    assert!(moving > 0.0, "scraping makes sound");
    // Continue with the speed at zero: feed another second of silence.
    let mut voice = voice;
    let mut tail = vec![0.0f32; 48_000 * 4];
    for block in tail.chunks_mut(256) {
        voice.process(block);
    }
    let end = rms(&tail[tail.len() - 4800..]);
    println!(
        "scrape RMS while moving {moving:.3e}, 4 s after stopping {end:.3e}, body energy {:.3e}",
        voice.body_energy()
    );
    assert!(
        end < moving * 1e-3,
        "the body rings down after the scrape stops"
    );
}

#[test]
fn bad_settings_are_refused_by_name() {
    let cases = [
        (
            Settings {
                normal_force_n: -1.0,
                ..Settings::default()
            },
            "normal_force_n",
        ),
        (
            Settings {
                bristle_stiffness_n_per_m: f64::NAN,
                ..Settings::default()
            },
            "bristle_stiffness_n_per_m",
        ),
        (
            Settings {
                mass_kg: 0.0,
                ..Settings::default()
            },
            "mass_kg",
        ),
        (
            Settings {
                speed_mps: f64::INFINITY,
                ..Settings::default()
            },
            "speed_mps",
        ),
        (
            Settings {
                contact_stiffness_n_per_m: 1e20,
                ..Settings::default()
            },
            "contact_stiffness_n_per_m",
        ),
        (
            Settings {
                stribeck_mps: 0.0,
                ..Settings::default()
            },
            "stribeck_mps",
        ),
    ];
    for (s, field) in cases {
        let problems = check_fields(&s.fields());
        assert!(
            problems.iter().any(|p| p.field == field),
            "{field}: {problems:?}"
        );
    }
    let mut s = Settings::default();
    s.modes[1].t60_s = f64::NAN;
    assert!(check_fields(&s.fields())
        .iter()
        .any(|p| p.field == "modes[1].t60_s"));
    assert!(check_fields(&Settings::default().fields()).is_empty());
    let inverted = Settings {
        mu_static: 0.2,
        mu_kinetic: 0.5,
        ..Settings::default()
    };
    assert!(!inverted.check(&ctx(Quality::Game, 1.0)).is_empty());
}

#[test]
fn tiers_measured_against_the_reference() {
    for motion in [Motion::Scrape, Motion::Roll] {
        let s = Settings {
            motion,
            ..Settings::default()
        };
        let timed = |q: Quality| {
            let t = std::time::Instant::now();
            let (_, x) = run(&s, q, 0.3);
            (x, t.elapsed().as_secs_f64() * 1e9 / (0.3 * 48_000.0))
        };
        let (reference, ns_ref) = timed(Quality::Reference);
        let (game, ns_game) = timed(Quality::Game);
        let (draft, ns_draft) = timed(Quality::Draft);
        let (eg, ed) = (error_db(&game, &reference), error_db(&draft, &reference));
        println!("{motion:?} tiers: draft {ed:.1} dB {ns_draft:.0} ns/sample, game {eg:.1} dB {ns_game:.0} ns/sample, reference {ns_ref:.0} ns/sample");
        assert!(eg.is_finite() && ed.is_finite());
        // Stick-slip is chaotic: the tiers slip at different instants, so their
        // samples part (the sample errors above) while what a listener hears, the
        // level and the spectral tilt (first difference over signal), follows the
        // physics every tier shares (normal force and speed set the power the
        // contact dissipates). A scrape's tiers agree to 0.5 dB on both (measured
        // 0.12 dB at most); rolling is rougher (docs/accuracy/report.md: 9.5 dB of
        // log-spectral distance at draft; measured here 4.1 dB of level and 0.7 dB of
        // tilt at draft), so 6 dB (half or double the amplitude) and 1.5 dB there.
        let tilt = |x: &[f32]| {
            let d: Vec<f32> = x.windows(2).map(|w| w[1] - w[0]).collect();
            db(rms(&d)) - db(rms(x))
        };
        let (level_db, tilt_db) = match motion {
            Motion::Scrape => (0.5, 0.5),
            _ => (6.0, 1.5),
        };
        for (q, x) in [("draft", &draft), ("game", &game)] {
            let (level, t) = (db(rms(x)) - db(rms(&reference)), tilt(x) - tilt(&reference));
            println!("{motion:?} {q}: level {level:+.2} dB, tilt {t:+.2} dB against the reference");
            assert!(
                level.abs() < level_db && t.abs() < tilt_db,
                "{motion:?} {q}: level {level:+.2} dB, tilt {t:+.2} dB from the reference"
            );
        }
    }
}

#[test]
fn output_is_block_size_invariant_and_process_never_allocates() {
    for motion in [Motion::Scrape, Motion::Roll] {
        let s = Settings {
            motion,
            ..Settings::default()
        };
        let c = ctx(Quality::Game, 0.3);
        let render = |block: usize| {
            let mut rng = SynthRng::seed_from_u64(6);
            let mut voice = FrictionState::new(&s, &c, &mut rng);
            let mut out = vec![0.0f32; c.frames()];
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
            assert_eq!(x, reference, "{motion:?}: blocks of {block}");
            assert_eq!(n, 0, "{motion:?}: blocks of {block}: process allocated");
        }
    }
}

/// Above the Stribeck speed a sliding contact rubs with kinetic friction, not static:
/// on a smooth surface (no lift, so the normal force is the load) the energy the
/// contact dissipates over the take is `μ_kinetic · N` times the distance the hand
/// moved. This is what makes stick–slip: friction that falls once the probe slips.
/// Two-sided: a contact stuck at `μ_static` (no Stribeck drop) dissipates 0.6/0.35
/// of it, one with no friction none.
#[test]
fn sliding_friction_falls_to_kinetic_above_the_stribeck_speed() {
    let s = Settings {
        roughness_mm: 0.0,
        speed_mps: 0.3,
        fade_s: 0.02,
        ..Settings::default()
    };
    let seconds = 0.5;
    let (voice, _) = run(&s, Quality::Reference, seconds);
    let p = voice.passivity();
    // The hand's path: full speed between two smoothstep ramps of `fade_s`, each of
    // which covers half of what full speed would.
    let distance = s.speed_mps * (seconds - s.fade_s);
    let mu = p.dissipated_j / (s.normal_force_n * distance);
    println!(
        "dissipated {:.4} J over {distance:.3} m at {} N: effective μ {mu:.3} (kinetic {}, static {})",
        p.dissipated_j, s.normal_force_n, s.mu_kinetic, s.mu_static
    );
    assert!(
        (mu - s.mu_kinetic).abs() < 0.05 * s.mu_kinetic,
        "sliding friction μ {mu:.3}, expected the kinetic {}",
        s.mu_kinetic
    );
}
