//! Friction: scraping and rolling, a rough surface and stick–slip driving a modal body.
//!
//! **Scrape.** A probe of mass `m` is dragged along a rough surface by a hand moving
//! at `speed_mps`, through a spring `k_d` (with damping). The probe touches the
//! surface through an elasto-plastic bristle of stiffness `σ0`: the bristle deflects
//! elastically until its force reaches the friction limit `μ(v)·F_n` (Coulomb with a
//! Stribeck peak, `μ = μ_k + (μ_s − μ_k)·exp(−(v/v_s)²)`), beyond which it slides.
//! So the probe sticks and slips (squeaks, chatter) or slides smoothly. Riding over
//! the fractal profile `h(x)` it is lifted and dropped, so the normal force is
//! `F_n = N + m·ḧ` (zero where the profile would pull it off).
//!
//! **Roll.** A ball of radius `R` rolls at `speed_mps` over the profile. It cannot
//! follow bumps narrower than its curvature: its contact point follows the upper
//! envelope `s(x) = max_u [h(x+u) − u²/2R]`. The ball's vertical motion under its
//! weight and the load `N` meets the surface through a one-sided spring (a simple
//! impact model), so it may leave the surface and land again on the bumps.
//!
//! In both, the reaction forces drive the body, a `ResonatorBank` (a heavy body:
//! its motion does not feed back into the contact). The body is driven by the rate
//! of change of the force (what a compact radiator radiates), so a static load is
//! silent.
//!
//! **Passivity.** Each contact step is solved implicitly (backward Euler on the
//! springs, the bristle projected onto its friction limit), which is dissipative for
//! any stiffness, mass or normal force: the friction force never does positive work
//! on the sliding motion, and the contact's energy (kinetic, spring, bristle,
//! gravity) rises only by the work of the declared driving motion (the hand, the
//! surface moving under the ball). Every step checks that balance; see
//! [`Passivity`].

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::filters::DcBlocker;
use super::resonator::{ModeSpec, Precision, ResonatorBank};
use super::{Field, Model, Problem, SynthContext, SynthRng, Take};
use crate::clip::Clip;
use crate::Quality;

/// Frames per processing block.
const BLOCK: usize = 256;
/// The body's silent modes are culled every this many frames.
const CULL_EVERY: u64 = 256;
/// Standard gravity, m/s².
const GRAVITY: f64 = 9.81;
/// Most body modes.
pub const MAX_MODES: usize = 64;
/// Most profile grid points (the profile repeats beyond).
const MAX_GRID: usize = 1 << 20;
/// Relative energy excess a step may show from rounding alone.
pub const PASSIVITY_TOLERANCE: f64 = 1e-9;

/// What rubs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Motion {
    /// A probe dragged over the surface (stick–slip friction and roughness).
    #[default]
    Scrape,
    /// A ball rolling over the surface.
    Roll,
}

/// One mode of the body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyMode {
    /// Frequency, 1..=100000 Hz (modes at or above Nyquist are dropped).
    pub freq_hz: f64,
    /// Decay to −60 dB, 0.001..=60 s.
    pub t60_s: f64,
    /// Level (mode shape at the contact and pickup), 0..=100.
    pub gain: f64,
}

