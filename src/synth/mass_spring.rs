//! Mass–spring networks (1-D/2-D): planks and rope bridges that creak under load and
//! break when a spring's strain passes its limit.
//!
//! A [`Network`] holds point masses with one (transverse) displacement each, linked
//! to each other or to the ground by Hooke springs with dashpots. A spring may be a
//! *nail joint*: its rest offset slides when its force passes a static friction limit
//! and settles back at the kinetic level (stick–slip), which is what makes wood
//! creak — each slip is a small force step, and the plank's own vibration makes the
//! next slip come at a vibration peak. A spring whose strain (elongation over its
//! rest length) passes its limit breaks: it is removed, a short splintering force
//! burst hits its two ends, and the network keeps simulating the pieces.
//!
//! Integrators ([`Integrator`]) and their stability bounds, for a mode ω with
//! damping rate γ (γ = 2ζω) and step h:
//! - symplectic Euler and velocity Verlet: stable for ω·h < √(4 − 2γh) (< 2);
//! - trapezoidal rule (an implicit solve of `M + h/2·C + h²/4·K` each step, banded
//!   Cholesky): unconditionally stable, and conserves the energy of an undamped
//!   linear network exactly;
//! - explicit Euler: unstable for every undamped mode (|1 + iωh| > 1); it exists only
//!   as the bad example of the accuracy table and networks refuse it unless built
//!   [`Stepping::Unchecked`].
//!
//! ω_max is bounded with Gershgorin's theorem on `M⁻¹K` (and γ_max on `M⁻¹C`), and a
//! network sub-steps automatically so that ω_max·h ≤ [`SAFE_OMEGA_DT`] (scaled down
//! with damping), or, with sub-stepping off, refuses with a [`Problem`] on
//! `substepping`. A last guard zeroes the state if it ever leaves the finite range,
//! so no output is ever inf or NaN.
//!
//! Tiers of the model: draft = symplectic Euler at the fewest safe sub-steps, game =
//! velocity Verlet at the fewest safe sub-steps, reference = trapezoidal with
//! ω_max·h ≤ 0.5 (at least 4 sub-steps). All in f64; every tier draws the same
//! random numbers.

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};
use crate::clip::Clip;
use crate::Quality;

/// Largest ω_max·h automatic sub-stepping allows for the explicit integrators.
pub const SAFE_OMEGA_DT: f64 = 1.8;
/// ω_max·h the reference tier's trapezoidal rule sub-steps to (for accuracy).
const REFERENCE_OMEGA_DT: f64 = 0.5;
/// Speeds below this (m/s) are zeroed after each output sample (no denormal tails).
const TINY_SPEED: f64 = 1e-30;
/// Largest displacement in m before the guard declares the state diverged.
const DIVERGED: f64 = 1e6;

/// A time-stepping scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Explicit (forward) Euler: unstable for any undamped mode. Accuracy table only.
    ExplicitEuler,
    /// Symplectic (semi-implicit) Euler: velocity first, then position.
    SymplecticEuler,
    /// Velocity Verlet (damping on the half-step velocity).
    Verlet,
    /// Trapezoidal rule: implicit, unconditionally stable.
    Trapezoidal,
}

impl Integrator {
    /// All of them, in the order of the accuracy table.
    pub const ALL: [Integrator; 4] = [
        Integrator::ExplicitEuler,
        Integrator::SymplecticEuler,
        Integrator::Verlet,
        Integrator::Trapezoidal,
    ];

    /// The integrator of a tier.
    pub fn for_quality(q: Quality) -> Self {
        match q {
            Quality::Draft => Integrator::SymplecticEuler,
            Quality::Game => Integrator::Verlet,
            Quality::Reference => Integrator::Trapezoidal,
        }
    }

    /// Largest stable ω·h for a mode with damping rate γ (1/s) at step h: `None`
    /// when unconditionally stable, `Some(0)` when no step is stable.
    pub fn stability_bound(self, gamma_h: f64) -> Option<f64> {
        match self {
            Integrator::ExplicitEuler => Some(0.0),
            Integrator::SymplecticEuler | Integrator::Verlet => {
                Some((4.0 - 2.0 * gamma_h).max(0.0).sqrt())
            }
            Integrator::Trapezoidal => None,
        }
    }

    /// Name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::ExplicitEuler => "explicit Euler",
            Integrator::SymplecticEuler => "symplectic Euler",
            Integrator::Verlet => "velocity Verlet",
            Integrator::Trapezoidal => "trapezoidal",
        }
    }
}

/// How a network divides each output sample into steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stepping {
    /// As many sub-steps as keep ω_max·h within this (≤ [`SAFE_OMEGA_DT`] is safe
    /// for the explicit schemes); at least `min` sub-steps.
    Auto {
        /// Target ω_max·h.
        omega_dt: f64,
        /// Fewest sub-steps.
        min: u32,
    },
    /// Exactly this many sub-steps; refused when that is beyond the stability bound.
    Fixed(u32),
    /// Exactly this many sub-steps with no stability check (accuracy studies of
    /// unstable schemes); the divergence guard still keeps the output finite.
    Unchecked(u32),
}

/// A nail joint: the spring's rest offset slides when its force passes `static_n`
/// and settles at `kinetic_n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Force at which the joint slips, in N (> 0).
    pub static_n: f64,
    /// Force the joint holds right after slipping, in N (0 ≤ kinetic ≤ static).
    pub kinetic_n: f64,
}

