//! The string model: tuning measured from the output to 0.05 cents at every tier,
//! stiff or struck, decay that follows the setting, and finite, deterministic output.

use animaudio::synth::string::{measure_pitch_hz, LoopDesign, Settings};
use animaudio::synth::{Model, SynthRng};
use animaudio::Quality;
use rand::SeedableRng;

use super::{ctx, RATE};

const NOTES: [f64; 7] = [40.0, 110.0, 220.0, 440.0, 880.0, 1760.0, 3520.0];

/// The tuning bound, in cents. The loop's phase delay at f0 is solved to equal the
/// period exactly at every tier (the draft's linear interpolator included), so what
/// is left is the state's rounding and the meter (which reads to 0.01 cents,
/// `pitch_meter_sees_a_few_cents`). Five hundredths is far below what people hear
/// (a few cents) and below the 0.86 cents that designing the fractional filter by
/// its nominal instead of its phase delay costs at game (issue 17).
const TUNING_CENTS: f64 = 0.05;

fn render(s: &Settings, q: Quality, seconds: f64) -> Vec<f32> {
    let ctx = ctx(q, seconds);
    let mut rng = SynthRng::seed_from_u64(7);
    let takes = s.render(&ctx, &mut rng).expect("renders");
    takes.into_iter().next().unwrap().clip.channels.remove(0)
}

fn sustained(freq_hz: f64) -> Settings {
    Settings {
        freq_hz,
        decay_s: 20.0,
        brightness: 0.9,
        ..Settings::default()
    }
}

fn cents(measured: f64, target: f64) -> f64 {
    1200.0 * (measured / target).log2()
}

#[test]
fn loop_phase_delay_is_one_period() {
    for q in [Quality::Draft, Quality::Game, Quality::Reference] {
        for f in NOTES {
            let s = Settings {
                stiffness: 0.3,
                ..sustained(f)
            };
            let d = LoopDesign::new(&s, RATE, q).unwrap();
            assert!(
                (d.loop_delay - RATE / f).abs() < 1e-9,
                "{q:?} {f} Hz: loop delay {} vs {}",
                d.loop_delay,
                RATE / f
            );
        }
    }
}

#[test]
fn tuning_within_five_hundredths_of_a_cent_at_every_tier() {
    for q in [Quality::Draft, Quality::Game, Quality::Reference] {
        let mut worst: f64 = 0.0;
        let mut row = String::new();
        for f in NOTES {
            let x = render(&sustained(f), q, 1.6);
            assert!(x.iter().all(|v| v.is_finite()));
            let c = cents(measure_pitch_hz(&x, RATE, f), f);
            row += &format!(" {f}:{c:+.3}");
            worst = worst.max(c.abs());
        }
        println!("{q:?} cents:{row}  (worst {worst:.4})");
        assert!(
            worst <= TUNING_CENTS,
            "{q:?}: worst tuning error {worst:.3} cents"
        );
    }
}

#[test]
fn stiff_string_fundamental_still_in_tune() {
    for q in [Quality::Draft, Quality::Game, Quality::Reference] {
        for f in [110.0, 440.0, 1760.0] {
            let s = Settings {
                stiffness: 0.5,
                ..sustained(f)
            };
            let x = render(&s, q, 1.6);
            let c = cents(measure_pitch_hz(&x, RATE, f), f);
            println!("stiff {q:?} {f} Hz: {c:+.4} cents");
            assert!(c.abs() <= TUNING_CENTS, "stiff {q:?} {f} Hz: {c:+.3} cents");
        }
    }
}

/// The stiffest strings the range allows at these pitches: the dispersion allpasses'
/// phase delay at f0 falls short of their DC delay `(1 + s)/(1 − s)` by 0.8 to 1.6
/// samples a section here (0.1 at the 0.5 of `stiff_string_fundamental_still_in_tune`),
/// so the phase must be unwrapped to the branch nearest that nominal, not to one
/// a whole period away, for the loop to fit in the period and to be one period long.
#[test]
fn stiffest_strings_the_range_allows_stay_in_tune() {
    for q in [Quality::Draft, Quality::Game, Quality::Reference] {
        for (f, stiffness) in [(440.0, 0.9), (1000.0, 0.8), (2000.0, 0.7)] {
            let s = Settings {
                stiffness,
                ..sustained(f)
            };
            let d = LoopDesign::new(&s, RATE, q)
                .unwrap_or_else(|p| panic!("{q:?} {f} Hz, stiffness {stiffness}: {p:?}"));
            assert!(
                (d.loop_delay - RATE / f).abs() < 1e-9,
                "{q:?} {f} Hz, stiffness {stiffness}: loop delay {} vs {}",
                d.loop_delay,
                RATE / f
            );
            let x = render(&s, q, 1.6);
            let c = cents(measure_pitch_hz(&x, RATE, f), f);
            println!("stiffness {stiffness} {q:?} {f} Hz: {c:+.4} cents");
            assert!(
                c.abs() <= TUNING_CENTS,
                "stiffness {stiffness} {q:?} {f} Hz: {c:+.3} cents"
            );
        }
    }
}