/// Settings of the friction model.
///
/// Quality tiers (the contact is the nonlinear part and is sub-stepped; the body
/// force is the mean over the sub-steps):
/// - `draft`: contact at the output rate, f32 body, at most 8 body modes.
/// - `game`: contact at 2× the output rate, f32 body, every mode.
/// - `reference`: contact at 8× the output rate, f64 body, every mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Scrape or roll.
    pub motion: Motion,
    /// Speed of the hand (scrape) or of the ball (roll), 0.001..=20 m/s.
    pub speed_mps: f64,
    /// Speed ramps up and down over this long at the start and end, 0..=10 s.
    pub fade_s: f64,
    /// Normal force pressing the probe or ball onto the surface, 0..=1e7 N.
    pub normal_force_n: f64,
    /// Mass of the probe or ball, 0.0001..=100 kg.
    pub mass_kg: f64,
    /// Stiffness of the spring between hand and probe, 1..=1e10 N/m.
    pub drive_stiffness_n_per_m: f64,
    /// Damping ratio of that spring, 0..=10.
    pub drive_damping: f64,
    /// Tangential stiffness of the contact bristle, 1..=1e13 N/m.
    pub bristle_stiffness_n_per_m: f64,
    /// Static friction coefficient, 0..=5 (≥ `mu_kinetic`).
    pub mu_static: f64,
    /// Kinetic friction coefficient, 0..=5.
    pub mu_kinetic: f64,
    /// Stribeck speed: how fast friction falls from static to kinetic, 1e-5..=10 m/s.
    pub stribeck_mps: f64,
    /// RMS height of the surface profile, 0..=10 mm.
    pub roughness_mm: f64,
    /// Spacing of the finest bumps, 0.01..=100 mm.
    pub grain_mm: f64,
    /// Octaves of bumps above the finest (each twice as wide), 1..=10.
    pub octaves: u32,
    /// Hurst exponent: bump height ∝ width^H, 0..=1 (0: rough, 1: smooth).
    pub hurst: f64,
    /// Radius of the rolling ball, 1..=1000 mm.
    pub ball_radius_mm: f64,
    /// Stiffness of the ball–surface contact, 1e3..=1e13 N/m.
    pub contact_stiffness_n_per_m: f64,
    /// How much the normal force drives the body, 0..=10.
    pub normal_coupling: f64,
    /// How much the friction force drives the body, 0..=10.
    pub tangential_coupling: f64,
    /// Output gain, 0..=1e6.
    pub gain: f64,
    /// The body's modes, 1..=64.
    pub modes: Vec<BodyMode>,
}

