//! A mass–spring network and its integrators: stability bounds, automatic
//! sub-stepping (or a refusal), stick–slip joints and springs that break.

use serde::{Deserialize, Serialize};

use super::lattice::{Grid, Lattice, Place};
use super::Problem;
use crate::Quality;

/// Largest ω_max·h automatic sub-stepping allows for the explicit integrators.
pub const SAFE_OMEGA_DT: f64 = 1.8;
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
    /// The masses' grid, if they lie on one: the explicit integrators then step the
    /// neighbour springs as arrays ([`Grid`]); `None` for any network.
    pub grid: Option<Grid>,
}

#[derive(Debug, Clone, Copy)]
struct Spring {
    spec: SpringSpec,
    /// Its ends' slots (see [`Network`]'s `u`).
    a: usize,
    b: usize,
    /// Whether the lattice or the per-spring pass computes its force.
    place: Place,
    /// Elongation at which it breaks (strain limit × length, m).
    break_at: f64,
    broken: bool,
}

/// The unbroken springs of the per-spring pass (all of them without a lattice) as
/// structure-of-arrays, in build order (the order each mass sums their forces in):
/// what the per-step loops read, without the spec's options and branches. Ends are
/// slots; the ground is a slot whose displacement and velocity stay exactly 0.0, so
/// a grounded spring computes `u[a] − 0.0` as the spec's form does and needs no
/// branch. A break removes its spring in place.
#[derive(Debug, Clone, Default)]
struct Lines {
    a: Vec<usize>,
    b: Vec<usize>,
    k: Vec<f64>,
    c: Vec<f64>,
    /// Rest offset from sliding (m).
    offset: Vec<f64>,
    /// The alarm's thresholds per entry ([`Alarm`]'s, infinite for a spring that
    /// neither breaks nor slips), so that the acceleration pass, which computes
    /// every elongation anyway, can tell whether any joint slips or breaks.
    break_at: Vec<f64>,
    static_n: Vec<f64>,
    /// The spring each entry is.
    id: Vec<usize>,
    /// Each spring's entry, or [`BROKEN`] (also for a spring in the lattice).
    slot: Vec<usize>,
}

/// The slot of a broken spring.
const BROKEN: usize = usize::MAX;

impl Lines {
    /// Remove the entries of broken springs, keeping the order; allocates nothing.
    fn drop_broken(&mut self, springs: &[Spring]) {
        let mut w = 0;
        for r in 0..self.id.len() {
            let id = self.id[r];
            if springs[id].broken {
                self.slot[id] = BROKEN;
                continue;
            }
            self.a[w] = self.a[r];
            self.b[w] = self.b[r];
            self.k[w] = self.k[r];
            self.c[w] = self.c[r];
            self.offset[w] = self.offset[r];
            self.break_at[w] = self.break_at[r];
            self.static_n[w] = self.static_n[r];
            self.id[w] = id;
            self.slot[id] = w;
            w += 1;
        }
        for v in [&mut self.a, &mut self.b, &mut self.id] {
            v.truncate(w);
        }
        for v in [
            &mut self.k,
            &mut self.c,
            &mut self.offset,
            &mut self.break_at,
            &mut self.static_n,
        ] {
            v.truncate(w);
        }
    }
}

/// A spring that can break or slip, with what its check reads.
#[derive(Debug, Clone, Copy)]
struct Watch {
    spring: usize,
    a: usize,
    b: usize,
    k: f64,
    break_at: f64,
    /// Static and kinetic friction (N); `None` for a spring that only breaks.
    friction: Option<(f64, f64)>,
}

/// The watched springs' thresholds as arrays, for the branch-free test of whether
/// any joint slips or breaks after a step (usually none does). A broken spring's
/// thresholds are infinite, as is the slip threshold of a spring without friction
/// or stiffness, so that they never call for the exact pass.
#[derive(Debug, Clone, Default)]
struct Alarm {
    a: Vec<usize>,
    b: Vec<usize>,
    k: Vec<f64>,
    break_at: Vec<f64>,
    static_n: Vec<f64>,
}

