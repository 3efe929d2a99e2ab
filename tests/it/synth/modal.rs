//! The resonator bank and the modal model, measured: decay of very high Q modes, modes
//! at and above Nyquist, Hunt–Crossley passivity, denormal tails, an hour-long tone,
//! retuning while ringing, SIMD against the scalar reference, material partials,
//! strike position at a node, footstep timing, and no allocation while rendering.

use crate::util::{identical, peak, rms};

use crate::alloc_guard::allocations;

use animaudio::synth::modal::{
    shape_ratios, BodyMode, ContactKind, CustomMode, HuntCrossley, Material, ModalState, Pattern,
    Settings, Shape, Tier,
};
use animaudio::synth::resonator::{ModeSpec, Precision, ResonatorBank};
use animaudio::synth::{Model, SynthRng};
use animaudio::Quality;
use rand::SeedableRng;

use super::{ctx, RATE};

const TIERS: [Quality; 3] = [Quality::Draft, Quality::Game, Quality::Reference];

fn render(s: &Settings, quality: Quality, seconds: f64, seed: u64) -> Vec<f32> {
    let mut rng = SynthRng::seed_from_u64(seed);
    let takes = s.render(&ctx(quality, seconds), &mut rng).expect("renders");
    takes.into_iter().next().unwrap().clip.channels.remove(0)
}

/// Magnitude of the Hann-windowed DFT of `x` at `hz`.
fn dft(x: &[f32], hz: f64) -> f64 {
    let n = x.len() as f64;
    let w = std::f64::consts::TAU * hz / RATE;
    let (mut re, mut im) = (0.0, 0.0);
    for (i, &v) in x.iter().enumerate() {
        let win = 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n).cos();
        let v = f64::from(v) * win;
        re += v * (w * i as f64).cos();
        im -= v * (w * i as f64).sin();
    }
    re.hypot(im) / n
}

/// The frequency of the largest DFT magnitude within ±`spread` (relative) of `hz`,
/// searched on a grid of 0.05 % and refined by a parabola, with its magnitude.
fn peak_near(x: &[f32], hz: f64, spread: f64) -> (f64, f64) {
    let steps = (spread / 5e-4).ceil() as i64;
    let at = |k: i64| hz * (1.0 + k as f64 * 5e-4);
    let mags: Vec<(i64, f64)> = (-steps..=steps).map(|k| (k, dft(x, at(k)))).collect();
    let (i, &(k, m)) = mags
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .unwrap();
    if i == 0 || i + 1 == mags.len() {
        return (at(k), m);
    }
    let (a, b, c) = (mags[i - 1].1, m, mags[i + 1].1);
    let d = 0.5 * (a - c) / (a - 2.0 * b + c);
    (hz * (1.0 + (k as f64 + d) * 5e-4), m)
}

/// Slope of the least-squares line through `(x, y)`.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (num, den) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    num / den
}

fn ring(bank: &mut ResonatorBank, frames: usize, block: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; frames];
    for b in out.chunks_mut(block) {
        bank.ring(b);
    }
    out
}

#[test]
fn q_of_1e5_decays_at_the_set_rate_at_every_precision() {
    let seconds = 10usize;
    for f in [20.0, 100.0, 1000.0] {
        let q = 1e5;
        // Q = ω/(2σ): σ = πf/Q, T60 = ln 1000 / σ.
        let t60 = 1000f64.ln() * q / (std::f64::consts::PI * f);
        for precision in [Precision::F32, Precision::F64] {
            let mut bank = ResonatorBank::new(RATE, precision);
            bank.set_modes(&[ModeSpec {
                freq_hz: f,
                t60_s: t60,
                gain: 1.0,
            }]);
            let pole = bank.pole(0).expect("kept");
            assert!(
                pole.radius < 1.0,
                "{f} Hz {precision:?}: radius {}",
                pole.radius
            );
            bank.strike(0.5);
            let y = ring(&mut bank, seconds * RATE as usize, 512);
            // Windows of one second hold whole periods: RMS = A·e^{−σt}/√2 closely.
            let points: Vec<(f64, f64)> = y
                .chunks(RATE as usize)
                .enumerate()
                .map(|(i, w)| (i as f64 + 0.5, rms(w).ln()))
                .collect();
            let sigma = -slope(&points);
            let measured = 1000f64.ln() / sigma;
            let err = measured / t60 - 1.0;
            println!(
                "Q 1e5 at {f} Hz, {precision:?} (runs {:?}): T60 set {t60:.0} s, measured {measured:.0} s ({:+.2} %), radius 1 - {:.3e}",
                pole.precision,
                100.0 * err,
                1.0 - pole.radius
            );
            assert!(err.abs() < 0.05, "{f} Hz {precision:?}: T60 off by {err}");
            assert_eq!(bank.active(), 1);
        }
    }
}

