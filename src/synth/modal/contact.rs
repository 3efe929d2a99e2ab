//! The Hunt–Crossley contact: a hammer meeting a body through a nonlinear
//! spring-damper, integrated in sub-steps so that it never gains energy.
//!
//! Two integrators, chosen per collision from the hammer mass, the body's
//! receptance and the stiffness. Velocity Verlet (explicit, second order) is used
//! when its step resolves the stiffest oscillation the contact can reach: the
//! contact spring at its largest penetration against the reduced mass of hammer and
//! body (`ω_c = √(k_lin·(1/m + Σ receptance))`, `ω_c·dt ≤ ½`). A heavy hammer on a
//! light body (mass ratios of 10³ and more) makes `ω_c` far faster than the contact
//! time the steps were sized from, and an explicit step there pumps energy in; those
//! collisions are integrated with an energy-stable implicit scheme instead: the
//! hammer and the modes by the implicit midpoint rule and the contact force as the
//! discrete gradient of its potential plus a damping term that only dissipates, so
//! the energy of hammer plus body can only fall, at any step size. The step count is
//! then raised towards `ω_c·dt ≤ ½` within a budget; beyond the budget the stiff
//! oscillation is under-resolved (less accurate) but still passive. Every Verlet
//! result is also checked against the energy it started with and redone implicitly
//! if it gained any.

/// A contact is simulated for at least this long, or four times its estimated
/// duration, up to `MAX_CONTACT_CAP_S` (a hammer resting on a very soft body).
const MAX_CONTACT_S: f64 = 0.05;
const MAX_CONTACT_CAP_S: f64 = 0.2;

/// Verlet is trusted while the stiffest contact oscillation turns by at most this
/// many radians per step (its stability limit is 2; ½ keeps the rebound accurate).
const VERLET_OMEGA_DT: f64 = 0.5;

/// The implicit scheme takes at most this many times the tier's sub-steps per
/// sample when it raises them to resolve a stiff contact (a cost bound: past it the
/// contact is less accurate, never unstable).
const IMPLICIT_BUDGET: f64 = 16.0;

/// The implicit scheme's whole budget is this many steps per requested step per
/// contact (the tier's `steps_per_contact`): 128 k at draft, 2 M at reference.
const IMPLICIT_STEPS_PER_CONTACT_STEP: f64 = 2000.0;

/// Energy a Verlet collision may appear to gain (rounding) before it is redone.
const ENERGY_SLACK: f64 = 1e-3;

/// A Hunt–Crossley contact between a hammer and a heavy body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HuntCrossley {
    /// k in N/m^α.
    pub stiffness: f64,
    /// α.
    pub exponent: f64,
    /// Coefficient of restitution the damping is set for.
    pub restitution: f64,
    /// Hammer mass in kg.
    pub hammer_kg: f64,
}

/// One mode of the struck body as the contact point feels it: the displacement
/// `u` there obeys `ü + 2σu̇ + ω²u = receptance·F`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyMode {
    /// Angular frequency ω in rad/s.
    pub omega: f64,
    /// Amplitude decay rate σ in 1/s.
    pub sigma: f64,
    /// Mode shape at the contact squared over the modal mass, in 1/kg.
    pub receptance: f64,
}

/// The outcome of one collision.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// Impulse (N·s) delivered in each output sample, from the first.
    pub impulses: Vec<f64>,
    /// Speed of the hammer leaving the body, in m/s.
    pub rebound_speed: f64,
    /// The hammer's velocity at the end, in m/s (positive: still towards the body).
    pub end_velocity: f64,
    /// Vibration energy (J) the body's modes carry when the hammer leaves.
    pub body_energy: f64,
    /// Sub-steps integrated.
    pub steps: usize,
}

