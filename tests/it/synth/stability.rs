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
    20.0 * f64::from(x.iter().fold(0.0f32, |m, v| m.max(v.abs())))
        .max(1e-30)
        .log10()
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
                assert!(
                    err.abs() < 0.02,
                    "{q:?} {f} Hz stiffness {stiffness}: T60 {t60:.3} s, set {decay}"
                );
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

/// Mean, RMS and the mean over the standard deviation of `x`, leaving out `skip`
/// seconds at each end (onsets, and the drive's fade in and out).
fn dc_stats(x: &[f32], rate: f64, skip: f64) -> (f64, f64, f64) {
    let n = ((skip * rate) as usize).min(x.len() / 2);
    let x = &x[n..x.len() - n];
    let m = mean(x);
    let rms = (x.iter().map(|&v| f64::from(v).powi(2)).sum::<f64>() / x.len().max(1) as f64).sqrt();
    (m, rms, m / std_dev(x).max(1e-30))
}

fn scrape_patch(normal_force: f64, seconds: f64) -> String {
    format!(
        r#"
model = "friction"
seconds = {seconds}
[friction]
motion = "scrape"
speed_mps = 0.3
normal_force_n = {normal_force}
"#
    )
}

fn rain_patch(rate_hz: f64, bubbles: f64, seconds: f64) -> String {
    format!(
        r#"
model = "stochastic"
seconds = {seconds}
[stochastic]
preset = "rain"
rate_hz = {rate_hz}
bubbles = {bubbles}
"#
    )
}

fn blast_patch(decay: f64, duration_ms: f64, seconds: f64) -> String {
    format!(
        r#"
model = "blast"
seconds = {seconds}
[blast.muzzle]
decay = {decay}
duration_ms = {duration_ms}
"#
    )
}

/// What reaches a listener has no DC, and no rising RMS under a decaying source.
/// The defects: a sticking scrape (1e3 N) sat at +0.381 with the AC 65 dB lower;
/// rain at 5e4 drops/s had mean/std +3.6; a blast with muzzle decay 0.1 and 500 ms
/// had a mean of −0.61 of its peak and an RMS rising over 3 s.
#[test]
fn no_dc_at_the_listener() {
    let rate = 48_000.0;
    for q in TIERS {
        for force in [1e3, 1e4] {
            // Measured once the blocker has settled from the drive's start.
            let x = raw(&scrape_patch(force, 3.0), q);
            let (m, rms, ratio) = dc_stats(&x, rate, 0.8);
            println!("{q:?} scrape {force} N: mean {m:+.2e}, rms {rms:.2e}, mean/std {ratio:+.3}");
            assert!(
                ratio.abs() < 0.05,
                "{q:?} scrape {force} N: mean/std {ratio:+.3}"
            );
        }
        for (rate_hz, bubbles) in [(5e4, 0.3), (1e4, 1.0), (600.0, 0.3)] {
            let x = raw(&rain_patch(rate_hz, bubbles, 1.5), q);
            let (m, rms, ratio) = dc_stats(&x, rate, 0.5);
            println!("{q:?} rain {rate_hz} Hz bubbles {bubbles}: mean {m:+.2e}, rms {rms:.2e}, mean/std {ratio:+.3}");
            assert!(
                ratio.abs() < 0.05,
                "{q:?} rain {rate_hz}: mean/std {ratio:+.3}"
            );
        }
        let x = raw(&blast_patch(0.1, 500.0, 3.0), q);
        let p = x.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let m = mean(&x) / f64::from(p);
        let thirds: Vec<f64> = x
            .chunks(x.len() / 3)
            .take(3)
            .map(|c| {
                10.0 * (c.iter().map(|&v| f64::from(v).powi(2)).sum::<f64>() / c.len() as f64)
                    .log10()
            })
            .collect();
        println!(
            "{q:?} blast decay 0.1, 500 ms: mean {m:+.4} of peak, RMS by second {thirds:.1?} dB"
        );
        assert!(m.abs() < 0.005, "{q:?} blast mean {m:+.4} of the peak");
        // Below −90 dB is silence: the patch's 20 Hz low cut leaves the second
        // third at about −150 dB and the third at −104 dB (what is left of the
        // truncated negative phase), which is no rise anyone hears.
        assert!(
            thirds[1] < thirds[0] && thirds[2] < thirds[1].max(-90.0),
            "{q:?} blast RMS rises: {thirds:?}"
        );
    }
}