/// One spring as built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringSpec {
    /// First mass.
    pub a: usize,
    /// Second mass, or `None` for the ground.
    pub b: Option<usize>,
    /// Stiffness in N/m (≥ 0).
    pub k: f64,
    /// Dashpot in N·s/m (≥ 0).
    pub c: f64,
    /// Rest length in m, for the strain (> 0).
    pub length_m: f64,
    /// Strain (elongation / length) at which it breaks; infinite = never.
    pub strain_limit: f64,
    /// Stick–slip joint, if any.
    pub friction: Option<Friction>,
}

/// A network as built: masses, springs, air damping.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NetworkSpec {
    /// Masses in kg (> 0).
    pub masses: Vec<f64>,
    /// Springs.
    pub springs: Vec<SpringSpec>,
    /// Air damping rate in 1/s (force −α·m·v on every mass).
    pub air_damping: f64,
    /// The splintering force burst a break applies (unit amplitude, scaled by the
    /// spring's force at the break); empty for none.
    pub snap_noise: Vec<f64>,
}

#[derive(Debug, Clone, Copy)]
struct Spring {
    spec: SpringSpec,
    /// Rest offset from sliding (m).
    offset: f64,
    /// Elongation at which it breaks (strain limit × length, m).
    break_at: f64,
    broken: bool,
}

#[derive(Debug, Clone, Copy, Default)]
struct Snap {
    a: usize,
    b: Option<usize>,
    amp: f64,
    at: usize,
}

/// Up to this many splinter bursts sound at once.
const MAX_SNAPS: usize = 4;

/// A running network. Built once (allocates); [`Network::step`] does not allocate.
#[derive(Debug, Clone)]
pub struct Network {
    integrator: Integrator,
    /// Sub-step in s.
    h: f64,
    substeps: u32,
    omega_max: f64,
    mass: Vec<f64>,
    inv_mass: Vec<f64>,
    air: f64,
    springs: Vec<Spring>,
    /// Springs that can break or slip (the others need no check after a step).
    watched: Vec<usize>,
    u: Vec<f64>,
    v: Vec<f64>,
    force: Vec<f64>,
    acc: Vec<f64>,
    /// Verlet: `acc` is stale (state set or a spring broke); force changes and
    /// slips update it in place.
    acc_stale: bool,
    /// Trapezoidal: banded Cholesky factor of M + h/2·C + h²/4·K and work space.
    bw: usize,
    chol: Vec<f64>,
    /// 1 / L_ii, so the (serial) substitutions multiply instead of divide.
    inv_diag: Vec<f64>,
    rhs: Vec<f64>,
    snap_noise: Vec<f64>,
    snaps: [Snap; MAX_SNAPS],
    slips: u64,
    breaks: u64,
    diverged: bool,
}

impl Network {
    /// Build a network stepping `integrator` at `dt_s` per output sample.
    ///
    /// # Errors
    /// A [`Problem`] on `substepping` when [`Stepping::Fixed`] is beyond the
    /// integrator's stability bound or the integrator is explicit Euler; on `masses`
    /// for an empty or non-positive mass, on `springs` for a spring naming a mass
    /// that does not exist.
    pub fn new(
        spec: &NetworkSpec,
        integrator: Integrator,
        dt_s: f64,
        stepping: Stepping,
    ) -> Result<Self, Problem> {
        let n = spec.masses.len();
        if n == 0 || spec.masses.iter().any(|&m| !(m > 0.0 && m.is_finite())) {
            return Err(Problem::new(
                "masses",
                "every mass must be a positive number of kg",
            ));
        }
        if spec
            .springs
            .iter()
            .any(|s| s.a >= n || s.b.is_some_and(|b| b >= n || b == s.a))
        {
            return Err(Problem::new(
                "springs",
                "a spring names a mass that does not exist",
            ));
        }
        // Gershgorin: every eigenvalue of M⁻¹K lies within max_i Σ_j |K_ij| / m_i.
        let mut row_k = vec![0.0; n];
        let mut row_c = vec![0.0; n];
        for s in &spec.springs {
            let w = if s.b.is_some() { 2.0 } else { 1.0 };
            row_k[s.a] += w * s.k;
            row_c[s.a] += w * s.c;
            if let Some(b) = s.b {
                row_k[b] += w * s.k;
                row_c[b] += w * s.c;
            }
        }
        let omega_max = (0..n)
            .map(|i| row_k[i] / spec.masses[i])
            .fold(0.0, f64::max)
            .sqrt();
        let gamma_max = (0..n)
            .map(|i| row_c[i] / spec.masses[i])
            .fold(0.0, f64::max)
            + spec.air_damping;
        let bound_at = |steps: u32| integrator.stability_bound(gamma_max * dt_s / f64::from(steps));
        let substeps = match stepping {
            Stepping::Unchecked(k) => k.max(1),
            _ if integrator == Integrator::ExplicitEuler => {
                return Err(Problem::new(
                    "substepping",
                    "explicit Euler is unstable for every undamped mode (|1 + iωh| > 1 at any \
                     step); use symplectic Euler, Verlet or trapezoidal",
                ))
            }
            Stepping::Fixed(k) => {
                let k = k.max(1);
                let wdt = omega_max * dt_s / f64::from(k);
                if let Some(b) = bound_at(k) {
                    if wdt >= b {
                        return Err(Problem::new(
                            "substepping",
                            format!(
                                "ω_max·dt = {wdt:.3} (ω_max ≤ {omega_max:.1} rad/s by Gershgorin, \
                                 {k} sub-step(s)) is at or beyond the {} stability bound {b:.3}; \
                                 turn sub-stepping on or lower the stiffness",
                                integrator.name()
                            ),
                        ));
                    }
                }
                k
            }
            Stepping::Auto { omega_dt, min } => {
                let mut k = ((omega_max * dt_s / omega_dt).ceil() as u32)
                    .max(min)
                    .max(1);
                // Damping lowers the explicit bound: add steps until within it.
                while let Some(b) = bound_at(k) {
                    if omega_max * dt_s / f64::from(k) < b * (omega_dt / 2.0).min(0.95) {
                        break;
                    }
                    k += 1;
                }
                k
            }
        };
        let h = dt_s / f64::from(substeps);
        let bw = spec
            .springs
            .iter()
            .filter_map(|s| s.b.map(|b| b.abs_diff(s.a)))
            .max()
            .unwrap_or(0);
        let mut net = Self {
            integrator,
            h,
            substeps,
            omega_max,
            mass: spec.masses.clone(),
            inv_mass: spec.masses.iter().map(|m| 1.0 / m).collect(),
            air: spec.air_damping,
            springs: spec
                .springs
                .iter()
                .map(|&spec| Spring {
                    spec,
                    offset: 0.0,
                    break_at: spec.strain_limit * spec.length_m,
                    broken: false,
                })
                .collect(),
            watched: spec
                .springs
                .iter()
                .enumerate()
                .filter(|(_, s)| s.strain_limit.is_finite() || s.friction.is_some())
                .map(|(i, _)| i)
                .collect(),
            u: vec![0.0; n],
            v: vec![0.0; n],
            force: vec![0.0; n],
            acc: vec![0.0; n],
            acc_stale: true,
            bw,
            chol: if integrator == Integrator::Trapezoidal {
                vec![0.0; n * (bw + 1)]
            } else {
                Vec::new()
            },
            inv_diag: vec![0.0; n],
            rhs: vec![0.0; n],
            snap_noise: spec.snap_noise.clone(),
            snaps: [Snap::default(); MAX_SNAPS],
            slips: 0,
            breaks: 0,
            diverged: false,
        };
        net.factor();
        Ok(net)
    }

