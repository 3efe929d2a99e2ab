//! The engine model: whole-cycle loops with click-free seams, firing frequency (even
//! and uneven firing), load, a passive exhaust waveguide, refused settings, and the
//! car_engine behaviour tracking an rpm sweep.

use crate::util::{db, rms};

use std::path::Path;

use animaudio::synth::combustion::Settings;
use animaudio::synth::resonator::Precision;
use animaudio::synth::waveguide::{Tube, Waveguide};
use animaudio::synth::{check_fields, Model, Patch, SynthRng, Take};
use animaudio::{render_offline, RenderOptions};
use animaudio::{Behavior, CompileOptions, Program, Quality};
use rand::SeedableRng;

use super::{ctx, RATE};

fn render(s: &Settings, seconds: f64, quality: Quality) -> Vec<Take> {
    let ctx = ctx(quality, seconds);
    assert!(check_fields(&s.fields()).is_empty());
    assert!(s.check(&ctx).is_empty(), "{:?}", s.check(&ctx));
    s.render(&ctx, &mut SynthRng::seed_from_u64(7)).unwrap()
}

fn settings(cylinders: u32, rpms: &[f64]) -> Settings {
    Settings {
        cylinders,
        rpms: rpms.to_vec(),
        ..Settings::default()
    }
}

fn samples(t: &Take) -> &[f32] {
    &t.clip.channels[0]
}

fn rpm_of(t: &Take) -> f64 {
    let s = t.suffix.as_deref().unwrap();
    s.rsplit('_').next().unwrap().parse().unwrap()
}

/// Frames summed by [`autocorr`]: enough for several periods of the slowest engine
/// measured, few enough for a debug build.
const AC_SPAN: usize = 6000;

/// Normalised circular autocorrelation at integer lag `lag`, over the first
/// [`AC_SPAN`] frames of the periodic `x`.
fn autocorr(x: &[f32], lag: usize) -> f64 {
    let n = x.len();
    let m = n.min(AC_SPAN);
    let e: f64 = x[..m].iter().map(|v| f64::from(*v).powi(2)).sum();
    let c: f64 = (0..m)
        .map(|i| f64::from(x[i]) * f64::from(x[(i + lag) % n]))
        .sum();
    c / e
}

/// The lag (fractional, by parabolic interpolation) of the autocorrelation's
/// maximum within `lo..=hi`, and its value.
fn autocorr_peak(x: &[f32], lo: usize, hi: usize) -> (f64, f64) {
    // Coarse search every 4 lags (the peaks searched are ≥ 100 lags wide), then
    // every lag around the best.
    let coarse = (lo..=hi)
        .step_by(4)
        .max_by(|a, b| autocorr(x, *a).total_cmp(&autocorr(x, *b)))
        .unwrap();
    let (lo, hi) = (coarse.saturating_sub(4).max(lo), (coarse + 4).min(hi));
    let r: Vec<f64> = (lo - 1..=hi + 1).map(|l| autocorr(x, l)).collect();
    let (i, _) = r[1..r.len() - 1]
        .iter()
        .enumerate()
        .fold(
            (0, f64::MIN),
            |b, (i, v)| if *v > b.1 { (i, *v) } else { b },
        );
    let (a, b, c) = (r[i], r[i + 1], r[i + 2]);
    let denom = a - 2.0 * b + c;
    let shift = if denom.abs() > 1e-15 {
        0.5 * (a - c) / denom
    } else {
        0.0
    };
    ((lo + i) as f64 + shift, b)
}

/// Measured firing frequency (autocorrelation peak within ±40 % of the expected
/// firing period) and its relative error.
fn firing_error(x: &[f32], rpm: f64, cylinders: u32) -> (f64, f64) {
    let want = rpm / 60.0 * f64::from(cylinders) / 2.0;
    let period = RATE / want;
    let (lag, _) = autocorr_peak(x, (0.6 * period) as usize, (1.4 * period) as usize);
    let got = RATE / lag;
    (got, (got - want) / want)
}

/// |step| across the loop seam, and the 99th percentile and largest |step| inside.
fn seam_steps(x: &[f32]) -> (f32, f32, f32) {
    let mut inner: Vec<f32> = x.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    inner.sort_by(f32::total_cmp);
    let seam = (x[0] - x[x.len() - 1]).abs();
    (seam, inner[inner.len() * 99 / 100], inner[inner.len() - 1])
}