#[test]
fn f32_poles_stay_inside_the_unit_circle_at_the_edges() {
    // Long decays, low and high frequencies, right below Nyquist.
    for f in [1.0, 5.0, 20.0, 1e3, 12e3, 23_999.0] {
        for t60 in [1e-4, 0.01, 1.0, 1e3, 1e6, 1e12] {
            for precision in [Precision::F32, Precision::F64] {
                let mut bank = ResonatorBank::new(RATE, precision);
                bank.set_modes(&[ModeSpec {
                    freq_hz: f,
                    t60_s: t60,
                    gain: 1.0,
                }]);
                let pole = bank.pole(0).unwrap();
                assert!(
                    pole.radius < 1.0,
                    "{f} Hz T60 {t60}: radius {}",
                    pole.radius
                );
            }
        }
    }
}

#[test]
fn modes_at_and_above_nyquist_are_dropped_and_never_alias() {
    let mut bank = ResonatorBank::new(RATE, Precision::F32);
    let spec = |freq_hz| ModeSpec {
        freq_hz,
        t60_s: 1.0,
        gain: 1.0,
    };
    bank.set_modes(&[spec(1000.0), spec(24_000.0), spec(30_000.0), spec(1e6)]);
    assert_eq!((bank.declared(), bank.kept()), (4, 1));
    assert!(bank.pole(1).is_none() && bank.pole(2).is_none());

    // The modal model: a ratio mode above Nyquist and fixed-Hz modes at and above it.
    let s = Settings {
        fundamental_hz: 1000.0,
        modes: vec![
            CustomMode {
                ratio: Some(1.0),
                hz: None,
                gain: 1.0,
                decay_s: Some(0.5),
            },
            CustomMode {
                ratio: Some(40.0),
                hz: None,
                gain: 1.0,
                decay_s: Some(0.5),
            },
            CustomMode {
                ratio: None,
                hz: Some(24_000.0),
                gain: 1.0,
                decay_s: Some(0.5),
            },
            CustomMode {
                ratio: None,
                hz: Some(30_000.0),
                gain: 1.0,
                decay_s: Some(0.5),
            },
        ],
        ..Settings::default()
    };
    for q in TIERS {
        let mut rng = SynthRng::seed_from_u64(1);
        let voice = ModalState::new(&s, &ctx(q, 0.3), &mut rng).unwrap();
        assert_eq!(voice.kept_modes(), 1, "{q:?}");
        let y = render(&s, q, 0.3, 1);
        assert!(y.iter().all(|v| v.is_finite()));
        let main = dft(&y, 1000.0);
        // 40 kHz would alias to 8 kHz, 30 kHz to 18 kHz, 24 kHz to 24 kHz.
        for alias in [8000.0, 18_000.0, 23_990.0] {
            let db = 20.0 * (dft(&y, alias) / main).log10();
            println!("{q:?}: energy at the alias {alias} Hz: {db:.0} dB re the 1 kHz mode");
            assert!(db < -100.0, "{q:?}: {alias} Hz at {db} dB");
        }
    }
}