    /// Gershgorin upper bound of the network's highest angular frequency, in rad/s.
    pub fn omega_max(&self) -> f64 {
        self.omega_max
    }

    /// Sub-steps per output sample.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// Number of masses.
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// A network always has masses; for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    /// Displacements in m.
    pub fn positions(&self) -> &[f64] {
        &self.u
    }

    /// Velocities in m/s.
    pub fn velocities(&self) -> &[f64] {
        &self.v
    }

    /// Set the initial displacement and velocity of mass `i`.
    pub fn set_state(&mut self, i: usize, u: f64, v: f64) {
        self.u[i] = u;
        self.v[i] = v;
        self.acc_stale = true;
    }

    /// Set the external force on mass `i` (N), held until changed.
    pub fn set_force(&mut self, i: usize, f: f64) {
        self.add_force(i, f - self.force[i]);
    }

    /// Add `df` N to the external force on mass `i`. The stored acceleration is
    /// linear in the force, so it is updated in place rather than recomputed.
    fn add_force(&mut self, i: usize, df: f64) {
        self.force[i] += df;
        self.acc[i] += df * self.inv_mass[i];
    }

    /// Joint slips so far.
    pub fn slips(&self) -> u64 {
        self.slips
    }

    /// Springs broken so far.
    pub fn breaks(&self) -> u64 {
        self.breaks
    }

    /// Whether the divergence guard fired (only possible with [`Stepping::Unchecked`]).
    pub fn diverged(&self) -> bool {
        self.diverged
    }

    /// Whether spring `i` has broken.
    pub fn is_broken(&self, i: usize) -> bool {
        self.springs[i].broken
    }

    /// Kinetic plus elastic energy in J (the elastic part about each spring's slid rest
    /// offset; external forces excluded).
    pub fn energy(&self) -> f64 {
        let kinetic: f64 = self
            .mass
            .iter()
            .zip(&self.v)
            .map(|(m, v)| 0.5 * m * v * v)
            .sum();
        let elastic: f64 = self
            .springs
            .iter()
            .filter(|s| !s.broken)
            .map(|s| {
                let e = self.elongation(s);
                0.5 * s.spec.k * e * e
            })
            .sum();
        kinetic + elastic
    }

    fn elongation(&self, s: &Spring) -> f64 {
        self.u[s.spec.a] - s.spec.b.map_or(0.0, |b| self.u[b]) - s.offset
    }

    /// Advance by one output sample. Real-time safe: no allocation.
    pub fn step(&mut self) {
        if self.diverged {
            return;
        }
        self.apply_snaps();
        for _ in 0..self.substeps {
            match self.integrator {
                Integrator::ExplicitEuler => self.explicit_euler(),
                Integrator::SymplecticEuler => self.symplectic_euler(),
                Integrator::Verlet => self.verlet(),
                Integrator::Trapezoidal => self.trapezoidal(),
            }
            self.joints();
        }
        // Velocities of a network at rest decay towards denormals: zero them first.
        for v in &mut self.v {
            if v.abs() < TINY_SPEED {
                *v = 0.0;
            }
        }
        if self
            .u
            .iter()
            .chain(&self.v)
            .any(|x| !x.is_finite() || x.abs() >= DIVERGED)
        {
            self.u.fill(0.0);
            self.v.fill(0.0);
            self.diverged = true;
        }
    }

