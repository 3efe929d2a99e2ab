//! Speed and accuracy of the resonator bank and the modal model.
//!
//! Prints, as medians of several runs:
//! 1. mode-updates per second of a freely ringing bank at 8, 64 and 1024 modes for each
//!    kernel family this CPU runs (scalar reference, AVX2, AVX-512F) and precision, and
//!    the cost of one-sample `step` calls;
//! 2. a body declaring 1024 modes of which only 16 are audible (the rest at or above
//!    Nyquist or excited below the threshold) against a body of just those 16;
//! 3. the denormal-tail check: the cost of the last block of 20 s after an impulse
//!    against the first block;
//! 4. the error of one damped mode against the analytic `e^{−t/τ}·sin(ωt)` per
//!    precision, and each modal-model tier against the reference tier, with ns/sample.
//!
//! Times are CPU time of the benchmark's thread (the machine is shared, and wall
//! time counts what the scheduler gives to others); still, compare figures within
//! one run only. Section 1a prints the issue's target (64 f32 modes on the default
//! kernel, ≥ 8 × 10⁹ mode-updates/s) beside a plain-loop baseline from the same run.
//!
//! ```text
//! cargo run --release -p animaudio-tools --bin bench_modal [-- --quick]
//! ```

use std::hint::black_box;
use std::time::Instant;

use animaudio::synth::resonator::{ModeSpec, Precision, ResonatorBank};

const RATE: f64 = 48_000.0;
/// Frames per `ring` call.
const BLOCK: usize = 256;
const BACKENDS: [&str; 3] = ["scalar", "avx2", "avx512f"];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `n` modes spread over 60 Hz … 18 kHz with a T60 that f32 holds.
fn spread_modes(n: usize) -> Vec<ModeSpec> {
    (0..n)
        .map(|i| ModeSpec {
            freq_hz: 60.0 * (300f64).powf(i as f64 / n.max(2) as f64),
            t60_s: 1.0,
            gain: 1.0 / n as f64,
        })
        .collect()
}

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

/// Median CPU seconds to ring `bank` (struck) for `frames` frames, as runs of at most
/// one second from a fresh clone each (so the modes stay above the threshold).
fn time_ring(bank: &ResonatorBank, frames: usize, reps: usize) -> f64 {
    let mut out = vec![0.0f32; BLOCK];
    let per_clone = (RATE as usize / BLOCK) * BLOCK;
    median(
        (0..reps)
            .map(|_| {
                let mut t = 0.0;
                let mut left = frames;
                while left > 0 {
                    let n = left.min(per_clone);
                    let mut b = bank.clone();
                    let t0 = thread_cpu();
                    for _ in 0..n / BLOCK {
                        out.fill(0.0);
                        b.ring(&mut out);
                        black_box(&out);
                    }
                    t += thread_cpu() - t0;
                    assert_eq!(b.active(), bank.active(), "a mode fell silent while timed");
                    left -= n;
                }
                t
            })
            .collect(),
    )
}

fn struck(backend: &str, precision: Precision, modes: &[ModeSpec]) -> Option<ResonatorBank> {
    let mut b = ResonatorBank::with_backend(RATE, precision, backend)?;
    b.set_modes(modes);
    b.strike(1.0);
    Some(b)
}

fn throughput(quick: bool) {
    println!("1. free-ringing bank: mode-updates per second (T60 1 s, blocks of {BLOCK})");
    println!(
        "   {:<8} {:<4} {:>14} {:>14} {:>14}",
        "kernel", "prec", "8 modes", "64 modes", "1024 modes"
    );
    let reps = if quick { 3 } else { 7 };
    for backend in BACKENDS {
        for (precision, name) in [(Precision::F32, "f32"), (Precision::F64, "f64")] {
            let mut row = format!("   {backend:<8} {name:<4}");
            for n in [8usize, 64, 1024] {
                let modes = spread_modes(n);
                let Some(bank) = struck(backend, precision, &modes) else {
                    row = String::new();
                    break;
                };
                assert_eq!(bank.active(), n);
                let updates = if quick { 4e6 } else { 4e7 };
                let frames = ((updates / n as f64) as usize).div_ceil(BLOCK) * BLOCK;
                let t = time_ring(&bank, frames, reps);
                row += &format!(" {:>14}", format!("{:.2e}", (n * frames) as f64 / t));
            }
            if !row.is_empty() {
                println!("{row}");
            }
        }
    }
}

