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

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};
use crate::clip::Clip;

mod contact;
mod settings;
mod shapes;
mod voice;

pub use contact::{BodyMode, Collision, HuntCrossley};
pub use settings::*;
pub use shapes::{mode_weight, shape_ratios};
pub use voice::{ModalState, Tier};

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
