//! The mass–spring measurements, shared by `bench_mass_spring` and `report`: a chain of
//! masses in its lowest mode against the analytic solution per integrator, and model
//! renders per tier. Times are the fastest of several runs (the machine is shared).

use std::time::Instant;

use animaudio::synth::mass_spring::{
    Integrator, Network, NetworkSpec, SpringSpec, Stepping, SAFE_OMEGA_DT,
};
use animaudio::synth::{Model, SynthContext, SynthRng};
use animaudio::Quality;
use rand::SeedableRng;

pub const RATE: f64 = 48_000.0;
pub const F1: f64 = 200.0;
/// Output samples per timed segment.
pub const TIMED_FRAMES: usize = 960;
/// The tiers, cheapest first.
pub const TIERS: [Quality; 3] = [Quality::Draft, Quality::Game, Quality::Reference];

/// A chain of `n` masses between fixed ends whose lowest mode is [`F1`], and that
/// mode's angular frequency.
pub fn chain(n: usize) -> (NetworkSpec, f64) {
    let m = 0.01;
    let w1 = 2.0 * std::f64::consts::PI * F1;
    let s1 = (std::f64::consts::PI / (2.0 * (n + 1) as f64)).sin();
    let k = m * (w1 / (2.0 * s1)).powi(2);
    let spring = |a, b| SpringSpec {
        a,
        b,
        k,
        c: 0.0,
        length_m: 1.0,
        strain_limit: f64::INFINITY,
        friction: None,
    };
    let mut springs = vec![spring(0, None), spring(n - 1, None)];
    springs.extend((1..n).map(|x| spring(x - 1, Some(x))));
    (
        NetworkSpec {
            masses: vec![m; n],
            springs,
            ..NetworkSpec::default()
        },
        w1,
    )
}

/// The chain of `n` started in its lowest mode shape against `φ_i·cos(ω1·t)`: (error
/// dB, ns per output sample, sub-steps, estimated ω_max), or the refusal.
pub fn chain_case(
    n: usize,
    integrator: Integrator,
    stepping: Stepping,
    seconds: f64,
    reps: usize,
) -> Result<(f64, f64, u32, f64), String> {
    let (spec, w1) = chain(n);
    let shape: Vec<f64> = (0..n)
        .map(|i| (std::f64::consts::PI * (i + 1) as f64 / (n + 1) as f64).sin())
        .collect();
    let frames = (seconds * RATE) as usize;
    let mut trace = vec![0.0; frames * n];
    let mut net = Network::new(&spec, integrator, 1.0 / RATE, stepping).map_err(|p| p.message)?;
    let substeps = net.substeps();
    let omega_max = net.omega_max();
    for (i, &s) in shape.iter().enumerate() {
        net.set_state(i, s, 0.0);
    }
    for f in 0..frames {
        net.step();
        trace[f * n..(f + 1) * n].copy_from_slice(net.positions());
    }
    // Timing: the fastest of `reps` short segments from the same start (short, so
    // that one of them runs without being preempted on this shared machine).
    let mut ns = f64::INFINITY;
    for _ in 0..reps {
        let mut net =
            Network::new(&spec, integrator, 1.0 / RATE, stepping).map_err(|p| p.message)?;
        for (i, &s) in shape.iter().enumerate() {
            net.set_state(i, s, 0.0);
        }
        let t0 = Instant::now();
        for _ in 0..TIMED_FRAMES {
            net.step();
        }
        std::hint::black_box(net.positions());
        ns = ns.min(t0.elapsed().as_nanos() as f64 / TIMED_FRAMES as f64);
    }
    let (mut err, mut sig) = (0.0, 0.0);
    for f in 0..frames {
        let c = (w1 * (f + 1) as f64 / RATE).cos();
        for i in 0..n {
            let exact = shape[i] * c;
            err += (trace[f * n + i] - exact).powi(2);
            sig += exact * exact;
        }
    }
    Ok((10.0 * (err / sig).log10(), ns, substeps, omega_max))
}

/// The first take and the fastest of `reps` renders, in ns per output sample.
pub fn render<M: Model>(m: &M, q: Quality, seconds: f64, reps: usize) -> (Vec<f32>, f64) {
    let ctx = SynthContext {
        sample_rate: RATE,
        quality: q,
        seconds,
    };
    let mut best = f64::INFINITY;
    let mut out = Vec::new();
    for _ in 0..reps {
        let mut rng = SynthRng::seed_from_u64(1);
        let t0 = Instant::now();
        let mut takes = m.render(&ctx, &mut rng).expect("renders");
        best = best.min(t0.elapsed().as_nanos() as f64 / ctx.frames() as f64);
        out = takes.remove(0).clip.channels.remove(0);
    }
    (out, best)
}

/// The integrator plans compared on the chain, by name.
pub const PLANS: [(&str, Integrator); 5] = [
    ("explicit Euler", Integrator::ExplicitEuler),
    ("symplectic Euler", Integrator::SymplecticEuler),
    ("velocity Verlet", Integrator::Verlet),
    ("trapezoidal", Integrator::Trapezoidal),
    ("trapezoidal, ωh ≤ 0.5", Integrator::Trapezoidal),
];

/// The stepping of plan `pi` (an index into [`PLANS`]) on a chain of `n` masses.
pub fn plan_stepping(pi: usize, n: usize) -> Stepping {
    let safe = Stepping::Auto {
        omega_dt: SAFE_OMEGA_DT,
        min: 1,
    };
    // Explicit Euler is refused by the checked paths; run it at the sub-steps
    // symplectic Euler would use.
    match pi {
        0 => {
            let (spec, _) = chain(n);
            let k = Network::new(&spec, Integrator::SymplecticEuler, 1.0 / RATE, safe)
                .map_or(1, |net| net.substeps());
            Stepping::Unchecked(k)
        }
        4 => Stepping::Auto {
            omega_dt: 0.5,
            min: 4,
        },
        _ => safe,
    }
}