impl Default for Settings {
    fn default() -> Self {
        let modes = [
            (310.0, 0.35, 1.0),
            (740.0, 0.3, 0.8),
            (1320.0, 0.25, 0.7),
            (2050.0, 0.2, 0.6),
            (2900.0, 0.15, 0.5),
            (3950.0, 0.12, 0.4),
            (5200.0, 0.1, 0.3),
            (6600.0, 0.08, 0.25),
        ]
        .iter()
        .map(|&(freq_hz, t60_s, gain)| BodyMode {
            freq_hz,
            t60_s,
            gain,
        })
        .collect();
        Self {
            motion: Motion::Scrape,
            speed_mps: 0.3,
            fade_s: 0.1,
            normal_force_n: 3.0,
            mass_kg: 0.05,
            drive_stiffness_n_per_m: 3000.0,
            drive_damping: 0.2,
            bristle_stiffness_n_per_m: 1e5,
            mu_static: 0.6,
            mu_kinetic: 0.35,
            stribeck_mps: 0.02,
            roughness_mm: 0.02,
            grain_mm: 0.5,
            octaves: 6,
            hurst: 0.6,
            ball_radius_mm: 15.0,
            contact_stiffness_n_per_m: 1e7,
            normal_coupling: 1.0,
            tangential_coupling: 0.5,
            gain: 1.0,
            modes,
        }
    }
}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        let mut f = vec![
            Field::new(
                "speed_mps",
                self.speed_mps,
                "m/s",
                (0.001, 20.0),
                "hand or ball speed",
            ),
            Field::new(
                "fade_s",
                self.fade_s,
                "s",
                (0.0, 10.0),
                "speed ramp at start and end",
            ),
            Field::new(
                "normal_force_n",
                self.normal_force_n,
                "N",
                (0.0, 1e7),
                "normal force",
            ),
            Field::new(
                "mass_kg",
                self.mass_kg,
                "kg",
                (1e-4, 100.0),
                "probe or ball mass",
            ),
            Field::new(
                "drive_stiffness_n_per_m",
                self.drive_stiffness_n_per_m,
                "N/m",
                (1.0, 1e10),
                "hand spring",
            ),
            Field::new(
                "drive_damping",
                self.drive_damping,
                "ratio",
                (0.0, 10.0),
                "hand spring damping",
            ),
            Field::new(
                "bristle_stiffness_n_per_m",
                self.bristle_stiffness_n_per_m,
                "N/m",
                (1.0, 1e13),
                "bristle stiffness",
            ),
            Field::new(
                "mu_static",
                self.mu_static,
                "",
                (0.0, 5.0),
                "static friction",
            ),
            Field::new(
                "mu_kinetic",
                self.mu_kinetic,
                "",
                (0.0, 5.0),
                "kinetic friction",
            ),
            Field::new(
                "stribeck_mps",
                self.stribeck_mps,
                "m/s",
                (1e-5, 10.0),
                "Stribeck speed",
            ),
            Field::new(
                "roughness_mm",
                self.roughness_mm,
                "mm",
                (0.0, 10.0),
                "RMS profile height",
            ),
            Field::new(
                "grain_mm",
                self.grain_mm,
                "mm",
                (0.01, 100.0),
                "finest bump spacing",
            ),
            Field::new(
                "octaves",
                f64::from(self.octaves),
                "",
                (1.0, 10.0),
                "octaves of bumps",
            ),
            Field::new(
                "hurst",
                self.hurst,
                "",
                (0.0, 1.0),
                "Hurst exponent of the profile",
            ),
            Field::new(
                "ball_radius_mm",
                self.ball_radius_mm,
                "mm",
                (1.0, 1000.0),
                "ball radius (roll)",
            ),
            Field::new(
                "contact_stiffness_n_per_m",
                self.contact_stiffness_n_per_m,
                "N/m",
                (1e3, 1e13),
                "ball contact stiffness",
            ),
            Field::new(
                "normal_coupling",
                self.normal_coupling,
                "×",
                (0.0, 10.0),
                "normal force into the body",
            ),
            Field::new(
                "tangential_coupling",
                self.tangential_coupling,
                "×",
                (0.0, 10.0),
                "friction force into the body",
            ),
            Field::new("gain", self.gain, "×", (0.0, 1e6), "output gain"),
        ];
        for (i, m) in self.modes.iter().enumerate() {
            f.push(Field::new(
                format!("modes[{i}].freq_hz"),
                m.freq_hz,
                "Hz",
                (1.0, 100_000.0),
                "body mode",
            ));
            f.push(Field::new(
                format!("modes[{i}].t60_s"),
                m.t60_s,
                "s",
                (0.001, 60.0),
                "its decay to −60 dB",
            ));
            f.push(Field::new(
                format!("modes[{i}].gain"),
                m.gain,
                "×",
                (0.0, 100.0),
                "its level",
            ));
        }
        f
    }

    fn check(&self, _ctx: &SynthContext) -> Vec<Problem> {
        let mut out = Vec::new();
        if self.mu_kinetic > self.mu_static {
            out.push(Problem::new("mu_kinetic", "must not exceed mu_static"));
        }
        if self.modes.is_empty() || self.modes.len() > MAX_MODES {
            out.push(Problem::new(
                "modes",
                format!("the body needs 1..={MAX_MODES} modes"),
            ));
        }
        out
    }

    fn render(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        let mut state = FrictionState::new(self, ctx, rng);
        let mut samples = vec![0.0f32; ctx.frames()];
        for block in samples.chunks_mut(BLOCK) {
            state.process(block);
        }
        Ok(vec![Take {
            suffix: None,
            clip: Clip {
                name: "friction".into(),
                sample_rate: ctx.sample_rate,
                channels: vec![samples],
                loop_points: None,
            },
        }])
    }
}

/// The energy balance of a contact so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Passivity {
    /// Contact steps taken.
    pub steps: u64,
    /// Largest `(E' − E − W) / (|E'| + |E| + |W| + tiny)` over all steps: how much
    /// energy a step gained beyond the work of the driving motion (≤ 0 is passive;
    /// rounding gives ~1e-16).
    pub worst_excess: f64,
    /// Total work done by the driving motion, J.
    pub work_j: f64,
    /// Total energy dissipated by friction, plasticity and the integrator, J.
    pub dissipated_j: f64,
    /// Steps whose excess passed [`PASSIVITY_TOLERANCE`]; their bristle or contact
    /// spring was relaxed to remove the gain. Zero unless something is wrong.
    pub corrections: u64,
}

