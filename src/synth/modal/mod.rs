//! Modal impacts: a body as a set of exact two-pole resonators (material presets for
//! wood, metal, glass, stone and plastic), struck at a position with a force pulse or a
//! nonlinear Hunt–Crossley contact; single hits, footsteps (heel then toe) and
//! fragments (several pieces bouncing with decaying strength).
//!
//! # The body
//!
//! A *shape* gives the modes' frequency ratios and shapes:
//! * `bar` — a free–free Euler–Bernoulli beam: `f_n ∝ β_n²` with `cos β cosh β = 1`
//!   (β = 4.730, 7.853, 10.996, …: ratios 1, 2.757, 5.404, 8.933, …);
//! * `plate` — a simply supported rectangular plate of aspect `a`:
//!   `f_mn ∝ m² + (n/a)²`, mode shape `sin(mπx)·sin(nπy)`;
//! * `shell` — the flexural ring modes of a thin cylindrical shell (a glass, a cup;
//!   Rayleigh): `f_n ∝ n(n²−1)/√(n²+1)` for n = 2, 3, …;
//! * `bell` — the twelve partials of a tuned church bell relative to the prime (hum
//!   0.5, prime 1, tierce 1.2, quint 1.5, nominal 2, …; Rossing, *The Science of
//!   Percussion Instruments*).
//!
//! Strike position weights each mode by its shape at the strike point (bar and plate;
//! shells and bells weigh every mode equally). A higher mode's gain falls as
//! `ratio^−rolloff`. Damping follows Rayleigh's law: the decay rate of a mode at
//! angular frequency ω is `σ(ω) = α + β·ω²` (T60 = ln 1000 / σ), with α and β set
//! from the fundamental's T60 (`decay_s`) and the share of it due to the β term
//! (`hf_damping`). A custom mode list (`modes`) replaces the shape.
//!
//! # The contact
//!
//! * `pulse` — a raised-cosine force of length `contact.time_s` carrying the impulse
//!   `strike.strength`, integrated exactly over each sample;
//! * `hunt-crossley` — a hammer of mass `m` hits the body at speed `strike.strength`
//!   (m/s): `F = k·x^α + λ·x^α·ẋ` for penetration `x > 0`, with
//!   `λ = 1.5·k·(1 − e)/v₀` for the restitution `e` (Hunt & Crossley 1975). The
//!   contact point gives way with the body's modes (each with modal mass
//!   `body_kg × mean φ²`, so a light body yields and a heavy one acts rigid; the body
//!   is held: no rigid-body motion). Hammer and modes are integrated together by
//!   kick–drift–kick sub-steps, the modes by their exact damped solution, the step
//!   sized from the contact time estimate `3·x_max/v₀` (exact for a linear spring up
//!   to 5 %), so even k = 10¹³ resolves. The force, integrated over each output
//!   sample, drives the body: harder hits are shorter and brighter.
//!
//! # Quality tiers
//!
//! | tier | precision | modes at most | threshold | contact sub-steps |
//! |---|---|---|---|---|
//! | draft | f32 (f64 where f32 loses the pole) | 24 | −80 dB | 64 per contact |
//! | game | f32 (f64 where f32 loses the pole) | 96 | −100 dB | 256 per contact |
//! | reference | f64 | all | −120 dB | 1024 per contact |
//!
//! Random numbers (detuning, timing, positions, strengths) are drawn identically at
//! every tier. Modes at or above Nyquist, modes the strikes excite below the
//! threshold and modes with a T60 under half a millisecond (they die inside the
//! contact) are left out; modes that decay below the threshold are culled and the
//! state stops when none is left.

use serde::{Deserialize, Serialize};

use super::resonator::{ModeSpec, Precision, ResonatorBank};
use super::{Field, Model, Problem, SynthContext, SynthRng, Take};
use crate::clip::Clip;
use crate::Quality;

mod contact;
mod shapes;

pub use contact::{BodyMode, Collision, HuntCrossley};
pub use shapes::{mode_weight, shape_ratios};

/// ln(1000): T60 = this / decay rate.
const LN_1000: f64 = 6.907_755_278_982_137;
/// Modes shorter than this (T60, seconds) are part of the click, not the ring.
const MIN_T60_S: f64 = 5e-4;
/// Frames per state block.
const BLOCK: usize = 256;
/// A take cut short while ringing fades out over this long (seconds).
const FADE_S: f64 = 0.005;
/// Largest number of modes a body may declare.
pub const MAX_MODES: usize = 1024;

/// Partials of a tuned church bell relative to the prime (Rossing).
const BELL: [f64; 12] = [
    0.5, 1.0, 1.2, 1.5, 2.0, 2.5, 2.667, 3.0, 4.0, 5.333, 6.667, 8.0,
];