    /// Accelerations at (u, v) into `acc`.
    fn accelerations(&mut self, v: Option<&[f64]>) {
        let v = v.unwrap_or(&self.v);
        for ((a, f), (m, vi)) in self
            .acc
            .iter_mut()
            .zip(&self.force)
            .zip(self.mass.iter().zip(v))
        {
            *a = f - self.air * m * vi;
        }
        for s in &self.springs {
            if s.broken {
                continue;
            }
            let sp = &s.spec;
            let (ub, vb) = sp.b.map_or((0.0, 0.0), |b| (self.u[b], v[b]));
            let f = sp.k * (self.u[sp.a] - ub - s.offset) + sp.c * (v[sp.a] - vb);
            self.acc[sp.a] -= f;
            if let Some(b) = sp.b {
                self.acc[b] += f;
            }
        }
        for (a, im) in self.acc.iter_mut().zip(&self.inv_mass) {
            *a *= im;
        }
    }

    fn explicit_euler(&mut self) {
        self.accelerations(None);
        let h = self.h;
        for i in 0..self.u.len() {
            self.u[i] += h * self.v[i];
            self.v[i] += h * self.acc[i];
        }
    }

    fn symplectic_euler(&mut self) {
        self.accelerations(None);
        let h = self.h;
        for i in 0..self.u.len() {
            self.v[i] += h * self.acc[i];
            self.u[i] += h * self.v[i];
        }
    }

    fn verlet(&mut self) {
        if self.acc_stale {
            self.accelerations(None);
            self.acc_stale = false;
        }
        let h = self.h;
        for i in 0..self.u.len() {
            self.v[i] += 0.5 * h * self.acc[i];
            self.u[i] += h * self.v[i];
        }
        // Damping sees the half-step velocity (the scheme stays explicit).
        self.accelerations(None);
        for i in 0..self.u.len() {
            self.v[i] += 0.5 * h * self.acc[i];
        }
    }

    /// (M + h/2·C + h²/4·K)·v1 = M·v0 − h/2·C·v0 − h·K·(u0 + h/4·v0) + h·f, then
    /// u1 = u0 + h/2·(v0 + v1). `f` includes the slid rest offsets.
    fn trapezoidal(&mut self) {
        let h = self.h;
        for i in 0..self.u.len() {
            self.rhs[i] = self.mass[i] * self.v[i] * (1.0 - 0.5 * h * self.air) + h * self.force[i];
        }
        for s in &self.springs {
            if s.broken {
                continue;
            }
            let sp = &s.spec;
            let (ub, vb) = sp.b.map_or((0.0, 0.0), |b| (self.u[b], self.v[b]));
            let du = self.u[sp.a] - ub;
            let dv = self.v[sp.a] - vb;
            let f = h * (sp.k * (du + 0.25 * h * dv - s.offset) + 0.5 * sp.c * dv);
            self.rhs[sp.a] -= f;
            if let Some(b) = sp.b {
                self.rhs[b] += f;
            }
        }
        self.solve();
        for i in 0..self.u.len() {
            self.u[i] += 0.5 * h * (self.v[i] + self.rhs[i]);
            self.v[i] = self.rhs[i];
        }
    }

    /// Factor the trapezoidal system matrix (banded Cholesky, in place).
    fn factor(&mut self) {
        if self.integrator != Integrator::Trapezoidal {
            return;
        }
        let (n, bw, h) = (self.u.len(), self.bw, self.h);
        let w = bw + 1;
        // chol[i·w + (i − j)] holds A[i][j] for i − bw ≤ j ≤ i.
        self.chol.fill(0.0);
        for i in 0..n {
            self.chol[i * w] = self.mass[i] * (1.0 + 0.5 * h * self.air);
        }
        for s in &self.springs {
            if s.broken {
                continue;
            }
            let sp = &s.spec;
            let x = 0.5 * h * sp.c + 0.25 * h * h * sp.k;
            self.chol[sp.a * w] += x;
            if let Some(b) = sp.b {
                self.chol[b * w] += x;
                let (i, j) = (sp.a.max(b), sp.a.min(b));
                self.chol[i * w + (i - j)] -= x;
            }
        }
        for i in 0..n {
            let j0 = i.saturating_sub(bw);
            for j in j0..=i {
                let mut sum = self.chol[i * w + (i - j)];
                for k in j0.max(j.saturating_sub(bw))..j {
                    sum -= self.chol[i * w + (i - k)] * self.chol[j * w + (j - k)];
                }
                if i == j {
                    self.chol[i * w] = sum.sqrt();
                    self.inv_diag[i] = 1.0 / sum.sqrt();
                } else {
                    self.chol[i * w + (i - j)] = sum * self.inv_diag[j];
                }
            }
        }
    }

    /// Solve (L·Lᵀ)·x = rhs in place.
    fn solve(&mut self) {
        let (n, bw) = (self.u.len(), self.bw);
        let w = bw + 1;
        for i in 0..n {
            let mut s = self.rhs[i];
            for k in i.saturating_sub(bw)..i {
                s -= self.chol[i * w + (i - k)] * self.rhs[k];
            }
            self.rhs[i] = s * self.inv_diag[i];
        }
        for i in (0..n).rev() {
            let mut s = self.rhs[i];
            for k in i + 1..(i + bw + 1).min(n) {
                s -= self.chol[k * w + (k - i)] * self.rhs[k];
            }
            self.rhs[i] = s * self.inv_diag[i];
        }
    }

