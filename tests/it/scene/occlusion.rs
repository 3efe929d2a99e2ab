//! Occlusion: its gain, and its low-pass's response at and above the cutoff.

use super::{compile, mono, render_s, write_tone};
use crate::util::{self, TempDir};

fn level(dir: &TempDir, occlusion: &str) -> f64 {
    let scene = compile(
        dir,
        "o",
        &format!(
            "[effects.occlusion]\n[[emitter]]\nname = \"tone\"\nbehaviour = \"tone.toml\"\n\
             effects = [\"occlusion\"]\nocclusion = {occlusion}\n"
        ),
    );
    util::rms(&mono(&render_s(&scene, 0.2))[2400..])
}

#[test]
fn the_cutoff_is_minus_3_db_and_the_gain_is_exact() {
    let dir = TempDir::new("scene-occlusion");
    write_tone(&dir);
    let open = level(&dir, "{}");
    let db = |x: f64| util::db(x / open);
    // Two-pole Butterworth by the bilinear transform: |H|² = 1 / (1 + (Ω/Ωc)⁴),
    // Ω = tan(πf/fs): −3.01 dB at the cutoff.
    let butterworth = |f: f64, fc: f64| {
        let w = |f: f64| (std::f64::consts::PI * f / 48_000.0).tan();
        -10.0 * (1.0 + (w(f) / w(fc)).powi(4)).log10()
    };
    for (fc, tone) in [
        (1000.0, 1000.0),
        (500.0, 1000.0),
        (2000.0, 1000.0),
        (250.0, 1000.0),
    ] {
        let got = db(level(&dir, &format!("{{ cutoff_hz = {fc} }}")));
        let want = butterworth(tone, fc);
        println!("cutoff {fc} Hz: a {tone} Hz tone at {got:.3} dB (Butterworth {want:.3} dB)");
        assert!(
            (got - want).abs() < 0.1,
            "cutoff {fc}: {got} dB, want {want} dB"
        );
    }
    let got = db(level(&dir, "{ gain_db = -12.0 }"));
    assert!((got + 12.0).abs() < 0.01, "{got} dB");
}
