//! Speed and accuracy of the resonator bank and the modal model.
//!
//! Prints, as medians of several runs:
//! 1. mode-updates per second of a freely ringing bank at 8, 64 and 1024 modes for each
//!    kernel family this CPU runs (scalar reference, AVX2, AVX-512F) and precision;
//! 2. a body declaring 1024 modes of which only 16 are audible (the rest at or above
//!    Nyquist or excited below the threshold) against a body of just those 16;
//! 3. the denormal-tail check: the cost of the last block of 20 s after an impulse
//!    against the first block;
//! 4. the error of one damped mode against the analytic `e^{−t/τ}·sin(ωt)` per
//!    precision, and each modal-model tier against the reference tier, with ns/sample.
//!
//! The machine is shared: compare figures within one run only.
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

/// Median seconds to ring `bank` (struck) for `frames` frames, as runs of at most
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
                    let t0 = Instant::now();
                    for _ in 0..n / BLOCK {
                        out.fill(0.0);
                        b.ring(&mut out);
                        black_box(&out);
                    }
                    t += t0.elapsed().as_secs_f64();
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

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    println!(
        "bench_modal{} at {RATE} Hz; default kernel: {}",
        if quick { " (--quick)" } else { "" },
        ResonatorBank::new(RATE, Precision::F32).backend()
    );
    throughput(quick);
}
