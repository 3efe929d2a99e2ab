//! Accuracy and cost of the mass–spring integrators, and the string's tuning.
//!
//! Times are the fastest of several runs (the machine is shared).
//!
//! 0. The issue's target: the plank at the game tier in CPU ns per sample (thread
//!    CPU time, medians), beside a fixed plain-loop baseline from the same run.
//! 1. Per integrator × chain size: a chain of N masses between fixed ends, started in
//!    its lowest mode shape, against the analytic solution `φ_i·cos(ω1·t)` (error
//!    energy over signal energy, dB), and ns per output sample (48 kHz). The chain's
//!    lowest mode is 200 Hz at every size, so larger chains are stiffer and sub-step.
//! 2. The plank patch per tier: error against the reference tier (joints held so the
//!    network stays linear and comparable) and ns per output sample.
//! 3. The string's tuning error per note and tier (cents, measured from the rendered
//!    tone), beside what forgetting the loop filter's sample would cost.
//!
//! ```text
//! cargo run --release -p animaudio-tools --bin bench_mass_spring [-- --quick]
//! ```

use animaudio::synth::mass_spring;
use animaudio::synth::string::{self, measure_pitch_hz};
use animaudio::synth::{Model, SynthContext, SynthRng};
use animaudio::Quality;
use animaudio_tools::measure::mass_spring::{
    chain, chain_case, plan_stepping, render, F1, PLANS, RATE, TIERS,
};
use rand::SeedableRng;