/// Material preset: default shape, decay, damping law, roll-off and contact hardness.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Material {
    /// A plank: bar modes, short decay, strongly frequency-dependent damping.
    #[default]
    Wood,
    /// A sheet or grate: plate modes, long decay, little high-frequency damping.
    Metal,
    /// A glass: shell modes, long bright decay, very hard contact.
    Glass,
    /// A stone: plate modes, detuned, very short decay.
    Stone,
    /// A plastic case: plate modes, short decay, soft contact.
    Plastic,
}

/// What a material implies unless the patch says otherwise.
struct Preset {
    shape: Shape,
    decay_s: f64,
    hf_damping: f64,
    rolloff: f64,
    contact_time_s: f64,
    stiffness: f64,
}

impl Material {
    fn preset(self) -> Preset {
        // Stiffnesses give about the pulse's contact time for a 50 g hammer at 1 m/s
        // (Hertz: T ≈ 2.87·(m²/(k²·v))^{1/5}).
        let (shape, decay_s, hf_damping, rolloff, contact_time_s, stiffness) = match self {
            Material::Wood => (Shape::Bar, 0.25, 0.7, 1.0, 1.0e-3, 2.2e7),
            Material::Metal => (Shape::Plate, 2.0, 0.15, 0.5, 2.5e-4, 7e8),
            Material::Glass => (Shape::Shell, 1.2, 0.3, 0.5, 1.5e-4, 2.5e9),
            Material::Stone => (Shape::Plate, 0.06, 0.8, 1.0, 3.5e-4, 3e8),
            Material::Plastic => (Shape::Plate, 0.15, 0.7, 1.0, 8e-4, 3.8e7),
        };
        Preset {
            shape,
            decay_s,
            hf_damping,
            rolloff,
            contact_time_s,
            stiffness,
        }
    }
}

/// Which frequency ratios and mode shapes a body has (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Shape {
    /// Free–free beam.
    Bar,
    /// Simply supported rectangular plate.
    Plate,
    /// Thin cylindrical shell (ring modes).
    Shell,
    /// Tuned church bell (twelve partials at most).
    Bell,
}

/// How the body is hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContactKind {
    /// A raised-cosine force pulse.
    #[default]
    Pulse,
    /// A hammer mass with a nonlinear Hunt–Crossley contact.
    HuntCrossley,
}

/// The sequence of hits in one take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pattern {
    /// One hit.
    #[default]
    Single,
    /// Heel then toe (two hits `footstep.gap_*_s` apart).
    Footstep,
    /// `fragments.pieces` bodies, each bouncing `fragments.bounces` times.
    Fragments,
}

/// One mode of a custom body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CustomMode {
    /// Frequency relative to `fundamental_hz` (0.01..=1000); give this or `hz`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ratio: Option<f64>,
    /// Fixed frequency in Hz, not scaled by the fundamental or a piece's size
    /// (1..=1e6; modes at or above Nyquist are dropped).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hz: Option<f64>,
    /// Gain relative to the others (−10..=10; the strike position does not apply).
    #[serde(default = "one")]
    pub gain: f64,
    /// T60 in seconds (1e-4..=1e6); default from the damping law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decay_s: Option<f64>,
}

/// Where and how hard the body is struck.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Strike {
    /// Position along the body, 0..=1 (bar: along its length; plate: x).
    pub position: f64,
    /// Position across a plate, 0..=1 (y).
    pub across: f64,
    /// Each hit's position moves by up to ± this, at random (0..=0.5).
    pub jitter: f64,
    /// Pulse: the impulse (0.001..=100, relative). Hunt–Crossley: the impact speed
    /// in m/s (0.001..=100).
    pub strength: f64,
}

impl Default for Strike {
    fn default() -> Self {
        Self {
            position: 0.3,
            across: 0.4,
            jitter: 0.05,
            strength: 1.0,
        }
    }
}

/// The contact model and its constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Contact {
    /// `pulse` or `hunt-crossley`.
    pub kind: ContactKind,
    /// Pulse length in seconds (1e-5..=0.05); default from the material.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    /// Hunt–Crossley stiffness k in N/m^α (1e3..=1e14); default from the material.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    /// Hunt–Crossley exponent α (1..=3; 1.5 is Hertzian).
    pub exponent: f64,
    /// Coefficient of restitution e (0.05..=1; 1 is lossless).
    pub restitution: f64,
    /// Hammer mass in kg (1e-4..=100).
    pub hammer_kg: f64,
}