/// A height profile on a regular grid, repeating, read with Catmull–Rom
/// interpolation (smooth slope, so `ḧ` has no spikes at grid points).
#[derive(Debug, Clone)]
struct Profile {
    h: Vec<f64>,
    spacing: f64,
}

impl Profile {
    /// A fractal profile long enough for `path_m`, drawn from `rng`.
    fn fractal(s: &Settings, path_m: f64, rng: &mut SynthRng) -> Self {
        let grain = s.grain_mm * 1e-3;
        let spacing = grain / 8.0;
        let octaves = s.octaves.clamp(1, 10) as usize;
        // A whole number of the widest bumps, so every octave repeats seamlessly.
        let unit = 8usize << (octaves - 1);
        let want = (path_m / spacing).ceil() as usize + 64;
        let n = want
            .div_ceil(unit)
            .max(1)
            .saturating_mul(unit)
            .min(MAX_GRID);
        let mut h = vec![0.0; n];
        for o in 0..octaves {
            let step = 8usize << o;
            let count = n / step;
            let lattice: Vec<f64> = (0..count)
                .map(|_| 2.0 * rng.random::<f64>() - 1.0)
                .collect();
            let amp = 2f64.powf(o as f64 * s.hurst);
            for (j, hj) in h.iter_mut().enumerate() {
                let i = j / step;
                let t = (j % step) as f64 / step as f64;
                let w = t * t * (3.0 - 2.0 * t);
                let a = lattice[i % count];
                let b = lattice[(i + 1) % count];
                *hj += amp * (a + w * (b - a));
            }
        }
        let rms = (h.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        let scale = if rms > 0.0 {
            s.roughness_mm * 1e-3 / rms
        } else {
            0.0
        };
        for x in &mut h {
            *x *= scale;
        }
        Self { h, spacing }
    }

    /// The upper envelope a ball of radius `r` rests on.
    fn ball_envelope(&self, r: f64) -> Self {
        let (lo, hi) = self
            .h
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        let reach = ((2.0 * r * (hi - lo)).sqrt() / self.spacing).ceil() as usize;
        let reach = reach.clamp(1, 128) as isize;
        let n = self.h.len() as isize;
        let h = (0..n)
            .map(|j| {
                (-reach..=reach)
                    .map(|u| {
                        let x = u as f64 * self.spacing;
                        self.h[(j + u).rem_euclid(n) as usize] - x * x / (2.0 * r)
                    })
                    .fold(f64::MIN, f64::max)
            })
            .collect();
        Self {
            h,
            spacing: self.spacing,
        }
    }

    fn at(&self, x_m: f64) -> f64 {
        let n = self.h.len() as i64;
        let u = x_m / self.spacing;
        let i = u.floor();
        let t = u - i;
        let i = i as i64;
        let p = |k: i64| self.h[(i + k).rem_euclid(n) as usize];
        let (p0, p1, p2, p3) = (p(-1), p(0), p(1), p(2));
        p1 + 0.5
            * t
            * (p2 - p0
                + t * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + t * (3.0 * (p1 - p2) + p3 - p0)))
    }
}

/// A running scrape or roll (the model's running state). Allocates only in [`FrictionState::new`].
#[derive(Debug, Clone)]
pub struct FrictionState {
    s: Settings,
    seconds: f64,
    sub_steps: u32,
    dt: f64,
    profile: Profile,
    body: ResonatorBank,
    frame: u64,
    time: f64,
    /// Hand (scrape) or ball centre (roll) position, m.
    drive_x: f64,
    /// Extension of the hand spring (scrape), m, kept as a state of its own so that
    /// the energy check does not lose it to cancellation between two positions.
    stretch: f64,
    /// The body force of the previous output sample.
    last_force: f64,
    /// What the body radiates has no DC: while the probe sticks, the bristle force
    /// ramps, and its constant rate of change would hold the body deflected.
    dc: DcBlocker,
    /// Probe position and velocity (scrape, along the surface) or ball height and
    /// vertical velocity (roll).
    x: f64,
    v: f64,
    /// Bristle deflection (scrape), m.
    z: f64,
    /// Profile heights at the last two steps (scrape: for ḧ; roll: for ṡ).
    h1: f64,
    h2: f64,
    passivity: Passivity,
}