/// This thread's CPU time in seconds: the machine is shared by several builds and
/// benchmarks, and wall time would count the time the scheduler gave to them.
fn thread_cpu() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median CPU ns per output sample of rendering `m` (one take of `seconds`, the
/// settling included, as a bank render pays it).
fn cpu_ns(m: &mass_spring::Settings, q: Quality, seconds: f64, reps: usize) -> f64 {
    let ctx = SynthContext {
        sample_rate: RATE,
        quality: q,
        seconds,
    };
    median(
        (0..reps)
            .map(|_| {
                let mut rng = SynthRng::seed_from_u64(1);
                let t0 = thread_cpu();
                std::hint::black_box(m.render(&ctx, &mut rng).expect("renders"));
                (thread_cpu() - t0) * 1e9 / ctx.frames() as f64
            })
            .collect(),
    )
}

/// The fixed baseline: a chain of 24 masses between fixed ends stepped by a plain
/// velocity-Verlet loop written here (no network, walker or joints), median CPU ns
/// per step. It does not change with the library, so it puts runs made on a loaded
/// machine, before and after a change, on one scale.
fn baseline_ns(reps: usize) -> f64 {
    const N: usize = 24;
    let (k, m, h) = (6.75e6, 1.0 / 3.0, 1.0 / RATE);
    let steps = 48_000;
    median(
        (0..reps)
            .map(|_| {
                let mut u = [0.0f64; N + 2];
                let mut v = [0.0f64; N + 2];
                let mut a = [0.0f64; N + 2];
                u[N / 2] = 1e-3;
                let t0 = thread_cpu();
                for _ in 0..steps {
                    for i in 1..=N {
                        v[i] += 0.5 * h * a[i];
                        u[i] += h * v[i];
                    }
                    for i in 1..=N {
                        a[i] = k / m * (u[i - 1] - 2.0 * u[i] + u[i + 1]);
                    }
                    for i in 1..=N {
                        v[i] += 0.5 * h * a[i];
                    }
                    std::hint::black_box(&mut u);
                }
                (thread_cpu() - t0) * 1e9 / steps as f64
            })
            .collect(),
    )
}

/// The issue's figure: the plank at the game tier in CPU ns per sample, against the
/// target and the fixed baseline, in one run.
fn target(quick: bool) {
    let reps = if quick { 3 } else { 9 };
    let seconds = if quick { 0.25 } else { 1.0 };
    println!("0. target: the plank at the game tier, CPU ns per output sample (48 kHz, {seconds} s takes, settling included)");
    let base = baseline_ns(reps);
    println!("{:<44} {:>12} {:>12}", "case", "ns/sample", "÷ baseline");
    println!(
        "{:<44} {base:>12.1} {:>12.2}",
        "baseline: plain Verlet loop, 24-mass chain", 1.0
    );
    let plank = mass_spring::Settings::default();
    let mut held = plank.clone();
    held.joint.static_n = 1e5;
    let mut two_rows = plank.clone();
    two_rows.rows = 2;
    let mut snap = plank.clone();
    snap.strain_limit = 0.004;
    snap.weak_strength = 0.175;
    for (name, m) in [
        ("plank 24 × 1, creaking (the default)", &plank),
        ("plank 24 × 1, joints held", &held),
        ("plank 24 × 2, creaking (bridge_creak)", &two_rows),
        ("plank 24 × 1, breaking (bridge_snap)", &snap),
    ] {
        let ns = cpu_ns(m, Quality::Game, seconds, reps);
        println!("{name:<44} {ns:>12.1} {:>12.2}", ns / base);
    }
    println!("target ≤ 400 ns/sample at the game tier (issue 14)");
    println!();
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    target(quick);
    let seconds = if quick { 0.25 } else { 1.0 };
    // The machine is shared: every time is the fastest of `reps` runs.
    let reps = if quick { 15 } else { 40 };
    let render_reps = if quick { 3 } else { 7 };
    let sizes: &[usize] = if quick {
        &[1, 8, 32, 128]
    } else {
        &[1, 8, 32, 128, 256]
    };

    println!("1. Chain of N masses in its lowest mode (f1 = {F1} Hz, 48 kHz, {seconds} s) vs the analytic solution");
    println!(
        "{:<24} {:>5} {:>10} {:>12} {:>12} {:>16}",
        "integrator", "N", "sub-steps", "error dB", "ns/sample", "ω_max est/exact"
    );
    for &n in sizes {
        for (pi, (name, integrator)) in PLANS.iter().enumerate() {
            let stepping = plan_stepping(pi, n);
            match chain_case(n, *integrator, stepping, seconds, reps) {
                Ok((db, ns, k, est)) => {
                    // Exact highest mode of the fixed–fixed chain.
                    let (spec, _) = chain(n);
                    let wk = (spec.springs[0].k / spec.masses[0]).sqrt();
                    let exact =
                        2.0 * wk * (std::f64::consts::PI * n as f64 / (2.0 * (n + 1) as f64)).sin();
                    println!(
                        "{name:<24} {n:>5} {k:>10} {db:>12.1} {ns:>12.1} {:>16.3}",
                        est / exact
                    );
                }
                Err(m) => println!("{name:<24} {n:>5} refused: {m}"),
            }
        }
    }

    println!();
    println!(
        "2. Plank patch (24 masses, 90 Hz, walker; joints held) per tier vs the reference tier"
    );
    println!("{:<10} {:>12} {:>12}", "tier", "error dB", "ns/sample");
    let mut plank = mass_spring::Settings::default();
    plank.joint.static_n = 1e5;
    let runs: Vec<_> = TIERS
        .iter()
        .map(|&q| render(&plank, q, seconds, render_reps))
        .collect();
    let reference = &runs[2].0;
    let pr: f64 = reference.iter().map(|v| f64::from(*v).powi(2)).sum();
    for (q, (x, ns)) in TIERS.iter().zip(&runs) {
        let pe: f64 = x
            .iter()
            .zip(reference)
            .map(|(a, b)| f64::from(a - b).powi(2))
            .sum();
        let db = if pe == 0.0 {
            f64::NEG_INFINITY
        } else {
            10.0 * (pe / pr).log10()
        };
        println!("{:<10} {db:>12.1} {ns:>12.1}", format!("{q:?}"));
    }
    let creak = mass_spring::Settings::default();
    for q in TIERS {
        let (_, ns) = render(&creak, q, seconds, render_reps);
        println!(
            "{:<10} {:>12} {ns:>12.1}   (creaking: stick–slip joints on)",
            format!("{q:?}"),
            ""
        );
    }

    println!();
    println!("3. String tuning at 48 kHz (cents; measured pitch of a 1.6 s tone)");
    let notes = [40.0, 110.0, 220.0, 440.0, 880.0, 1760.0, 3520.0];
    print!("{:<26}", "note Hz");
    for f in notes {
        print!("{f:>9}");
    }
    println!("{:>11}", "ns/sample");
    print!("{:<26}", "one loop sample forgotten");
    for f in notes {
        let p = RATE / f;
        print!("{:>9.2}", 1200.0 * (p / (p + 1.0)).log2());
    }
    println!();
    for q in TIERS {
        print!("{:<26}", format!("{q:?}"));
        let mut ns_sum = 0.0;
        for f in notes {
            let s = string::Settings {
                freq_hz: f,
                decay_s: 20.0,
                brightness: 0.9,
                ..string::Settings::default()
            };
            let (x, ns) = render(&s, q, 1.6, render_reps);
            ns_sum += ns;
            print!(
                "{:>9.3}",
                1200.0 * (measure_pitch_hz(&x, RATE, f) / f).log2()
            );
        }
        println!("{:>11.1}", ns_sum / notes.len() as f64);
    }
}