#[test]
fn every_loop_is_whole_cycles_with_a_seam_like_any_other_step() {
    let s = settings(4, &[1000.0, 2500.0, 4000.0, 7000.0]);
    let takes = render(&s, 0.24, Quality::Game);
    assert_eq!(takes.len(), 8, "4 rpm × 2 loads");
    println!("take            frames  cycles   seam     p99 step  max step");
    for t in &takes {
        let x = samples(t);
        let lp = t.clip.loop_points.unwrap();
        assert_eq!((lp.start, lp.end), (0, x.len()), "loops the whole clip");
        let cycles = x.len() as f64 * rpm_of(t) / (120.0 * RATE);
        assert!(
            (cycles - cycles.round()).abs() < 0.01,
            "{:?}: {cycles} cycles",
            t.suffix
        );
        assert!(x.iter().all(|v| v.is_finite()));
        let (seam, p99, max) = seam_steps(x);
        println!(
            "{:<14} {:>7} {:>7.3} {seam:>9.2e} {p99:>9.2e} {max:>9.2e}",
            t.suffix.as_deref().unwrap(),
            x.len(),
            cycles
        );
        assert!(
            seam <= p99,
            "{:?}: seam step {seam} above the 99th percentile step {p99}",
            t.suffix
        );
    }
}

#[test]
fn a_seam_continues_the_waveform() {
    // Stronger than a small step: the loop is the steady state, so a loop rendered
    // twice as long from the same engine repeats; within one take, the sample after
    // the last is predicted by the first as well as any sample by its predecessor.
    let s = settings(4, &[3000.0]);
    for t in render(&s, 0.2, Quality::Draft) {
        let x = samples(&t);
        let n = x.len();
        // Second difference across the seam versus inside.
        let d2 = |i: usize| (x[(i + 2) % n] - 2.0 * x[(i + 1) % n] + x[i]).abs();
        let mut inner: Vec<f32> = (0..n - 2).map(d2).collect();
        inner.sort_by(f32::total_cmp);
        let seam = d2(n - 2).max(d2(n - 1));
        let p99 = inner[inner.len() * 99 / 100];
        println!(
            "{:?}: seam curvature {seam:.2e}, inner p99 {p99:.2e}",
            t.suffix
        );
        assert!(seam <= p99, "{:?}", t.suffix);
    }
}

#[test]
fn firing_frequency_tracks_rpm_for_even_firing() {
    // Per-cylinder timing offsets (2° spread by default) move the autocorrelation
    // peak by up to ~1 % of the 180° interval of a four; with them off only the
    // noise (intake, crackle, cycle-to-cycle variation) is left to move it.
    let cases: [(f64, f64, &[u32]); 2] = [(0.0, 0.005, &[1, 4, 6, 8]), (2.0, 0.01, &[4])];
    for (timing_deg, tolerance, counts) in cases {
        for &cylinders in counts {
            let mut s = settings(cylinders, &[1000.0, 3000.0, 7000.0]);
            s.variation.timing_deg = timing_deg;
            for t in render(&s, 0.12, Quality::Draft) {
                let (got, err) = firing_error(samples(&t), rpm_of(&t), cylinders);
                println!(
                    "timing spread {timing_deg}°, {cylinders} cyl {:<9} firing {got:8.2} Hz, error {:+.3} %",
                    t.suffix.as_deref().unwrap(),
                    100.0 * err
                );
                assert!(
                    err.abs() < tolerance,
                    "{cylinders} cyl {:?}: {err}",
                    t.suffix
                );
            }
        }
    }
}