    /// Stick–slip and breaking, after each sub-step.
    fn joints(&mut self) {
        let mut refactor = false;
        for w in 0..self.watched.len() {
            let idx = self.watched[w];
            let s = self.springs[idx];
            if s.broken {
                continue;
            }
            let e = self.elongation(&s);
            if e.abs() > s.break_at {
                let spring = &mut self.springs[idx];
                spring.broken = true;
                self.breaks += 1;
                refactor = true;
                if let Some(slot) = self
                    .snaps
                    .iter_mut()
                    .find(|x| x.at >= self.snap_noise.len())
                {
                    *slot = Snap {
                        a: s.spec.a,
                        b: s.spec.b,
                        amp: s.spec.k * e.abs(),
                        at: 0,
                    };
                }
                continue;
            }
            if let Some(fr) = s.spec.friction {
                let f = s.spec.k * e;
                if f.abs() > fr.static_n && s.spec.k > 0.0 {
                    let ds = e - e.signum() * fr.kinetic_n / s.spec.k;
                    self.springs[idx].offset += ds;
                    self.slips += 1;
                    // Sliding the rest offset by ds changes the spring force by k·ds.
                    let df = s.spec.k * ds;
                    self.acc[s.spec.a] += df * self.inv_mass[s.spec.a];
                    if let Some(b) = s.spec.b {
                        self.acc[b] -= df * self.inv_mass[b];
                    }
                }
            }
        }
        if refactor {
            self.acc_stale = true;
            self.factor();
        }
    }

    /// The splinter bursts of recent breaks, as forces on the broken spring's ends
    /// (on top of the external forces, for this output sample).
    fn apply_snaps(&mut self) {
        let len = self.snap_noise.len();
        for k in 0..MAX_SNAPS {
            let s = self.snaps[k];
            if s.at >= len {
                continue;
            }
            // Remove last sample's burst force, add this one's (decaying quadratically).
            let env = |at: usize| {
                let t = 1.0 - at as f64 / len as f64;
                t * t
            };
            let prev = if s.at > 0 {
                s.amp * env(s.at - 1) * self.snap_noise[s.at - 1]
            } else {
                0.0
            };
            let now = s.amp * env(s.at) * self.snap_noise[s.at];
            self.add_force(s.a, now - prev);
            if let Some(b) = s.b {
                self.add_force(b, prev - now);
            }
            self.snaps[k].at += 1;
        }
    }
}

/// Which structure a patch builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// A wooden plank: a grid of masses on two end supports, nailed (stick–slip
    /// joints beside each support).
    #[default]
    Plank,
    /// A rope bridge: rope lines (rows) tied to posts at the ends, linked across by
    /// planks lashed on with slipping joints, which creak as the walker's weight
    /// sways from side to side.
    RopeBridge,
}

/// Someone walking across.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Walker {
    /// Weight in N (0..=5000).
    pub weight_n: f64,
    /// Walking speed in m/s (0.05..=5).
    pub speed_m_s: f64,
    /// Where the walker is when the clip starts, as a fraction of the length (0..=1;
    /// it has been walking for a moment already, so start past 0.06 for a clean
    /// start at the default speed).
    pub start: f64,
    /// Footfalls per second (0.2..=5).
    pub step_hz: f64,
    /// How much the weight bobs with each footfall, as a fraction of it (0..=1).
    pub bob: f64,
    /// How far the weight shifts sideways from foot to foot, as a fraction of the
    /// width (0..=0.5; needs `rows` ≥ 2).
    pub sway: f64,
    /// Time over which the weight comes onto the structure at the start of the clip
    /// (a raised-cosine ramp), in s (0..=2; 0 = already on it, settled).
    pub arrive_s: f64,
}

impl Default for Walker {
    fn default() -> Self {
        Self {
            weight_n: 700.0,
            speed_m_s: 1.2,
            start: 0.1,
            step_hz: 1.8,
            bob: 0.4,
            sway: 0.2,
            arrive_s: 0.15,
        }
    }
}

/// The nail joints beside the supports (plank) or lashings (rope bridge).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Joint {
    /// Force at which a joint slips, in N (0.01..=1e5).
    pub static_n: f64,
    /// Force it holds right after a slip, as a fraction of `static_n` (0..=1).
    pub kinetic_ratio: f64,
    /// Joint stiffness over the structure's spring stiffness (0.01..=10).
    pub stiffness_ratio: f64,
}

impl Default for Joint {
    fn default() -> Self {
        Self {
            static_n: 40.0,
            kinetic_ratio: 0.9,
            stiffness_ratio: 0.5,
        }
    }
}

