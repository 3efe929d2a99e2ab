//! The Hunt–Crossley contact measured two-sided: not only "never gains energy" but
//! the rebound the restitution asks for, and the energy a yielding body takes.
//!
//! On a rigid body the rebound is known exactly, whatever the stiffness k and the
//! exponent α: with `F = k·x^α·(1 + μ·ẋ)` the hammer obeys `m·v·dv/dx = −k·x^α·(1 + μ·v)`,
//! so `m·v·dv/(1 + μ·v) = −k·x^α·dx`, and over the whole contact (x from 0 back to 0)
//! the right side integrates to zero. With `a = μ·v₀` and `b = μ·v_out` that leaves
//! `a − ln(1 + a) = −b − ln(1 − b)` (Hunt & Crossley 1975; Marhefka & Orin 1999,
//! eq. 11), and for μ = 3(1 − e)/(2·v₀) the rebound is e·v₀ to first order in 1 − e.

use animaudio::synth::modal::{BodyMode, HuntCrossley, Tier};
use animaudio::Quality;

use super::RATE;

const TIERS: [Quality; 3] = [Quality::Draft, Quality::Game, Quality::Reference];
const HAMMER_KG: f64 = 0.05;

/// The exact rebound speed on a rigid body for restitution `e` at impact `v0`,
/// solving `−b − ln(1 − b) = a − ln(1 + a)` for b ∈ (0, 1) by bisection (the left
/// side rises monotonically from 0 to ∞ there).
fn exact_rebound(e: f64, v0: f64) -> f64 {
    let mu = 1.5 * (1.0 - e) / v0;
    if mu == 0.0 {
        return v0;
    }
    let a = mu * v0;
    let target = a - (1.0 + a).ln();
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let b = 0.5 * (lo + hi);
        if -b - (1.0 - b).ln() < target {
            lo = b;
        } else {
            hi = b;
        }
    }
    0.5 * (lo + hi) / mu
}

#[test]
fn the_rebound_on_a_rigid_body_is_what_the_restitution_asks_for() {
    // The first-order relation itself: the exact rebound is within (1 − e)² of e·v₀
    // (its second-order term, ½·a²·… ≤ (1 − e)² for a = 1.5·(1 − e) ≤ 1.5·0.3).
    for e in [0.95, 0.9, 0.8, 0.7] {
        let r = exact_rebound(e, 1.0);
        assert!((r - e).abs() <= (1.0 - e) * (1.0 - e), "e {e}: exact {r}");
    }
    let mut worst = [0.0f64; 3];
    for k in [1e7, 1e9, 1e11, 1e13] {
        for alpha in [1.0, 1.5, 2.5] {
            for e in [1.0, 0.9, 0.7, 0.4] {
                for v0 in [0.05, 1.0, 20.0] {
                    for (t, q) in TIERS.into_iter().enumerate() {
                        let hc = HuntCrossley {
                            stiffness: k,
                            exponent: alpha,
                            restitution: e,
                            hammer_kg: HAMMER_KG,
                        };
                        let c = hc.collide(v0, RATE, Tier::of(q).contact_steps);
                        let want = exact_rebound(e, v0);
                        let err = (c.rebound_speed - want).abs() / v0;
                        worst[t] = worst[t].max(err);
                        // A thousandth of the impact speed: far below the 30 % that a
                        // damping off by a factor of ten moves the rebound at e 0.7
                        // (μ 1.5 → 0.15 rebounds at 0.97·v₀), and above what the
                        // sub-stepping costs even at draft (printed below).
                        assert!(
                            err < 1e-3,
                            "k {k:e} α {alpha} e {e} v {v0} {q:?}: rebound {} m/s, exact {want}",
                            c.rebound_speed
                        );
                    }
                }
            }
        }
    }
    println!(
        "rigid-body rebound, worst |v_out − exact| / v₀: draft {:.1e}, game {:.1e}, reference {:.1e}",
        worst[0], worst[1], worst[2]
    );
}

