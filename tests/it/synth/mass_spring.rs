//! Mass–spring networks: stability at the edge of each integrator's bound, accuracy
//! against the analytic spring, energy conservation, breaking, and the model's refusals.

use crate::alloc_guard::allocations;
use crate::util::{peak, rms};

use animaudio::synth::mass_spring::{
    Grid, Integrator, Network, NetworkSpec, Settings, SpringSpec, Stepping,
};
use animaudio::synth::{Model, SynthRng};
use animaudio::Quality;
use rand::{RngExt, SeedableRng};

use super::{ctx, RATE};

const DT: f64 = 1.0 / RATE;

fn spring(a: usize, b: Option<usize>, k: f64) -> SpringSpec {
    SpringSpec {
        a,
        b,
        k,
        c: 0.0,
        length_m: 1.0,
        strain_limit: f64::INFINITY,
        friction: None,
    }
}

/// One 1 kg mass on a ground spring with natural frequency ω.
fn oscillator(omega: f64) -> NetworkSpec {
    NetworkSpec {
        masses: vec![1.0],
        springs: vec![spring(0, None, omega * omega)],
        ..NetworkSpec::default()
    }
}

#[test]
fn stability_edges_bounded_or_refused() {
    let mut failures = Vec::new();
    for integrator in Integrator::ALL {
        for wdt in [1.9, 1.99, 2.0, 2.01] {
            for stepping in [
                Stepping::Fixed(1),
                Stepping::Auto {
                    omega_dt: 1.8,
                    min: 1,
                },
            ] {
                let spec = oscillator(wdt / DT);
                let outcome = match Network::new(&spec, integrator, DT, stepping) {
                    Err(p) => {
                        assert_eq!(p.field, "substepping");
                        assert!(!p.message.is_empty());
                        "refused".to_owned()
                    }
                    Ok(mut net) => {
                        net.set_state(0, 1.0, 0.0);
                        let mut peak: f64 = 0.0;
                        for _ in 0..20_000 {
                            net.step();
                            let u = net.positions()[0];
                            assert!(u.is_finite());
                            peak = peak.max(u.abs());
                        }
                        // Symplectic Euler / Verlet at ω·h < 2: the invariant ellipse
                        // has semi-axis 1/√(1 − (ωh/2)²).
                        let wh = wdt / f64::from(net.substeps());
                        let allowed = match integrator {
                            Integrator::Trapezoidal => 1.0 + 1e-9,
                            _ => 1.001 / (1.0 - (wh / 2.0).powi(2)).sqrt(),
                        };
                        if peak > allowed || net.diverged() {
                            failures
                                .push(format!("{integrator:?} {wdt} {stepping:?}: peak {peak}"));
                        }
                        format!("ran, {} sub-step(s), peak {peak:.3}", net.substeps())
                    }
                };
                println!(
                    "{:<18} ω·dt {wdt:<5} {:<40} {outcome}",
                    integrator.name(),
                    format!("{stepping:?}")
                );
                // What must be refused: explicit Euler always; the others' fixed steps at ≥ 2.
                let must_refuse = integrator == Integrator::ExplicitEuler
                    || (matches!(stepping, Stepping::Fixed(_))
                        && wdt >= 2.0
                        && integrator != Integrator::Trapezoidal);
                assert_eq!(
                    outcome == "refused",
                    must_refuse,
                    "{integrator:?} {wdt} {stepping:?}"
                );
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn unchecked_explicit_euler_never_emits_nan() {
    let mut net = Network::new(
        &oscillator(2.01 / DT),
        Integrator::ExplicitEuler,
        DT,
        Stepping::Unchecked(1),
    )
    .unwrap();
    net.set_state(0, 1.0, 0.0);
    for _ in 0..100_000 {
        net.step();
        assert!(net.positions()[0].is_finite() && net.velocities()[0].is_finite());
    }
    assert!(
        net.diverged(),
        "explicit Euler at ω·dt = 2.01 must grow until the guard stops it"
    );
}

/// Amplitude (dB) and phase (degrees) error of u(t) against cos(ωt) over its last
/// 11 cycles (25 ms at 440 Hz, a whole number of samples), after `seconds`.
fn spring_error(
    integrator: Integrator,
    stepping: Stepping,
    omega: f64,
    seconds: f64,
) -> (f64, f64) {
    let mut net = Network::new(&oscillator(omega), integrator, DT, stepping).unwrap();
    net.set_state(0, 1.0, 0.0);
    let n = (seconds * RATE) as usize;
    let tail = 1200;
    let (mut c, mut s) = (0.0, 0.0);
    for i in 1..=n {
        net.step();
        if i > n - tail {
            let t = i as f64 * DT;
            c += net.positions()[0] * (omega * t).cos();
            s += net.positions()[0] * (omega * t).sin();
        }
    }
    let (c, s) = (2.0 * c / tail as f64, 2.0 * s / tail as f64);
    let amp_db = 20.0 * (c.hypot(s)).log10();
    let phase_deg = s.atan2(c).to_degrees();
    (amp_db, phase_deg)
}

#[test]
fn single_spring_against_analytic() {
    let omega = 2.0 * std::f64::consts::PI * 440.0;
    let cases = [
        (Integrator::ExplicitEuler, Stepping::Unchecked(8), 0.1),
        (Integrator::SymplecticEuler, Stepping::Fixed(1), 1.0),
        (Integrator::Verlet, Stepping::Fixed(1), 1.0),
        (Integrator::Trapezoidal, Stepping::Fixed(1), 1.0),
        (Integrator::Trapezoidal, Stepping::Fixed(4), 1.0),
    ];
    let mut errs = Vec::new();
    for (integrator, stepping, secs) in cases {
        let (a, p) = spring_error(integrator, stepping, omega, secs);
        println!(
            "{:<18} {stepping:?} after {secs} s: amplitude {a:+.4} dB, phase {p:+.2}°",
            integrator.name()
        );
        errs.push((integrator, a, p));
    }
    // Verlet and trapezoidal keep the amplitude; their phase drifts by (ωh)²/24 and
    // (ωh)²/12 of a cycle per cycle; explicit Euler grows.
    let ee = errs[0].1;
    assert!(
        ee > 0.5,
        "explicit Euler should gain amplitude, got {ee} dB"
    );
    for &(i, a, p) in &errs[2..] {
        assert!(a.abs() < 0.01 && p.abs() < 50.0, "{i:?}: {a} dB {p}°");
    }
    // Symplectic Euler's position amplitude is off by about ωh/2 at some phases.
    assert!(
        errs[1].1.abs() < 0.3,
        "symplectic Euler amplitude {} dB",
        errs[1].1
    );
    // Four trapezoidal sub-steps cut its phase drift sixteen-fold.
    assert!(errs[4].2.abs() < errs[3].2.abs() / 10.0);
}

/// An undamped 8 × 3 grid with both ends on ground springs, randomly displaced.
fn grid(k: f64) -> NetworkSpec {
    let (nx, ny) = (8, 3);
    let idx = |x: usize, y: usize| x * ny + y;
    let mut springs = Vec::new();
    for y in 0..ny {
        springs.push(spring(idx(0, y), None, k));
        springs.push(spring(idx(nx - 1, y), None, k));
        for x in 1..nx {
            springs.push(spring(idx(x - 1, y), Some(idx(x, y)), k));
        }
    }
    for x in 0..nx {
        for y in 1..ny {
            springs.push(spring(idx(x, y - 1), Some(idx(x, y)), k));
        }
    }
    NetworkSpec {
        masses: vec![0.1; nx * ny],
        springs,
        ..NetworkSpec::default()
    }
}

#[test]
fn undamped_energy_is_conserved() {
    let spec = grid(2.0e6);
    for integrator in [
        Integrator::SymplecticEuler,
        Integrator::Verlet,
        Integrator::Trapezoidal,
    ] {
        let mut net = Network::new(
            &spec,
            integrator,
            DT,
            Stepping::Auto {
                omega_dt: 1.8,
                min: 1,
            },
        )
        .unwrap();
        let mut rng = SynthRng::seed_from_u64(3);
        for i in 0..net.len() {
            net.set_state(i, rng.random::<f64>() - 0.5, 0.0);
        }
        let e0 = net.energy();
        let (mut lo, mut hi) = (e0, e0);
        for _ in 0..48_000 {
            net.step();
            let e = net.energy();
            lo = lo.min(e);
            hi = hi.max(e);
        }
        let spread = (hi - lo) / e0;
        println!(
            "{:<18} ω_max·dt ≤ {:.3}: energy within {:.3e} of its start over 1 s",
            integrator.name(),
            net.omega_max() * DT / f64::from(net.substeps()),
            spread
        );
        // Symplectic Euler conserves a modified energy O(ωh) away from the true one,
        // Verlet one O((ωh)²) away; the trapezoidal rule conserves it exactly.
        let wh = net.omega_max() * DT / f64::from(net.substeps());
        let bound = match integrator {
            Integrator::SymplecticEuler => wh,
            Integrator::Verlet => 0.5 * wh * wh,
            _ => 1e-9,
        };
        assert!(spread < bound, "{integrator:?}: energy spread {spread}");
    }
}

#[test]
fn lattice_steps_the_grid_as_the_per_spring_pass_does() {
    // The same damped 8 × 3 grid with and without its grid hint: the lattice sums
    // each mass's forces in another order, so the bits differ, but only by rounding.
    // Over 0.5 s of free ringing (about 20 periods of the lowest mode, 24 000 steps)
    // the two stay within 1e-12 of the motion's size (measured 2.2e-15); a spring
    // misplaced in the arrays (wrong neighbour, wrong sign, a dropped damper) is off
    // by tens of percent within a period.
    let mut spec = grid(2.0e6);
    for (i, s) in spec.springs.iter_mut().enumerate() {
        s.c = 2.0 + (i % 5) as f64;
        s.k *= 1.0 + 0.1 * (i % 3) as f64;
    }
    spec.air_damping = 4.0;
    let on_grid = NetworkSpec {
        grid: Some(Grid { nx: 8, ny: 3 }),
        ..spec.clone()
    };
    for integrator in [Integrator::SymplecticEuler, Integrator::Verlet] {
        let stepping = Stepping::Auto {
            omega_dt: 1.8,
            min: 1,
        };
        let mut a = Network::new(&spec, integrator, DT, stepping).unwrap();
        let mut b = Network::new(&on_grid, integrator, DT, stepping).unwrap();
        let mut rng = SynthRng::seed_from_u64(9);
        for i in 0..a.len() {
            let (u, v) = (
                1e-3 * (rng.random::<f64>() - 0.5),
                rng.random::<f64>() - 0.5,
            );
            a.set_state(i, u, v);
            b.set_state(i, u, v);
        }
        a.set_force(4, -3.0);
        b.set_force(4, -3.0);
        let (mut worst, mut size) = (0.0f64, 0.0f64);
        for _ in 0..24_000 {
            a.step();
            b.step();
            for (x, y) in a.positions().iter().zip(b.positions()) {
                worst = worst.max((x - y).abs());
                size = size.max(x.abs());
            }
        }
        println!(
            "{}: lattice within {:.2e} of the per-spring pass (motion up to {size:.2e} m)",
            integrator.name(),
            worst / size
        );
        assert!(size > 1e-5, "{integrator:?}: the grid should ring");
        assert!(
            worst < 1e-12 * size,
            "{integrator:?}: lattice off by {worst:e} m"
        );
    }
}

#[test]
fn a_grid_that_does_not_hold_the_masses_is_refused() {
    let spec = NetworkSpec {
        grid: Some(Grid { nx: 7, ny: 3 }),
        ..grid(1e6)
    };
    let p = Network::new(&spec, Integrator::Verlet, DT, Stepping::Fixed(1)).unwrap_err();
    assert_eq!(p.field, "grid");
}

/// A chain of `n` masses between ground springs whose spring joining masses 4 and 5
/// has a low strain limit (it breaks when mass 5 is pulled hard), with `snap_noise`
/// as its splinter burst.
fn breaking_chain(n: usize, snap_noise: Vec<f64>) -> NetworkSpec {
    let mut springs = vec![spring(0, None, 1e6), spring(n - 1, None, 1e6)];
    for x in 1..n {
        let mut s = spring(x - 1, Some(x), 1e6);
        s.c = 2.0;
        s.length_m = 0.1;
        s.strain_limit = if x == 5 { 0.01 } else { f64::INFINITY };
        springs.push(s);
    }
    NetworkSpec {
        masses: vec![0.2; n],
        springs,
        air_damping: 1.0,
        snap_noise,
        grid: None,
    }
}

/// A deterministic splinter burst of `len` samples in [−1, 1).
fn splinter_noise(len: usize) -> Vec<f64> {
    (0..len)
        .map(|i| ((i * 7919) % 200) as f64 / 100.0 - 1.0)
        .collect()
}

#[test]
fn overstrained_spring_breaks_with_a_transient() {
    // A chain of 10 masses between ground springs, pulled down harder and harder at
    // its middle; the spring beside the pull has a low strain limit.
    let n = 10;
    let chain = breaking_chain(n, splinter_noise(1200));
    // Each scheme, and the explicit ones also on the lattice (the chain is a 10 × 1
    // grid), where the break cuts a spring out of the arrays.
    let lattice = NetworkSpec {
        grid: Some(Grid { nx: n, ny: 1 }),
        ..chain.clone()
    };
    for (spec, integrator) in [
        (&chain, Integrator::SymplecticEuler),
        (&chain, Integrator::Verlet),
        (&chain, Integrator::Trapezoidal),
        (&lattice, Integrator::SymplecticEuler),
        (&lattice, Integrator::Verlet),
    ] {
        let mut net = Network::new(
            spec,
            integrator,
            DT,
            Stepping::Auto {
                omega_dt: 1.8,
                min: 1,
            },
        )
        .unwrap();
        let mut out = Vec::new();
        let mut prev = vec![0.0; n];
        let mut broke_at = None;
        for i in 0..24_000 {
            net.set_force(5, -(i as f64) * 0.5);
            net.step();
            // Heard as the model hears it, through unequal pick-up weights: with equal
            // ones the burst's equal and opposite forces on the two (equal) ends
            // would cancel in the sum.
            let acc: f64 = net
                .velocities()
                .iter()
                .zip(&mut prev)
                .enumerate()
                .map(|(m, (v, p))| {
                    let a = (v - *p) * RATE;
                    *p = *v;
                    (0.5 + m as f64 / n as f64) * a
                })
                .sum();
            assert!(acc.is_finite());
            out.push(acc.abs());
            if broke_at.is_none() && net.breaks() > 0 {
                broke_at = Some(i);
            }
        }
        let at = broke_at.unwrap_or_else(|| panic!("{integrator:?}: the spring never broke"));
        let before = out[at - 2400..at - 10]
            .iter()
            .fold(0.0f64, |m, &x| m.max(x));
        let after = out[at..at + 96].iter().fold(0.0f64, |m, &x| m.max(x));
        let late: f64 = out[out.len() - 480..].iter().sum::<f64>() / 480.0;
        println!(
            "{:<18} broke at {:.4} s; peak |a| before {before:.1}, in the 2 ms after {after:.1}, still moving {late:.2}",
            integrator.name(),
            at as f64 / RATE
        );
        assert!(
            after > 10.0 * before.max(1e-3),
            "{integrator:?}: no transient at the break"
        );
        assert!(late > 0.0 && net.positions().iter().all(|u| u.is_finite()));
        assert_eq!(net.breaks(), 1, "only the weak spring breaks");
    }
}

#[test]
fn model_refuses_unstable_settings_by_field() {
    let stiff = Settings {
        fundamental_hz: 2000.0,
        masses: 64,
        substepping: false,
        ..Settings::default()
    };
    let p = stiff.check(&ctx(Quality::Game, 0.5));
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].field, "substepping");
    println!("refusal: {}", p[0]);
    // With sub-stepping on the same network renders, finite.
    let ok = Settings {
        substepping: true,
        ..stiff
    };
    assert!(ok.check(&ctx(Quality::Game, 0.5)).is_empty());
    let ee = Settings {
        integrator: Some(Integrator::ExplicitEuler),
        ..Settings::default()
    };
    assert_eq!(ee.check(&ctx(Quality::Game, 0.5))[0].field, "integrator");
}

#[test]
fn plank_renders_finite_and_tiers_agree() {
    // Joints that never slip keep the network linear, so the tiers can be compared
    // sample by sample (stick–slip is chaotic: one sub-step earlier and it diverges).
    let mut s = Settings::default();
    s.joint.static_n = 1e5;
    let mut takes = Vec::new();
    for q in [Quality::Draft, Quality::Game, Quality::Reference] {
        let mut rng = SynthRng::seed_from_u64(1);
        let x = s
            .render(&ctx(q, 0.5), &mut rng)
            .unwrap()
            .remove(0)
            .clip
            .channels
            .remove(0);
        assert!(x.iter().all(|v| v.is_finite()));
        let rms = (x.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
        println!("{q:?}: rms {rms:.3e}");
        assert!(rms > 1e-6, "{q:?}: silent");
        takes.push(x);
    }
    // Same physics: draft and game stay within -30 dB (3 % of the amplitude) of the
    // reference. Measured -48.6 dB at both; -30 leaves room for the integrator
    // changes under way (perf-synth) while a tier that detunes the plank's modes or
    // loses its damping (tens of percent) fails.
    let r = &takes[2];
    let pr: f64 = r.iter().map(|v| f64::from(*v).powi(2)).sum();
    for (q, x) in ["draft", "game"].iter().zip(&takes) {
        let pe: f64 = x.iter().zip(r).map(|(a, b)| f64::from(a - b).powi(2)).sum();
        let db = 10.0 * (pe / pr).log10();
        println!("{q} vs reference: {db:.1} dB");
        assert!(db < -30.0, "{q}: {db:.1} dB from the reference");
    }
}

fn render_model(s: &Settings, q: Quality, seconds: f64) -> Vec<f32> {
    let ctx = ctx(q, seconds);
    let mut rng = SynthRng::seed_from_u64(4);
    s.render(&ctx, &mut rng)
        .unwrap()
        .remove(0)
        .clip
        .channels
        .remove(0)
}

#[test]
fn stick_slip_joints_make_the_creak() {
    use animaudio::synth::mass_spring::Preset;
    for preset in [Preset::Plank, Preset::RopeBridge] {
        let mut creaking = Settings {
            preset,
            rows: 2,
            ..Settings::default()
        };
        // Already on the structure and walking: the steady creak of each footfall.
        creaking.walker.start = 0.3;
        creaking.walker.arrive_s = 0.0;
        if preset == Preset::RopeBridge {
            // Lashings carry only the sideways shift of the weight: they slip at lower
            // forces, and further.
            creaking.joint.static_n = 20.0;
            creaking.joint.kinetic_ratio = 0.2;
        }
        let mut held = creaking.clone();
        held.joint.static_n = 1e5;
        let a = render_model(&creaking, Quality::Game, 0.4);
        let b = render_model(&held, Quality::Game, 0.4);
        assert!(a.iter().chain(&b).all(|v| v.is_finite()));
        let db = 20.0 * (rms(&a) / rms(&b)).log10();
        println!("{preset:?}: slipping joints {db:+.1} dB over held joints");
        assert!(db > 10.0, "{preset:?}: the creak adds only {db:.1} dB");
    }
}

#[test]
fn plank_snaps_audibly_and_rings_on() {
    let s = Settings {
        strain_limit: 0.004,
        weak_strength: 0.16,
        weak_at: 0.5,
        ..Settings::default()
    };
    // The walker starts near the weak spring.
    let mut s = s;
    s.walker.start = 0.3;
    let mut unbreakable = s.clone();
    unbreakable.strain_limit = 10.0;
    let x = render_model(&s, Quality::Game, 0.6);
    let y = render_model(&unbreakable, Quality::Game, 0.6);
    let at = x.iter().position(|v| v.abs() == peak(&x)).unwrap();
    let db = 20.0 * f64::from(peak(&x) / peak(&y)).log10();
    let tail = &x[x.len() - 4800..];
    println!(
        "snap at {:.3} s, {db:+.1} dB over the unbroken plank's peak; tail rms {:.2e}",
        at as f64 / RATE,
        rms(tail)
    );
    assert!(db > 12.0, "the snap is only {db:.1} dB above the creak");
    assert!(
        at > 4800,
        "the snap should come as the walker nears the weak spring"
    );
    assert!(
        tail.iter().all(|v| v.is_finite()) && rms(tail) > 0.0,
        "the pieces keep moving"
    );
}

#[test]
fn stepping_a_network_never_allocates_even_as_joints_slip_and_springs_break() {
    // A chain whose middle spring breaks and whose grounded end joint slips while it
    // is timed: the rare paths (the break's refactor, the splinter burst) included.
    for (integrator, on_grid) in [
        (Integrator::SymplecticEuler, false),
        (Integrator::Verlet, false),
        (Integrator::Trapezoidal, false),
        (Integrator::SymplecticEuler, true),
        (Integrator::Verlet, true),
    ] {
        let n = 8;
        let mut springs = vec![spring(0, None, 4e4), spring(n - 1, None, 4e4)];
        springs.extend((1..n).map(|x| spring(x - 1, Some(x), 4e4)));
        springs[2 + n / 2 - 1].strain_limit = 3e-4;
        springs.push(SpringSpec {
            friction: Some(animaudio::synth::mass_spring::Friction {
                static_n: 1.0,
                kinetic_n: 0.8,
            }),
            ..spring(0, None, 2e4)
        });
        let spec = NetworkSpec {
            masses: vec![0.05; n],
            springs,
            air_damping: 2.0,
            snap_noise: (0..64)
                .map(|i| ((i * 37 % 11) as f64 - 5.0) / 5.0)
                .collect(),
            grid: on_grid.then_some(Grid { nx: n, ny: 1 }),
        };
        let mut net = Network::new(
            &spec,
            integrator,
            DT,
            Stepping::Auto {
                omega_dt: 0.5,
                min: 1,
            },
        )
        .unwrap();
        let load: Vec<f64> = (0..n)
            .map(|i| if i == n / 2 { -40.0 } else { 0.0 })
            .collect();
        let allocated = allocations(|| {
            for _ in 0..4800 {
                net.set_forces(&load);
                net.step();
            }
        });
        assert!(
            net.breaks() > 0 && net.slips() > 0,
            "{integrator:?}: the test should break a spring and slip a joint ({} breaks, {} slips)",
            net.breaks(),
            net.slips()
        );
        assert_eq!(
            allocated, 0,
            "{integrator:?} (lattice: {on_grid}): stepping allocated"
        );
    }
}

/// The splinter burst acts on the broken spring's ends as the burst itself
/// (`amp · (1 − s/len)² · noise[s]` at its sample s), whether the caller sets every
/// mass's force afresh each sample (as the walker does) or holds them, and leaves
/// no force behind when it ends. (It used to act through its sample-to-sample
/// difference when every force was set afresh: that reset took back the last
/// sample's burst force.)
#[test]
fn splinter_burst_acts_as_designed_however_the_forces_are_set() {
    let n = 10;
    let len = 600;
    let noise = splinter_noise(len);
    let chain = breaking_chain(n, noise.clone());
    let lattice = NetworkSpec {
        grid: Some(Grid { nx: n, ny: 1 }),
        ..chain.clone()
    };
    for (spec, integrator) in [
        (&chain, Integrator::Trapezoidal),
        (&chain, Integrator::SymplecticEuler),
        (&lattice, Integrator::Verlet),
    ] {
        for every_sample in [true, false] {
            let mut net = Network::new(spec, integrator, DT, Stepping::Fixed(4)).unwrap();
            let pull = |i: usize| -(i as f64) * 0.5;
            let mut load = vec![0.0; n];
            let mut broke = None;
            // What each end receives beyond the load, per sample of the burst and a
            // little after it.
            let (mut on_a, mut on_b) = (Vec::new(), Vec::new());
            for i in 0..40_000 {
                load[5] = pull(i);
                if every_sample {
                    net.set_forces(&load);
                } else {
                    net.set_force(5, pull(i));
                }
                net.step();
                if let Some(at) = broke {
                    if i - at <= len + 10 {
                        on_a.push(net.forces()[4]);
                        on_b.push(net.forces()[5] - pull(i));
                    }
                } else if net.breaks() > 0 {
                    broke = Some(i);
                }
            }
            let label = format!(
                "{integrator:?}, forces set {}",
                if every_sample {
                    "every sample"
                } else {
                    "once (held)"
                }
            );
            assert!(
                broke.is_some() && on_a.len() == len + 10,
                "{label}: no break ({broke:?}, {} samples)",
                on_a.len()
            );
            // The burst's first sample gives its amplitude (the spring's force at the
            // break, signed by the noise); every later one must follow the design.
            let amp = on_a[0] / noise[0];
            assert!(amp.abs() > 1.0, "{label}: burst amplitude {amp}");
            let designed: Vec<f64> = (0..len + 10)
                .map(|s| {
                    if s < len {
                        let e = 1.0 - s as f64 / len as f64;
                        amp * e * e * noise[s]
                    } else {
                        0.0
                    }
                })
                .collect();
            let energy = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
            let err_a: Vec<f64> = on_a.iter().zip(&designed).map(|(g, d)| g - d).collect();
            let err_b: Vec<f64> = on_b.iter().zip(&designed).map(|(g, d)| g + d).collect();
            let db = |e: &[f64]| 10.0 * (energy(e) / energy(&designed)).log10();
            println!(
                "{label}: burst rms {:.3} N designed, {:.3} / {:.3} N received on the ends; error {:.1} / {:.1} dB",
                (energy(&designed) / len as f64).sqrt(),
                (energy(&on_a) / len as f64).sqrt(),
                (energy(&on_b) / len as f64).sqrt(),
                db(&err_a),
                db(&err_b),
            );
            let worst = err_a
                .iter()
                .chain(&err_b)
                .fold(0.0f64, |m, e| m.max(e.abs()));
            assert!(
                worst < 1e-9 * amp.abs(),
                "{label}: the ends receive {worst:.3e} N off the designed burst (amplitude {amp:.3})"
            );
        }
    }
}