impl HuntCrossley {
    /// Estimated contact time at impact speed `v0` (m/s): `3·x_max/v₀` with
    /// `x_max = ((α+1)·m·v₀²/(2k))^{1/(α+1)}` the undamped maximum penetration.
    pub fn contact_time(&self, v0: f64) -> f64 {
        let a1 = self.exponent + 1.0;
        let x_max = (a1 * self.hammer_kg * v0 * v0 / (2.0 * self.stiffness)).powf(1.0 / a1);
        3.0 * x_max / v0
    }

    /// Integrate a hit at `v0` m/s on a rigid body; see [`collide_with`](Self::collide_with).
    pub fn collide(&self, v0: f64, sample_rate: f64, steps_per_contact: usize) -> Collision {
        self.collide_with(&[], v0, sample_rate, steps_per_contact)
    }

    /// Integrate a hit at `v0` m/s on a body whose contact point moves with `body`'s
    /// modes, with about `steps_per_contact` sub-steps over the estimated contact
    /// time (more if the fastest mode needs them: ω·dt ≤ ½; at least one per sample),
    /// until the hammer leaves (a light body may throw it off and be struck again
    /// before it does).
    ///
    /// The integrator is chosen from the hammer mass, the body and the stiffness
    /// (see the module documentation). A Verlet sub-step is kick–drift–kick: half
    /// the contact force's impulse on the hammer and, opposite, on each mode; a drift
    /// in which the hammer moves freely and each mode evolves by its exact damped free
    /// solution (stable at any step); the force at the new penetration `x = y − Σu`
    /// and relative speed; the second half impulse. An implicit sub-step solves for
    /// the penetration at its end (see `implicit`).
    pub fn collide_with(
        &self,
        body: &[BodyMode],
        v0: f64,
        sample_rate: f64,
        steps_per_contact: usize,
    ) -> Collision {
        let dt_sample = 1.0 / sample_rate;
        let sub = self.sub_steps(body, v0, sample_rate, steps_per_contact);
        let (omega_c, damp_rate) = self.stiffest(body, v0);
        let explicit_ok = omega_c.max(damp_rate) * dt_sample / sub as f64 <= VERLET_OMEGA_DT;
        if explicit_ok {
            let c = self.verlet(body, v0, sample_rate, sub);
            let e_in = 0.5 * self.hammer_kg * v0 * v0;
            let e_out = 0.5 * self.hammer_kg * c.end_velocity * c.end_velocity + c.body_energy;
            if e_out <= e_in * (1.0 + ENERGY_SLACK) {
                return c;
            }
        }
        // Raise the steps towards resolving the stiff oscillation, within the budget
        // (per sample, and over the longest contact simulated).
        let need = (omega_c.max(damp_rate) * dt_sample / VERLET_OMEGA_DT).ceil() as usize;
        let samples = self.max_samples(v0, sample_rate) as f64;
        let total = IMPLICIT_STEPS_PER_CONTACT_STEP * steps_per_contact as f64;
        let budget = ((IMPLICIT_BUDGET * sub as f64).min(total / samples) as usize).max(sub);
        self.implicit(body, v0, sample_rate, need.clamp(sub, budget))
    }

    /// The most output samples a collision is simulated for.
    fn max_samples(&self, v0: f64, sample_rate: f64) -> usize {
        let t_c = self.contact_time(v0);
        (MAX_CONTACT_S.max(4.0 * t_c).min(MAX_CONTACT_CAP_S) * sample_rate).ceil() as usize + 1
    }

    /// Sub-steps per sample from the contact time and the fastest mode (ω·dt ≤ ½;
    /// at least one per sample).
    fn sub_steps(
        &self,
        body: &[BodyMode],
        v0: f64,
        sample_rate: f64,
        steps_per_contact: usize,
    ) -> usize {
        let dt_sample = 1.0 / sample_rate;
        let t_c = self.contact_time(v0);
        let omega_max = body.iter().fold(0.0f64, |w, b| w.max(b.omega));
        let per_contact = dt_sample * steps_per_contact as f64 / t_c;
        (per_contact.max(2.0 * omega_max * dt_sample).ceil() as usize).max(1)
    }