#[test]
fn hunt_crossley_never_gains_energy() {
    for k in [1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13] {
        for e in [1.0, 0.7, 0.2] {
            for alpha in [1.0, 1.5, 2.5] {
                for v0 in [0.05, 1.0, 20.0] {
                    for q in TIERS {
                        let hc = HuntCrossley {
                            stiffness: k,
                            exponent: alpha,
                            restitution: e,
                            hammer_kg: 0.05,
                        };
                        let c = hc.collide(v0, RATE, Tier::of(q).contact_steps);
                        assert!(c.impulses.iter().all(|j| j.is_finite() && *j >= 0.0));
                        let gain = c.rebound_speed / v0 - 1.0;
                        assert!(
                            gain <= 1e-3,
                            "k {k:e} α {alpha} e {e} v {v0} {q:?}: rebound {}",
                            c.rebound_speed
                        );
                        // The impulse is the momentum change.
                        let j: f64 = c.impulses.iter().sum();
                        let dp = 0.05 * (v0 - c.end_velocity);
                        assert!((j / dp - 1.0).abs() < 1e-6, "impulse {j} vs {dp}");
                        if e == 1.0 {
                            assert!(gain > -2e-3, "elastic but rebound {}", c.rebound_speed);
                        }
                    }
                }
            }
        }
    }
    let hc = |k| HuntCrossley {
        stiffness: k,
        exponent: 1.5,
        restitution: 1.0,
        hammer_kg: 0.05,
    };
    let worst = [1e7, 1e10, 1e13]
        .map(|k| hc(k).collide(1.0, RATE, 64).rebound_speed - 1.0)
        .map(f64::abs);
    println!("elastic Hunt-Crossley at draft sub-steps, |rebound/impact - 1| for k 1e7, 1e10, 1e13: {:.1e} {:.1e} {:.1e}", worst[0], worst[1], worst[2]);
    // On a light, yielding body (a 10 g plate's modes up to 20 kHz, 50 g hammer): the
    // hammer's rebound energy plus the body's vibration never exceed the impact's.
    let body: Vec<BodyMode> = (1..=7)
        .map(|n| BodyMode {
            omega: std::f64::consts::TAU * 400.0 * (n * n) as f64,
            sigma: 5.0 + n as f64,
            receptance: 1.0 / (0.25 * 0.01),
        })
        .collect();
    for k in [1e7, 1e9, 1e11, 1e13] {
        for e in [1.0, 0.5] {
            for q in TIERS {
                let h = HuntCrossley {
                    stiffness: k,
                    exponent: 1.5,
                    restitution: e,
                    hammer_kg: 0.05,
                };
                let c = h.collide_with(&body, 1.0, RATE, Tier::of(q).contact_steps);
                let e_in = 0.5 * 0.05;
                let e_out = 0.5 * 0.05 * c.end_velocity.powi(2) + c.body_energy;
                assert!(c.impulses.iter().all(|j| j.is_finite()));
                assert!(
                    e_out <= e_in * 1.002 && c.rebound_speed <= 1.001,
                    "k {k:e} e {e} {q:?}: energy {e_in} -> {e_out}, rebound {}",
                    c.rebound_speed
                );
                if q == Quality::Reference && e == 1.0 {
                    println!(
                        "k {k:e} on a 10 g body: rebound {:.4} m/s, body takes {:.1} % of the energy, energy error {:+.1e}",
                        c.rebound_speed,
                        100.0 * c.body_energy / e_in,
                        e_out / e_in - 1.0
                    );
                }
            }
        }
    }
    // Through the model, the stiffest contact still renders finite sound.
    let mut s = Settings::default();
    s.contact.kind = ContactKind::HuntCrossley;
    s.contact.stiffness = Some(1e13);
    s.strike.strength = 50.0;
    for q in TIERS {
        let y = render(&s, q, 0.2, 3);
        assert!(y.iter().all(|v| v.is_finite()) && rms(&y) > 0.0);
    }
}