/// Settings of the mass-spring model.
///
/// Tiers: draft = symplectic Euler, game = velocity Verlet (both at the fewest
/// sub-steps with ω_max·dt ≤ 1.8), reference = trapezoidal with ω_max·dt ≤ 0.5
/// (see the module docs). `integrator` overrides the tier's choice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Structure.
    pub preset: Preset,
    /// Length in m (0.2..=50).
    pub length_m: f64,
    /// Masses along the length (2..=256).
    pub masses: u32,
    /// Rows of masses across the width (1..=8; the rope bridge uses at least 2).
    pub rows: u32,
    /// Total mass in kg (0.1..=2000).
    pub mass_kg: f64,
    /// Lowest mode of the structure on rigid supports, in Hz (5..=2000): sets the
    /// spring stiffness.
    pub fundamental_hz: f64,
    /// T60 of the lowest mode in s (0.02..=20).
    pub decay_s: f64,
    /// Share of the damping that is stiffness-proportional (0..=1): higher modes
    /// then decay faster (ζ grows with frequency, as in wood).
    pub stiffness_damping: f64,
    /// Strain at which a spring breaks (1e-6..=10). Springs beside the supports are
    /// twice as strong.
    pub strain_limit: f64,
    /// Strength of the weakest spring (the one nearest `weak_at`) relative to the
    /// others (0.01..=1).
    pub weak_strength: f64,
    /// Where the weakest spring is, as a fraction of the length (0..=1).
    pub weak_at: f64,
    /// The walker.
    pub walker: Walker,
    /// The joints.
    pub joint: Joint,
    /// Integrator; `None` takes the tier's.
    pub integrator: Option<Integrator>,
    /// Sub-step automatically to stay stable; off = refuse when the tier's integrator
    /// would be unstable at one step per sample.
    pub substepping: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            preset: Preset::Plank,
            length_m: 2.0,
            masses: 24,
            rows: 1,
            mass_kg: 8.0,
            fundamental_hz: 90.0,
            decay_s: 0.6,
            stiffness_damping: 0.5,
            strain_limit: 1.0,
            weak_strength: 1.0,
            weak_at: 0.5,
            walker: Walker::default(),
            joint: Joint::default(),
            integrator: None,
            substepping: true,
        }
    }
}

/// A built structure: the network and how to load and hear it.
#[derive(Debug, Clone)]
struct Structure {
    spec: NetworkSpec,
    nx: usize,
    ny: usize,
}

impl Settings {
    fn rows(&self) -> usize {
        match self.preset {
            Preset::Plank => self.rows as usize,
            Preset::RopeBridge => (self.rows as usize).max(2),
        }
    }

    /// The structure. Mass `x·ny + y` is column x, row y (so the band of K is `ny`).
    fn structure(&self, snap_noise: Vec<f64>) -> Structure {
        let nx = self.masses as usize;
        let ny = self.rows();
        let m = self.mass_kg / (nx * ny) as f64;
        let spacing = self.length_m / (nx + 1) as f64;
        // Lowest mode of a chain fixed at both ends: ω1 = 2·√(k/m)·sin(π / (2(n+1))).
        let w1 = 2.0 * std::f64::consts::PI * self.fundamental_hz;
        let s1 = (std::f64::consts::PI / (2.0 * (nx + 1) as f64)).sin();
        let k = m * (w1 / (2.0 * s1)).powi(2);
        // Damping: γ1 = 2·ln(1000)/T60, split between air (α) and stiffness (β·ω²).
        let gamma1 = 2.0 * 1000f64.ln() / self.decay_s;
        let beta = self.stiffness_damping * gamma1 / (w1 * w1);
        let alpha = (1.0 - self.stiffness_damping) * gamma1;
        let idx = |x: usize, y: usize| x * ny + y;
        let weak = ((self.weak_at * nx as f64).round() as usize).min(nx);
        let mut springs = Vec::new();
        let (k_cross, joint_fr) = match self.preset {
            Preset::Plank => (k, false),
            Preset::RopeBridge => (0.5 * k, true),
        };
        let kj = self.joint.stiffness_ratio * k;
        let friction = Some(Friction {
            static_n: self.joint.static_n,
            kinetic_n: self.joint.static_n * self.joint.kinetic_ratio,
        });
        for y in 0..ny {
            // Longitudinal springs: support–0, 0–1, …, (nx−1)–support. Spring x ends at
            // mass x (x = 0 and x = nx are the supports).
            for x in 0..=nx {
                let strength = if x == 0 || x == nx {
                    2.0
                } else if x == weak {
                    self.weak_strength
                } else {
                    1.0
                };
                let (a, b) = match x {
                    0 => (idx(0, y), None),
                    _ if x == nx => (idx(nx - 1, y), None),
                    _ => (idx(x - 1, y), Some(idx(x, y))),
                };
                springs.push(SpringSpec {
                    a,
                    b,
                    k,
                    c: beta * k,
                    length_m: spacing,
                    strain_limit: self.strain_limit * strength,
                    friction: None,
                });
            }
            // Nail joints beside the supports: parallel springs that slip (a rope
            // bridge's ropes are tied to their posts instead).
            let nailed: &[usize] = match self.preset {
                Preset::Plank => &[0, nx - 1],
                Preset::RopeBridge => &[],
            };
            for &x in nailed {
                springs.push(SpringSpec {
                    a: idx(x, y),
                    b: None,
                    k: kj,
                    c: beta * kj,
                    length_m: spacing,
                    strain_limit: f64::INFINITY,
                    friction,
                });
            }
        }
        // Across the width: plank fibres, or planks lashed to the ropes by slipping joints.
        for x in 0..nx {
            for y in 1..ny {
                springs.push(SpringSpec {
                    a: idx(x, y - 1),
                    b: Some(idx(x, y)),
                    k: k_cross,
                    c: beta * k_cross,
                    length_m: spacing,
                    strain_limit: f64::INFINITY,
                    friction: None,
                });
                if joint_fr {
                    springs.push(SpringSpec {
                        a: idx(x, y - 1),
                        b: Some(idx(x, y)),
                        k: kj,
                        c: beta * kj,
                        length_m: spacing,
                        strain_limit: f64::INFINITY,
                        friction,
                    });
                }
            }
        }
        Structure {
            spec: NetworkSpec {
                masses: vec![m; nx * ny],
                springs,
                air_damping: alpha,
                snap_noise,
            },
            nx,
            ny,
        }
    }