    /// Upper bounds of the contact's angular frequency and damping rate over the
    /// hit: energy never grows, so the penetration stays below the rigid-body
    /// maximum `x_max`, where the spring's slope `k·α·x^(α−1)` (α ≥ 1) and the
    /// damping `k·x^α·μ` are largest; both act on the reduced mass, whose inverse is
    /// `1/m + Σ receptance`.
    fn stiffest(&self, body: &[BodyMode], v0: f64) -> (f64, f64) {
        let a1 = self.exponent + 1.0;
        let x_max = (a1 * self.hammer_kg * v0 * v0 / (2.0 * self.stiffness)).powf(1.0 / a1);
        let inv_mass = 1.0 / self.hammer_kg
            + body
                .iter()
                .filter(|b| b.sigma < b.omega && b.receptance > 0.0)
                .map(|b| b.receptance)
                .sum::<f64>();
        let slope = self.stiffness * self.exponent * x_max.powf(self.exponent - 1.0);
        let mu = 1.5 * (1.0 - self.restitution) / v0;
        let damping = self.stiffness * x_max.powf(self.exponent) * mu;
        ((slope * inv_mass).sqrt(), damping * inv_mass)
    }

    /// Velocity Verlet with `sub` steps per sample (see [`collide_with`](Self::collide_with)).
    fn verlet(&self, body: &[BodyMode], v0: f64, sample_rate: f64, sub: usize) -> Collision {
        let dt_sample = 1.0 / sample_rate;
        let t_c = self.contact_time(v0);
        let dt = dt_sample / sub as f64;
        // λ/k: the velocity-dependent part of the force per unit elastic force.
        let mu = 1.5 * (1.0 - self.restitution) / v0;
        let (k, a, m) = (self.stiffness, self.exponent, self.hammer_kg);
        let force = |x: f64, v: f64| {
            if x <= 0.0 {
                0.0
            } else {
                (k * x.powf(a) * (1.0 + mu * v)).max(0.0)
            }
        };
        // Per mode: receptance, decay over a step, cos/sin of its damped angle, ω_d, σ.
        let modes: Vec<[f64; 6]> = body
            .iter()
            .filter(|b| b.sigma < b.omega && b.receptance > 0.0)
            .map(|b| {
                let wd = (b.omega * b.omega - b.sigma * b.sigma).sqrt();
                [
                    b.receptance,
                    (-b.sigma * dt).exp(),
                    (wd * dt).cos(),
                    (wd * dt).sin(),
                    wd,
                    b.sigma,
                ]
            })
            .collect();
        // Displacement and velocity of each mode at the contact point.
        let mut u = vec![(0.0f64, 0.0f64); modes.len()];
        let max_samples =
            (MAX_CONTACT_S.max(4.0 * t_c).min(MAX_CONTACT_CAP_S) * sample_rate).ceil() as usize + 1;
        let (mut y, mut v) = (0.0f64, v0);
        let mut f = 0.0;
        let mut impulses = Vec::new();
        let mut steps = 0;
        'samples: for _ in 0..max_samples {
            let mut j = 0.0;
            for _ in 0..sub {
                v -= 0.5 * dt * f / m;
                for (q, c) in u.iter_mut().zip(&modes) {
                    q.1 += 0.5 * dt * c[0] * f;
                }
                y += dt * v;
                let (mut ub, mut vb) = (0.0, 0.0);
                for (q, c) in u.iter_mut().zip(&modes) {
                    let [_, e, cs, sn, wd, sigma] = *c;
                    let b = (q.1 + sigma * q.0) / wd;
                    let (q0, q1) = (q.0, q.1);
                    q.0 = e * (q0 * cs + b * sn);
                    q.1 = e * (q1 * cs - (wd * q0 + sigma * b) * sn);
                    ub += q.0;
                    vb += q.1;
                }
                let f_next = force(y - ub, v - vb);
                v -= 0.5 * dt * f_next / m;
                for (q, c) in u.iter_mut().zip(&modes) {
                    q.1 += 0.5 * dt * c[0] * f_next;
                }
                j += 0.5 * dt * (f + f_next);
                f = f_next;
                steps += 1;
                // Done once apart and the hammer flies back (or drifts in at under 1 %
                // of its impact speed: what is left of the hit is inaudible). Apart
                // while it still moves in (the surface sprang away), it strikes again.
                if y - ub <= 0.0 && v - vb < 0.0 && v < 0.01 * v0 {
                    impulses.push(j);
                    break 'samples;
                }
            }
            impulses.push(j);
        }
        drop_untouched(&mut impulses);
        // ½·M·(q̇² + ω²q²) per mode, with u = φ·q and receptance = φ²/M.
        let body_energy = u
            .iter()
            .zip(&modes)
            .map(|(q, c)| {
                let w2 = c[4] * c[4] + c[5] * c[5];
                0.5 * (q.1 * q.1 + w2 * q.0 * q.0) / c[0]
            })
            .sum();
        Collision {
            impulses,
            rebound_speed: (-v).max(0.0),
            end_velocity: v,
            body_energy,
            steps,
        }
    }

    /// The energy-stable scheme, `sub` steps per sample. Over a step of length h the
    /// contact force F is constant; the hammer and each mode advance by the implicit
    /// midpoint rule, so their end displacements are affine in F, and so is the
    /// penetration: `x₁ = X − C·F`. F is the discrete gradient of the contact
    /// potential `V(x) = k·x₊^(α+1)/(α+1)`, `(V(x₁) − V(x₀))/(x₁ − x₀)`, plus the
    /// Hunt–Crossley damping `k·μ·x̄^α·(x₁ − x₀)/h`, clamped at zero (the surfaces do
    /// not pull). Then the energy of hammer, modes and contact changes by exactly
    /// −(damping work) − (modal damping) ≤ 0 per step, whatever h. F grows with x₁,
    /// so `x₁ − X + C·F(x₁) = 0` has one root, bracketed in `[X − C·F(X), X]` and
    /// found by the Illinois method.
    fn implicit(&self, body: &[BodyMode], v0: f64, sample_rate: f64, sub: usize) -> Collision {
        let dt_sample = 1.0 / sample_rate;
        let t_c = self.contact_time(v0);
        let h = dt_sample / sub as f64;
        let mu = 1.5 * (1.0 - self.restitution) / v0;
        let (k, a, m) = (self.stiffness, self.exponent, self.hammer_kg);
        let pot = |x: f64| {
            if x > 0.0 {
                k * x.powf(a + 1.0) / (a + 1.0)
            } else {
                0.0
            }
        };
        let pow_a = |x: f64| if x > 0.0 { x.powf(a) } else { 0.0 };
        let force = |x0: f64, x1: f64, p0: f64, v_pot0: f64| {
            if x0 <= 0.0 && x1 <= 0.0 {
                return 0.0;
            }
            let dx = x1 - x0;
            let p1 = pow_a(x1);
            // The difference quotient loses its digits when the ends nearly meet;
            // there the slope at the midpoint is the same to second order.
            let elastic = if dx.abs() > 1e-9 * x0.abs().max(x1.abs()) {
                (pot(x1) - v_pot0) / dx
            } else {
                k * pow_a(0.5 * (x0 + x1))
            };
            (elastic + k * mu * 0.5 * (p0 + p1) * dx / h).max(0.0)
        };
        // Per mode: ω², σ, receptance, and the midpoint rule's D = 2 + h²ω²/2 + 2σh.
        let modes: Vec<[f64; 4]> = body
            .iter()
            .filter(|b| b.sigma < b.omega && b.receptance > 0.0)
            .map(|b| {
                let w2 = b.omega * b.omega;
                [
                    w2,
                    b.sigma,
                    b.receptance,
                    2.0 + 0.5 * h * h * w2 + 2.0 * b.sigma * h,
                ]
            })
            .collect();
        let c_modes: f64 = modes.iter().map(|c| h * h * c[2] / c[3]).sum();
        let c_all = h * h / (2.0 * m) + c_modes;
        let mut u = vec![(0.0f64, 0.0f64); modes.len()];
        let max_samples =
            (MAX_CONTACT_S.max(4.0 * t_c).min(MAX_CONTACT_CAP_S) * sample_rate).ceil() as usize + 1;
        let (mut y, mut v) = (0.0f64, v0);
        let mut x0 = 0.0f64;
        let mut impulses = Vec::new();
        let mut steps = 0;
        'samples: for _ in 0..max_samples {
            let mut j = 0.0;
            for _ in 0..sub {
                // Where the penetration ends without a force: X.
                let drift: f64 = u
                    .iter()
                    .zip(&modes)
                    .map(|(q, c)| q.0 + h * (2.0 * q.1 - h * c[0] * q.0) / c[3])
                    .sum();
                let big_x = y + h * v - drift;
                let (p0, v_pot0) = (pow_a(x0), pot(x0));
                let g = |x1: f64| x1 - big_x + c_all * force(x0, x1, p0, v_pot0);
                let f_free = force(x0, big_x, p0, v_pot0);
                let x1 = if f_free <= 0.0 {
                    big_x
                } else {
                    let (mut lo, mut hi) = (big_x - c_all * f_free, big_x);
                    let (mut g_lo, mut g_hi) = (g(lo), c_all * f_free);
                    // Converged when the residual is a rounding-sized fraction of
                    // the penetration: the energy error per step is that times F.
                    let tol = 1e-12 * big_x.abs().max(x0.abs()).max(hi - lo);
                    let mut side = 0i8;
                    let mut x = lo;
                    for _ in 0..100 {
                        if g_lo >= 0.0 {
                            x = lo;
                            break;
                        }
                        x = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
                        if !(x > lo && x < hi) {
                            x = 0.5 * (lo + hi);
                        }
                        let gx = g(x);
                        if gx.abs() <= tol || hi - lo <= tol {
                            break;
                        }
                        if gx < 0.0 {
                            (lo, g_lo) = (x, gx);
                            if side == -1 {
                                g_hi *= 0.5;
                            }
                            side = -1;
                        } else {
                            (hi, g_hi) = (x, gx);
                            if side == 1 {
                                g_lo *= 0.5;
                            }
                            side = 1;
                        }
                    }
                    x
                };
                let f = force(x0, x1, p0, v_pot0);
                let v1 = v - h * f / m;
                y += 0.5 * h * (v + v1);
                v = v1;
                let (mut ub, mut vb) = (0.0, 0.0);
                for (q, c) in u.iter_mut().zip(&modes) {
                    let w_mid = (2.0 * q.1 - h * c[0] * q.0 + h * c[2] * f) / c[3];
                    q.0 += h * w_mid;
                    q.1 = 2.0 * w_mid - q.1;
                    ub += q.0;
                    vb += q.1;
                }
                // The penetration from the state itself, so that rounding in the
                // solve does not accumulate.
                x0 = y - ub;
                j += h * f;
                steps += 1;
                if x0 <= 0.0 && v - vb < 0.0 && v < 0.01 * v0 {
                    impulses.push(j);
                    break 'samples;
                }
            }
            impulses.push(j);
        }
        drop_untouched(&mut impulses);
        let body_energy = u
            .iter()
            .zip(&modes)
            .map(|(q, c)| 0.5 * (q.1 * q.1 + c[0] * q.0 * q.0) / c[2])
            .sum();
        Collision {
            impulses,
            rebound_speed: (-v).max(0.0),
            end_velocity: v,
            body_energy,
            steps,
        }
    }
}

/// Samples after the hammer's last touch carry nothing: drop them (keeping one, so
/// a collision always has an impulse to apply).
fn drop_untouched(impulses: &mut Vec<f64>) {
    let touched = impulses
        .iter()
        .rposition(|j| *j != 0.0)
        .map_or(0, |i| i + 1);
    impulses.truncate(touched.max(1));
}