/// Silence is trimmed at the level written, after `peak_db`. The defect: a quiet
/// wind (0.1 m/s, level exponent 4, peak −1 dBFS) was trimmed at its own level
/// first and became a one-sample file.
#[test]
fn quiet_sounds_are_normalised_before_they_are_trimmed() {
    let wind = r#"
model = "wind"
seconds = 3.0
peak_db = -1.0
[wind]
speed_mps = 0.1
level_exponent = 4.0
"#;
    for q in TIERS {
        let x = render_with(wind, q, false).unwrap();
        println!(
            "{q:?} quiet wind: {} frames, peak {:.2} dBFS",
            x.len(),
            peak_dbfs(&x)
        );
        assert!(
            x.len() as f64 >= 0.99 * 3.0 * 48_000.0,
            "{q:?}: {} frames",
            x.len()
        );
        assert!((peak_dbfs(&x) + 1.0).abs() < 0.01);
        // Negative control: its raw level is below half a 16-bit step throughout,
        // which is what the old order trimmed on.
        let r = raw(wind, q);
        assert!(
            peak_dbfs(&r) < 20.0 * (0.5f64 / 32768.0).log10(),
            "{q:?}: raw {:.1}",
            peak_dbfs(&r)
        );
    }
    // A decaying one-shot is cut where it falls below half a step of what is
    // written, and fades into the cut: the last 5 ms hold at most a few steps.
    let ring = r#"
model = "modal"
seconds = 4.0
peak_db = -1.0
[modal]
fundamental_hz = 300.0
modes = [{ ratio = 1.0, gain = 1.0, decay_s = 0.5 }]
"#;
    for q in TIERS {
        let x = render_with(ring, q, false).unwrap();
        let tail = &x[x.len() - 240..];
        let step = 1.0 / 32768.0;
        let end_db = peak_dbfs(tail);
        println!(
            "{q:?} ring: cut at {:.3} s, last 5 ms peak {end_db:.1} dBFS",
            x.len() as f64 / 48_000.0
        );
        assert!(
            tail.iter().all(|v| v.abs() <= 4.0 * step),
            "{q:?}: ends at {end_db:.1} dBFS"
        );
        assert!(x.len() < 4 * 48_000, "{q:?}: the silence was not trimmed");
        assert!(tail[tail.len() - 1].abs() <= 0.5 * step);
    }
}