impl Default for Contact {
    fn default() -> Self {
        Self {
            kind: ContactKind::Pulse,
            time_s: None,
            stiffness: None,
            exponent: 1.5,
            restitution: 0.7,
            hammer_kg: 0.05,
        }
    }
}

/// Heel-then-toe timing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Footstep {
    /// Shortest heel-to-toe gap in seconds (0.005..=1).
    pub gap_min_s: f64,
    /// Longest heel-to-toe gap in seconds (0.005..=1, ≥ `gap_min_s`).
    pub gap_max_s: f64,
    /// Weakest toe relative to the heel (0.01..=2).
    pub toe_min: f64,
    /// Strongest toe relative to the heel (0.01..=2, ≥ `toe_min`).
    pub toe_max: f64,
    /// Toe position minus heel position along the body (−1..=1).
    pub toe_offset: f64,
}

impl Default for Footstep {
    fn default() -> Self {
        Self {
            gap_min_s: 0.06,
            gap_max_s: 0.12,
            toe_min: 0.4,
            toe_max: 0.8,
            toe_offset: 0.15,
        }
    }
}

/// Pieces bouncing with decaying strength.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Fragments {
    /// Number of pieces, each its own body (1..=32).
    pub pieces: u32,
    /// Hits per piece (1..=32).
    pub bounces: u32,
    /// Time from a piece's first hit to its second, in seconds (0.001..=2).
    pub first_gap_s: f64,
    /// Ratio of successive gaps and strengths (0.05..=0.95).
    pub restitution: f64,
    /// Pieces are up to this much smaller (higher) than the body (1..=8).
    pub size_spread: f64,
    /// Pieces start within this many seconds (0..=2).
    pub scatter_s: f64,
}

impl Default for Fragments {
    fn default() -> Self {
        Self {
            pieces: 1,
            bounces: 4,
            first_gap_s: 0.06,
            restitution: 0.5,
            size_spread: 1.5,
            scatter_s: 0.05,
        }
    }
}

fn one() -> f64 {
    1.0
}

/// Settings of the modal model. Options left out take the material's values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Material preset.
    pub material: Material,
    /// Frequency ratios and mode shapes; default from the material.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shape: Option<Shape>,
    /// Frequency of the first mode in Hz (10..=20000); the bell's prime.
    pub fundamental_hz: f64,
    /// Modes of the shape (1..=1024; a bell has 12 at most). Ignored with `modes`.
    pub mode_count: u32,
    /// Custom modes; when given they replace the shape.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub modes: Vec<CustomMode>,
    /// T60 of the fundamental in seconds (0.001..=1e4); default from the material.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decay_s: Option<f64>,
    /// Share of the fundamental's decay rate due to the β·ω² term (0..=1); the rest
    /// is α. Higher: high modes die faster. Default from the material.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hf_damping: Option<f64>,
    /// Gain of a mode falls as ratio^−rolloff (0..=4); default from the material.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rolloff: Option<f64>,
    /// Plate aspect ratio, long side over short (1..=8).
    pub plate_aspect: f64,
    /// Each mode is detuned at random by up to ± this fraction (0..=0.3).
    pub inharmonicity: f64,
    /// Mass of the body in kg (1e-4..=1e4): with a Hunt–Crossley contact, a light
    /// body gives way under the hammer (its modes move the contact point).
    pub body_kg: f64,
    /// Strike position and strength.
    pub strike: Strike,
    /// Contact model.
    pub contact: Contact,
    /// Single hit, footstep or fragments.
    pub pattern: Pattern,
    /// Footstep timing (pattern = "footstep").
    pub footstep: Footstep,
    /// Fragments (pattern = "fragments").
    pub fragments: Fragments,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            material: Material::Wood,
            shape: None,
            fundamental_hz: 220.0,
            mode_count: 32,
            modes: Vec::new(),
            decay_s: None,
            hf_damping: None,
            rolloff: None,
            plate_aspect: 1.4,
            inharmonicity: 0.0,
            body_kg: 2.0,
            strike: Strike::default(),
            contact: Contact::default(),
            pattern: Pattern::Single,
            footstep: Footstep::default(),
            fragments: Fragments::default(),
        }
    }
}

/// Dynamic range every tier keeps below a strike's loudest mode (−80 dB, the draft
/// tier's threshold): see [`ModalState::new`].
const MIN_RANGE: f64 = 1e-4;

/// The accuracy knobs of a tier (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tier {
    /// Resonator precision.
    pub precision: Precision,
    /// Most modes a body keeps (the first ones declared).
    pub max_modes: usize,
    /// Amplitude threshold of a mode, relative to the body's full scale.
    pub threshold: f64,
    /// Hunt–Crossley sub-steps per estimated contact time.
    pub contact_steps: usize,
}

