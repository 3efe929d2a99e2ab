//! The `auto` crossfade law per band (issue 12, item 8): at every midpoint between
//! two keys, on and off throttle, each octave band of the crossfade sounds as loud
//! as the two layers it blends (their power mean, ±1 dB), measured from outside on
//! the car engine with the library's FFT.

use animaudio::picture::spectrum::fft;
use animaudio::{
    render_with, Automation, Behavior, CompileOptions, LimiterSettings, Program, RenderOptions,
};

use crate::util::TempDir;

const RATE: f64 = 48_000.0;
/// ISO octave-band centres (Hz) the test measures; a band spans fc/√2 .. fc·√2.
const CENTRES: [f64; 9] = [
    63.0, 125.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0, 8000.0, 16000.0,
];
const KEYS: [u32; 7] = [1000, 2000, 3000, 4000, 5000, 6000, 7000];

/// Octave-band powers (dB) of interleaved stereo, left + right, by Welch's method
/// (Hann windows of 8192, half overlapped).
fn octave_levels(x: &[f32]) -> [f64; 9] {
    const N: usize = 8192;
    let mono: Vec<f64> = x
        .chunks(2)
        .map(|f| f64::from(f[0]) + f64::from(f[1]))
        .collect();
    let mut power = vec![0.0f64; N / 2];
    let mut start = 0;
    while start + N <= mono.len() {
        let mut re: Vec<f64> = (0..N)
            .map(|i| {
                let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / N as f64).cos();
                mono[start + i] * w
            })
            .collect();
        let mut im = vec![0.0; N];
        fft(&mut re, &mut im);
        for k in 0..N / 2 {
            power[k] += re[k] * re[k] + im[k] * im[k];
        }
        start += N / 2;
    }
    let mut bands = [0.0; 9];
    for (b, fc) in CENTRES.iter().enumerate() {
        let (lo, hi) = (fc / 2f64.sqrt(), fc * 2f64.sqrt());
        let sum: f64 = (1..N / 2)
            .filter(|&k| {
                let f = k as f64 * RATE / N as f64;
                f >= lo && f < hi
            })
            .map(|k| power[k])
            .sum();
        bands[b] = 10.0 * (sum + 1e-30).log10();
    }
    bands
}

/// car_engine.toml with the `set` layers kept only for the `keep` keys (all other
/// sets untouched), its bank an absolute path.
fn car_with(dir: &TempDir, name: &str, set: &str, keep: &[u32]) -> Program {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/behaviors/car_engine.toml")).unwrap();
    let text = text.replace(
        "bank = \"../samples/car_engine\"",
        &format!("bank = \"{root}/samples/car_engine\""),
    );
    // Each layer is three lines (clip, key, set) after its header; whatever follows
    // them in the block (the routes, after the last layer) stays.
    let mut blocks = text.split("[[crossfader.layer]]");
    let mut out = blocks.next().unwrap().to_owned();
    for block in blocks {
        let dropped = KEYS
            .iter()
            .any(|k| block.contains(&format!("clip = \"engine_{set}_{k}\"")) && !keep.contains(k));
        if dropped {
            let rest: Vec<&str> = block.splitn(5, '\n').collect();
            out.push_str(rest.get(4).copied().unwrap_or(""));
        } else {
            out.push_str("[[crossfader.layer]]");
            out.push_str(block);
        }
    }
    let path = dir.path(&format!("{name}.toml"));
    std::fs::write(&path, out).unwrap();
    let b = Behavior::load(&path).unwrap_or_else(|e| panic!("{e}"));
    Program::compile(&b, &CompileOptions::default()).unwrap()
}

/// Two seconds at a steady rpm and load (the first half second dropped), limiter off.
fn steady(program: &Program, rpm: f64, load: f64) -> Vec<f32> {
    let opts = RenderOptions {
        seconds: 2.5,
        seed: 1,
        automation: vec![
            Automation::parse(&format!("rpm={rpm}")).unwrap(),
            Automation::parse(&format!("load={load}")).unwrap(),
        ],
        triggers: Vec::new(),
    };
    let off = LimiterSettings {
        enabled: false,
        ..LimiterSettings::default()
    };
    let mut out = Vec::new();
    render_with(program, &opts, &off, &mut out, &mut |_, _| {}).unwrap();
    out.drain(..2 * (RATE as usize / 2));
    out
}

#[test]
fn octave_bands_at_every_midpoint_stay_near_their_two_layers() {
    let dir = TempDir::new("xf-bands");
    let full = car_with(&dir, "car", "none", &[]);
    let mut worst = 0.0f64;
    let mut failures = Vec::new();
    for (set, load) in [("off", 0.0), ("on", 1.0)] {
        for pair in KEYS.windows(2) {
            let (lo, hi) = (pair[0], pair[1]);
            let mid = f64::from(lo + hi) / 2.0;
            let mixed = octave_levels(&steady(&full, mid, load));
            let alone_lo = octave_levels(&steady(&car_with(&dir, "lo", set, &[lo]), mid, load));
            let alone_hi = octave_levels(&steady(&car_with(&dir, "hi", set, &[hi]), mid, load));
            let mut row = format!("{set:3} {mid:6} rpm:");
            for b in 0..CENTRES.len() {
                let p = |db: f64| 10f64.powf(db / 10.0);
                let mean = 10.0 * ((p(alone_lo[b]) + p(alone_hi[b])) / 2.0).log10();
                let top = alone_lo
                    .iter()
                    .chain(&alone_hi)
                    .fold(f64::MIN, |a, &v| a.max(v));
                let diff = mixed[b] - mean;
                row.push_str(&format!(" {diff:+5.1}"));
                // Bands 50 dB under the loudest carry nothing a listener hears.
                // The target: every other band within ±1 dB of the mean.
                let bound = 1.0;
                if mean > top - 50.0 {
                    worst = worst.max(diff.abs());
                    if diff.abs() > bound {
                        failures.push(format!("{set} {mid} rpm {} Hz: {diff:+.1} dB", CENTRES[b]));
                    }
                }
            }
            println!("{row}");
        }
    }
    println!("worst band {worst:.2} dB off its layers' mean");
    assert!(
        failures.is_empty(),
        "bands off their layers' mean: {failures:?}"
    );
}