/// A valid value is accepted at every tier, and a refusal's advice can be followed.
/// The defects: a 5 kHz string at 32 kHz or 22.05 kHz refused "stiffness 0 is too
/// stiff"; 3 kHz at 22.05 kHz refused at reference only; draft refused a wood strike
/// of a 100 kg hammer and a strike of strength 0.001 as inaudible; the exhaust's
/// range maximum reflection (0.99) refused as ringing too long.
#[test]
fn valid_settings_render_at_every_tier_and_refusals_can_be_followed() {
    for (rate, f) in [(32_000, 5000.0), (22_050, 5000.0), (22_050, 3000.0)] {
        let text = string_patch(rate, f, 1.0, 0.0, 0.6);
        for q in TIERS {
            let x = raw(&text, q);
            let pitch = animaudio::synth::string::measure_pitch_hz(&x, f64::from(rate), f);
            let cents = 1200.0 * (pitch / f).log2();
            assert!(
                cents.abs() < 1.0,
                "{q:?} {f} Hz at {rate}: {cents:+.2} cents"
            );
        }
    }
    // Too stiff for the period: refused on the field, with a value that renders.
    let err = render_with(
        &string_patch(48_000, 5000.0, 1.0, 0.9, 0.3),
        Quality::Reference,
        true,
    )
    .expect_err("0.9 at 5 kHz fills the period");
    assert!(
        err.contains("string.stiffness") && err.contains("at most"),
        "{err}"
    );
    let most: f64 = err
        .rsplit("at most ")
        .next()
        .and_then(|t| t.split(|c: char| !(c.is_ascii_digit() || c == '.')).next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no value in {err}"));
    for q in TIERS {
        raw(&string_patch(48_000, 5000.0, 1.0, most, 0.3), q);
    }
    let strike = |strength: f64, hammer: f64, body: f64| {
        format!(
            r#"
model = "modal"
seconds = 0.5
[modal]
material = "wood"
body_kg = {body}
[modal.strike]
strength = {strength}
[modal.contact]
kind = "hunt-crossley"
hammer_kg = {hammer}
"#
        )
    };
    for text in [strike(1.0, 100.0, 1.0), strike(0.001, 0.05, 1.0)] {
        let levels: Vec<f64> = TIERS.iter().map(|&q| peak_dbfs(&raw(&text, q))).collect();
        println!("quiet strike peaks by tier: {levels:.1?} dBFS");
        assert!(
            (levels[0] - levels[2]).abs() < 3.0,
            "draft unlike reference: {levels:?}"
        );
    }
    let exhaust = r#"
model = "combustion"
seconds = 0.12
[combustion]
rpms = [1000]
loads = { on = 1.0 }
[combustion.exhaust]
end_reflection = 0.99
valve_reflection = 0.99
length_m = 10.0
speed_m_s = 200.0
"#;
    for q in TIERS {
        let x = raw(exhaust, q);
        assert!(x.iter().all(|v| v.is_finite()) && peak_dbfs(&x) > -100.0);
    }
}

/// The smallest patch of each model; the sweep draws settings into it.
const SWEEP_BASES: [(&str, &str); 9] = [
    (
        "modal",
        "[modal]\nmaterial = \"metal\"\n[modal.contact]\nkind = \"hunt-crossley\"\n",
    ),
    ("string", "[string]\n"),
    ("mass-spring", "[mass_spring]\n"),
    ("stochastic", "[stochastic]\npreset = \"rain\"\n"),
    ("friction", "[friction]\n"),
    ("wind", "[wind]\n"),
    (
        "combustion",
        "[combustion]\nrpms = [2000]\nloads = { on = 1.0 }\n",
    ),
    ("blast", "[blast]\n"),
    ("bird", "[bird]\n"),
];

/// Settings drawn per case, out of the model's fields.
const SWEEP_FIELDS_PER_CASE: usize = 3;

/// Cases per model: `ANIMAUDIO_SWEEP_CASES` or, for CI, 12 (× 3 tiers × 9 models
/// = 324 renders).
fn sweep_cases() -> usize {
    std::env::var("ANIMAUDIO_SWEEP_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(12)
}

/// Set `path` (`strike.position`, `exhaust.length_m`) to `x` in the model's table,
/// as an integer if the setting is one.
fn set_setting(doc: &mut toml::Table, table: &str, path: &str, x: f64, integer: bool) -> bool {
    let mut node = doc
        .entry(table.to_owned())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let keys: Vec<&str> = path.split('.').collect();
    for k in &keys[..keys.len() - 1] {
        let Some(t) = node.as_table_mut() else {
            return false;
        };
        node = t
            .entry((*k).to_owned())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    }
    let Some(t) = node.as_table_mut() else {
        return false;
    };
    let v = if integer {
        toml::Value::Integer(x.round() as i64)
    } else {
        toml::Value::Float(x)
    };
    t.insert(keys[keys.len() - 1].to_owned(), v);
    true
}

/// A seeded sweep over every model's settings ranges, each case rendered at every
/// tier at the model's own level and checked from the output: accepted or refused
/// alike at every tier (a refusal naming a field); finite; DC at least 20 dB below
/// the RMS; the same duration of sound (above −60 dB of the peak) within 10 % (or
/// 10 ms) of the reference; the passive models (modal, string) never louder late
/// than early and never past what a passive contact can give (modal: 8·v₀·√N;
/// string: +40 dBFS); the string's fundamental at its T60 within
/// 2 % and its pitch within a cent (draft: 5). Prints the counts.
#[test]
fn seeded_sweep_over_every_models_ranges() {
    use rand::{RngExt, SeedableRng};
    let started = std::time::Instant::now();
    let rate = 48_000.0;
    let cases = sweep_cases();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(18);
    let mut failures = Vec::new();
    let mut summary = Vec::new();
    for (model, base) in SWEEP_BASES {
        let table = model.replace('-', "_");
        let head = format!("model = \"{model}\"\nseconds = 0.4\n");
        let base_text = format!("{head}{base}");
        let fields = Patch::parse(&base_text, Path::new("sweep.toml"))
            .unwrap_or_else(|e| panic!("{model}: {e}"))
            .fields();
        // Settings that are lists (`modes[2].ratio`) are left as the base has them.
        let fields: Vec<_> = fields
            .into_iter()
            .filter(|f| !f.name.contains('['))
            .collect();
        let (mut rendered, mut refused, mut checked_t60) = (0, 0, 0);
        for case in 0..cases {
            let mut doc: toml::Table = base_text.parse().unwrap();
            let mut drawn = Vec::new();
            for _ in 0..SWEEP_FIELDS_PER_CASE {
                let f = &fields[rng.random_range(0..fields.len())];
                let u: f64 = rng.random();
                // Log-uniform over ranges spanning decades, so both ends are reached.
                let x = if f.min > 0.0 && f.max / f.min > 100.0 {
                    f.min * (f.max / f.min).powf(u)
                } else {
                    f.min + (f.max - f.min) * u
                };
                let integer = f.value.fract() == 0.0
                    && f.min.fract() == 0.0
                    && f.max.fract() == 0.0
                    && !base_text.contains(&format!("{} = {:.1}", f.name, f.value));
                set_setting(&mut doc, &table, &f.name, x, integer);
                drawn.push(format!("{} = {x:.4e}", f.name));
            }
            let mut text = toml::to_string(&doc).unwrap();
            if Patch::parse(&text, Path::new("sweep.toml"))
                .err()
                .is_some_and(|e| e.to_string().contains("invalid type"))
            {
                // An integer setting written as a float (or the other way): redo
                // the draws' types from what the parser says.
                for d in &drawn {
                    let (name, x) = d.split_once(" = ").unwrap();
                    let x: f64 = x.parse().unwrap();
                    let mut alt = doc.clone();
                    set_setting(&mut alt, &table, name, x, true);
                    let t = toml::to_string(&alt).unwrap();
                    if !Patch::parse(&t, Path::new("sweep.toml"))
                        .err()
                        .is_some_and(|e| {
                            e.to_string().contains(name) && e.to_string().contains("invalid type")
                        })
                    {
                        doc = alt;
                    }
                }
                text = toml::to_string(&doc).unwrap();
            }
            let label = format!("{model} case {case} ({})", drawn.join(", "));
            let outs: Vec<Result<Vec<f32>, String>> =
                TIERS.iter().map(|&q| render_with(&text, q, true)).collect();
            if outs.iter().all(Result::is_err) {
                refused += 1;
                let e = outs[0].as_ref().unwrap_err();
                println!("{label}: refused: {e}");
                if e.contains("invalid type") {
                    // The sweep wrote a setting in a type the model does not take.
                    continue;
                }
                if !e.contains(&format!("{table}.")) && !e.contains("seconds") {
                    failures.push(format!("{label}: refused without naming a field: {e}"));
                }
                continue;
            }
            if let Some(i) = outs.iter().position(Result::is_err) {
                failures.push(format!(
                    "{label}: refused at {:?} only: {}",
                    TIERS[i],
                    outs[i].as_ref().unwrap_err()
                ));
                continue;
            }
            rendered += 3;
            let outs: Vec<Vec<f32>> = outs.into_iter().map(Result::unwrap).collect();
            let reference_len = sounding_s(&outs[2], rate);
            for (q, x) in TIERS.iter().zip(&outs) {
                if !x.iter().all(|v| v.is_finite()) {
                    failures.push(format!("{label} {q:?}: non-finite"));
                    continue;
                }
                let rms =
                    (x.iter().map(|&v| f64::from(v).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
                if rms > 0.0 && mean(x).abs() > 0.1 * rms {
                    failures.push(format!(
                        "{label} {q:?}: mean {:+.2e} vs RMS {rms:.2e}",
                        mean(x)
                    ));
                }
                let len = sounding_s(x, rate);
                if (len - reference_len).abs() > (0.1 * reference_len).max(0.01) {
                    failures.push(format!(
                        "{label} {q:?}: sounds {len:.3} s, reference {reference_len:.3} s"
                    ));
                }
                // A passive contact moves the hammer by at most 2·v₀ (a pulse: its
                // impulse), and each of at most N modes rings at most at its gain
                // (≤ 1, a few at a free bar's ends) times that: 8·v₀·√N bounds it.
                let ceiling = if model == "modal" {
                    let patch = Patch::parse(&text, Path::new("sweep.toml")).unwrap();
                    let get =
                        |n: &str| patch.fields().iter().find(|f| f.name == n).map(|f| f.value);
                    let v0 = get("strike.strength").unwrap_or(1.0);
                    let n = get("mode_count").unwrap_or(64.0);
                    20.0 * (8.0 * v0 * n.sqrt()).log10()
                } else {
                    40.0
                };
                if matches!(model, "modal" | "string") {
                    let half = x.len() / 2;
                    let e1 = x[..half].iter().map(|&v| f64::from(v).powi(2)).sum::<f64>();
                    let e2 = x[half..].iter().map(|&v| f64::from(v).powi(2)).sum::<f64>();
                    if e2 > e1 * 1.26 || peak_dbfs(x) > ceiling {
                        failures.push(format!(
                            "{label} {q:?}: energy gain (halves {e1:.2e} → {e2:.2e}, peak {:.1} dBFS)",
                            peak_dbfs(x)
                        ));
                    }
                }
            }
            if model == "string" {
                // The fundamental's decay and pitch, where the clip holds enough of it.
                let patch = Patch::parse(&text, Path::new("sweep.toml")).unwrap();
                let get = |n: &str| patch.fields().iter().find(|f| f.name == n).map(|f| f.value);
                let (f, decay, transpose) = (
                    get("freq_hz").unwrap(),
                    get("decay_s").unwrap(),
                    get("transpose").unwrap(),
                );
                let f0 = f * (transpose / 12.0).exp2();
                if decay >= 0.5 && f0 >= 60.0 {
                    checked_t60 += 1;
                    let long = text.replace("seconds = 0.4", "seconds = 0.8");
                    for q in TIERS {
                        let x = raw(&long, q);
                        if x.len() < (0.75 * rate) as usize {
                            // Trimmed: quieter than half a 16-bit step at its own
                            // level before the window ends (nothing to measure).
                            continue;
                        }
                        let pitch = animaudio::synth::string::measure_pitch_hz(&x, rate, f0);
                        let cents = 1200.0 * (pitch / f0).log2();
                        let t60 = t60_of(&x, rate, pitch, 0.1, 0.6);
                        let limit = if q == Quality::Draft { 5.0 } else { 1.0 };
                        if cents.abs() > limit || (t60 / decay - 1.0).abs() > 0.02 {
                            failures.push(format!("{label} {q:?}: {f0:.1} Hz T60 {decay:.3}: measured {t60:.3} s, {cents:+.2} cents"));
                        }
                    }
                }
            }
        }
        summary.push(format!("{model}: {cases} cases, {rendered} renders, {refused} refused at every tier, {checked_t60} T60/pitch checks"));
    }
    for s in &summary {
        println!("{s}");
    }
    println!("sweep: {} s", started.elapsed().as_secs_f64());
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