impl Tier {
    /// The knobs of `quality`.
    pub fn of(quality: Quality) -> Self {
        match quality {
            Quality::Draft => Tier {
                precision: Precision::F32,
                max_modes: 24,
                threshold: 1e-4,
                contact_steps: 64,
            },
            Quality::Game => Tier {
                precision: Precision::F32,
                max_modes: 96,
                threshold: 1e-5,
                contact_steps: 256,
            },
            Quality::Reference => Tier {
                precision: Precision::F64,
                max_modes: MAX_MODES,
                threshold: 1e-6,
                contact_steps: 1024,
            },
        }
    }
}

/// One hit of a body: when, where, how hard.
#[derive(Debug, Clone, Copy)]
struct Hit {
    start_s: f64,
    position: f64,
    strength: f64,
}

/// One body and its hits, as drawn.
struct Piece {
    scale: f64,
    detune: Vec<f64>,
    hits: Vec<Hit>,
}

/// A hit ready to play: its first frame, its input (one value per frame) and the
/// body's modes with the gains of its strike point.
#[derive(Debug, Clone)]
struct Drive {
    start: usize,
    input: Vec<f32>,
    specs: Vec<ModeSpec>,
}

/// One body ringing.
#[derive(Debug, Clone)]
struct Body {
    bank: ResonatorBank,
    drives: Vec<Drive>,
}

/// A rendering modal sound: bodies and their scheduled hits. Built with
/// [`ModalState::new`] (allocates); [`ModalState::process`] does not allocate.
#[derive(Debug, Clone)]
pub struct ModalState {
    bodies: Vec<Body>,
    input: Vec<f32>,
    frame: usize,
}

impl Settings {
    fn preset(&self) -> Preset {
        self.material.preset()
    }

    fn shape(&self) -> Shape {
        self.shape.unwrap_or(self.preset().shape)
    }

    fn decay(&self) -> f64 {
        self.decay_s.unwrap_or(self.preset().decay_s)
    }

    fn hf(&self) -> f64 {
        self.hf_damping.unwrap_or(self.preset().hf_damping)
    }

    fn roll(&self) -> f64 {
        self.rolloff.unwrap_or(self.preset().rolloff)
    }

    fn contact_time(&self) -> f64 {
        self.contact.time_s.unwrap_or(self.preset().contact_time_s)
    }

    fn stiffness(&self) -> f64 {
        self.contact.stiffness.unwrap_or(self.preset().stiffness)
    }

    /// Number of declared modes.
    fn declared(&self) -> usize {
        if self.modes.is_empty() {
            match self.shape() {
                Shape::Bell => (self.mode_count as usize).min(BELL.len()),
                _ => self.mode_count as usize,
            }
        } else {
            self.modes.len()
        }
    }

    /// Draw every random number of a take, in a fixed order whatever the tier.
    fn draw(&self, rng: &mut SynthRng) -> Vec<Piece> {
        let mut u = || 2.0 * rand::RngExt::random::<f64>(rng) - 1.0;
        let n = self.declared();
        let s = &self.strike;
        let (pieces, bounces) = match self.pattern {
            Pattern::Single => (1, 1),
            Pattern::Footstep => (1, 2),
            Pattern::Fragments => (self.fragments.pieces, self.fragments.bounces),
        };
        let mut out = Vec::new();
        for p in 0..pieces {
            let (scale, start, strength) = (u(), u(), u());
            let detune: Vec<f64> = (0..n).map(|_| self.inharmonicity * u()).collect();
            let mut hits = Vec::new();
            let fr = &self.fragments;
            let mut t = 0.0;
            for b in 0..bounces {
                let (pos, gap, amp) = (u(), u(), u());
                let position = (s.position + s.jitter * pos).clamp(0.0, 1.0);
                let hit = match self.pattern {
                    Pattern::Single => Hit {
                        start_s: 0.0,
                        position,
                        strength: s.strength,
                    },
                    Pattern::Footstep if b == 0 => Hit {
                        start_s: 0.0,
                        position,
                        strength: s.strength,
                    },
                    Pattern::Footstep => {
                        let f = &self.footstep;
                        let mid = |lo: f64, hi: f64, x: f64| lo + (hi - lo) * 0.5 * (x + 1.0);
                        Hit {
                            start_s: mid(f.gap_min_s, f.gap_max_s, gap),
                            position: (position + f.toe_offset).clamp(0.0, 1.0),
                            strength: s.strength * mid(f.toe_min, f.toe_max, amp),
                        }
                    }
                    Pattern::Fragments => {
                        let first = if p == 0 {
                            0.0
                        } else {
                            fr.scatter_s * 0.5 * (start + 1.0)
                        };
                        if b > 0 {
                            t += fr.first_gap_s
                                * fr.restitution.powi(b as i32 - 1)
                                * (1.0 + 0.3 * gap);
                        }
                        Hit {
                            start_s: first + t,
                            position,
                            strength: s.strength
                                * (0.75 + 0.25 * strength)
                                * fr.restitution.powi(b as i32)
                                * (1.0 + 0.2 * amp),
                        }
                    }
                };
                hits.push(hit);
            }
            let scale = match self.pattern {
                Pattern::Fragments if p > 0 => 1.0 + (fr.size_spread - 1.0) * 0.5 * (scale + 1.0),
                _ => 1.0,
            };
            out.push(Piece {
                scale,
                detune,
                hits,
            });
        }
        out
    }

