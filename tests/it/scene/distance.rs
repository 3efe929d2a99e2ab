//! Distance: each OpenAL 1.1 model, measured from the rendered level of a tone at
//! a range of distances, within 0.1 dB of the specification's formula.

use super::{compile, mono, render_s, write_tone};
use crate::util::{self, TempDir};

const REF: f64 = 2.0;
const MAX: f64 = 200.0;

/// OpenAL 1.1 §3.4, written out independently of the library, with the gain
/// clamped to 0..=1 as OpenAL's default AL_MIN_GAIN/AL_MAX_GAIN do.
fn formula(model: &str, d: f64, rolloff: f64) -> f64 {
    let c = d.clamp(REF, MAX);
    let g = match model {
        "inverse" => REF / (REF + rolloff * (d - REF)),
        "inverse-clamped" => REF / (REF + rolloff * (c - REF)),
        "linear" => 1.0 - rolloff * (d.min(MAX) - REF) / (MAX - REF),
        "linear-clamped" => 1.0 - rolloff * (c - REF) / (MAX - REF),
        "exponent" => (d / REF).powf(-rolloff),
        "exponent-clamped" => (c / REF).powf(-rolloff),
        _ => unreachable!(),
    };
    g.clamp(0.0, 1.0)
}

fn level(dir: &TempDir, model: &str, rolloff: f64, d: Option<f64>) -> f64 {
    let (effects, uses) = match d {
        Some(_) => (
            format!("[effects.distance]\nmodel = \"{model}\"\nreference_m = {REF}\nmax_m = {MAX}\nrolloff = {rolloff}\n"),
            "[\"distance\"]",
        ),
        None => (String::new(), "[]"),
    };
    let scene = compile(
        dir,
        "d",
        &format!(
            "{effects}[[emitter]]\nname = \"tone\"\nbehaviour = \"tone.toml\"\neffects = {uses}\n\
             position = [{}, 0.0, 0.0]\n",
            d.unwrap_or(1.0)
        ),
    );
    // Skip the first period's fade-in.
    util::rms(&mono(&render_s(&scene, 0.1))[256..])
}

#[test]
fn every_model_is_within_a_tenth_of_a_db_of_its_formula() {
    let dir = TempDir::new("scene-distance");
    write_tone(&dir);
    let open = level(&dir, "", 1.0, None);
    let models = [
        "inverse",
        "inverse-clamped",
        "linear",
        "linear-clamped",
        "exponent",
        "exponent-clamped",
    ];
    for model in models {
        for rolloff in [1.0, 0.5] {
            for d in [0.5, 1.0, 2.0, 3.0, 7.5, 20.0, 60.0, 150.0, 199.0] {
                let want = formula(model, d, rolloff);
                let got = level(&dir, model, rolloff, Some(d)) / open;
                let err = util::db(got) - util::db(want);
                assert!(
                    err.abs() < 0.1,
                    "{model} rolloff {rolloff} at {d} m: {:.3} dB, formula {:.3} dB",
                    util::db(got),
                    util::db(want)
                );
            }
        }
    }
    // Beyond the maximum distance an emitter is virtual: silent, whatever the model.
    for model in models {
        assert_eq!(level(&dir, model, 1.0, Some(MAX * 1.5)), 0.0, "{model}");
    }
}
