//! The Hunt–Crossley contact: a hammer meeting a body through a nonlinear
//! spring-damper, integrated in sub-steps so that it never gains energy.

/// A contact is simulated for at least this long, or four times its estimated
/// duration, up to `MAX_CONTACT_CAP_S` (a hammer resting on a very soft body).
const MAX_CONTACT_S: f64 = 0.05;
const MAX_CONTACT_CAP_S: f64 = 0.2;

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
    /// Each sub-step is kick–drift–kick (velocity Verlet): half the contact force's
    /// impulse on the hammer and, opposite, on each mode; a drift in which the hammer
    /// moves freely and each mode evolves by its exact damped free solution (stable
    /// at any step); the force at the new penetration `x = y − Σu` and relative speed;
    /// the second half impulse.
    pub fn collide_with(
        &self,
        body: &[BodyMode],
        v0: f64,
        sample_rate: f64,
        steps_per_contact: usize,
    ) -> Collision {
        let dt_sample = 1.0 / sample_rate;
        let t_c = self.contact_time(v0);
        // Steps resolve the contact and the fastest body mode (ω·dt ≤ ½).
        let omega_max = body.iter().fold(0.0f64, |w, b| w.max(b.omega));
        let per_contact = dt_sample * steps_per_contact as f64 / t_c;
        let sub = (per_contact.max(2.0 * omega_max * dt_sample).ceil() as usize).max(1);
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
        // Samples after the hammer's last touch carry nothing.
        let touched = impulses
            .iter()
            .rposition(|j| *j != 0.0)
            .map_or(0, |i| i + 1);
        impulses.truncate(touched.max(1));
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
}