    /// The input (per output frame) of one hit of `strength` on a body with `body`
    /// modes at the contact point.
    fn drive(&self, strength: f64, body: &[BodyMode], sample_rate: f64, tier: &Tier) -> Vec<f64> {
        match self.contact.kind {
            ContactKind::Pulse => {
                // ∫ (1 − cos 2πt/τ)/τ dt = (t − τ/(2π)·sin 2πt/τ)/τ, exactly per sample.
                let tau = self.contact_time();
                let w = std::f64::consts::TAU / tau;
                let prim = |t: f64| {
                    let t = t.clamp(0.0, tau);
                    (t - (w * t).sin() / w) / tau
                };
                let frames = (tau * sample_rate).ceil() as usize;
                (0..frames.max(1))
                    .map(|i| {
                        let (t0, t1) = (i as f64 / sample_rate, (i + 1) as f64 / sample_rate);
                        strength * (prim(t1) - prim(t0))
                    })
                    .collect()
            }
            ContactKind::HuntCrossley => {
                let hc = HuntCrossley {
                    stiffness: self.stiffness(),
                    exponent: self.contact.exponent,
                    restitution: self.contact.restitution,
                    hammer_kg: self.contact.hammer_kg,
                };
                hc.collide_with(body, strength, sample_rate, tier.contact_steps)
                    .impulses
                    .into_iter()
                    .map(|j| j / self.contact.hammer_kg)
                    .collect()
            }
        }
    }

    /// Frequency ratio or fixed Hz, gain weight, optional T60 and plate indices of
    /// each declared mode.
    fn mode_table(&self) -> Vec<Declared> {
        if self.modes.is_empty() {
            let roll = self.roll();
            shape_ratios(self.shape(), self.declared(), self.plate_aspect)
                .into_iter()
                .map(|(r, m, n)| Declared {
                    freq: ModeFreq::Ratio(r),
                    weight: r.powf(-roll),
                    decay_s: None,
                    indices: (m, n),
                })
                .collect()
        } else {
            self.modes
                .iter()
                .map(|c| {
                    let f = match (c.hz, c.ratio) {
                        (Some(hz), _) => ModeFreq::Hz(hz),
                        (None, r) => ModeFreq::Ratio(r.unwrap_or(1.0)),
                    };
                    Declared {
                        freq: f,
                        weight: c.gain,
                        decay_s: c.decay_s,
                        indices: (0, 0),
                    }
                })
                .collect()
        }
    }
}

/// A declared mode: frequency, gain weight, optional T60 and the plate's indices.
#[derive(Debug, Clone, Copy)]
struct Declared {
    freq: ModeFreq,
    weight: f64,
    decay_s: Option<f64>,
    indices: (usize, usize),
}

#[derive(Debug, Clone, Copy)]
enum ModeFreq {
    Ratio(f64),
    Hz(f64),
}