#[test]
fn the_tail_reaches_exact_zero_and_the_voice_stops() {
    for precision in [Precision::F32, Precision::F64] {
        let mut bank = ResonatorBank::new(RATE, precision);
        let modes: Vec<ModeSpec> = (0..64)
            .map(|i| ModeSpec {
                freq_hz: 50.0 + 300.0 * i as f64,
                t60_s: 0.5 + 0.05 * i as f64,
                gain: 0.1,
            })
            .collect();
        bank.set_modes(&modes);
        bank.strike(1.0);
        let y = ring(&mut bank, 20 * RATE as usize, 256);
        assert!(
            bank.is_silent(),
            "{precision:?}: {} modes left",
            bank.active()
        );
        assert_eq!(bank.energy(), 0.0);
        let last_sound = y.iter().rposition(|v| *v != 0.0).unwrap();
        println!(
            "{precision:?}: 64 modes (T60 ≤ 3.7 s) silent after {:.2} s; then exact zeros",
            last_sound as f64 / RATE
        );
        assert!(last_sound < 10 * RATE as usize);
    }
    for q in TIERS {
        let mut rng = SynthRng::seed_from_u64(5);
        let mut voice = ModalState::new(&Settings::default(), &ctx(q, 20.0), &mut rng).unwrap();
        let mut out = [0.0f32; 256];
        let mut blocks = 0;
        while voice.process(&mut out) {
            blocks += 1;
            assert!(blocks < 20 * 48_000 / 256, "{q:?}: the voice never stopped");
        }
        assert_eq!(voice.active_modes(), 0);
        println!(
            "{q:?}: wood hit released after {:.2} s",
            blocks as f64 * 256.0 / RATE
        );
    }
}

#[test]
fn an_hour_long_tone_keeps_its_amplitude() {
    // Release builds compute the full hour; debug builds (cargo test) one minute.
    let seconds = if cfg!(debug_assertions) { 60 } else { 3600 };
    let t60 = 1e9;
    let mut bank = ResonatorBank::new(RATE, Quality::Draft.into_precision());
    bank.set_modes(&[ModeSpec {
        freq_hz: 440.0,
        t60_s: t60,
        gain: 1.0,
    }]);
    // f32 cannot hold this pole; the draft tier's bank runs the mode in f64.
    assert_eq!(bank.active_f64(), 0);
    let a = 0.5;
    bank.strike(a);
    assert_eq!(bank.active_f64(), 1);
    let mut out = vec![0.0f32; 4800];
    let (mut sum, mut n) = (0.0f64, 0u64);
    let mut last_peak = 0.0f32;
    for second in 0..seconds {
        for half in 0..10 {
            out.fill(0.0);
            bank.ring(&mut out);
            assert!(out.iter().all(|v| v.is_finite()));
            sum += out.iter().map(|&v| f64::from(v)).sum::<f64>();
            n += out.len() as u64;
            if second + 1 == seconds && half == 9 {
                last_peak = out.iter().fold(0.0, |m, v| m.max(v.abs()));
            }
        }
    }
    let t = seconds as f64;
    let expected = a * 10f64.powf(-3.0 * t / t60);
    let err = f64::from(last_peak) / expected - 1.0;
    let dc = sum / n as f64;
    println!(
        "{seconds} s at 440 Hz: last peak {last_peak:.6} vs {expected:.6} ({err:+.1e}), mean {dc:.1e}"
    );
    assert!(err.abs() < 1e-3, "amplitude drifted by {err}");
    assert!(dc.abs() < 1e-5, "DC drift {dc}");
}

/// The precision a tier's bank uses (a local helper so the test names the tier).
trait TierPrecision {
    fn into_precision(self) -> Precision;
}

impl TierPrecision for Quality {
    fn into_precision(self) -> Precision {
        Tier::of(self).precision
    }
}