impl FrictionState {
    /// A state for `ctx`; the surface profile is drawn from `rng`.
    pub fn new(s: &Settings, ctx: &SynthContext, rng: &mut SynthRng) -> Self {
        let (sub_steps, precision, max_modes) = match ctx.quality {
            Quality::Draft => (1, Precision::F32, 8),
            Quality::Game => (2, Precision::F32, MAX_MODES),
            Quality::Reference => (8, Precision::F64, MAX_MODES),
        };
        let path = s.speed_mps * ctx.seconds + 0.01;
        let mut profile = Profile::fractal(s, path, rng);
        if s.motion == Motion::Roll {
            profile = profile.ball_envelope(s.ball_radius_mm * 1e-3);
        }
        let mut body = ResonatorBank::new(ctx.sample_rate, precision);
        let specs: Vec<ModeSpec> = s
            .modes
            .iter()
            .take(max_modes)
            .map(|m| ModeSpec {
                freq_hz: m.freq_hz,
                t60_s: m.t60_s,
                gain: m.gain,
            })
            .collect();
        body.set_modes(&specs);
        let h0 = profile.at(0.0);
        // The ball starts resting on the surface under its load.
        let x = match s.motion {
            Motion::Scrape => 0.0,
            Motion::Roll => {
                h0 - (s.mass_kg * GRAVITY + s.normal_force_n) / s.contact_stiffness_n_per_m
            }
        };
        Self {
            s: s.clone(),
            seconds: ctx.seconds,
            sub_steps,
            dt: 1.0 / (ctx.sample_rate * f64::from(sub_steps)),
            profile,
            body,
            frame: 0,
            time: 0.0,
            drive_x: 0.0,
            stretch: 0.0,
            last_force: 0.0,
            dc: DcBlocker::new(ctx.sample_rate),
            x,
            v: 0.0,
            z: 0.0,
            h1: h0,
            h2: h0,
            passivity: Passivity::default(),
        }
    }

    /// The energy balance so far.
    pub fn passivity(&self) -> Passivity {
        self.passivity
    }

    /// Energy of the body's modes (Σ|z|²), to check that it stays bounded.
    pub fn body_energy(&self) -> f64 {
        self.body.energy()
    }

    /// Driving speed at time `t`: `speed_mps` with smooth ramps at both ends.
    fn drive_speed(&self, t: f64) -> f64 {
        let f = self.s.fade_s;
        if f <= 0.0 {
            return self.s.speed_mps;
        }
        let ramp = |u: f64| {
            let u = u.clamp(0.0, 1.0);
            u * u * (3.0 - 2.0 * u)
        };
        self.s.speed_mps * ramp(t / f) * ramp((self.seconds - t) / f)
    }

    /// Account one step in `p`; true if it gained energy beyond rounding.
    fn record(p: &mut Passivity, before: f64, after: f64, work: f64) -> bool {
        p.steps += 1;
        p.work_j += work;
        let excess = after - before - work;
        p.dissipated_j -= excess.min(0.0);
        let rel = excess / (after.abs() + before.abs() + work.abs() + 1e-300);
        p.worst_excess = p.worst_excess.max(rel);
        rel > PASSIVITY_TOLERANCE
    }