#[test]
fn an_uneven_firing_order_puts_the_cycle_frequency_first() {
    // A 90° V-twin (Ducati-like): fires at 0° and 270°, intervals 270° and 450°.
    let s = Settings {
        firing_angles_deg: vec![0.0, 270.0],
        ..settings(2, &[1500.0, 4000.0])
    };
    for t in render(&s, 0.24, Quality::Game) {
        let x = samples(&t);
        let rpm = rpm_of(&t);
        let cycle = RATE * 120.0 / rpm;
        let firing = cycle / 2.0;
        let (_, r_firing) = autocorr_peak(x, (0.6 * firing) as usize, (1.4 * firing) as usize);
        let (lag, r_cycle) = autocorr_peak(x, (0.8 * cycle) as usize, (1.2 * cycle) as usize);
        let err = (RATE / lag - rpm / 120.0) / (rpm / 120.0);
        println!(
            "V-twin {:<9} cycle {:7.2} Hz (error {:+.3} %), r(cycle) {r_cycle:.3} vs best r near the mean firing interval {r_firing:.3}",
            t.suffix.as_deref().unwrap(),
            RATE / lag,
            100.0 * err
        );
        assert!(err.abs() < 0.005);
        assert!(r_cycle > r_firing + 0.05, "{:?}", t.suffix);
    }
    // The same engine fired evenly repeats at the firing interval.
    for t in render(&settings(2, &[1500.0, 4000.0]), 0.24, Quality::Game) {
        let (_, err) = firing_error(samples(&t), rpm_of(&t), 2);
        assert!(err.abs() < 0.005, "{:?}", t.suffix);
    }
}

#[test]
fn on_throttle_is_louder_in_the_highs_too() {
    let s = settings(4, &[1000.0, 4000.0, 7000.0]);
    let takes = render(&s, 0.24, Quality::Game);
    let find = |name: &str| {
        takes
            .iter()
            .find(|t| t.suffix.as_deref() == Some(name))
            .unwrap()
    };
    for rpm in [1000, 4000, 7000] {
        let on = samples(find(&format!("on_{rpm}")));
        let off = samples(find(&format!("off_{rpm}")));
        let bright = |x: &[f32]| {
            // Level of the first difference relative to the signal: a tilt towards highs.
            let d: Vec<f32> = x.windows(2).map(|w| w[1] - w[0]).collect();
            db(rms(&d)) - db(rms(x))
        };
        println!(
            "{rpm} rpm: RMS on {:.1} dB, off {:.1} dB; brightness on {:.1} dB, off {:.1} dB",
            db(rms(on)),
            db(rms(off)),
            bright(on),
            bright(off)
        );
        assert!(
            db(rms(on)) > db(rms(off)) + 3.0,
            "{rpm}: on-throttle has more energy"
        );
        // Not only in the firing fundamentals: the high-weighted level (the first
        // difference, +6 dB per octave) rises too. It is not brighter in tilt (at
        // 1000 rpm the off-throttle crackle tilts higher): the name says what holds.
        let highs = |x: &[f32]| {
            let d: Vec<f32> = x.windows(2).map(|w| w[1] - w[0]).collect();
            db(rms(&d))
        };
        assert!(
            highs(on) > highs(off),
            "{rpm}: on-throttle highs {:.1} dB, off {:.1} dB",
            highs(on),
            highs(off)
        );
    }
}

#[test]
fn a_lossless_waveguide_stays_bounded() {
    for (order, precision) in [
        (1, Precision::F32),
        (3, Precision::F32),
        (5, Precision::F64),
    ] {
        let tube = Tube {
            sample_rate: RATE,
            length_m: 0.7777,
            speed_m_s: 343.0,
            end_reflection: 1.0,
            valve_reflection: 1.0,
            end_cutoff_hz: RATE,
            loss_hz: RATE,
        };
        let mut wg = Waveguide::new(&tube, order, precision);
        let mut first = 0.0f64;
        let mut last = 0.0f64;
        // An ideal open end (reflection −1 at every frequency) radiates nothing:
        // watch the waves inside.
        let seconds = 20;
        for n in 0..seconds * 48_000 {
            // A smooth pulse (so interpolation loses little) then free running.
            let x = if n < 64 {
                (std::f64::consts::PI * n as f64 / 64.0).sin().powi(2)
            } else {
                0.0
            };
            let y = wg.step(x);
            assert!(y.is_finite(), "order {order}: non-finite at {n}");
            // Every wave in flight is in the lines at any instant: sampling their
            // peak now and then sees all of it.
            if n % 256 != 0 {
                continue;
            }
            let inside = wg.peak();
            assert!(inside.is_finite(), "order {order}: non-finite at {n}");
            if n < 48_000 {
                first = first.max(inside);
            } else if n >= (seconds - 1) * 48_000 {
                last = last.max(inside);
            }
        }
        println!(
            "lossless tube, order {order} {precision:?}: peak first s {first:.4}, last s {last:.4}, energy {:.4}",
            wg.energy()
        );
        assert!(
            last <= first * 1.001,
            "order {order}: grew {first} → {last}"
        );
    }
    // Exactly integer delay and no filters: the energy is conserved exactly.
    let tube = Tube {
        sample_rate: RATE,
        length_m: 1.0,
        speed_m_s: 480.0,
        end_reflection: 1.0,
        valve_reflection: 1.0,
        end_cutoff_hz: RATE,
        loss_hz: RATE,
    };
    let mut wg = Waveguide::new(&tube, 3, Precision::F64);
    wg.step(1.0);
    let e0 = wg.energy();
    for _ in 0..480_000 {
        wg.step(0.0);
    }
    assert_eq!(wg.energy(), e0);
}

