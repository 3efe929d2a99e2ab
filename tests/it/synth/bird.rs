//! The bird model: chirps sweep the way they are set, are silent below the phonation
//! threshold, and stay finite and deterministic.

use crate::util::{rms, zero_crossings};

use animaudio::synth::bird::Settings;
use animaudio::synth::{Model, SynthRng};
use animaudio::Quality;
use rand::SeedableRng;

use super::{ctx, RATE};

fn render(s: &Settings, q: Quality, seconds: f64) -> Vec<f32> {
    let ctx = ctx(q, seconds);
    let mut rng = SynthRng::seed_from_u64(5);
    s.render(&ctx, &mut rng)
        .unwrap()
        .remove(0)
        .clip
        .channels
        .remove(0)
}

/// Frequency from upward zero crossings (linearly interpolated) in `x[a..b]`.
fn zero_crossing_hz(x: &[f32], a: usize, b: usize) -> f64 {
    let times = zero_crossings(&x[a.saturating_sub(1)..b]);
    assert!(times.len() > 4, "too few crossings in {a}..{b}");
    (times.len() - 1) as f64 * RATE / (times[times.len() - 1] - times[0])
}

fn one_chirp(start_hz: f64, end_hz: f64) -> Settings {
    Settings {
        syllables: 1,
        syllable_s: 0.3,
        start_hz,
        end_hz,
        jitter: 0.0,
        breath_noise: 0.0,
        nonlinearity: 0.2,
        tract_hz: 0.5 * (start_hz + end_hz),
        tract_q: 1.0,
        ..Settings::default()
    }
}

#[test]
fn chirps_sweep_as_set() {
    for q in [Quality::Draft, Quality::Game, Quality::Reference] {
        for (f0, f1) in [(2000.0, 4000.0), (5000.0, 2500.0)] {
            let x = render(&one_chirp(f0, f1), q, 0.4);
            assert!(x.iter().all(|v| v.is_finite()));
            // The chirp starts at 10 ms and lasts 300 ms; measure over 10 ms windows
            // centred at 30 % and 70 % of it, where the pitch is f0·(f1/f0)^u.
            let at = |u: f64| ((0.01 + 0.3 * u) * RATE) as usize;
            let w = (0.005 * RATE) as usize;
            for u in [0.3, 0.7] {
                let measured = zero_crossing_hz(&x, at(u) - w, at(u) + w);
                let expected = f0 * (f1 / f0).powf(u);
                let cents = 1200.0 * (measured / expected).log2();
                println!("{q:?} {f0}→{f1} Hz at {u}: {measured:.0} Hz (expected {expected:.0}, {cents:+.1} cents)");
                assert!(
                    cents.abs() < 30.0,
                    "{q:?} {f0}→{f1} at {u}: {measured} vs {expected}"
                );
            }
        }
    }
}

#[test]
fn silent_below_the_phonation_threshold() {
    let loud = render(&one_chirp(3000.0, 3000.0), Quality::Game, 0.4);
    let quiet = render(
        &Settings {
            pressure: 0.8,
            ..one_chirp(3000.0, 3000.0)
        },
        Quality::Game,
        0.4,
    );
    let ratio_db = 20.0 * (rms(&quiet).max(1e-12) / rms(&loud)).log10();
    println!("below threshold: {ratio_db:.1} dB re above");
    assert!(ratio_db < -60.0, "{ratio_db} dB");
}

#[test]
fn trill_modulates_pitch_and_variations_differ() {
    let trill = Settings {
        trill_hz: 30.0,
        trill_depth: 0.3,
        ..one_chirp(3000.0, 3000.0)
    };
    let x = render(&trill, Quality::Game, 0.4);
    // Over 1/60 s windows the pitch alternates between the trill's extremes.
    let w = (RATE / 120.0) as usize;
    let freqs: Vec<f64> = (0..12)
        .map(|i| {
            let c = (0.06 * RATE) as usize + i * w;
            zero_crossing_hz(&x, c - w / 2, c + w / 2)
        })
        .collect();
    let (lo, hi) = freqs
        .iter()
        .fold((f64::MAX, 0.0f64), |(l, h), &f| (l.min(f), h.max(f)));
    println!("trill range {lo:.0}..{hi:.0} Hz");
    assert!(hi / lo > 1.15, "trill range {lo}..{hi}");
    // Two generators, two chirp sets; one generator, the same one.
    let d = Settings::default();
    let ctx = ctx(Quality::Game, 0.5);
    let a = d.render(&ctx, &mut SynthRng::seed_from_u64(1)).unwrap();
    let b = d.render(&ctx, &mut SynthRng::seed_from_u64(1)).unwrap();
    let c = d.render(&ctx, &mut SynthRng::seed_from_u64(2)).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
}