/// The baseline: the same recurrence as a plain loop over 16-lane f32 arrays (what
/// the compiler makes of it: AVX-512 on this machine), ringing `modes` from the
/// bank's strike state, summing each sample's lanes in order. Median mode-updates
/// per CPU second, measured like [`time_ring`].
fn plain_loop(modes: &[ModeSpec], frames: usize, reps: usize) -> f64 {
    const L: usize = 16;
    let groups = modes.len().div_ceil(L);
    let mut pr = vec![[0.0f32; L]; groups];
    let mut pi = vec![[0.0f32; L]; groups];
    let mut re0 = vec![[0.0f32; L]; groups];
    for (i, m) in modes.iter().enumerate() {
        let theta = std::f64::consts::TAU * m.freq_hz / RATE;
        let r = 10f64.powf(-3.0 / (m.t60_s * RATE));
        pr[i / L][i % L] = (r * theta.cos()) as f32;
        pi[i / L][i % L] = (r * theta.sin()) as f32;
        re0[i / L][i % L] = m.gain as f32;
    }
    let mut out = vec![0.0f32; BLOCK];
    let per_clone = (RATE as usize / BLOCK) * BLOCK;
    let t = median(
        (0..reps)
            .map(|_| {
                let mut t = 0.0;
                let mut left = frames;
                while left > 0 {
                    let n = left.min(per_clone);
                    let mut re = re0.clone();
                    let mut im = vec![[0.0f32; L]; groups];
                    let t0 = thread_cpu();
                    for _ in 0..n / BLOCK {
                        for o in out.iter_mut() {
                            let mut acc = [0.0f32; L];
                            for (((pr, pi), re), im) in
                                pr.iter().zip(&pi).zip(re.iter_mut()).zip(im.iter_mut())
                            {
                                for l in 0..L {
                                    let r = pr[l] * re[l] - pi[l] * im[l];
                                    im[l] = pr[l] * im[l] + pi[l] * re[l];
                                    re[l] = r;
                                    acc[l] += im[l];
                                }
                            }
                            *o = acc.iter().sum();
                        }
                        black_box(&out);
                    }
                    t += thread_cpu() - t0;
                    left -= n;
                }
                t
            })
            .collect(),
    );
    (modes.len() * frames) as f64 / t
}

/// The issue's figure: 64 f32 modes on the default kernel against the target and
/// against the plain loop, in one run.
fn target(quick: bool) {
    println!();
    println!("1a. target: 64 f32 modes, default kernel, mode-updates per CPU second");
    let reps = if quick { 5 } else { 15 };
    let modes = spread_modes(64);
    let bank = struck(
        ResonatorBank::new(RATE, Precision::F32).backend(),
        Precision::F32,
        &modes,
    )
    .expect("the default kernel");
    let frames = if quick { 96_000 } else { 480_000 };
    let kernel = (64 * frames) as f64 / time_ring(&bank, frames, reps);
    let plain = plain_loop(&modes, frames, reps);
    println!("   {:<34} {:>12} {:>14}", "", "updates/s", "÷ plain loop");
    println!(
        "   {:<34} {:>12} {:>14.2}",
        format!("bank ({})", bank.backend()),
        format!("{kernel:.2e}"),
        kernel / plain
    );
    println!(
        "   {:<34} {:>12} {:>14.2}",
        "plain 16-lane loop (baseline)",
        format!("{plain:.2e}"),
        1.0
    );
    println!(
        "   target ≥ 8.00e9 (issue 14); the bank {}",
        if kernel >= 8e9 {
            "meets it"
        } else {
            "does NOT meet it"
        }
    );
}