#[test]
fn refuses_nan_negative_and_huge_settings() {
    let bad = [
        ("cylinders = 0", "combustion.cylinders"),
        ("cylinders = 40", "combustion.cylinders"),
        ("rpms = [1000.0, nan]", "combustion.rpms[1]"),
        ("rpms = [-3000.0]", "combustion.rpms[0]"),
        (
            "firing_angles_deg = [0.0, 900.0]\ncylinders = 2",
            "combustion.firing_angles_deg[1]",
        ),
        (
            "firing_angles_deg = [0.0, 90.0]",
            "combustion.firing_angles_deg",
        ),
        ("loads = { on = 2.0 }", "combustion.loads.on"),
        ("loads = { \"On Throttle\" = 1.0 }", "combustion.loads"),
        ("exhaust.length_m = -1.0", "combustion.exhaust.length_m"),
        ("exhaust.speed_m_s = inf", "combustion.exhaust.speed_m_s"),
        (
            "exhaust.end_reflection = 1.5",
            "combustion.exhaust.end_reflection",
        ),
        ("pulse.width_deg = 0.0", "combustion.pulse.width_deg"),
        ("intake.level = 1e30", "combustion.intake.level"),
    ];
    for (line, field) in bad {
        let src = format!("model = \"combustion\"\nseconds = 0.2\n[combustion]\n{line}\n");
        let err = Patch::parse(&src, Path::new("e.toml")).expect_err(line);
        let msg = err.to_string();
        println!("{line:<44} → {msg}");
        assert!(msg.contains(field), "{line}: {msg}");
    }
    // A short pipe at a low rate is too short for the waveguide.
    let src = "model = \"combustion\"\nsample_rate = 8000\n[combustion]\nexhaust = { length_m = 0.1, speed_m_s = 1500.0 }\n";
    let msg = Patch::parse(src, Path::new("e.toml"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("combustion.exhaust.length_m"), "{msg}");
}

#[test]
fn tiers_draw_the_same_noise_and_agree() {
    let s = settings(4, &[3000.0]);
    let draft = render(&s, 0.12, Quality::Draft);
    let reference = render(&s, 0.12, Quality::Reference);
    for (d, r) in draft.iter().zip(&reference) {
        let err: Vec<f32> = samples(d)
            .iter()
            .zip(samples(r))
            .map(|(a, b)| a - b)
            .collect();
        let rel = db(rms(&err)) - db(rms(samples(r)));
        println!("{:?}: draft vs reference {rel:.1} dB", d.suffix);
        // The accuracy report (docs/accuracy/report.md) measures the car engine's
        // draft at -46.8 dB of sample error: every tier fires at the same instants,
        // so the error is the exhaust's interpolation. 6 dB above it (twice the
        // error amplitude) still fails a tier that loses that accuracy.
        assert!(
            rel < -40.0,
            "{:?}: draft {rel:.1} dB from the reference",
            d.suffix
        );
    }
}

#[test]
fn the_car_engine_behaviour_tracks_an_rpm_sweep_without_clicks() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let b = Behavior::load(root.join("behaviors/car_engine.toml")).unwrap();
    let p = Program::compile(&b, &CompileOptions::default()).unwrap();
    let seconds = 4.0;
    let opts = RenderOptions {
        seconds,
        seed: 1,
        automation: vec![animaudio::param::Automation::parse("rpm=800..7000").unwrap()],
        triggers: Vec::new(),
    };
    let out = render_offline(&p, &opts, &mut |_, _| {}).unwrap();
    let left: Vec<f32> = out.iter().step_by(2).copied().collect();
    let fs = 48_000.0;
    let win = 4800;
    let mut worst: f64 = 0.0;
    for w in (2..left.len() / win - 1).step_by(3) {
        let x = &left[w * win..(w + 1) * win];
        let t = (w as f64 + 0.5) * win as f64 / fs;
        // The rpm parameter is smoothed (40 ms): a first-order smoother follows a
        // ramp 40 ms late.
        let rpm = 800.0 + (7000.0 - 800.0) * (t - 0.040) / seconds;
        let want = rpm / 30.0;
        let period = fs / want;
        // Linear autocorrelation within the window.
        let ac = |lag: usize| -> f64 {
            (0..x.len() - lag)
                .map(|i| f64::from(x[i]) * f64::from(x[i + lag]))
                .sum()
        };
        let (lo, hi) = ((0.75 * period) as usize, (1.25 * period) as usize);
        let best = (lo..=hi).max_by(|a, b| ac(*a).total_cmp(&ac(*b))).unwrap();
        let err = (fs / best as f64 - want) / want;
        println!(
            "t {t:.2} s, rpm {rpm:6.0}: engine order {want:6.1} Hz, measured {:6.1} Hz ({:+.1} %)",
            fs / best as f64,
            100.0 * err
        );
        worst = worst.max(err.abs());
    }
    assert!(
        worst < 0.03,
        "engine order tracks the sweep within 3 %: {worst}"
    );
    // Clicks: the largest step in each 25 ms, relative to that window's 99th
    // percentile step, is no larger in the sweep than in the loops themselves
    // (the sharpest firing onsets set that ratio).
    let spikiness = |x: &[f32]| -> (f32, usize) {
        let steps: Vec<f32> = x.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        let mut worst = (0.0f32, 0);
        for (i, c) in steps.chunks(1200).enumerate() {
            let mut sorted = c.to_vec();
            sorted.sort_by(f32::total_cmp);
            let r = sorted[sorted.len() - 1] / sorted[sorted.len() * 99 / 100].max(1e-9);
            if r > worst.0 {
                worst = (r, i * 1200);
            }
        }
        worst
    };
    let mut loops: f32 = 0.0;
    for entry in std::fs::read_dir(root.join("samples/car_engine")).unwrap() {
        let clip = animaudio::clip::load_wav(&entry.unwrap().path()).unwrap();
        let x = &clip.channels[0];
        let twice: Vec<f32> = x.iter().chain(x).copied().collect();
        loops = loops.max(spikiness(&twice).0);
    }
    let (sweep, at) = spikiness(&left[4800..]);
    println!(
        "largest step / its 25 ms window's 99th-percentile step: sweep {sweep:.2} (at {:.3} s), loops {loops:.2}",
        (at + 4800) as f64 / fs
    );
    assert!(
        sweep <= loops * 1.25,
        "a click in the sweep: {sweep} vs {loops} in the loops"
    );
}

