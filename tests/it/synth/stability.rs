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