/// Per-sample calls, as models with feedback use the bank (`step`).
fn stepping(quick: bool) {
    println!();
    println!("1b. step(): one sample per call (models with per-sample feedback)");
    println!(
        "   {:<8} {:>16} {:>16}",
        "modes", "ringing ns/call", "driven ns/call"
    );
    let reps = if quick { 3 } else { 7 };
    let frames = if quick { 48_000 } else { 240_000 };
    for n in [4usize, 16, 64] {
        for backend in BACKENDS {
            let Some(bank) = struck(backend, Precision::F32, &spread_modes(n)) else {
                continue;
            };
            let time = |drive: f64| {
                median(
                    (0..reps)
                        .map(|_| {
                            let mut b = bank.clone();
                            let t0 = Instant::now();
                            let mut y = 0.0;
                            for i in 0..frames {
                                y += b.step(if i % 2 == 0 { drive } else { -drive });
                            }
                            black_box(y);
                            t0.elapsed().as_secs_f64() * 1e9 / frames as f64
                        })
                        .collect(),
                )
            };
            println!(
                "   {:<14} {:>16.1} {:>16.1}",
                format!("{n} {backend}"),
                time(0.0),
                time(1e-3)
            );
        }
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    println!(
        "bench_modal{} at {RATE} Hz; default kernel: {}",
        if quick { " (--quick)" } else { "" },
        ResonatorBank::new(RATE, Precision::F32).backend()
    );
    throughput(quick);
    target(quick);
    stepping(quick);
    sparse(quick);
    denormal_tail(quick);
    single_mode(quick);
    patches(quick);
}

/// Median ns per frame of ringing `bank` over `frames`.
fn ns_per_frame(bank: &ResonatorBank, frames: usize, reps: usize) -> f64 {
    time_ring(bank, frames, reps) * 1e9 / frames as f64
}

fn sparse(quick: bool) {
    println!();
    println!("2. a body declaring 1024 modes with 16 audible, against a body of those 16 (f32, default kernel)");
    let reps = if quick { 3 } else { 9 };
    let frames = if quick { 12_288 } else { 48_128 };
    let audible: Vec<ModeSpec> = spread_modes(16)
        .into_iter()
        .map(|m| ModeSpec {
            freq_hz: m.freq_hz * 0.5,
            ..m
        })
        .collect();
    let small = struck("avx512f", Precision::F32, &audible)
        .or_else(|| struck("avx2", Precision::F32, &audible))
        .unwrap_or_else(|| struck("scalar", Precision::F32, &audible).unwrap());
    let backend = small.backend();
    // 1008 more modes at or above Nyquist.
    let mut above = audible.clone();
    above.extend((0..1008).map(|i| ModeSpec {
        freq_hz: 24_000.0 + 50.0 * i as f64,
        t60_s: 1.0,
        gain: 1.0,
    }));
    // 1008 more modes the strike excites below the threshold (−140 dB).
    let mut faint = audible.clone();
    faint.extend((0..1008).map(|i| ModeSpec {
        freq_hz: 100.0 + 20.0 * i as f64,
        t60_s: 1.0,
        gain: 1e-7,
    }));
    let t_small = ns_per_frame(&small, frames, reps);
    println!(
        "   {:<44} {:>9} {:>7} {:>12} {:>8}",
        "body", "declared", "active", "ns/frame", "× 16"
    );
    println!(
        "   {:<44} {:>9} {:>7} {:>12.1} {:>8.2}",
        "16 audible modes",
        16,
        small.active(),
        t_small,
        1.0
    );
    for (name, specs) in [
        ("+1008 at or above Nyquist", &above),
        ("+1008 excited below the threshold", &faint),
    ] {
        let b = struck(backend, Precision::F32, specs).unwrap();
        let t = ns_per_frame(&b, frames, reps);
        println!(
            "   {name:<44} {:>9} {:>7} {t:>12.1} {:>8.2}",
            b.declared(),
            b.active(),
            t / t_small
        );
    }
}

fn denormal_tail(quick: bool) {
    println!();
    println!("3. denormal tail: 64 modes struck, then 20 s of ringing in blocks of {BLOCK}");
    let reps = if quick { 3 } else { 7 };
    let modes: Vec<ModeSpec> = (0..64)
        .map(|i| ModeSpec {
            freq_hz: 50.0 + 300.0 * i as f64,
            t60_s: 0.5 + 0.05 * i as f64,
            gain: 0.1,
        })
        .collect();
    let blocks = (20.0 * RATE) as usize / BLOCK;
    let mut first = Vec::new();
    let mut last = Vec::new();
    let mut out = vec![0.0f32; BLOCK];
    for _ in 0..reps {
        let mut b = ResonatorBank::new(RATE, Precision::F32);
        b.set_modes(&modes);
        b.strike(1.0);
        for k in 0..blocks {
            out.fill(0.0);
            let t0 = Instant::now();
            b.ring(&mut out);
            let t = t0.elapsed().as_secs_f64();
            black_box(&out);
            if k == 0 {
                first.push(t);
            } else if k + 1 == blocks {
                last.push(t);
                assert!(b.is_silent());
            }
        }
    }
    let (f, l) = (median(first) * 1e9, median(last) * 1e9);
    println!(
        "   first block {f:.0} ns, last block {l:.0} ns: ratio {:.3} (limit 1.5)",
        l / f
    );
}

/// RMS error of `y` against `reference`, in dB re the reference's RMS.
fn error_db(y: &[f32], reference: &[f64]) -> f64 {
    let (mut e, mut r) = (0.0, 0.0);
    for (a, b) in y.iter().zip(reference) {
        e += (f64::from(*a) - b).powi(2);
        r += b * b;
    }
    if e == 0.0 {
        return f64::NEG_INFINITY;
    }
    10.0 * (e / r).log10()
}

fn single_mode(quick: bool) {
    use animaudio::synth::modal::Tier;
    use animaudio::Quality;
    println!();
    println!("4a. one damped mode against e^(-t/τ)·sin(ωt), 2 s (error in dB re the signal)");
    println!(
        "   {:<10} {:<24} {:>12} {:>12} {:>10}",
        "tier", "mode", "runs in", "error dB", "ns/sample"
    );
    let reps = if quick { 3 } else { 7 };
    let frames = 2 * RATE as usize;
    for (f, t60) in [(440.0, 2.0), (3000.0, 0.3), (30.0, 60.0)] {
        let sigma = 1000f64.ln() / t60;
        let w = std::f64::consts::TAU * f;
        let exact: Vec<f64> = (1..=frames)
            .map(|n| {
                let t = n as f64 / RATE;
                0.5 * (-sigma * t).exp() * (w * t).sin()
            })
            .collect();
        for q in [Quality::Draft, Quality::Game, Quality::Reference] {
            let mut b = ResonatorBank::new(RATE, Tier::of(q).precision);
            b.set_modes(&[ModeSpec {
                freq_hz: f,
                t60_s: t60,
                gain: 1.0,
            }]);
            b.strike(0.5);
            let runs = if b.active_f64() == 1 { "f64" } else { "f32" };
            let mut y = vec![0.0f32; frames];
            let mut times = Vec::new();
            for _ in 0..reps {
                let mut c = b.clone();
                y.fill(0.0);
                let t0 = Instant::now();
                for block in y.chunks_mut(BLOCK) {
                    c.ring(block);
                }
                times.push(t0.elapsed().as_secs_f64());
            }
            let t = median(times) * 1e9 / frames as f64;
            println!(
                "   {:<10} {:<24} {runs:>12} {:>12.1} {t:>10.2}",
                format!("{q:?}"),
                format!("{f} Hz, T60 {t60} s"),
                error_db(&y, &exact)
            );
        }
    }
}

fn patches(quick: bool) {
    use animaudio::synth::{Patch, SynthOptions};
    use animaudio::Quality;
    println!();
    println!("4b. the modal patches per tier against the reference tier (variation 1)");
    println!(
        "   {:<14} {:<10} {:>10} {:>12}",
        "patch", "tier", "error dB", "ns/sample"
    );
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/synth");
    let reps = if quick { 1 } else { 5 };
    for name in [
        "step_wood",
        "step_metal",
        "debris",
        "glass_shard",
        "glass_break",
    ] {
        let Ok(patch) = Patch::load(root.join(format!("{name}.toml"))) else {
            println!("   {name:<14} (missing)");
            continue;
        };
        let run = |q| {
            let opts = SynthOptions {
                variations: Some(1),
                quality: Some(q),
                ..SynthOptions::default()
            };
            let mut times = Vec::new();
            let mut clip = None;
            for _ in 0..reps {
                let t0 = Instant::now();
                let r = patch.render(&opts).expect("renders");
                times.push(t0.elapsed().as_secs_f64());
                clip = Some(r.into_iter().next().unwrap().clip);
            }
            (clip.unwrap(), median(times))
        };
        let (reference, t_ref) = run(Quality::Reference);
        let r64: Vec<f64> = reference.channels[0]
            .iter()
            .map(|&v| f64::from(v))
            .collect();
        let frames = patch.file.seconds * f64::from(patch.file.sample_rate);
        for (q, (clip, t)) in [
            (Quality::Draft, run(Quality::Draft)),
            (Quality::Game, run(Quality::Game)),
            (Quality::Reference, (reference.clone(), t_ref)),
        ] {
            println!(
                "   {name:<14} {:<10} {:>10.1} {:>12.1}",
                format!("{q:?}"),
                error_db(&clip.channels[0], &r64),
                t * 1e9 / frames
            );
        }
    }
}