#[test]
fn retuning_every_block_keeps_energy_continuous() {
    let mut bank = ResonatorBank::new(RATE, Precision::F32);
    let specs = |k: usize| -> Vec<ModeSpec> {
        (0..16)
            .map(|i| {
                let wobble = 1.0 + 0.2 * ((k * 7 + i) as f64 * 0.37).sin();
                ModeSpec {
                    freq_hz: (200.0 + 500.0 * i as f64) * wobble,
                    // Alternating short and very long decays move modes between f32
                    // and f64 while they ring.
                    t60_s: if (k + i).is_multiple_of(3) {
                        100.0
                    } else {
                        0.8
                    },
                    gain: 0.05,
                }
            })
            .collect()
    };
    // No culling here: only the retuning may change the energy.
    bank.set_threshold(0.0);
    bank.set_modes(&specs(0));
    bank.strike(1.0);
    let block = 64;
    let r_min: f64 = 10f64.powf(-3.0 / (0.8 * RATE));
    let mut e = bank.energy();
    let mut peak = 0.0f32;
    for k in 1..2000 {
        bank.set_modes(&specs(k));
        let mut out = vec![0.0f32; block];
        bank.ring(&mut out);
        peak = out.iter().fold(peak, |m, v| m.max(v.abs()));
        let e2 = bank.energy();
        assert!(e2 <= e * (1.0 + 1e-5), "block {k}: energy rose {e} -> {e2}");
        assert!(
            e2 >= e * r_min.powi(2 * block as i32) * (1.0 - 1e-5),
            "block {k}: energy fell faster than the decay allows {e} -> {e2}"
        );
        e = e2;
    }
    // Bounded transients: the output never exceeds the sum of the mode amplitudes.
    assert!(f64::from(peak) <= 16.0 * 0.05 * 1.001, "peak {peak}");
}

#[test]
fn simd_kernels_match_the_scalar_reference_bit_for_bit() {
    // Mixed: every fifth mode decays too slowly for f32 and runs in f64. Narrow: every
    // mode in f32, the banks' usual case, which skips the f64 sum.
    for mixed in [true, false] {
        kernels_match_the_reference(mixed);
    }
}

fn kernels_match_the_reference(mixed: bool) {
    let specs: Vec<ModeSpec> = (0..100)
        .map(|i| ModeSpec {
            freq_hz: 30.0 + 251.3 * i as f64,
            t60_s: if mixed && i % 5 == 0 {
                300.0
            } else {
                0.05 + 0.02 * i as f64
            },
            gain: ((i * 37 % 11) as f64 - 5.0) / 7.0,
        })
        .collect();
    let input: Vec<f32> = (0..300)
        .map(|i| ((i * 7919 % 263) as f32 - 131.0) / 131.0)
        .collect();
    for count in [1, 7, 16, 33, 64, 100] {
        let run = |backend: &str, block: usize| -> Option<Vec<f32>> {
            let mut bank = ResonatorBank::with_backend(RATE, Precision::F32, backend)?;
            bank.set_modes(&specs[..count]);
            bank.strike(0.3);
            let mut out = vec![0.0f32; 300];
            for (i, o) in input.chunks(block).zip(out.chunks_mut(block)) {
                bank.process(i, o);
            }
            let mut tail = ring(&mut bank, 6_000, block);
            out.append(&mut tail);
            out.push(bank.step(0.25) as f32);
            Some(out)
        };
        // One sample per call is the reference itself (`step`'s lane loop, summed in
        // f64); every kernel and block size must give its bits.
        let reference = run("scalar", 1).unwrap();
        assert!(reference.iter().any(|v| *v != 0.0));
        for backend in ["scalar", "avx2", "avx512f"] {
            for block in [1, 7, 64, 512] {
                let Some(out) = run(backend, block) else {
                    continue;
                };
                assert!(
                    identical(&out, &reference),
                    "{count} modes (mixed precision: {mixed}), {backend}, blocks of {block}"
                );
            }
        }
    }
}

