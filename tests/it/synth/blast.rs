//! The blast model: a gunshot's onset, peak and decay; the tail's length; the
//! explosion's size; silence at the end; refused settings.

use std::path::Path;

use animaudio::synth::blast::Settings;
use animaudio::synth::{check_fields, Model, Patch, SynthOptions, SynthRng};
use animaudio::Quality;
use rand::SeedableRng;

use super::{ctx, RATE};

fn render(s: &Settings, seconds: f64, quality: Quality) -> Vec<f32> {
    let ctx = ctx(quality, seconds);
    assert!(check_fields(&s.fields()).is_empty());
    assert!(s.check(&ctx).is_empty());
    let takes = s.render(&ctx, &mut SynthRng::seed_from_u64(5)).unwrap();
    assert_eq!(takes.len(), 1);
    let x = takes[0].clip.channels[0].clone();
    assert!(x.iter().all(|v| v.is_finite()));
    x
}

fn patch(name: &str) -> Settings {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = Patch::load(root.join("samples/synth").join(name)).unwrap();
    p.file.blast.clone().unwrap()
}

/// RMS in dB of consecutive windows of `win` frames.
fn envelope_db(x: &[f32], win: usize) -> Vec<f64> {
    x.chunks(win)
        .map(|c| {
            let ms = c.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>() / c.len() as f64;
            10.0 * ms.max(1e-30).log10()
        })
        .collect()
}

fn peak(x: &[f32]) -> (usize, f32) {
    x.iter().enumerate().fold(
        (0, 0.0),
        |b, (i, v)| if v.abs() > b.1 { (i, v.abs()) } else { b },
    )
}

#[test]
fn a_shot_starts_within_a_millisecond_peaks_then_decays() {
    let s = patch("gun_shot.toml");
    let x = render(&s, 0.3, Quality::Game);
    let (at, top) = peak(&x);
    let onset = x.iter().position(|v| v.abs() > 0.01 * top).unwrap();
    println!(
        "shot: onset (−40 dB re peak) at {:.3} ms, peak at {:.3} ms",
        onset as f64 / RATE * 1e3,
        at as f64 / RATE * 1e3
    );
    assert!(onset as f64 / RATE < 1e-3, "onset within the first ms");
    assert!(at as f64 / RATE < 5e-3, "peak within 5 ms");
    let env = envelope_db(&x, 480); // 10 ms windows
    println!(
        "shot envelope, 10 ms windows (dB): {:?}",
        env.iter().take(12).map(|d| d.round()).collect::<Vec<_>>()
    );
    assert!(env[0] > env[2] + 10.0, "falls by > 10 dB within 30 ms");
    assert!(env[2] > env[25] + 10.0, "and keeps falling");
}

#[test]
fn the_tail_decays_at_the_set_t60() {
    for t60 in [0.5, 1.2, 2.0] {
        let mut s = patch("gun_tail.toml");
        s.tail.t60_s = t60;
        s.tail.echoes = 0;
        let x = render(&s, t60 + 0.3, Quality::Draft);
        // Least-squares slope of the 20 ms envelope between 0.1 s and 0.8·T60.
        let env = envelope_db(&x, 960);
        let pts: Vec<(f64, f64)> = env
            .iter()
            .enumerate()
            .map(|(i, d)| ((i as f64 + 0.5) * 0.02, *d))
            .filter(|(t, _)| *t > 0.1 && *t < 0.8 * t60)
            .collect();
        let n = pts.len() as f64;
        let (mt, md) = pts
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
        let slope = pts.iter().map(|p| (p.0 - mt) * (p.1 - md)).sum::<f64>()
            / pts.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
        let measured = -60.0 / slope;
        println!("tail T60 set {t60} s, measured {measured:.3} s");
        assert!((measured - t60).abs() < 0.15 * t60, "{t60}: {measured}");
    }
    // The patch as shipped: audible (within 60 dB of its loudest 20 ms) for
    // roughly its T60 (1.2 s) plus its swell.
    let s = patch("gun_tail.toml");
    let x = render(&s, 2.5, Quality::Game);
    let env = envelope_db(&x, 960);
    let top = env.iter().copied().fold(f64::MIN, f64::max);
    let last = env.iter().rposition(|d| *d > top - 60.0).unwrap();
    let length = (last + 1) as f64 * 0.02;
    println!("gun_tail: within 60 dB of its peak for {length:.2} s");
    assert!((0.9..=1.8).contains(&length), "{length}");
}

