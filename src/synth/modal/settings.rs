//! A modal patch's settings as a designer writes them: material presets, the shape,
//! the strike, the contact, footsteps and fragments.

use serde::{Deserialize, Serialize};

/// Partials of a tuned church bell relative to the prime (Rossing).
pub(super) const BELL: [f64; 12] = [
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
pub(super) struct Preset {
    pub(super) shape: Shape,
    pub(super) decay_s: f64,
    pub(super) hf_damping: f64,
    pub(super) rolloff: f64,
    pub(super) contact_time_s: f64,
    pub(super) stiffness: f64,
}

impl Material {
    pub(super) fn preset(self) -> Preset {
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
