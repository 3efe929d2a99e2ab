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
//! random numbers. Draft and game also take the walker's sines from phasors and
//! sum the pick-up in lanes (a few ulps from the reference's `sin` and serial sum).
//!
//! A break's splinter burst acts on the broken spring's two ends as the burst
//! itself, on top of whatever external forces are set (the walker's, every sample).

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};
use crate::clip::Clip;
use crate::Quality;

mod lattice;
mod network;

pub use lattice::Grid;
pub use network::{
    Friction, Integrator, Network, NetworkSpec, SpringSpec, Stepping, SAFE_OMEGA_DT,
};

/// ω_max·h the reference tier's trapezoidal rule sub-steps to (for accuracy).
const REFERENCE_OMEGA_DT: f64 = 0.5;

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
                grid: Some(Grid { nx, ny }),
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

    /// The running state of a render: the network, its splinter burst and pick-up
    /// gains drawn from `rng` (the same draws at every tier).
    fn state(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<State, Problem> {
        let rate = ctx.sample_rate;
        // The splinter burst, then the pickup gains.
        let snap: Vec<f64> = (0..(SNAP_S * rate) as usize)
            .map(|_| 2.0 * rng.random::<f64>() - 1.0)
            .collect();
        let (net, st) = self.network(ctx, snap)?;
        let pickup: Vec<f64> = (0..net.len()).map(|_| 0.5 + rng.random::<f64>()).collect();
        let fast = ctx.quality != Quality::Reference;
        let w = &self.walker;
        Ok(State {
            fast,
            avx2: cfg!(target_arch = "x86_64") && crate::dsp::simd::Isa::Avx2.is_supported(),
            // θ = π·step_hz·t: the sway is sin θ, the bob sin 2θ.
            stride: Phasor::new(std::f64::consts::PI * w.step_hz / rate),
            arrival: Phasor::new(std::f64::consts::PI / (w.arrive_s.max(1e-9) * rate)),
            window: (0, st.nx),
            prev_v: vec![0.0; net.len()],
            forces: vec![0.0; net.len()],
            columns: vec![0.0; st.nx],
            rows: vec![0.0; st.ny],
            arrived: 0.5 - 0.5 * std::f64::consts::PI.cos(),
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
        })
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
        let mut state = self.state(ctx, rng)?;
        // Settle under the walker's weight first, so the render starts with the load on.
        state.settle();
        let rate = ctx.sample_rate;
        let mut out = vec![0.0f32; ctx.frames()];
        for block in out.chunks_mut(BLOCK) {
            state.process(block);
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

/// Samples between exact anchors of a [`Phasor`].
const ANCHOR: i64 = 256;

/// sin and cos of `step·n` for consecutive samples n, by rotating the last pair by
/// `step` (four products instead of a libm call), re-anchored on the exact values
/// every [`ANCHOR`] samples and whenever n does not follow the last one, so that
/// the rounding a rotation adds (a few ulps per sample) never accumulates past
/// ~`ANCHOR` ulps (about 1e-13 relative).
#[derive(Debug, Clone, Copy)]
struct Phasor {
    /// The last sample given, and its sin and cos.
    n: i64,
    sin: f64,
    cos: f64,
    step_sin: f64,
    step_cos: f64,
}

impl Phasor {
    fn new(step: f64) -> Self {
        let (step_sin, step_cos) = step.sin_cos();
        Self {
            n: i64::MIN,
            sin: 0.0,
            cos: 1.0,
            step_sin,
            step_cos,
        }
    }

    /// sin and cos at sample `n`; `angle` gives `step·n` (as the exact form computes
    /// it) when the phasor anchors.
    #[inline(always)]
    fn at(&mut self, n: i64, angle: impl FnOnce() -> f64) -> (f64, f64) {
        if n != self.n.wrapping_add(1) || n.rem_euclid(ANCHOR) == 0 {
            (self.sin, self.cos) = angle().sin_cos();
        } else {
            let (s, c) = (self.sin, self.cos);
            self.sin = s * self.step_cos + c * self.step_sin;
            self.cos = c * self.step_cos - s * self.step_sin;
        }
        self.n = n;
        (self.sin, self.cos)
    }
}

/// The pick-up sum `Σ p·(v − pv)` in four lanes (mass i in lane i mod 4), the lanes
/// added pairwise at the end, and `pv ← v`: four independent add chains instead of
/// one, and a loop the compiler vectorises. Rounds differently from the serial sum
/// (the reference tier's); [`pickup_lanes_scalar`] is its plain form.
#[inline(always)]
fn pickup_lanes(v: &[f64], pv: &mut [f64], p: &[f64]) -> f64 {
    let mut lane = [0.0f64; 4];
    let (v4, vr) = v.as_chunks::<4>();
    let (pv4, pvr) = pv.as_chunks_mut::<4>();
    let (p4, pr) = p.as_chunks::<4>();
    for ((v, pv), p) in v4.iter().zip(pv4.iter_mut()).zip(p4) {
        for j in 0..4 {
            lane[j] += p[j] * (v[j] - pv[j]);
        }
        *pv = *v;
    }
    for (j, ((v, pv), p)) in vr.iter().zip(pvr.iter_mut()).zip(pr).enumerate() {
        lane[j] += p * (v - *pv);
        *pv = *v;
    }
    (lane[0] + lane[1]) + (lane[2] + lane[3])
}

/// [`pickup_lanes`] written out mass by mass (its test's reference).
#[cfg(test)]
fn pickup_lanes_scalar(v: &[f64], pv: &mut [f64], p: &[f64]) -> f64 {
    let mut lane = [0.0f64; 4];
    for i in 0..v.len() {
        lane[i % 4] += p[i] * (v[i] - pv[i]);
    }
    pv.copy_from_slice(v);
    (lane[0] + lane[1]) + (lane[2] + lane[3])
}

/// A network under a walker, heard as the pickup-weighted acceleration of its masses
/// (a small radiator's pressure follows its volume acceleration).
///
/// The draft and game tiers (`fast`) take the walker's sines from phasors and the
/// pick-up sum in lanes; the reference tier calls `sin`/`cos` and sums serially.
/// Both set the walker's forces on the columns its footprint covers now or covered
/// at the last sample only (the others' force is 0 and stays so), which gives the
/// same forces as setting every mass.
struct State {
    fast: bool,
    /// Whether `settle` and `process` run their AVX2 builds (where the CPU has it).
    avx2: bool,
    /// The walker's stride (θ = π·step_hz·t) and arrival (π·t/arrive_s) at the fast
    /// tiers.
    stride: Phasor,
    arrival: Phasor,
    /// Columns `lo..hi` the footprint covered at the last `load`.
    window: (usize, usize),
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
    /// Scratch of `load`: the force on each mass, the footprint's share of each
    /// column and row.
    forces: Vec<f64>,
    columns: Vec<f64>,
    rows: Vec<f64>,
    /// The arrival ramp once the walker is on (`0.5 − 0.5·cos π`, computed once).
    arrived: f64,
}

impl State {
    /// Apply the walker's weight at time `t` (s): spread along the length over the
    /// nearest columns and split between the nearest rows.
    ///
    /// Every mass's force is `−weight · column share · row share`, set in one pass
    /// ([`Network::set_forces`]); the shares are zero outside the footprint. A
    /// splinter burst the network is applying stays on top of these forces.
    #[inline(always)]
    fn load(&mut self, n: i64) {
        let t = n as f64 / self.rate;
        let w = &self.walker;
        let pos = (w.start * self.length_m + w.speed_m_s * t).clamp(0.0, self.length_m);
        // With no arrival time the weight is on all along (during the settle too).
        let arrival = if w.arrive_s <= 0.0 {
            1.0
        } else {
            let u = (t / w.arrive_s).clamp(0.0, 1.0);
            // The ends need no cosine: cos 0 = 1 exactly, and cos π once.
            if u == 1.0 {
                self.arrived
            } else if u == 0.0 {
                0.0
            } else if self.fast {
                let arrive_s = w.arrive_s;
                let (_, c) = self.arrival.at(n, || std::f64::consts::PI * (t / arrive_s));
                0.5 - 0.5 * c
            } else {
                0.5 - 0.5 * (std::f64::consts::PI * u).cos()
            }
        };
        // sin θ and sin 2θ = 2·sin θ·cos θ, θ = π·step_hz·t.
        let (sin_half, sin_step) = if self.fast {
            let step_hz = w.step_hz;
            let (s, c) = self.stride.at(n, || std::f64::consts::PI * step_hz * t);
            (s, 2.0 * s * c)
        } else {
            (
                (std::f64::consts::PI * w.step_hz * t).sin(),
                (2.0 * std::f64::consts::PI * w.step_hz * t).sin(),
            )
        };
        let weight = arrival * w.weight_n * (1.0 + w.bob * sin_step);
        // Column coordinate: masses sit at (x + 1)·spacing.
        let col = pos / self.length_m * (self.nx + 1) as f64 - 1.0;
        let x0 = col.floor();
        let frac = col - x0;
        // Across the width: the weight shifts from foot to foot, one sway cycle per
        // two footfalls; split between the two nearest rows. (One row: row 0 takes
        // it all, and the sway is not computed: `side · 0` is 0 for any side.)
        let row = if self.ny > 1 {
            let side = 0.5 + w.sway * sin_half;
            side * (self.ny - 1) as f64
        } else {
            0.0
        };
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
        for (y, r) in self.rows.iter_mut().enumerate() {
            *r = split(y, y0, yfrac);
        }
        // Along the length: a cubic B-spline footprint over four masses, so the load
        // moves from mass to mass with a continuous rate (a two-mass split would
        // click at every mass it passes). Column x0 − 1 + j takes weight j.
        let t = frac;
        let spline = [
            (1.0 - t).powi(3) / 6.0,
            (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0,
            (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0,
            t * t * t / 6.0,
        ];
        // The columns it covers now, and those it covered at the last sample (whose
        // force goes back to 0).
        let nx = self.nx;
        let lo = ((x0 - 1.0).max(0.0) as usize).min(nx);
        let hi = ((x0 + 3.0).max(0.0) as usize).min(nx);
        let (lo_was, hi_was) = self.window;
        let (from, to) = (lo.min(lo_was), hi.max(hi_was));
        self.window = (lo, hi);
        self.columns[from..to].fill(0.0);
        for (j, s) in spline.iter().enumerate() {
            let x = x0 - 1.0 + j as f64;
            if x >= 0.0 && x < nx as f64 {
                self.columns[x as usize] = *s;
            }
        }
        let ny = self.ny;
        let forces = &mut self.forces[from * ny..to * ny];
        for (f, share) in forces.chunks_exact_mut(ny).zip(&self.columns[from..to]) {
            for (f, r) in f.iter_mut().zip(&self.rows) {
                *f = -weight * share * r;
            }
        }
        self.net.set_forces_from(from * ny, forces);
    }

    /// Let the structure settle under the walker on its way in: the 0.1 s before the
    /// clip, with every velocity scaled by up to 0.99 per sample (about ζ = 0.4 on a
    /// 90 Hz lowest mode), the extra damping fading out so that releasing it excites
    /// nothing. The load is already moving and bobbing when the clip starts, so the
    /// start is not a step in its rate.
    fn settle(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where the CPU runs AVX2.
            unsafe { self.settle_avx2() };
            return;
        }
        self.settle_body();
    }

    /// [`State::settle`] compiled for AVX2 (see [`State::process_avx2`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn settle_avx2(&mut self) {
        self.settle_body();
    }

    #[inline(always)]
    fn settle_body(&mut self) {
        let frames = (SETTLE_S * self.rate) as usize;
        for i in 0..frames {
            self.load(i as i64 - frames as i64);
            self.net.step();
            let keep = 1.0 - 0.01 * (1.0 - i as f64 / frames as f64).powi(2);
            self.net.scale_velocities(keep);
        }
        self.prev_v.copy_from_slice(self.net.velocities());
    }

    fn process(&mut self, out: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where the CPU runs AVX2.
            unsafe { self.process_avx2(out) };
            return;
        }
        self.process_body(out);
    }

    /// [`State::process`] compiled for AVX2: `floor` is one instruction instead of a
    /// libm call, and the walker's and pick-up's loops run wider. No FMA and no
    /// reassociation, so the bits are the baseline build's (a test compares them).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn process_avx2(&mut self, out: &mut [f32]) {
        self.process_body(out);
    }

    #[inline(always)]
    fn process_body(&mut self, out: &mut [f32]) {
        let k = self.rate;
        // DC blocker pole (≈ 10 Hz at 48 kHz).
        let r = 1.0 - 2.0 * std::f64::consts::PI * 10.0 / k;
        for o in out.iter_mut() {
            self.load(self.frame as i64);
            self.net.step();
            self.frame += 1;
            let acc = if self.fast {
                pickup_lanes(self.net.velocities(), &mut self.prev_v, &self.pickup) * k
            } else {
                let mut acc = 0.0;
                for ((&v, pv), p) in self
                    .net
                    .velocities()
                    .iter()
                    .zip(self.prev_v.iter_mut())
                    .zip(&self.pickup)
                {
                    acc += p * (v - *pv) * k;
                    *pv = v;
                }
                acc
            };
            let y = acc - self.dc_x + r * self.dc_y;
            self.dc_x = acc;
            self.dc_y = if y.abs() < 1e-30 { 0.0 } else { y };
            // The clip joins a creak already under way: fade in over 5 ms.
            let fade = (self.frame as f64 / (FADE_IN_S * k)).min(1.0);
            *o = (y * 1e-3 * fade) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A deterministic sequence in (−0.5, 0.5) (a logistic map).
    fn wobble(seed: f64) -> impl FnMut() -> f64 {
        let mut r = seed;
        move || {
            r = (r * 3.97 * (1.0 - r)).clamp(0.01, 0.99);
            r - 0.5
        }
    }

    #[test]
    fn lane_pickup_agrees_with_its_scalar_form_bit_for_bit_and_the_serial_sum_closely() {
        let mut next = wobble(0.31);
        for n in 1..=64 {
            let v: Vec<f64> = (0..n).map(|_| 0.3 * next()).collect();
            let pv: Vec<f64> = (0..n).map(|_| 0.3 * next()).collect();
            let p: Vec<f64> = (0..n).map(|_| 1.0 + next()).collect();
            let (mut a, mut b) = (pv.clone(), pv.clone());
            let lanes = pickup_lanes(&v, &mut a, &p);
            let scalar = pickup_lanes_scalar(&v, &mut b, &p);
            assert_eq!(lanes.to_bits(), scalar.to_bits(), "{n} masses");
            assert!(a == v && b == v, "{n} masses: the velocities are kept");
            // Against the reference tier's serial sum: only the order of the additions
            // differs, so within a few ulps of the terms' magnitude.
            let terms: Vec<f64> = (0..n).map(|i| p[i] * (v[i] - pv[i])).collect();
            let serial = terms.iter().fold(0.0, |s, t| s + t);
            let scale: f64 = terms.iter().map(|t| t.abs()).sum();
            assert!(
                (lanes - serial).abs() <= 1e-15 * scale * n as f64,
                "{n} masses: {lanes} vs {serial}"
            );
        }
    }

    #[test]
    fn phasor_tracks_the_exact_sines_and_anchors_on_them() {
        let rate = 48_000.0;
        let step = std::f64::consts::PI * 1.8 / rate;
        let mut ph = Phasor::new(step);
        let mut worst = 0.0f64;
        // From the settling (negative samples) through a minute.
        for n in -4800..(60 * 48_000) {
            let t = n as f64 / rate;
            let exact = (std::f64::consts::PI * 1.8 * t).sin_cos();
            let (s, c) = ph.at(n, || std::f64::consts::PI * 1.8 * t);
            worst = worst.max((s - exact.0).abs()).max((c - exact.1).abs());
            if n.rem_euclid(ANCHOR) == 0 {
                assert_eq!((s, c), exact, "sample {n} is an anchor");
            }
        }
        println!("largest error of the rotation: {worst:.2e}");
        // Measured 9.2e-14 (a minute at 1.8 Hz).
        assert!(worst < 2e-13, "the phasor strays {worst:.2e} from sin/cos");
        // A sample that does not follow the last one anchors.
        let (s, _) = ph.at(7, || 7.0 * step);
        assert_eq!(s, (7.0 * step).sin());
    }

    /// The AVX2 build of the walker, pick-up and output loop gives the baseline
    /// build's bits (a creaking 24 × 2 plank and a breaking one, at the game and
    /// reference tiers).
    #[test]
    fn avx2_render_agrees_with_the_baseline_bit_for_bit() {
        let creak = Settings {
            rows: 2,
            ..Settings::default()
        };
        let snap = Settings {
            strain_limit: 0.004,
            weak_strength: 0.175,
            ..Settings::default()
        };
        let mut wide = false;
        for (s, q) in [
            (&creak, Quality::Game),
            (&snap, Quality::Game),
            (&snap, Quality::Reference),
        ] {
            let ctx = SynthContext {
                sample_rate: 48_000.0,
                quality: q,
                seconds: 0.6,
            };
            let outs: Vec<Vec<f32>> = [false, true]
                .iter()
                .map(|&on| {
                    let mut rng = SynthRng::seed_from_u64(9);
                    let mut st = s.state(&ctx, &mut rng).unwrap();
                    st.avx2 &= on;
                    wide |= st.avx2;
                    st.settle();
                    let mut out = vec![0.0f32; ctx.frames()];
                    for block in out.chunks_mut(BLOCK) {
                        st.process(block);
                    }
                    out
                })
                .collect();
            assert!(
                outs[0]
                    .iter()
                    .zip(&outs[1])
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{q:?}: the builds differ"
            );
            assert!(outs[0].iter().any(|&x| x != 0.0), "{q:?}: silent");
        }
        if !wide {
            println!("no AVX2 on this CPU: the baseline build only");
        }
    }

    /// Setting the walker's force only on the columns its footprint covers now or
    /// covered last sample gives the same forces, and the same network, bit for bit,
    /// as setting every mass each sample (the window forced open).
    #[test]
    fn windowed_walker_forces_equal_setting_every_mass() {
        for (preset, rows, q) in [
            (Preset::Plank, 2, Quality::Game),
            (Preset::Plank, 1, Quality::Reference),
            (Preset::RopeBridge, 3, Quality::Draft),
        ] {
            let s = Settings {
                preset,
                rows,
                // Fast enough to cross the plank in the test.
                walker: Walker {
                    start: 0.0,
                    speed_m_s: 5.0,
                    ..Walker::default()
                },
                ..Settings::default()
            };
            let ctx = SynthContext {
                sample_rate: 48_000.0,
                quality: q,
                seconds: 0.5,
            };
            let mut rng = SynthRng::seed_from_u64(3);
            let mut windowed = s.state(&ctx, &mut rng).unwrap();
            let mut rng = SynthRng::seed_from_u64(3);
            let mut full = s.state(&ctx, &mut rng).unwrap();
            let nx = full.nx;
            for n in -4800..24_000 {
                windowed.load(n);
                full.window = (0, nx);
                full.load(n);
                let (a, b) = (windowed.net.forces(), full.net.forces());
                assert!(
                    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{preset:?} {q:?}, sample {n}: forces differ"
                );
                windowed.net.step();
                full.net.step();
                let (a, b) = (windowed.net.positions(), full.net.positions());
                assert!(
                    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{preset:?} {q:?}, sample {n}: positions differ"
                );
            }
            assert!(windowed.window.0 > nx / 2, "the walker crossed the plank");
        }
    }
}