#[test]
fn the_committed_bank_is_whole_seamless_cycles() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("samples/car_engine");
    let mut bytes = 0;
    let mut rms_db = std::collections::BTreeMap::<String, Vec<f64>>::new();
    for load in ["on", "off"] {
        for rpm in (1..=7).map(|k| k * 1000) {
            let path = dir.join(format!("engine_{load}_{rpm}.wav"));
            bytes += std::fs::metadata(&path).unwrap().len();
            let clip = animaudio::clip::load_wav(&path).unwrap();
            let x = &clip.channels[0];
            let cycles = x.len() as f64 * f64::from(rpm) / (120.0 * RATE);
            assert!(
                (cycles - cycles.round()).abs() < 0.01,
                "{path:?}: {cycles} cycles"
            );
            let (seam, p99, max) = seam_steps(x);
            let (got, err) = firing_error(x, f64::from(rpm), 4);
            println!(
                "engine_{load}_{rpm:<5} {:>3} cycles, seam step {seam:.2e} (p99 {p99:.2e}, max {max:.2e}), firing {got:7.2} Hz ({:+.3} %), RMS {:.1} dBFS",
                cycles.round(),
                100.0 * err,
                db(rms(x))
            );
            assert!(seam <= p99, "{path:?}");
            assert!(err.abs() < 0.01, "{path:?}: {err}");
            rms_db.entry(load.to_owned()).or_default().push(db(rms(x)));
        }
    }
    for (load, v) in &rms_db {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        println!("set {load}: mean RMS {mean:.1} dBFS");
    }
    println!("bank size {bytes} bytes");
    assert!(bytes < 1_500_000, "within the 1.5 MB budget");
}
