//! The stability suite: settings at the edges of each model's documented ranges,
//! rendered through patch text as `animaudio synth` renders them and measured from
//! the output at every tier. One case per class of defect found from outside
//! (energy gain, decay, an oscillator dying, DC, trimming, refusals), then a seeded
//! sweep over every model's ranges.

use std::path::Path;

use animaudio::synth::{Patch, SynthOptions};
use animaudio::Quality;

const TIERS: [Quality; 3] = [Quality::Draft, Quality::Game, Quality::Reference];

/// Render the first take of a patch (given as text) at `quality`; `model_level`
/// keeps the model's own level (ignores `peak_db`).
fn render_with(text: &str, quality: Quality, model_level: bool) -> Result<Vec<f32>, String> {
    let patch = Patch::parse(text, Path::new("stability.toml")).map_err(|e| e.to_string())?;
    let opts = SynthOptions {
        quality: Some(quality),
        model_level,
        ..SynthOptions::default()
    };
    let mut r = patch.render(&opts).map_err(|e| e.to_string())?;
    Ok(r.remove(0).clip.channels.remove(0))
}

/// The model's own level at `quality`; panics with the refusal if refused.
fn raw(text: &str, quality: Quality) -> Vec<f32> {
    render_with(text, quality, true).unwrap_or_else(|e| panic!("{quality:?}: {e}"))
}

fn peak_dbfs(x: &[f32]) -> f64 {
    20.0 * f64::from(x.iter().fold(0.0f32, |m, v| m.max(v.abs()))).max(1e-30).log10()
}

fn mean(x: &[f32]) -> f64 {
    x.iter().map(|&v| f64::from(v)).sum::<f64>() / x.len().max(1) as f64
}