#[test]
fn an_explosion_is_lower_and_longer_than_a_shot() {
    let shot = render(&patch("gun_shot.toml"), 0.3, Quality::Game);
    let boom = render(&patch("explosion_boom.toml"), 2.5, Quality::Game);
    // Zero-crossing rate over the loud part: a proxy for the spectral centroid.
    let zcr = |x: &[f32]| {
        let (at, top) = peak(x);
        let end = x
            .iter()
            .rposition(|v| v.abs() > 0.1 * top)
            .unwrap()
            .max(at + 2);
        let seg = &x[at..end];
        seg.windows(2)
            .filter(|w| (w[0] < 0.0) != (w[1] < 0.0))
            .count() as f64
            / seg.len() as f64
            * RATE
            / 2.0
    };
    let long = |x: &[f32]| {
        let env = envelope_db(x, 960);
        let top = env.iter().copied().fold(f64::MIN, f64::max);
        (env.iter().rposition(|d| *d > top - 60.0).unwrap() + 1) as f64 * 0.02
    };
    println!(
        "shot: {:.0} Hz crossing rate, {:.2} s long; boom: {:.0} Hz, {:.2} s",
        zcr(&shot),
        long(&shot),
        zcr(&boom),
        long(&boom)
    );
    assert!(zcr(&boom) * 4.0 < zcr(&shot), "the boom is much lower");
    assert!(long(&boom) > 2.0 && long(&shot) < 0.5);
}

#[test]
fn a_shot_ends_in_exact_silence_and_stops_computing() {
    let x = render(&patch("gun_shot.toml"), 10.0, Quality::Game);
    let last = x.iter().rposition(|v| *v != 0.0).unwrap();
    println!(
        "shot: last non-zero sample at {:.3} s of 10 s",
        last as f64 / RATE
    );
    assert!((last as f64 / RATE) < 1.5, "the voice stops once silent");
}

#[test]
fn tiers_render_the_same_shot() {
    let s = patch("gun_shot.toml");
    let reference = render(&s, 0.3, Quality::Reference);
    for q in [Quality::Draft, Quality::Game] {
        let x = render(&s, 0.3, q);
        let err: f64 = x
            .iter()
            .zip(&reference)
            .map(|(a, b)| f64::from(a - b).powi(2))
            .sum();
        let sig: f64 = reference.iter().map(|b| f64::from(*b).powi(2)).sum();
        let db = 10.0 * (err / sig).log10();
        println!("{q:?} vs reference: {db:.1} dB");
        assert!(db < -15.0, "{q:?}: {db}");
    }
}

#[test]
fn patches_render_and_refuse_bad_settings() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for name in ["gun_shot.toml", "gun_tail.toml", "explosion_boom.toml"] {
        let p = Patch::load(root.join("samples/synth").join(name)).unwrap();
        let takes = p
            .render(&SynthOptions {
                variations: Some(2),
                quality: Some(Quality::Draft),
                ..SynthOptions::default()
            })
            .unwrap();
        assert_eq!(takes.len(), 2);
        assert!(
            takes[0].clip.channels[0] != takes[1].clip.channels[0],
            "variations differ"
        );
    }
    let bad = [
        ("dry = -1.0", "blast.dry"),
        ("muzzle = { duration_ms = nan }", "blast.muzzle.duration_ms"),
        ("muzzle = { peak = 1e9 }", "blast.muzzle.peak"),
        ("muzzle = { rise_ms = 0.0 }", "blast.muzzle.rise_ms"),
        ("barrel = { length_m = -0.5 }", "blast.barrel.length_m"),
        (
            "barrel = { breech_reflection = 1.0 }",
            "blast.barrel.breech_reflection",
        ),
        ("click = { freq_hz = inf }", "blast.click.freq_hz"),
        ("tail = { t60_s = 0.0 }", "blast.tail.t60_s"),
        ("tail = { echoes = 100 }", "blast.tail.echoes"),
    ];
    for (line, field) in bad {
        let src = format!("model = \"blast\"\nseconds = 0.2\n[blast]\n{line}\n");
        let msg = Patch::parse(&src, Path::new("b.toml"))
            .expect_err(line)
            .to_string();
        println!("{line:<40} → {msg}");
        assert!(msg.contains(field), "{line}: {msg}");
    }
    let src = "model = \"blast\"\nsample_rate = 8000\n[blast]\nbarrel = { length_m = 0.05, speed_m_s = 2000.0 }\n";
    let msg = Patch::parse(src, Path::new("b.toml"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("blast.barrel.length_m"), "{msg}");
}