#[test]
fn a_yielding_body_takes_the_energy_the_hammer_loses() {
    // A 10 g plate's modes up to 20 kHz under a 50 g hammer, elastic contact: what
    // the hammer loses, the modes carry, less only what their own decay σ dissipates
    // while the collision lasts (a fraction of at most 1 − e^(−2·σ_max·T)).
    let body: Vec<BodyMode> = (1..=7)
        .map(|n| BodyMode {
            omega: std::f64::consts::TAU * 400.0 * (n * n) as f64,
            sigma: 5.0 + n as f64,
            receptance: 1.0 / (0.25 * 0.01),
        })
        .collect();
    let sigma_max = body.iter().fold(0.0f64, |s, b| s.max(b.sigma));
    let e_in = 0.5 * HAMMER_KG;
    for k in [1e7, 1e9, 1e11, 1e13] {
        for q in TIERS {
            let h = HuntCrossley {
                stiffness: k,
                exponent: 1.5,
                restitution: 1.0,
                hammer_kg: HAMMER_KG,
            };
            let c = h.collide_with(&body, 1.0, RATE, Tier::of(q).contact_steps);
            let hammer = 0.5 * HAMMER_KG * c.end_velocity.powi(2);
            let lasted = c.impulses.len() as f64 / RATE;
            let decayed = 1.0 - (-2.0 * sigma_max * lasted).exp();
            let e_out = hammer + c.body_energy;
            // The body takes a real share, so a body energy of zero cannot pass.
            assert!(
                c.body_energy > 0.01 * e_in,
                "k {k:e} {q:?}: the body takes {:.2e} J of {e_in} J",
                c.body_energy
            );
            assert!(
                hammer < e_in * (1.0 - 0.01),
                "k {k:e} {q:?}: the hammer keeps {hammer} J of {e_in}"
            );
            // Two-sided: what the hammer lost is in the body, to the integrator's
            // 0.2 % (the upper bound the passivity test uses) plus the decay.
            assert!(
                e_out <= e_in * 1.002 && e_out >= e_in * (1.0 - decayed - 0.002),
                "k {k:e} {q:?}: energy {e_in} J -> hammer {hammer} J + body {} J over {lasted} s (decay allows {decayed:.1e})",
                c.body_energy
            );
        }
    }
}

#[test]
fn the_tiers_agree_on_a_dissipative_hit_on_a_light_body() {
    // A hammer on one body mode as light as itself, ten and a hundred times lighter,
    // restitution 0.5: the heavier hammers take the implicit scheme at draft and game
    // and Verlet at reference, so each integrator's contact damping is checked
    // against the other's. The energy left after the hit (hammer plus body, as a
    // fraction of the impact's) is the physics; the tiers differ only in sub-steps.
    // Draft's 64 sub-steps per contact leave up to 2.2e-3 of the impact energy
    // (k 1e7, equal masses), game's 4.1e-4: the bounds are twice those and five times
    // below what a contact damping off by ten moves it (1e-2 and more).
    for ratio in [1.0, 10.0, 100.0] {
        for k in [1e7, 1e9, 1e11] {
            let body = [BodyMode {
                omega: std::f64::consts::TAU * 300.0,
                sigma: 3.0,
                receptance: ratio / HAMMER_KG,
            }];
            let left = |q: Quality| {
                let h = HuntCrossley {
                    stiffness: k,
                    exponent: 1.5,
                    restitution: 0.5,
                    hammer_kg: HAMMER_KG,
                };
                let c = h.collide_with(&body, 1.0, RATE, Tier::of(q).contact_steps);
                (0.5 * HAMMER_KG * c.end_velocity.powi(2) + c.body_energy) / (0.5 * HAMMER_KG)
            };
            let [draft, game, reference] = TIERS.map(left);
            // Dissipative: a real share is lost, none gained.
            assert!(
                reference < 0.99 && reference > 0.0,
                "ratio {ratio} k {k:e}: {reference}"
            );
            assert!(
                (game - reference).abs() < 8.2e-4 && (draft - reference).abs() < 4.4e-3,
                "ratio {ratio} k {k:e}: energy left draft {draft:.5}, game {game:.5}, reference {reference:.5}"
            );
        }
    }
}

/// The exact duration of an elastic hit on a rigid body, over `x_max / v₀`: energy
/// conservation gives `ẋ = v₀·√(1 − (x/x_max)^(α+1))`, so the contact lasts
/// `T = 2·(x_max/v₀)·∫₀¹ du/√(1 − u^(α+1))` (π at α = 1, the half period of the
/// linear spring; 2.94 at Hertz's α = 1.5). Integrated after `u = 1 − s²`, which
/// takes the end point's singularity away.
fn exact_duration_over_xmax_per_v0(alpha: f64) -> f64 {
    let n = 20_000;
    let p = alpha + 1.0;
    let sum: f64 = (0..n)
        .map(|i| {
            let s = (i as f64 + 0.5) / n as f64;
            2.0 * s / (1.0 - (1.0 - s * s).powf(p)).sqrt()
        })
        .sum();
    2.0 * sum / n as f64
}