/// Peaks of a body struck with long, flat decays, at the given ratios.
fn measured_ratios(material: Material, shape: Option<Shape>, expected: &[f64]) -> Vec<f64> {
    let s = Settings {
        material,
        shape,
        fundamental_hz: 300.0,
        mode_count: expected.len() as u32,
        decay_s: Some(1.0),
        hf_damping: Some(0.0),
        rolloff: Some(0.0),
        strike: animaudio::synth::modal::Strike {
            position: 0.13,
            across: 0.29,
            jitter: 0.0,
            strength: 1.0,
        },
        ..Settings::default()
    };
    let y = render(&s, Quality::Reference, 0.5, 2);
    // `fundamental_hz` is ratio 1 (a bell's prime).
    let f1 = 300.0;
    expected
        .iter()
        .map(|r| peak_near(&y, f1 * r, 0.006).0 / f1)
        .collect()
}

#[test]
fn material_presets_ring_at_their_partial_ratios() {
    // Published ratios: free bar β_n² (4.730², 7.853², …), a simply supported plate of
    // aspect 1.4 (m² + (n/1.4)²), a thin shell n(n²−1)/√(n²+1), a tuned bell.
    let cases: [(Material, Option<Shape>, Vec<f64>); 4] = [
        (
            Material::Wood,
            None,
            vec![1.0, 2.7565, 5.4039, 8.9329, 13.3443],
        ),
        (
            Material::Metal,
            None,
            vec![1.0, 2.0135, 2.9865, 3.7027, 4.0],
        ),
        (Material::Glass, None, vec![1.0, 2.8284, 5.4226, 8.7694]),
        (
            Material::Metal,
            Some(Shape::Bell),
            vec![0.5, 1.0, 1.2, 1.5, 2.0],
        ),
    ];
    for (material, shape, expected) in cases {
        let got = measured_ratios(material, shape, &expected);
        println!("{material:?} {shape:?}: expected {expected:?}, measured {got:.4?}");
        for (g, e) in got.iter().zip(&expected) {
            assert!((g / e - 1.0).abs() < 2e-3, "{material:?}: {g} vs {e}");
        }
    }
    // The preset table agrees with the published free-bar ratios.
    let bar = shape_ratios(Shape::Bar, 3, 1.0);
    assert!((bar[1].0 - 2.7565).abs() < 1e-3 && (bar[2].0 - 5.4039).abs() < 1e-3);
}

#[test]
fn striking_a_node_silences_that_mode() {
    // The centre of a free bar is a node of its antisymmetric modes (2nd, 4th).
    let r = shape_ratios(Shape::Bar, 4, 1.0);
    let body = |position| Settings {
        material: Material::Wood,
        fundamental_hz: 300.0,
        mode_count: 4,
        decay_s: Some(1.0),
        hf_damping: Some(0.0),
        rolloff: Some(0.0),
        strike: animaudio::synth::modal::Strike {
            position,
            jitter: 0.0,
            ..Default::default()
        },
        ..Settings::default()
    };
    let level = |y: &[f32], k: usize| dft(y, 300.0 * r[k].0);
    let centre = render(&body(0.5), Quality::Reference, 0.5, 1);
    let off = render(&body(0.3), Quality::Reference, 0.5, 1);
    for k in [1, 3] {
        let silent = 20.0 * (level(&centre, k) / level(&centre, 0)).log10();
        let heard = 20.0 * (level(&off, k) / level(&off, 0)).log10();
        println!(
            "bar mode {}: struck at the node {silent:.0} dB, at 0.3 {heard:.0} dB (re mode 1)",
            k + 1
        );
        assert!(
            silent < -100.0 && heard > -60.0,
            "mode {}: {silent} / {heard}",
            k + 1
        );
    }
}