    /// One scrape step; returns the force on the body.
    fn scrape_step(&mut self) -> f64 {
        let s = &self.s;
        let dt = self.dt;
        let m = s.mass_kg;
        let kd = s.drive_stiffness_n_per_m;
        let cd = 2.0 * s.drive_damping * (kd * m).sqrt();
        let k0 = s.bristle_stiffness_n_per_m;
        let vd = self.drive_speed(self.time);
        // Normal force: the load plus what lifting the probe over the profile takes.
        let h0 = self.profile.at(self.x);
        let lift = m * (h0 - 2.0 * self.h1 + self.h2) / (dt * dt);
        let fn_ = (s.normal_force_n + lift).max(0.0);
        let sv = self.v / s.stribeck_mps;
        let mu = s.mu_kinetic + (s.mu_static - s.mu_kinetic) * (-sv * sv).exp();
        let z_max = mu * fn_ / k0;
        let before = self.energy();
        let rhs = m * self.v + dt * (kd * (self.stretch + dt * vd) + cd * vd);
        // Stick (elastic bristle), solved implicitly.
        let mut v = (rhs - dt * k0 * self.z) / (m + dt * dt * (kd + k0) + dt * cd);
        let mut z = self.z + dt * v;
        if z.abs() > z_max {
            // Slip: the bristle sits at its friction limit, on the side it was pushed.
            z = z_max.copysign(z);
            v = (rhs - dt * k0 * z) / (m + dt * dt * kd + dt * cd);
        }
        self.v = v;
        self.z = z;
        self.x += dt * v;
        self.drive_x += dt * vd;
        self.stretch += dt * (vd - v);
        let work = dt * vd * (kd * self.stretch + cd * (vd - v));
        let after = self.energy();
        if Self::record(&mut self.passivity, before, after, work) {
            self.z = 0.0;
            self.passivity.corrections += 1;
        }
        self.h2 = self.h1;
        self.h1 = h0;
        s.normal_coupling * (fn_ - s.normal_force_n) + s.tangential_coupling * k0 * self.z
    }

    /// One roll step; returns the force on the body.
    fn roll_step(&mut self) -> f64 {
        let s = &self.s;
        let dt = self.dt;
        let m = s.mass_kg;
        let kc = s.contact_stiffness_n_per_m;
        let load = m * GRAVITY + s.normal_force_n;
        self.drive_x += dt * self.drive_speed(self.time);
        let surface = self.profile.at(self.drive_x);
        let surface_v = (surface - self.h1) / dt;
        let before = self.energy();
        // In contact (implicit spring); if that would pull, the ball flies.
        let mut v = (m * self.v + dt * (kc * (surface - self.x) - load)) / (m + dt * dt * kc);
        let mut force = kc * (surface - self.x - dt * v);
        if force <= 0.0 {
            v = self.v - dt * load / m;
            force = 0.0;
        }
        self.v = v;
        self.x += dt * v;
        self.h2 = self.h1;
        self.h1 = surface;
        let work = dt * surface_v * force;
        let after = self.energy();
        if Self::record(&mut self.passivity, before, after, work) {
            // Relax the contact spring: put the ball on the surface.
            self.x = self.x.max(surface);
            self.passivity.corrections += 1;
        }
        s.normal_coupling * (force - load)
    }

    /// Energy of the contact: kinetic, springs, bristle, gravity (J).
    fn energy(&self) -> f64 {
        let s = &self.s;
        let kinetic = 0.5 * s.mass_kg * self.v * self.v;
        match s.motion {
            Motion::Scrape => {
                let e = self.stretch;
                kinetic
                    + 0.5 * s.drive_stiffness_n_per_m * e * e
                    + 0.5 * s.bristle_stiffness_n_per_m * self.z * self.z
            }
            Motion::Roll => {
                let d = (self.h1 - self.x).max(0.0);
                let load = s.mass_kg * GRAVITY + s.normal_force_n;
                kinetic + load * self.x + 0.5 * s.contact_stiffness_n_per_m * d * d
            }
        }
    }

    /// Render the next `out.len()` frames into `out` (overwriting it). Real-time
    /// safe: no allocation. The output does not depend on how it is split into
    /// blocks (the body is culled on the state's own frame grid).
    pub fn process(&mut self, out: &mut [f32]) {
        for o in out.iter_mut() {
            let mut sum = 0.0;
            for _ in 0..self.sub_steps {
                sum += match self.s.motion {
                    Motion::Scrape => self.scrape_step(),
                    Motion::Roll => self.roll_step(),
                };
                self.time += self.dt;
            }
            // A compact radiator radiates the rate of change of the force: a static
            // load is silent (and puts no DC into the body).
            let force = sum / f64::from(self.sub_steps);
            let y = self.body.step(self.s.gain * (force - self.last_force));
            *o = self.dc.step(y) as f32;
            self.last_force = force;
            self.frame += 1;
            if self.frame.is_multiple_of(CULL_EVERY) {
                self.body.cull();
            }
        }
    }
}