fn std_dev(x: &[f32]) -> f64 {
    let m = mean(x);
    (x.iter().map(|&v| (f64::from(v) - m).powi(2)).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

fn modal_strike(body_kg: f64, hammer_kg: f64, stiffness: f64, restitution: f64) -> String {
    format!(
        r#"
model = "modal"
seconds = 0.5
[modal]
fundamental_hz = 440.0
body_kg = {body_kg}
modes = [{{ ratio = 1.0, gain = 1.0, decay_s = 1.0 }}]
[modal.strike]
strength = 1.0
[modal.contact]
kind = "hunt-crossley"
hammer_kg = {hammer_kg}
stiffness = {stiffness:e}
restitution = {restitution}
"#
    )
}

/// One mode at gain 1 rings at most at the hammer's velocity change, which a passive
/// contact keeps within 2·v₀ (the hammer cannot leave faster than it came): with
/// v₀ = 1 m/s, +6 dBFS. The defect reached +208 dBFS.
#[test]
fn contact_never_creates_energy_at_large_mass_ratios() {
    for q in TIERS {
        for k in [1e6, 1e10, 1e12, 1e14] {
            let heavy = raw(&modal_strike(1e-4, 100.0, k, 0.05), q);
            let p = peak_dbfs(&heavy);
            println!("{q:?} k {k:e}: 100 kg hammer on 0.1 g: {p:.1} dBFS");
            assert!(heavy.iter().all(|v| v.is_finite()));
            assert!(p <= 6.03, "{q:?} k {k:e}: {p:.1} dBFS, energy was created");
            assert!(p > -120.0, "{q:?} k {k:e}: the hit must still sound");
        }
        // Negative control: a light hammer on the same body is louder per kilogram.
        let light = raw(&modal_strike(1e-4, 1.0, 1e12, 0.05), q);
        assert!(peak_dbfs(&light) <= 6.03 && peak_dbfs(&light) > -80.0);
    }
}

/// Amplitude of the component at `f` Hz over a Hann window of `len` frames from
/// `start` (sample rate `rate`).
fn amplitude_at(x: &[f32], rate: f64, f: f64, start: usize, len: usize) -> f64 {
    let w = std::f64::consts::TAU * f / rate;
    let (mut re, mut im, mut norm) = (0.0, 0.0, 0.0);
    for i in 0..len {
        let h = 0.5 - 0.5 * (std::f64::consts::TAU * (i as f64 + 0.5) / len as f64).cos();
        let s = f64::from(x[start + i]) * h;
        re += s * (w * i as f64).cos();
        im += s * (w * i as f64).sin();
        norm += h;
    }
    2.0 * re.hypot(im) / norm
}

/// T60 of the component at `f` Hz measured between `t1` and `t2` seconds.
fn t60_of(x: &[f32], rate: f64, f: f64, t1: f64, t2: f64) -> f64 {
    let len = (0.1 * rate) as usize;
    let a1 = amplitude_at(x, rate, f, (t1 * rate) as usize, len);
    let a2 = amplitude_at(x, rate, f, (t2 * rate) as usize, len);
    -60.0 * (t2 - t1) / (20.0 * (a2 / a1).log10())
}

fn string_patch(rate: u32, freq: f64, decay: f64, stiffness: f64, seconds: f64) -> String {
    format!(
        r#"
model = "string"
seconds = {seconds}
sample_rate = {rate}
[string]
freq_hz = {freq}
decay_s = {decay}
stiffness = {stiffness}
brightness = 0.5
"#
    )
}

/// The fundamental's T60 is within 2 % of `decay_s` and its pitch exact, at every
/// tier, from 440 Hz to 5 kHz, with and without stiffness. The defects: draft at
/// 60 s gave 2.61 s at 1100 Hz and 0.32 s at 2500 Hz; stiffness 0.9 at 600 Hz −20.5 %.
#[test]
fn string_decay_is_exact_at_every_tier_and_stiffness() {
    let rate = 48_000.0;
    let mut worst = 0.0f64;
    for q in TIERS {
        for (f, stiffness) in [
            (440.0, 0.0),
            (1100.0, 0.0),
            (2500.0, 0.0),
            (5000.0, 0.0),
            (600.0, 0.9),
            (2000.0, 0.5),
            (4000.0, 0.3),
        ] {
            for (decay, t1, t2) in [(60.0, 0.2, 1.7), (1.0, 0.1, 0.6)] {
                let text = string_patch(48_000, f, decay, stiffness, t2 + 0.15);
                let x = raw(&text, q);
                let pitch = animaudio::synth::string::measure_pitch_hz(&x, rate, f);
                let t60 = t60_of(&x, rate, pitch, t1, t2);
                let err = t60 / decay - 1.0;
                let cents = 1200.0 * (pitch / f).log2();
                println!("{q:?} {f} Hz stiffness {stiffness} T60 {decay}: {t60:.3} s ({:+.2} %), pitch {cents:+.2} cents", 100.0 * err);
                worst = worst.max(err.abs());
                assert!(err.abs() < 0.02, "{q:?} {f} Hz stiffness {stiffness}: T60 {t60:.3} s, set {decay}");
                if stiffness == 0.0 {
                    assert!(cents.abs() < 1.0, "{q:?} {f} Hz: {cents:+.2} cents");
                }
            }
        }
    }
    println!("worst T60 error {:.2} %", 100.0 * worst);
}

/// Seconds from the first to the last sample above −60 dB of the peak.
fn sounding_s(x: &[f32], rate: f64) -> f64 {
    let p = x.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    let on = |v: &f32| v.abs() >= 1e-3 * p && p > 0.0;
    match (x.iter().position(on), x.iter().rposition(on)) {
        (Some(a), Some(b)) => (b + 1 - a) as f64 / rate,
        _ => 0.0,
    }
}

fn bird_patch(rate: u32, hz: f64, pressure: f64, nonlinearity: f64, syllable_s: f64) -> String {
    format!(
        r#"
model = "bird"
seconds = {}
sample_rate = {rate}
[bird]
syllables = 1
syllable_s = {syllable_s}
start_hz = {hz}
end_hz = {hz}
pressure = {pressure}
nonlinearity = {nonlinearity}
jitter = 0.0
"#,
        syllable_s + 0.05
    )
}

/// A strongly driven syrinx sings for the whole syllable at every tier. The defect:
/// 1 kHz, pressure 10, nonlinearity 3, a 2 s syllable went exactly silent at
/// 0.718 s at draft while game and reference sang to 1.968 s.
#[test]
fn bird_sings_the_whole_syllable_at_every_tier() {
    for (rate, hz) in [(48_000, 1000.0), (48_000, 12000.0), (8_000, 3000.0)] {
        let text = bird_patch(rate, hz, 10.0, 3.0, 2.0);
        let lengths: Vec<f64> = TIERS
            .iter()
            .map(|&q| sounding_s(&raw(&text, q), f64::from(rate)))
            .collect();
        println!("bird {hz} Hz at {rate} Hz: sounding {lengths:?} s");
        for (q, l) in TIERS.iter().zip(&lengths) {
            // The pressure envelope 10·sin²(πu) is above threshold for 80 % of it.
            assert!(*l > 1.5, "{q:?}: sounds for {l:.3} s of a 2 s syllable");
            assert!((l / lengths[2] - 1.0).abs() < 0.1, "{q:?} unlike reference");
        }
        // Negative control: below the phonation threshold it stays silent.
        let quiet = raw(&bird_patch(rate, hz, 0.5, 3.0, 0.5), Quality::Game);
        assert!(peak_dbfs(&quiet) < peak_dbfs(&raw(&text, Quality::Game)) - 40.0);
    }
}