#[test]
fn a_footstep_is_heel_then_toe_60_to_120_ms_apart() {
    let s = Settings {
        pattern: Pattern::Footstep,
        decay_s: Some(0.03),
        ..Settings::default()
    };
    let mut gaps = Vec::new();
    for seed in 0..8 {
        let y = render(&s, Quality::Game, 0.4, seed);
        // Onsets: 1 ms frames whose peak jumps above 4× the previous 5 ms.
        let env: Vec<f32> = y.chunks(48).map(peak).collect();
        let top = peak(&env);
        let onsets: Vec<usize> = (5..env.len())
            .filter(|&i| {
                let before = peak(&env[i - 5..i]);
                env[i] > 4.0 * before && env[i] > 0.05 * top
            })
            .collect();
        assert!(env[0] > 0.05 * top, "the heel starts the take");
        assert_eq!(
            onsets.len(),
            1,
            "seed {seed}: one toe onset, got {onsets:?}"
        );
        gaps.push(onsets[0]);
    }
    println!("heel-to-toe gaps (ms) over 8 seeds: {gaps:?}");
    assert!(gaps.iter().all(|g| (59..=121).contains(g)));
    assert!(gaps.iter().any(|g| *g != gaps[0]), "gaps vary");
}

#[test]
fn fragments_bounce_with_decaying_strength() {
    let s = Settings {
        material: Material::Glass,
        fundamental_hz: 2500.0,
        decay_s: Some(0.05),
        pattern: Pattern::Fragments,
        ..Settings::default()
    };
    let y = render(&s, Quality::Game, 0.5, 4);
    // Bounces at 0, ~60, ~90, ~105 ms: each onset's peak is below the previous one.
    let peaks: Vec<f32> = [(0.0, 0.03), (0.045, 0.08), (0.08, 0.098), (0.098, 0.115)]
        .iter()
        .map(|(a, b)| peak(&y[(a * RATE) as usize..(b * RATE) as usize]))
        .collect();
    println!("fragment bounce peaks: {peaks:?}");
    assert!(peaks.windows(2).all(|w| w[1] < w[0]) && peaks[3] > 0.0);
}