    fn integrator(&self, q: Quality) -> Integrator {
        self.integrator.unwrap_or(Integrator::for_quality(q))
    }

    fn stepping(&self, q: Quality) -> Stepping {
        match (self.substepping, self.integrator(q)) {
            (false, _) => Stepping::Fixed(1),
            (true, Integrator::Trapezoidal) => Stepping::Auto {
                omega_dt: REFERENCE_OMEGA_DT,
                min: 4,
            },
            (true, _) => Stepping::Auto {
                omega_dt: SAFE_OMEGA_DT,
                min: 1,
            },
        }
    }

    fn network(
        &self,
        ctx: &SynthContext,
        snap_noise: Vec<f64>,
    ) -> Result<(Network, Structure), Problem> {
        let st = self.structure(snap_noise);
        let q = ctx.quality;
        let net = Network::new(
            &st.spec,
            self.integrator(q),
            1.0 / ctx.sample_rate,
            self.stepping(q),
        )
        .map_err(|p| {
            if self.integrator == Some(Integrator::ExplicitEuler) {
                Problem::new("integrator", p.message)
            } else {
                p
            }
        })?;
        Ok((net, st))
    }
}

/// How long the structure settles under the load before a clip starts, in s.
const SETTLE_S: f64 = 0.1;
/// Fade-in at the start of a clip, in s.
const FADE_IN_S: f64 = 0.005;
/// Length of a splinter burst in s.
const SNAP_S: f64 = 0.025;
/// Frames per processing block.
const BLOCK: usize = 256;

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        let w = &self.walker;
        let j = &self.joint;
        vec![
            Field::new("length_m", self.length_m, "m", (0.2, 50.0), "length"),
            Field::new(
                "masses",
                f64::from(self.masses),
                "",
                (2.0, 256.0),
                "masses along the length",
            ),
            Field::new(
                "rows",
                f64::from(self.rows),
                "",
                (1.0, 8.0),
                "rows across the width",
            ),
            Field::new("mass_kg", self.mass_kg, "kg", (0.1, 2000.0), "total mass"),
            Field::new(
                "fundamental_hz",
                self.fundamental_hz,
                "Hz",
                (5.0, 2000.0),
                "lowest mode",
            ),
            Field::new(
                "decay_s",
                self.decay_s,
                "s",
                (0.02, 20.0),
                "T60 of the lowest mode",
            ),
            Field::new(
                "stiffness_damping",
                self.stiffness_damping,
                "0..1",
                (0.0, 1.0),
                "share of stiffness-proportional damping",
            ),
            Field::new(
                "strain_limit",
                self.strain_limit,
                "",
                (1e-6, 10.0),
                "strain that breaks a spring",
            ),
            Field::new(
                "weak_strength",
                self.weak_strength,
                "×",
                (0.01, 1.0),
                "weakest spring's strength",
            ),
            Field::new(
                "weak_at",
                self.weak_at,
                "0..1",
                (0.0, 1.0),
                "where the weakest spring is",
            ),
            Field::new(
                "walker.weight_n",
                w.weight_n,
                "N",
                (0.0, 5000.0),
                "walker's weight",
            ),
            Field::new(
                "walker.speed_m_s",
                w.speed_m_s,
                "m/s",
                (0.05, 5.0),
                "walking speed",
            ),
            Field::new(
                "walker.start",
                w.start,
                "0..1",
                (0.0, 1.0),
                "start position",
            ),
            Field::new(
                "walker.step_hz",
                w.step_hz,
                "Hz",
                (0.2, 5.0),
                "footfalls per second",
            ),
            Field::new(
                "walker.bob",
                w.bob,
                "0..1",
                (0.0, 1.0),
                "weight bob per footfall",
            ),
            Field::new(
                "walker.sway",
                w.sway,
                "0..1",
                (0.0, 0.5),
                "sideways shift per footfall",
            ),
            Field::new(
                "walker.arrive_s",
                w.arrive_s,
                "s",
                (0.0, 2.0),
                "weight ramps on over this",
            ),
            Field::new(
                "joint.static_n",
                j.static_n,
                "N",
                (0.01, 1e5),
                "force that slips a joint",
            ),
            Field::new(
                "joint.kinetic_ratio",
                j.kinetic_ratio,
                "0..1",
                (0.0, 1.0),
                "force held after a slip",
            ),
            Field::new(
                "joint.stiffness_ratio",
                j.stiffness_ratio,
                "×",
                (0.01, 10.0),
                "joint over structure stiffness",
            ),
        ]
    }

    fn check(&self, ctx: &SynthContext) -> Vec<Problem> {
        match self.network(ctx, Vec::new()) {
            Ok(_) => Vec::new(),
            Err(p) => vec![p],
        }
    }

    fn render(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        let rate = ctx.sample_rate;
        // Same draws at every tier: the splinter burst, then the pickup gains.
        let snap: Vec<f64> = (0..(SNAP_S * rate) as usize)
            .map(|_| 2.0 * rng.random::<f64>() - 1.0)
            .collect();
        let (net, st) = self.network(ctx, snap)?;
        let pickup: Vec<f64> = (0..net.len()).map(|_| 0.5 + rng.random::<f64>()).collect();
        let mut voice = Voice {
            prev_v: vec![0.0; net.len()],
            net,
            nx: st.nx,
            ny: st.ny,
            walker: self.walker.clone(),
            length_m: self.length_m,
            rate,
            frame: 0,
            pickup,
            dc_x: 0.0,
            dc_y: 0.0,
        };
        // Settle under the walker's weight first, so the render starts with the load on.
        voice.settle();
        let mut out = vec![0.0f32; ctx.frames()];
        for block in out.chunks_mut(BLOCK) {
            voice.process(block);
        }
        Ok(vec![Take {
            suffix: None,
            clip: Clip {
                name: "mass_spring".to_owned(),
                sample_rate: rate,
                channels: vec![out],
                loop_points: None,
            },
        }])
    }
}