/// A splinter burst under way: the broken spring's ends, the spring's force at the
/// break, how far the burst has run, and the force it adds to the ends now.
#[derive(Debug, Clone, Copy, Default)]
struct Snap {
    /// Whether the slot holds a burst (its force may still be on the ends).
    live: bool,
    a: usize,
    b: Option<usize>,
    amp: f64,
    at: usize,
    /// The burst's force in `force` now: +held on `a`, −held on `b`. Kept so that
    /// each sample replaces it (and setting the external forces keeps it), so that
    /// the ends feel the burst itself rather than its change from the last sample.
    held: f64,
}

/// Whether a network steps with the AVX2 build: with a lattice (whose loops it
/// widens; the per-spring pass gains nothing), where the CPU runs it.
fn lattice_avx2(lattice: bool) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        lattice && crate::dsp::simd::Isa::Avx2.is_supported()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = lattice;
        false
    }
}

/// Up to this many splinter bursts sound at once.
const MAX_SNAPS: usize = 4;

/// A running network. Built once (allocates); [`Network::step`] does not allocate.
///
/// Per-mass state lives in slots: `base` ground slots, the `n` masses in order, then
/// more ground slots (one without a lattice, `base = 0`, the ground at slot `n`;
/// the lattice's `ny` on each side, see `lattice::Lattice`).
#[derive(Debug, Clone)]
pub struct Network {
    integrator: Integrator,
    /// Sub-step in s.
    h: f64,
    substeps: u32,
    omega_max: f64,
    mass: Vec<f64>,
    /// Slot of mass 0.
    base: usize,
    /// Per slot (0 on ground slots).
    inv_mass: Vec<f64>,
    air: f64,
    /// `air · mass`, per slot (the damping force is `(α·m)·v`).
    air_mass: Vec<f64>,
    springs: Vec<Spring>,
    /// The neighbour springs of a grid, for the explicit integrators.
    lattice: Option<Lattice>,
    /// Step with the AVX2 build ([`Network::step_avx2`]): a lattice, on a CPU that
    /// runs it.
    avx2: bool,
    lines: Lines,
    /// Springs that can break or slip (the others need no check after a step).
    watched: Vec<Watch>,
    alarm: Alarm,
    /// Displacements, velocities, external forces and accelerations per slot (on
    /// ground slots `u`, `v` and `force` stay 0.0; `acc` and `rhs[n]` are scratch).
    u: Vec<f64>,
    v: Vec<f64>,
    force: Vec<f64>,
    acc: Vec<f64>,
    /// Verlet: `acc` is stale (state set or a spring broke); force changes and
    /// slips update it in place.
    acc_stale: bool,
    /// Whether the last acceleration pass found a joint that slips or breaks at
    /// the displacements it read ([`Network::alarmed`]'s answer, for Verlet, whose
    /// sub-step ends with that pass).
    alarm_seen: bool,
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
        let lattice = match spec.grid {
            None => None,
            Some(g) => match Lattice::new(g, &spec.springs, n) {
                // The implicit solve has its own spring pass.
                Some(l) if integrator != Integrator::Trapezoidal => Some(l),
                Some(_) => None,
                None => {
                    return Err(Problem::new(
                        "grid",
                        format!("a {} × {} grid does not hold {n} masses", g.nx, g.ny),
                    ))
                }
            },
        };
        let (lattice, places) = match lattice {
            Some((l, p)) => (Some(l), p),
            None => (None, vec![Place::Line; spec.springs.len()]),
        };
        let (base, slots, ground) = match &lattice {
            Some(l) => (l.base(), l.len(), 0),
            None => (0, n + 1, n),
        };
        let slot = |i: usize| i + base;
        let bw = spec
            .springs
            .iter()
            .filter_map(|s| s.b.map(|b| b.abs_diff(s.a)))
            .max()
            .unwrap_or(0);
        let springs: Vec<Spring> = spec
            .springs
            .iter()
            .zip(&places)
            .map(|(&spec, &place)| Spring {
                spec,
                a: slot(spec.a),
                b: spec.b.map_or(ground, slot),
                place,
                break_at: spec.strain_limit * spec.length_m,
                broken: false,
            })
            .collect();
        let listed: Vec<&Spring> = springs.iter().filter(|s| s.place == Place::Line).collect();
        let mut entry = vec![BROKEN; springs.len()];
        for (e, (id, _)) in springs
            .iter()
            .enumerate()
            .filter(|(_, s)| s.place == Place::Line)
            .enumerate()
        {
            entry[id] = e;
        }
        let lines = Lines {
            a: listed.iter().map(|s| s.a).collect(),
            b: listed.iter().map(|s| s.b).collect(),
            k: listed.iter().map(|s| s.spec.k).collect(),
            c: listed.iter().map(|s| s.spec.c).collect(),
            offset: vec![0.0; listed.len()],
            break_at: listed.iter().map(|s| s.break_at).collect(),
            static_n: listed
                .iter()
                .map(|s| match s.spec.friction {
                    Some(f) if s.spec.k > 0.0 => f.static_n,
                    _ => f64::INFINITY,
                })
                .collect(),
            id: springs
                .iter()
                .enumerate()
                .filter(|(_, s)| s.place == Place::Line)
                .map(|(i, _)| i)
                .collect(),
            slot: entry,
        };
        let watched: Vec<Watch> = springs
            .iter()
            .enumerate()
            .filter(|(_, s)| s.spec.strain_limit.is_finite() || s.spec.friction.is_some())
            .map(|(i, s)| Watch {
                spring: i,
                a: s.a,
                b: s.b,
                k: s.spec.k,
                break_at: s.break_at,
                friction: s.spec.friction.map(|f| (f.static_n, f.kinetic_n)),
            })
            .collect();
        let alarm = Alarm {
            a: watched.iter().map(|w| w.a).collect(),
            b: watched.iter().map(|w| w.b).collect(),
            k: watched.iter().map(|w| w.k).collect(),
            break_at: watched.iter().map(|w| w.break_at).collect(),
            static_n: watched
                .iter()
                .map(|w| match w.friction {
                    Some((static_n, _)) if w.k > 0.0 => static_n,
                    _ => f64::INFINITY,
                })
                .collect(),
        };
        let per_slot = |f: &dyn Fn(f64) -> f64| {
            let mut x = vec![0.0; slots];
            for (x, &m) in x[base..].iter_mut().zip(&spec.masses) {
                *x = f(m);
            }
            x
        };
        let mut net = Self {
            integrator,
            h,
            substeps,
            omega_max,
            mass: spec.masses.clone(),
            base,
            inv_mass: per_slot(&|m| 1.0 / m),
            air: spec.air_damping,
            air_mass: per_slot(&|m| spec.air_damping * m),
            springs,
            avx2: lattice_avx2(lattice.is_some()),
            lattice,
            lines,
            watched,
            alarm,
            u: vec![0.0; slots],
            v: vec![0.0; slots],
            force: vec![0.0; slots],
            acc: vec![0.0; slots],
            acc_stale: true,
            alarm_seen: false,
            bw,
            chol: if integrator == Integrator::Trapezoidal {
                vec![0.0; n * (bw + 1)]
            } else {
                Vec::new()
            },
            inv_diag: vec![0.0; n],
            rhs: vec![0.0; n + 1],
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
        self.mass.len()
    }