#[test]
fn tiers_draw_the_same_randomness_and_renders_are_deterministic() {
    let s = Settings {
        pattern: Pattern::Fragments,
        inharmonicity: 0.05,
        ..Settings::default()
    };
    let reference = render(&s, Quality::Reference, 0.5, 9);
    assert_eq!(reference, render(&s, Quality::Reference, 0.5, 9));
    for q in [Quality::Draft, Quality::Game] {
        let y = render(&s, q, 0.5, 9);
        let err: f64 = y
            .iter()
            .zip(&reference)
            .map(|(a, b)| f64::from(a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let db = 20.0 * (err / (rms(&reference) * (reference.len() as f64).sqrt())).log10();
        println!("{q:?} vs reference: {db:.1} dB");
        assert!(db < -20.0, "{q:?} departs from the reference by {db} dB");
    }
}

#[test]
fn rendering_a_voice_never_allocates() {
    let mut s = Settings {
        pattern: Pattern::Fragments,
        ..Settings::default()
    };
    s.fragments.pieces = 3;
    for q in TIERS {
        let mut rng = SynthRng::seed_from_u64(2);
        let mut voice = ModalState::new(&s, &ctx(q, 1.0), &mut rng).unwrap();
        let mut out = [0.0f32; 256];
        let n = allocations(|| {
            for _ in 0..200 {
                voice.process(&mut out);
            }
        });
        assert_eq!(n, 0, "{q:?}: ModalState::process allocated");
    }
}

#[test]
fn patch_fields_cover_every_setting_and_reject_bad_input() {
    let s = Settings::default();
    let names: Vec<String> = s.fields().into_iter().map(|f| f.name).collect();
    for name in [
        "strike.position",
        "contact.stiffness",
        "footstep.gap_min_s",
        "fragments.restitution",
    ] {
        assert!(names.iter().any(|n| n == name), "{name} missing");
    }
    let mut bad = Settings::default();
    bad.strike.position = f64::NAN;
    assert!(!animaudio::synth::check_fields(&bad.fields()).is_empty());
    bad = Settings::default();
    bad.footstep.gap_min_s = 0.2;
    bad.footstep.gap_max_s = 0.1;
    assert!(!bad.check(&ctx(Quality::Game, 1.0)).is_empty());
}

#[test]
fn a_harder_contact_sounds_brighter() {
    // Brightness: RMS of the first difference over the RMS (ω-weighted: it grows with
    // the spectral centroid), for soft to hard contacts.
    let share = |kind: ContactKind, stiffness: f64, time_s: f64| {
        let mut s = Settings {
            material: Material::Metal,
            fundamental_hz: 200.0,
            mode_count: 64,
            ..Settings::default()
        };
        s.contact.kind = kind;
        s.contact.stiffness = Some(stiffness);
        s.contact.time_s = Some(time_s);
        let y = render(&s, Quality::Game, 0.3, 1);
        let d: Vec<f32> = y.windows(2).map(|w| w[1] - w[0]).collect();
        rms(&d) / rms(&y)
    };
    let hc: Vec<f64> = [1e5, 1e7, 1e9]
        .iter()
        .map(|&k| share(ContactKind::HuntCrossley, k, 1e-3))
        .collect();
    let pulse: Vec<f64> = [4e-3, 1e-3, 1e-4]
        .iter()
        .map(|&t| share(ContactKind::Pulse, 1e8, t))
        .collect();
    println!("brightness (rms of the difference / rms): Hunt-Crossley k 1e5/1e7/1e9 {hc:.3?}, pulse 4/1/0.1 ms {pulse:.3?}");
    assert!(hc.windows(2).all(|w| w[1] > w[0]) && pulse.windows(2).all(|w| w[1] > w[0]));
}

/// A custom mode's `gain` may be left out: it is then 1, as documented ("gain
/// relative to the others"), so a patch that leaves it out sounds exactly like one
/// that writes `gain = 1.0` — not a silent mode.
#[test]
fn a_custom_mode_without_a_gain_rings_at_gain_one() {
    let patch = |gain: &str| -> Settings {
        toml::from_str(&format!(
            "fundamental_hz = 440.0\nmodes = [{{ ratio = 1.0, decay_s = 0.5{gain} }}, \
             {{ ratio = 2.7, gain = 0.5, decay_s = 0.5 }}]\n"
        ))
        .unwrap()
    };
    let (left_out, written) = (patch(""), patch(", gain = 1.0"));
    assert_eq!(left_out.modes[0].gain, 1.0);
    let (a, b) = (
        render(&left_out, Quality::Game, 0.2, 1),
        render(&written, Quality::Game, 0.2, 1),
    );
    assert!(identical(&a, &b), "a left-out gain renders as gain 1");
    let (first, second) = (dft(&a, 440.0), dft(&a, 2.7 * 440.0));
    println!("the mode left without a gain {first:.3e}, the one at gain 0.5 {second:.3e}");
    assert!(
        first > second,
        "the mode without a gain sounds, louder than the one at 0.5"
    );
}

/// Each fragment's first hit is drawn at 0.75 ± 0.25 of the strike's strength, and
/// ± 20 % more: between 0.4 and 1.2 of what the same strike sounds like alone (the
/// single pattern, at exactly the strike's strength). Fragments vary, none is
/// silent, none is much louder than the strike.
#[test]
fn fragment_hits_vary_within_their_drawn_strengths() {
    let mut s = Settings {
        pattern: Pattern::Fragments,
        ..Settings::default()
    };
    s.fragments.bounces = 1;
    s.fragments.size_spread = 1.0;
    s.strike.jitter = 0.0;
    let single = peak(&render(
        &Settings {
            pattern: Pattern::Single,
            ..s.clone()
        },
        Quality::Game,
        0.05,
        0,
    ));
    let peaks: Vec<f32> = (0..24)
        .map(|seed| peak(&render(&s, Quality::Game, 0.05, seed)) / single)
        .collect();
    let (lo, hi) = peaks.iter().fold((f32::INFINITY, 0.0f32), |(lo, hi), &p| {
        (lo.min(p), hi.max(p))
    });
    println!("first-hit peaks over 24 takes: {lo:.3} … {hi:.3} of the strike alone");
    assert!(
        lo >= 0.4 * 0.95 && hi <= 1.2 * 1.05,
        "first hits {lo} … {hi}"
    );
    assert!(hi / lo > 1.2, "they vary: {lo} … {hi}");
}