#[test]
fn the_estimated_contact_time_is_the_duration_of_a_hit() {
    // `contact_time` sizes the sub-steps and the simulated span of every hit: its
    // `3·x_max/v₀` is within 12 % of the exact duration over the exponents patches
    // use (−4.5 % at α = 1, +1.9 % at 1.5, +11.6 % at 2.5), and the hit the
    // integrator makes of it lasts that long too.
    assert!((exact_duration_over_xmax_per_v0(1.0) - std::f64::consts::PI).abs() < 1e-3);
    for alpha in [1.0, 1.5, 2.5] {
        for k in [1e7, 1e9, 1e11] {
            for v0 in [0.05, 1.0, 20.0] {
                let hc = HuntCrossley {
                    stiffness: k,
                    exponent: alpha,
                    restitution: 1.0,
                    hammer_kg: HAMMER_KG,
                };
                let x_max =
                    ((alpha + 1.0) * HAMMER_KG * v0 * v0 / (2.0 * k)).powf(1.0 / (alpha + 1.0));
                let exact = exact_duration_over_xmax_per_v0(alpha) * x_max / v0;
                let estimate = hc.contact_time(v0);
                assert!(
                    (estimate / exact - 1.0).abs() < 0.12,
                    "α {alpha} k {k:e} v {v0}: estimated {estimate:e} s, exact {exact:e} s"
                );
                // The integrated hit: its impulses span the exact duration, to a sample.
                let c = hc.collide(v0, RATE, Tier::of(Quality::Game).contact_steps);
                let lasted = c.impulses.len() as f64 / RATE;
                assert!(
                    (lasted - exact).abs() <= 1.0 / RATE + 0.02 * exact,
                    "α {alpha} k {k:e} v {v0}: the hit lasted {lasted:e} s, exact {exact:e} s"
                );
            }
        }
    }
}

#[test]
fn a_hit_is_integrated_in_bounded_time() {
    // A hit that never finishes hangs the render that asked for it. A watchdog ends
    // the whole test binary at once rather than leaving the hang to the suite's
    // timeout: the collisions here take milliseconds even in a debug build.
    let (done, finished) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let hc = HuntCrossley {
            stiffness: 1e9,
            exponent: 1.5,
            restitution: 0.7,
            hammer_kg: HAMMER_KG,
        };
        let body = [BodyMode {
            omega: std::f64::consts::TAU * 300.0,
            sigma: 3.0,
            receptance: 10.0 / HAMMER_KG,
        }];
        let steps: Vec<usize> = TIERS
            .into_iter()
            .map(|q| {
                hc.collide_with(&body, 1.0, RATE, Tier::of(q).contact_steps)
                    .steps
            })
            .collect();
        let _ = done.send(steps);
    });
    match finished.recv_timeout(std::time::Duration::from_secs(30)) {
        Ok(steps) => assert!(steps.iter().all(|&s| s > 0), "{steps:?}"),
        Err(_) => {
            // Written past the harness's capture, which `exit` would discard.
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "a_hit_is_integrated_in_bounded_time: three collisions took over 30 s"
            );
            std::process::exit(101);
        }
    }
}

#[test]
fn a_heavy_hammer_on_a_light_body_is_resolved_at_every_tier() {
    // Mass ratios of 10³ and 10⁴: the contact's stiffest oscillation is set by the
    // body's receptance (`ω_c = √(k_lin·(1/m + Σ receptance))`, module documentation
    // of `synth::modal::contact`), 30 and 100 times faster than the hammer's mass
    // alone makes it, and the implicit scheme's steps are raised for it. Raised, every
    // tier leaves the energy (hammer plus body, over the impact's) within 3e-7 of a
    // run with 64 times the reference tier's steps; sized from the hammer's mass
    // alone, draft at 10³ and game at 10⁴ are 4.5e-5 off and reference 1.7e-5
    // (measured with that change made). The bound, 1e-5, lies between.
    for ratio in [1e3, 1e4] {
        let body = [BodyMode {
            omega: std::f64::consts::TAU * 300.0,
            sigma: 3.0,
            receptance: ratio / HAMMER_KG,
        }];
        let hc = HuntCrossley {
            stiffness: 1e7,
            exponent: 1.5,
            restitution: 0.5,
            hammer_kg: HAMMER_KG,
        };
        let left = |steps: usize| {
            let c = hc.collide_with(&body, 1.0, RATE, steps);
            (0.5 * HAMMER_KG * c.end_velocity.powi(2) + c.body_energy) / (0.5 * HAMMER_KG)
        };
        let fine = left(64 * Tier::of(Quality::Reference).contact_steps);
        // Dissipative, and the body took a real share of what the hammer lost.
        assert!(fine < 1.0 && fine > 0.99, "ratio {ratio:e}: {fine}");
        for q in TIERS {
            let got = left(Tier::of(q).contact_steps);
            assert!(
                (got - fine).abs() < 1e-5,
                "ratio {ratio:e} {q:?}: energy left {got:.8}, finely integrated {fine:.8}"
            );
        }
    }
}