/// Amplitude of the component at `f` over a Hann window starting at `start`.
fn amplitude(x: &[f32], f: f64, start: usize, len: usize) -> f64 {
    let w = 2.0 * std::f64::consts::PI * f / RATE;
    let (mut re, mut im, mut norm) = (0.0, 0.0, 0.0);
    for i in 0..len {
        let h = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * (i as f64 + 0.5) / len as f64).cos();
        let s = f64::from(x[start + i]) * h;
        re += s * (w * i as f64).cos();
        im += s * (w * i as f64).sin();
        norm += h;
    }
    2.0 * (re * re + im * im).sqrt() / norm
}

#[test]
fn decay_follows_setting() {
    for (f, t60) in [(220.0, 0.5), (220.0, 2.0), (880.0, 1.0)] {
        let s = Settings {
            freq_hz: f,
            decay_s: t60,
            brightness: 0.3,
            ..Settings::default()
        };
        let x = render(&s, Quality::Game, 1.2);
        let len = 4800;
        let (t1, t2) = (0.1, 0.6);
        let a1 = amplitude(&x, f, (t1 * RATE) as usize, len);
        let a2 = amplitude(&x, f, (t2 * RATE) as usize, len);
        let db_per_s = 20.0 * (a2 / a1).log10() / (t2 - t1);
        let measured = -60.0 / db_per_s;
        println!("{f} Hz T60 set {t60} s, measured {measured:.3} s");
        assert!(
            (measured / t60 - 1.0).abs() < 0.05,
            "{f} Hz: T60 {measured:.3} s, set {t60} s"
        );
    }
}

#[test]
fn deterministic_and_stops_when_silent() {
    let s = Settings {
        decay_s: 0.1,
        ..Settings::default()
    };
    let a = render(&s, Quality::Game, 3.0);
    let b = render(&s, Quality::Game, 3.0);
    assert_eq!(a, b);
    // −60 dB per 0.1 s: after 2.5 s the voice has stopped and writes exact zeros.
    assert!(a[(2.5 * RATE) as usize..].iter().all(|&v| v == 0.0));
    assert!(a[..4800].iter().any(|&v| v.abs() > 1e-3));
}

#[test]
fn too_stiff_is_refused_by_field() {
    let s = Settings {
        freq_hz: 5000.0,
        stiffness: 0.9,
        ..Settings::default()
    };
    let ctx = ctx(Quality::Reference, 0.1);
    let p = s.check(&ctx);
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(p[0].field, "stiffness");
}

#[test]
fn pitch_meter_sees_a_few_cents() {
    // The meter itself must resolve detuning well below a cent, damped or not.
    for (f, detune) in [(40.0, 0.5), (440.0, -3.0), (3520.0, 15.0)] {
        let true_f = f * 2f64.powf(detune / 1200.0);
        let x: Vec<f32> = (0..(1.6 * RATE) as usize)
            .map(|i| {
                let t = i as f64 / RATE;
                ((2.0 * std::f64::consts::PI * true_f * t).sin() * (-2.0 * t).exp()) as f32
            })
            .collect();
        let c = cents(measure_pitch_hz(&x, RATE, f), f);
        assert!(
            (c - detune).abs() < 0.01,
            "{f} Hz {detune:+} cents read {c:+.4}"
        );
    }
}

#[test]
fn struck_string_is_in_tune_too() {
    use animaudio::synth::string::Excitation;
    for f in [110.0, 880.0] {
        let s = Settings {
            excitation: Excitation::Strike,
            hardness: 0.4,
            ..sustained(f)
        };
        let x = render(&s, Quality::Game, 1.6);
        assert!(x.iter().all(|v| v.is_finite()));
        let c = cents(measure_pitch_hz(&x, RATE, f), f);
        assert!(c.abs() <= TUNING_CENTS, "struck {f} Hz: {c:+.3} cents");
    }
}