impl ModalState {
    /// Build the bodies and hits of one take. Draws all its random numbers here.
    ///
    /// # Errors
    /// A [`Problem`] if the settings make no sound at all at this rate (every mode at
    /// or above Nyquist).
    pub fn new(s: &Settings, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Self, Problem> {
        let tier = Tier::of(ctx.quality);
        let fs = ctx.sample_rate;
        let pieces = s.draw(rng);
        let table = s.mode_table();
        // Full scale of a body: the gains of all declared modes, whatever the tier.
        let norm = table
            .iter()
            .map(|m| m.weight * m.weight)
            .sum::<f64>()
            .sqrt()
            .max(1e-30);
        let w1 = std::f64::consts::TAU * s.fundamental_hz;
        let sigma1 = LN_1000 / s.decay();
        let alpha = (1.0 - s.hf()) * sigma1;
        let beta = s.hf() * sigma1 / (w1 * w1);
        let custom = !s.modes.is_empty();
        let shape = s.shape();
        // Mean square of the mode shapes over the body: modal mass = body mass × this.
        let mean_square = match shape {
            Shape::Plate if !custom => 0.25,
            _ => 1.0,
        };
        let mut bodies = Vec::with_capacity(pieces.len());
        let mut built = Vec::with_capacity(pieces.len());
        let mut loudest = 0.0f64;
        let mut audible = false;
        for piece in &pieces {
            // Frequencies and decays of the modes this tier keeps.
            let count = table.len().min(tier.max_modes);
            let modes: Vec<(f64, f64)> = table
                .iter()
                .take(count)
                .enumerate()
                .map(|(i, d)| {
                    let hz = match d.freq {
                        ModeFreq::Ratio(r) => {
                            s.fundamental_hz * piece.scale * r * (1.0 + piece.detune[i])
                        }
                        ModeFreq::Hz(hz) => hz,
                    };
                    let w = std::f64::consts::TAU * hz;
                    (hz, d.decay_s.unwrap_or(LN_1000 / (alpha + beta * w * w)))
                })
                .collect();
            let sounding = |hz: f64, t60: f64| t60 >= MIN_T60_S && hz < ctx.nyquist();
            // Mode shape at each hit's point.
            let shape_at = |d: &Declared, hit: &Hit| {
                if custom {
                    1.0
                } else {
                    mode_weight(shape, d.indices, hit.position, s.strike.across)
                }
            };
            let drives: Vec<(Hit, Vec<f64>)> = piece
                .hits
                .iter()
                .map(|h| {
                    let body: Vec<BodyMode> = table
                        .iter()
                        .zip(&modes)
                        .filter(|(_, &(hz, t60))| sounding(hz, t60))
                        .map(|(d, &(hz, t60))| BodyMode {
                            omega: std::f64::consts::TAU * hz,
                            sigma: LN_1000 / t60,
                            receptance: shape_at(d, h).powi(2) / (s.body_kg * mean_square),
                        })
                        .collect();
                    (*h, s.drive(h.strength, &body, fs, &tier))
                })
                .collect();
            // The largest amplitude any hit gives each mode: |g·X(θ)|, X the hit's
            // input spectrum at the mode; and each hit's gain per mode.
            let mut per_mode = Vec::with_capacity(count);
            for (d, &(hz, t60)) in table.iter().zip(&modes) {
                let theta = std::f64::consts::TAU * hz / fs;
                let gains: Vec<f64> = drives
                    .iter()
                    .map(|(hit, _)| d.weight * shape_at(d, hit) / norm)
                    .collect();
                let peak = drives
                    .iter()
                    .zip(&gains)
                    .map(|((_, x), g)| {
                        // Σ x[j]·e^{iθj}, the phasor advanced by rotation.
                        let (c, sn) = (theta.cos(), theta.sin());
                        let (mut re, mut im, mut pr, mut pi) = (0.0, 0.0, 1.0, 0.0);
                        for v in x {
                            re += v * pr;
                            im += v * pi;
                            (pr, pi) = (pr * c - pi * sn, pr * sn + pi * c);
                        }
                        (g * re.hypot(im)).abs()
                    })
                    .fold(0.0, f64::max);
                let sounds = sounding(hz, t60);
                if sounds {
                    loudest = loudest.max(peak);
                }
                per_mode.push((hz, t60, gains, peak, sounds));
            }
            built.push((drives, per_mode));
        }
        // A quiet strike (a light tap, a heavy hammer on a soft body) keeps at least
        // `MIN_RANGE` of dynamic range below its loudest mode at every tier, so that
        // a tier whose fixed threshold would cull every mode still renders what the
        // others render (quieter strikes are normalised up by `peak_db` anyway).
        let threshold = tier.threshold.min(MIN_RANGE * loudest);
        for (drives, per_mode) in built {
            // One spec list per hit: the hits strike at different points, so the
            // gains differ; frequencies and decays are the same.
            let mut specs = vec![Vec::with_capacity(per_mode.len()); drives.len()];
            for (hz, t60, gains, peak, sounds) in per_mode {
                let keep = peak >= threshold && sounds;
                audible |= keep;
                for (spec, g) in specs.iter_mut().zip(&gains) {
                    spec.push(ModeSpec {
                        freq_hz: hz,
                        t60_s: t60,
                        gain: if keep { *g } else { 0.0 },
                    });
                }
            }
            let mut bank = ResonatorBank::new(fs, tier.precision);
            bank.set_threshold(threshold);
            bank.set_modes(&specs[0]);
            let drives = drives
                .into_iter()
                .zip(specs)
                .map(|((hit, x), specs)| Drive {
                    start: (hit.start_s * fs).round() as usize,
                    input: x.iter().map(|&v| v as f32).collect(),
                    specs,
                })
                .collect();
            bodies.push(Body { bank, drives });
        }
        if !audible {
            return Err(Problem::new(
                "fundamental_hz",
                "no mode of this body sounds at this sample rate (all at or above \
                 Nyquist, or decaying faster than a modal body can)",
            ));
        }
        Ok(Self {
            bodies,
            input: vec![0.0; BLOCK],
            frame: 0,
        })
    }

    /// Add the next `out.len()` frames (at most 256) to `out`. Returns `false` once
    /// every body is silent and no hit is left (nothing more will sound).
    ///
    /// Real-time safe: no allocation.
    pub fn process(&mut self, out: &mut [f32]) -> bool {
        let n = out.len().min(BLOCK);
        let (f0, f1) = (self.frame, self.frame + n);
        let mut more = false;
        for body in &mut self.bodies {
            let input = &mut self.input[..n];
            let mut driven = false;
            input.fill(0.0);
            for d in &body.drives {
                let (s, e) = (d.start, d.start + d.input.len());
                if e <= f0 || s >= f1 {
                    continue;
                }
                if (f0..f1).contains(&s) {
                    // Its strike point's gains; the ringing state carries on.
                    body.bank.set_modes(&d.specs);
                }
                for t in s.max(f0)..e.min(f1) {
                    input[t - f0] += d.input[t - s];
                }
                driven = true;
            }
            if driven {
                body.bank.process(input, &mut out[..n]);
            } else {
                body.bank.ring(&mut out[..n]);
            }
            more |= !body.bank.is_silent() || body.drives.iter().any(|d| d.start >= f1);
        }
        self.frame = f1;
        more
    }

    /// Modes ringing over all bodies.
    pub fn active_modes(&self) -> usize {
        self.bodies.iter().map(|b| b.bank.active()).sum()
    }

    /// Modes kept (below Nyquist) over all bodies.
    pub fn kept_modes(&self) -> usize {
        self.bodies.iter().map(|b| b.bank.kept()).sum()
    }
}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        let mut f = vec![
            Field::new(
                "fundamental_hz",
                self.fundamental_hz,
                "Hz",
                (10.0, 20_000.0),
                "frequency of the first mode",
            ),
            Field::new(
                "mode_count",
                f64::from(self.mode_count),
                "",
                (1.0, MAX_MODES as f64),
                "modes of the shape",
            ),
            Field::new(
                "decay_s",
                self.decay(),
                "s",
                (1e-3, 1e4),
                "T60 of the fundamental",
            ),
            Field::new(
                "hf_damping",
                self.hf(),
                "0..1",
                (0.0, 1.0),
                "share of the β·ω² damping term",
            ),
            Field::new(
                "rolloff",
                self.roll(),
                "",
                (0.0, 4.0),
                "gain falls as ratio^-rolloff",
            ),
            Field::new(
                "plate_aspect",
                self.plate_aspect,
                "×",
                (1.0, 8.0),
                "plate long side over short",
            ),
            Field::new(
                "inharmonicity",
                self.inharmonicity,
                "×",
                (0.0, 0.3),
                "random detune of each mode",
            ),
            Field::new(
                "body_kg",
                self.body_kg,
                "kg",
                (1e-4, 1e4),
                "mass of the body",
            ),
            Field::new(
                "strike.position",
                self.strike.position,
                "0..1",
                (0.0, 1.0),
                "strike point along the body",
            ),
            Field::new(
                "strike.across",
                self.strike.across,
                "0..1",
                (0.0, 1.0),
                "strike point across a plate",
            ),
            Field::new(
                "strike.jitter",
                self.strike.jitter,
                "0..1",
                (0.0, 0.5),
                "random move of each hit",
            ),
            Field::new(
                "strike.strength",
                self.strike.strength,
                "",
                (1e-3, 100.0),
                "impulse (pulse) or impact speed in m/s",
            ),
            Field::new(
                "contact.time_s",
                self.contact_time(),
                "s",
                (1e-5, 0.05),
                "pulse length",
            ),
            Field::new(
                "contact.stiffness",
                self.stiffness(),
                "N/m^a",
                (1e3, 1e14),
                "Hunt-Crossley stiffness",
            ),
            Field::new(
                "contact.exponent",
                self.contact.exponent,
                "",
                (1.0, 3.0),
                "Hunt-Crossley exponent",
            ),
            Field::new(
                "contact.restitution",
                self.contact.restitution,
                "",
                (0.05, 1.0),
                "coefficient of restitution",
            ),
            Field::new(
                "contact.hammer_kg",
                self.contact.hammer_kg,
                "kg",
                (1e-4, 100.0),
                "hammer mass",
            ),
            Field::new(
                "footstep.gap_min_s",
                self.footstep.gap_min_s,
                "s",
                (0.005, 1.0),
                "shortest heel-to-toe gap",
            ),
            Field::new(
                "footstep.gap_max_s",
                self.footstep.gap_max_s,
                "s",
                (0.005, 1.0),
                "longest heel-to-toe gap",
            ),
            Field::new(
                "footstep.toe_min",
                self.footstep.toe_min,
                "×",
                (0.01, 2.0),
                "weakest toe vs heel",
            ),
            Field::new(
                "footstep.toe_max",
                self.footstep.toe_max,
                "×",
                (0.01, 2.0),
                "strongest toe vs heel",
            ),
            Field::new(
                "footstep.toe_offset",
                self.footstep.toe_offset,
                "",
                (-1.0, 1.0),
                "toe minus heel position",
            ),
            Field::new(
                "fragments.pieces",
                f64::from(self.fragments.pieces),
                "",
                (1.0, 32.0),
                "bodies",
            ),
            Field::new(
                "fragments.bounces",
                f64::from(self.fragments.bounces),
                "",
                (1.0, 32.0),
                "hits per body",
            ),
            Field::new(
                "fragments.first_gap_s",
                self.fragments.first_gap_s,
                "s",
                (1e-3, 2.0),
                "first to second hit",
            ),
            Field::new(
                "fragments.restitution",
                self.fragments.restitution,
                "",
                (0.05, 0.95),
                "ratio of successive gaps and strengths",
            ),
            Field::new(
                "fragments.size_spread",
                self.fragments.size_spread,
                "×",
                (1.0, 8.0),
                "pieces up to this much higher",
            ),
            Field::new(
                "fragments.scatter_s",
                self.fragments.scatter_s,
                "s",
                (0.0, 2.0),
                "pieces start within",
            ),
        ];
        for (i, m) in self.modes.iter().enumerate() {
            if let Some(r) = m.ratio {
                f.push(Field::new(
                    format!("modes[{i}].ratio"),
                    r,
                    "×",
                    (0.01, 1000.0),
                    "frequency over the fundamental",
                ));
            }
            if let Some(hz) = m.hz {
                f.push(Field::new(
                    format!("modes[{i}].hz"),
                    hz,
                    "Hz",
                    (1.0, 1e6),
                    "fixed frequency",
                ));
            }
            f.push(Field::new(
                format!("modes[{i}].gain"),
                m.gain,
                "",
                (-10.0, 10.0),
                "relative gain",
            ));
            if let Some(d) = m.decay_s {
                f.push(Field::new(
                    format!("modes[{i}].decay_s"),
                    d,
                    "s",
                    (1e-4, 1e6),
                    "T60 of this mode",
                ));
            }
        }
        f
    }

    fn check(&self, _ctx: &SynthContext) -> Vec<Problem> {
        let mut p = Vec::new();
        if self.footstep.gap_min_s > self.footstep.gap_max_s {
            p.push(Problem::new(
                "footstep.gap_max_s",
                "must be at least footstep.gap_min_s",
            ));
        }
        if self.footstep.toe_min > self.footstep.toe_max {
            p.push(Problem::new(
                "footstep.toe_max",
                "must be at least footstep.toe_min",
            ));
        }
        if self.modes.len() > MAX_MODES {
            p.push(Problem::new("modes", format!("at most {MAX_MODES} modes")));
        }
        for (i, m) in self.modes.iter().enumerate() {
            if m.ratio.is_some() == m.hz.is_some() {
                p.push(Problem::new(
                    format!("modes[{i}]"),
                    "give exactly one of ratio and hz",
                ));
            }
        }
        p
    }

    fn render(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        let mut state = ModalState::new(self, ctx, rng)?;
        let frames = ctx.frames();
        let mut out = vec![0.0f32; frames];
        let mut sounding = true;
        for block in out.chunks_mut(BLOCK) {
            sounding = state.process(block);
            if !sounding {
                break;
            }
        }
        if sounding {
            // Cut short while ringing: fade the last 5 ms so the end does not click.
            let n = ((FADE_S * ctx.sample_rate) as usize).min(frames);
            for (i, v) in out[frames - n..].iter_mut().enumerate() {
                let t = (i as f64 + 0.5) / n as f64;
                *v *= (0.5 + 0.5 * (std::f64::consts::PI * t).cos()) as f32;
            }
        }
        Ok(vec![Take {
            suffix: None,
            clip: Clip {
                name: "modal".to_owned(),
                sample_rate: ctx.sample_rate,
                channels: vec![out],
                loop_points: None,
            },
        }])
    }
}