    /// A network always has masses; for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.mass.is_empty()
    }

    /// Displacements in m.
    pub fn positions(&self) -> &[f64] {
        &self.u[self.base..self.base + self.mass.len()]
    }

    /// Velocities in m/s.
    pub fn velocities(&self) -> &[f64] {
        &self.v[self.base..self.base + self.mass.len()]
    }

    /// The force acting on each mass now, in N: the external force as set, plus any
    /// splinter burst of a recent break on the broken spring's ends.
    pub fn forces(&self) -> &[f64] {
        &self.force[self.base..self.base + self.mass.len()]
    }

    /// Scale every velocity by `keep`. The stored acceleration stays: Verlet's is
    /// that of the last half-step velocity, which this does not touch (recomputing
    /// it would cost a second spring pass per sample while a patch settles), and the
    /// other schemes compute theirs afresh each step.
    pub fn scale_velocities(&mut self, keep: f64) {
        let (b0, n) = (self.base, self.mass.len());
        for v in &mut self.v[b0..b0 + n] {
            *v *= keep;
        }
    }

    /// Set the external force on every mass (N; `f` holds one per mass), held until
    /// changed: [`Network::set_force`] for each, in one pass. A splinter burst under
    /// way keeps acting on top.
    pub fn set_forces(&mut self, f: &[f64]) {
        let n = self.mass.len();
        self.set_forces_from(0, &f[..n]);
    }

    /// Set the external force on masses `first..first + f.len()` (N), held until
    /// changed; the others keep theirs. A splinter burst under way keeps acting on
    /// top.
    ///
    /// # Panics
    /// If the masses named do not exist.
    pub fn set_forces_from(&mut self, first: usize, f: &[f64]) {
        let (b0, n) = (self.base, self.mass.len());
        assert!(first + f.len() <= n, "set_forces_from past the last mass");
        let (lo, hi) = (b0 + first, b0 + first + f.len());
        for (((f, force), acc), inv) in f
            .iter()
            .zip(&mut self.force[lo..hi])
            .zip(&mut self.acc[lo..hi])
            .zip(&self.inv_mass[lo..hi])
        {
            let df = f - *force;
            *force += df;
            *acc += df * inv;
        }
        // Put back the burst force the loop has just taken off its ends.
        for k in 0..MAX_SNAPS {
            let s = self.snaps[k];
            if !s.live || s.held == 0.0 {
                continue;
            }
            if (first..first + f.len()).contains(&s.a) {
                self.add_force(s.a, s.held);
            }
            if let Some(b) = s.b.filter(|b| (first..first + f.len()).contains(b)) {
                self.add_force(b, -s.held);
            }
        }
    }

    /// Set the initial displacement and velocity of mass `i`.
    pub fn set_state(&mut self, i: usize, u: f64, v: f64) {
        let (b0, n) = (self.base, self.mass.len());
        self.u[b0..b0 + n][i] = u;
        self.v[b0..b0 + n][i] = v;
        self.acc_stale = true;
    }

    /// Set the external force on mass `i` (N), held until changed. A splinter burst
    /// under way keeps acting on top.
    pub fn set_force(&mut self, i: usize, f: f64) {
        let (b0, n) = (self.base, self.mass.len());
        self.add_force(i, f + self.burst_on(i) - self.force[b0..b0 + n][i]);
    }

    /// Add `df` N to the external force on mass `i`. The stored acceleration is
    /// linear in the force, so it is updated in place rather than recomputed.
    fn add_force(&mut self, i: usize, df: f64) {
        let (b0, n) = (self.base, self.mass.len());
        self.force[b0..b0 + n][i] += df;
        self.acc[b0..b0 + n][i] += df * self.inv_mass[b0 + i];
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
            .zip(&self.v[self.base..])
            .map(|(m, v)| 0.5 * m * v * v)
            .sum();
        let elastic: f64 = self
            .springs
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.broken)
            .map(|(i, s)| {
                let e = self.elongation(i);
                0.5 * s.spec.k * e * e
            })
            .sum();
        kinetic + elastic
    }

    /// Elongation of unbroken spring `i` about its slid rest offset.
    fn elongation(&self, i: usize) -> f64 {
        let s = &self.springs[i];
        self.u[s.a] - self.u[s.b] - self.offset(i)
    }

    /// Rest offset of spring `i` from sliding (0 for a spring in the lattice, which
    /// has no friction, and for a broken one).
    fn offset(&self, i: usize) -> f64 {
        let l = &self.lines;
        l.offset.get(l.slot[i]).copied().unwrap_or(0.0)
    }

    /// With a lattice: one acceleration pass at the current state, and each mass's
    /// acceleration and external force (for the lattice's tests).
    #[cfg(test)]
    pub(super) fn lattice_pass(&mut self) -> Option<(Vec<f64>, Vec<f64>)> {
        self.lattice.as_ref()?;
        self.accelerations();
        let (b0, n) = (self.base, self.mass.len());
        Some((
            self.acc[b0..b0 + n].to_vec(),
            self.force[b0..b0 + n].to_vec(),
        ))
    }

    /// Advance by one output sample. Real-time safe: no allocation.
    pub fn step(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only when the CPU runs AVX2.
            unsafe { self.step_avx2() };
            return;
        }
        self.step_body();
    }

    /// [`Network::step`] compiled for AVX2: the lattice's loops over slots run four
    /// lanes wide. No FMA, and the loops are element-wise, so every bit is the
    /// baseline build's (a test steps both and compares).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn step_avx2(&mut self) {
        self.step_body();
    }

    /// Turn the AVX2 build of the step off (or on, where the CPU runs it); whether
    /// it is on.
    #[cfg(test)]
    pub(super) fn use_avx2(&mut self, on: bool) -> bool {
        self.avx2 = on && lattice_avx2(self.lattice.is_some());
        self.avx2
    }

    #[inline(always)]
    fn step_body(&mut self) {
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
        let (b0, n) = (self.base, self.mass.len());
        // Velocities of a network at rest decay towards denormals: zero them first,
        // then check both displacement and velocity, in one pass. Folded without an
        // early exit (and `|`, not `||`) so that the loop vectorises.
        let bad = |x: f64| !x.is_finite() | (x.abs() >= DIVERGED);
        let mut out = false;
        for (u, v) in self.u[b0..b0 + n].iter().zip(&mut self.v[b0..b0 + n]) {
            if v.abs() < TINY_SPEED {
                *v = 0.0;
            }
            out |= bad(*u) | bad(*v);
        }
        if out {
            self.u.fill(0.0);
            self.v.fill(0.0);
            self.diverged = true;
        }
    }

    /// Accelerations at (u, v) into `acc`. Without a lattice each mass sums its
    /// spring forces in build order, as the springs' own loop does; with one, the
    /// lattice's sums first, then the per-spring pass's in build order.
    #[inline(always)]
    fn accelerations(&mut self) {
        let (b0, n, len) = (self.base, self.mass.len(), self.u.len());
        let mut any = false;
        if let Some(lattice) = &mut self.lattice {
            any =
                lattice.accelerations(&self.u, &self.v, &self.force, &self.air_mass, &mut self.acc);
        } else {
            for (((a, f), am), vi) in self.acc[..n]
                .iter_mut()
                .zip(&self.force)
                .zip(&self.air_mass)
                .zip(&self.v[..n])
            {
                *a = f - am * vi;
            }
        }
        let (u, v, acc) = (&self.u[..len], &self.v[..len], &mut self.acc[..len]);
        let l = &self.lines;
        let limits = l.break_at.iter().zip(&l.static_n);
        for (((((&a, &b), k), c), offset), (break_at, static_n)) in
            l.a.iter()
                .zip(&l.b)
                .zip(&l.k)
                .zip(&l.c)
                .zip(&l.offset)
                .zip(limits)
        {
            assert!(a < len && b < len);
            // SAFETY: just checked: `u`, `v` and `acc` hold `len` entries. (The check
            // is one compare per spring where indexing would make six, in the
            // network's hottest loop; `new` refuses springs naming a mass that does
            // not exist, so it never fails.)
            let (ua, ub, va, vb) = unsafe {
                (
                    *u.get_unchecked(a),
                    *u.get_unchecked(b),
                    *v.get_unchecked(a),
                    *v.get_unchecked(b),
                )
            };
            let e = ua - ub - offset;
            // The alarm's test, on the elongation it would compute itself.
            any |= (e.abs() > *break_at) | ((k * e).abs() > *static_n);
            let f = k * e + c * (va - vb);
            // SAFETY: as above. The ground's entry is scratch.
            unsafe {
                *acc.get_unchecked_mut(a) -= f;
                *acc.get_unchecked_mut(b) += f;
            }
        }
        for (a, im) in self.acc[b0..b0 + n].iter_mut().zip(&self.inv_mass[b0..]) {
            *a *= im;
        }
        self.alarm_seen = any;
    }

    #[inline(always)]
    fn explicit_euler(&mut self) {
        self.accelerations();
        let (h, b0, n) = (self.h, self.base, self.mass.len());
        let acc = &self.acc[b0..b0 + n];
        for ((u, v), a) in self.u[b0..b0 + n]
            .iter_mut()
            .zip(&mut self.v[b0..b0 + n])
            .zip(acc)
        {
            *u += h * *v;
            *v += h * a;
        }
    }

    #[inline(always)]
    fn symplectic_euler(&mut self) {
        self.accelerations();
        let (h, b0, n) = (self.h, self.base, self.mass.len());
        let acc = &self.acc[b0..b0 + n];
        for ((u, v), a) in self.u[b0..b0 + n]
            .iter_mut()
            .zip(&mut self.v[b0..b0 + n])
            .zip(acc)
        {
            *v += h * a;
            *u += h * *v;
        }
    }

    #[inline(always)]
    fn verlet(&mut self) {
        if self.acc_stale {
            self.accelerations();
            self.acc_stale = false;
        }
        let (h, b0, n) = (self.h, self.base, self.mass.len());
        // `0.5 * h * a` rounds as (0.5·h)·a.
        let half = 0.5 * h;
        let acc = &self.acc[b0..b0 + n];
        for ((u, v), a) in self.u[b0..b0 + n]
            .iter_mut()
            .zip(&mut self.v[b0..b0 + n])
            .zip(acc)
        {
            *v += half * a;
            *u += h * *v;
        }
        // Damping sees the half-step velocity (the scheme stays explicit).
        self.accelerations();
        for (v, a) in self.v[b0..b0 + n].iter_mut().zip(&self.acc[b0..b0 + n]) {
            *v += half * a;
        }
    }

    /// (M + h/2·C + h²/4·K)·v1 = M·v0 − h/2·C·v0 − h·K·(u0 + h/4·v0) + h·f, then
    /// u1 = u0 + h/2·(v0 + v1). `f` includes the slid rest offsets.
    fn trapezoidal(&mut self) {
        let (h, n) = (self.h, self.mass.len());
        for i in 0..n {
            self.rhs[i] = self.mass[i] * self.v[i] * (1.0 - 0.5 * h * self.air) + h * self.force[i];
        }
        let l = &self.lines;
        for s in 0..l.id.len() {
            let (a, b) = (l.a[s], l.b[s]);
            let du = self.u[a] - self.u[b];
            let dv = self.v[a] - self.v[b];
            let f = h * (l.k[s] * (du + 0.25 * h * dv - l.offset[s]) + 0.5 * l.c[s] * dv);
            self.rhs[a] -= f;
            // The ground's entry (b = n) is scratch.
            self.rhs[b] += f;
        }
        self.solve();
        for i in 0..n {
            self.u[i] += 0.5 * h * (self.v[i] + self.rhs[i]);
            self.v[i] = self.rhs[i];
        }
    }

    /// Factor the trapezoidal system matrix (banded Cholesky, in place).
    fn factor(&mut self) {
        if self.integrator != Integrator::Trapezoidal {
            return;
        }
        let (n, bw, h) = (self.mass.len(), self.bw, self.h);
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
        let (n, bw) = (self.mass.len(), self.bw);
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

    /// Whether any watched spring would slip or break now: the exact pass's tests
    /// (`|e| > break_at`, `|k·e| > static_n`), without its branches.
    fn alarmed(&self) -> bool {
        let (u, al, l) = (&self.u, &self.alarm, &self.lines);
        let ends = al.a.iter().zip(&al.b).zip(&self.watched);
        let limits = al.k.iter().zip(&al.break_at).zip(&al.static_n);
        let mut any = false;
        for (((&a, &b), j), ((&k, &break_at), &static_n)) in ends.zip(limits) {
            // A broken spring's thresholds are infinite: any offset does (and one in
            // the lattice has none).
            let offset = l.offset.get(l.slot[j.spring]).copied().unwrap_or(0.0);
            let e = u[a] - u[b] - offset;
            any |= (e.abs() > break_at) | ((k * e).abs() > static_n);
        }
        any
    }

    /// Stick–slip and breaking, after each sub-step.
    fn joints(&mut self) {
        // Verlet's sub-step ends with an acceleration pass at the displacements the
        // alarm would read, which has answered it already: one pass over the
        // springs per sub-step instead of two.
        let alarmed = if self.integrator == Integrator::Verlet {
            self.alarm_seen
        } else {
            self.alarmed()
        };
        if !alarmed {
            return;
        }
        let mut refactor = false;
        for w in 0..self.watched.len() {
            let j = self.watched[w];
            if self.springs[j.spring].broken {
                continue;
            }
            let e = self.u[j.a] - self.u[j.b] - self.offset(j.spring);
            if e.abs() > j.break_at {
                self.springs[j.spring].broken = true;
                if let Some(lattice) = &mut self.lattice {
                    lattice.cut(self.springs[j.spring].place);
                }
                self.alarm.break_at[w] = f64::INFINITY;
                self.alarm.static_n[w] = f64::INFINITY;
                self.breaks += 1;
                refactor = true;
                let spec = self.springs[j.spring].spec;
                if let Some(slot) = self
                    .snaps
                    .iter_mut()
                    .find(|x| !x.live && !self.snap_noise.is_empty())
                {
                    *slot = Snap {
                        live: true,
                        a: spec.a,
                        b: spec.b,
                        amp: spec.k * e.abs(),
                        at: 0,
                        held: 0.0,
                    };
                }
                continue;
            }
            if let Some((static_n, kinetic_n)) = j.friction {
                let f = j.k * e;
                if f.abs() > static_n && j.k > 0.0 {
                    let ds = e - e.signum() * kinetic_n / j.k;
                    self.lines.offset[self.lines.slot[j.spring]] += ds;
                    self.slips += 1;
                    // Sliding the rest offset by ds changes the spring force by k·ds.
                    let df = j.k * ds;
                    self.acc[j.a] += df * self.inv_mass[j.a];
                    if self.springs[j.spring].spec.b.is_some() {
                        self.acc[j.b] -= df * self.inv_mass[j.b];
                    }
                }
            }
        }
        if refactor {
            self.lines.drop_broken(&self.springs);
            self.acc_stale = true;
            self.factor();
        }
    }

    /// The splinter bursts of recent breaks, as forces on the broken spring's ends
    /// (on top of the external forces, for this output sample): each sample's burst
    /// force replaces the last one's, and the sample after a burst ends takes its
    /// force off.
    fn apply_snaps(&mut self) {
        let len = self.snap_noise.len();
        for k in 0..MAX_SNAPS {
            let s = self.snaps[k];
            if !s.live {
                continue;
            }
            // Decaying quadratically to 0 at the end of the noise.
            let now = if s.at < len {
                let t = 1.0 - s.at as f64 / len as f64;
                s.amp * (t * t) * self.snap_noise[s.at]
            } else {
                0.0
            };
            self.add_force(s.a, now - s.held);
            if let Some(b) = s.b {
                self.add_force(b, s.held - now);
            }
            let slot = &mut self.snaps[k];
            slot.held = now;
            slot.at += 1;
            slot.live = s.at < len;
        }
    }

    /// The splinter bursts' force on mass `i` now (N).
    fn burst_on(&self, i: usize) -> f64 {
        let mut f = 0.0;
        for s in self.snaps.iter().filter(|s| s.live) {
            if s.a == i {
                f += s.held;
            }
            if s.b == Some(i) {
                f -= s.held;
            }
        }
        f
    }
}