/// A network under a walker, heard as the pickup-weighted acceleration of its masses
/// (a small radiator's pressure follows its volume acceleration).
struct Voice {
    net: Network,
    nx: usize,
    ny: usize,
    walker: Walker,
    length_m: f64,
    rate: f64,
    frame: u64,
    pickup: Vec<f64>,
    prev_v: Vec<f64>,
    dc_x: f64,
    dc_y: f64,
}

impl Voice {
    /// Apply the walker's weight at time `t` (s): spread along the length over the
    /// nearest columns and split between the nearest rows.
    fn load(&mut self, t: f64) {
        let w = &self.walker;
        let pos = (w.start * self.length_m + w.speed_m_s * t).clamp(0.0, self.length_m);
        // With no arrival time the weight is on all along (during the settle too).
        let arrival = if w.arrive_s <= 0.0 {
            1.0
        } else {
            let u = (t / w.arrive_s).clamp(0.0, 1.0);
            0.5 - 0.5 * (std::f64::consts::PI * u).cos()
        };
        let weight = arrival
            * w.weight_n
            * (1.0 + w.bob * (2.0 * std::f64::consts::PI * w.step_hz * t).sin());
        // Column coordinate: masses sit at (x + 1)·spacing.
        let col = pos / self.length_m * (self.nx + 1) as f64 - 1.0;
        let x0 = col.floor();
        let frac = col - x0;
        // Across the width: the weight shifts from foot to foot, one sway cycle per
        // two footfalls; split between the two nearest rows.
        let side = 0.5 + w.sway * (std::f64::consts::PI * w.step_hz * t).sin();
        let row = side * (self.ny - 1) as f64;
        let y0 = row.floor();
        let yfrac = row - y0;
        let split = |i: usize, at: f64, frac: f64| {
            if i as f64 == at {
                1.0 - frac
            } else if i as f64 == at + 1.0 {
                frac
            } else {
                0.0
            }
        };
        // Along the length: a cubic B-spline footprint over four masses, so the load
        // moves from mass to mass with a continuous rate (a two-mass split would
        // click at every mass it passes).
        let t = frac;
        let spline = [
            (1.0 - t).powi(3) / 6.0,
            (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0,
            (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0,
            t * t * t / 6.0,
        ];
        for x in 0..self.nx {
            let k = x as f64 - (x0 - 1.0);
            let share = if (0.0..4.0).contains(&k) {
                spline[k as usize]
            } else {
                0.0
            };
            for y in 0..self.ny {
                let f = -weight * share * split(y, y0, yfrac);
                self.net.set_force(x * self.ny + y, f);
            }
        }
    }

    /// Let the structure settle under the walker on its way in: the 0.1 s before the
    /// clip, with every velocity scaled by up to 0.99 per sample (about ζ = 0.4 on a
    /// 90 Hz lowest mode), the extra damping fading out so that releasing it excites
    /// nothing. The load is already moving and bobbing when the clip starts, so the
    /// start is not a step in its rate.
    fn settle(&mut self) {
        let frames = (SETTLE_S * self.rate) as usize;
        for i in 0..frames {
            self.load((i as f64 - frames as f64) / self.rate);
            self.net.step();
            let keep = 1.0 - 0.01 * (1.0 - i as f64 / frames as f64).powi(2);
            for m in 0..self.net.len() {
                let (u, v) = (self.net.positions()[m], self.net.velocities()[m]);
                self.net.set_state(m, u, keep * v);
            }
        }
        self.prev_v.copy_from_slice(self.net.velocities());
    }

    fn process(&mut self, out: &mut [f32]) {
        let k = self.rate;
        // DC blocker pole (≈ 10 Hz at 48 kHz).
        let r = 1.0 - 2.0 * std::f64::consts::PI * 10.0 / k;
        for o in out.iter_mut() {
            self.load(self.frame as f64 / k);
            self.net.step();
            self.frame += 1;
            let mut acc = 0.0;
            for (i, (&v, pv)) in self
                .net
                .velocities()
                .iter()
                .zip(self.prev_v.iter_mut())
                .enumerate()
            {
                acc += self.pickup[i] * (v - *pv) * k;
                *pv = v;
            }
            let y = acc - self.dc_x + r * self.dc_y;
            self.dc_x = acc;
            self.dc_y = if y.abs() < 1e-30 { 0.0 } else { y };
            // The clip joins a creak already under way: fade in over 5 ms.
            let fade = (self.frame as f64 / (FADE_IN_S * k)).min(1.0);
            *o = (y * 1e-3 * fade) as f32;
        }
    }
}
