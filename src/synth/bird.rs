//! Bird-like chirps: a syrinx (a membrane driven by airflow) whose tension sweeps.
//!
//! The labium is a driven mass–spring with nonlinear dissipation, after the
//! physical model of Laje, Gardner & Mindlin (Phys. Rev. E 65, 051921, 2002):
//!
//! `x'' + ε·ω·(x² − (p − 1))·x' + ω²·x = 0`
//!
//! where ω (set by the syringeal muscles' tension) follows each syllable's pitch
//! sweep and p is the air-sac pressure relative to the phonation threshold: below 1
//! the labium is damped and silent, above it the airflow feeds energy faster than
//! the tissue dissipates it and the labium oscillates (a Hopf bifurcation) with an
//! amplitude near 2·√(p − 1), a little richer in harmonics as ε grows. Breath noise
//! on the pressure starts the oscillation and roughens it. The airflow through the
//! opening (∝ x') passes a short vocal tract, here one resonance (a state-variable
//! band-pass) mixed with the direct sound.
//!
//! Syllables: pitch sweeps from `start_hz` to `end_hz` (exponentially in time, bent
//! by `sweep_curve`), with an optional trill (vibrato of `trill_depth` octaves at
//! `trill_hz`); the pressure envelope is a sin² bump. Each syllable's frequencies,
//! length and pressure are jittered from the variation's generator.
//!
//! Tiers (oversampling of the nonlinear oscillator; all f64): draft 2×, game 4×,
//! reference 8×, raised where a strongly driven labium (high pressure and
//! nonlinearity: a relaxation oscillation) changes faster than that resolves. The
//! oscillator's step is semi-implicit Euler with its linear
//! frequency pre-warped, so the pitch is exact at every rate; the oversampled signal
//! is averaged down to the output rate. Every tier draws the same random numbers
//! (breath noise at the output rate, four draws per syllable).

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};
use crate::clip::Clip;
use crate::Quality;

/// Settings of the bird model.
///
/// Tiers: draft, game and reference oversample the syrinx 2×, 4× and 8×.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Number of syllables (chirps) in the clip (1..=12). An integer, so a `[vary]`
    /// range draws whole numbers.
    pub syllables: u32,
    /// Length of one syllable in s (0.01..=2).
    pub syllable_s: f64,
    /// Silence between syllables in s (0..=2).
    pub gap_s: f64,
    /// Pitch at a syllable's start in Hz (200..=12000).
    pub start_hz: f64,
    /// Pitch at its end in Hz (200..=12000; below `start_hz` sweeps down).
    pub end_hz: f64,
    /// Bend of the sweep, −1..=1 (0 = exponential in time; > 0 = most of the sweep
    /// early; < 0 = late).
    pub sweep_curve: f64,
    /// Trill (vibrato) rate in Hz (0..=300; 0 = none).
    pub trill_hz: f64,
    /// Trill depth in octaves (0..=1).
    pub trill_depth: f64,
    /// Peak air pressure over the phonation threshold (0..=10; below 1 = silent).
    pub pressure: f64,
    /// Nonlinearity ε of the labium's dissipation (0.01..=3): larger = more
    /// harmonics, harsher.
    pub nonlinearity: f64,
    /// Breath noise on the pressure (0..=1).
    pub breath_noise: f64,
    /// Random variation of each syllable's pitches, length and pressure, as a
    /// fraction (0..=0.5).
    pub jitter: f64,
    /// Vocal-tract resonance in Hz (200..=20000; kept below 0.45 × the sample rate).
    pub tract_hz: f64,
    /// Q of the resonance (0.5..=30).
    pub tract_q: f64,
    /// Share of the sound that passes through the resonance (0..=1).
    pub tract_mix: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            syllables: 3,
            syllable_s: 0.08,
            gap_s: 0.05,
            start_hz: 2500.0,
            end_hz: 4500.0,
            sweep_curve: 0.0,
            trill_hz: 0.0,
            trill_depth: 0.0,
            pressure: 2.0,
            nonlinearity: 0.4,
            breath_noise: 0.05,
            jitter: 0.1,
            tract_hz: 4000.0,
            tract_q: 2.0,
            tract_mix: 0.7,
        }
    }
}

/// Frames per processing block.
const BLOCK: usize = 256;

/// One syllable after jitter.
#[derive(Debug, Clone, Copy)]
struct Syllable {
    start_frame: usize,
    frames: usize,
    f_start: f64,
    f_end: f64,
    pressure: f64,
}

impl Settings {
    fn oversampling(q: Quality) -> usize {
        match q {
            Quality::Draft => 2,
            Quality::Game => 4,
            Quality::Reference => 8,
        }
    }

    /// The syllables, jittered: four draws each, in order.
    fn syllables(&self, rate: f64, rng: &mut SynthRng) -> Vec<Syllable> {
        let mut out = Vec::new();
        let mut t = 0.01;
        for _ in 0..self.syllables {
            let mut j = || 1.0 + self.jitter * (2.0 * rng.random::<f64>() - 1.0);
            let (a, b, c, d) = (j(), j(), j(), j());
            let len = self.syllable_s * c;
            out.push(Syllable {
                start_frame: (t * rate) as usize,
                frames: (len * rate).max(1.0) as usize,
                f_start: (self.start_hz * a).clamp(100.0, 0.4 * rate),
                f_end: (self.end_hz * b).clamp(100.0, 0.4 * rate),
                pressure: self.pressure * d,
            });
            t += len + self.gap_s;
        }
        out
    }
}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        vec![
            Field::new(
                "syllables",
                f64::from(self.syllables),
                "",
                (1.0, 12.0),
                "chirps per clip",
            ),
            Field::new(
                "syllable_s",
                self.syllable_s,
                "s",
                (0.01, 2.0),
                "length of a chirp",
            ),
            Field::new(
                "gap_s",
                self.gap_s,
                "s",
                (0.0, 2.0),
                "silence between chirps",
            ),
            Field::new(
                "start_hz",
                self.start_hz,
                "Hz",
                (200.0, 12000.0),
                "pitch at the start",
            ),
            Field::new(
                "end_hz",
                self.end_hz,
                "Hz",
                (200.0, 12000.0),
                "pitch at the end",
            ),
            Field::new(
                "sweep_curve",
                self.sweep_curve,
                "",
                (-1.0, 1.0),
                "bend of the sweep",
            ),
            Field::new("trill_hz", self.trill_hz, "Hz", (0.0, 300.0), "trill rate"),
            Field::new(
                "trill_depth",
                self.trill_depth,
                "oct",
                (0.0, 1.0),
                "trill depth",
            ),
            Field::new(
                "pressure",
                self.pressure,
                "×",
                (0.0, 10.0),
                "pressure over threshold",
            ),
            Field::new(
                "nonlinearity",
                self.nonlinearity,
                "",
                (0.01, 3.0),
                "labium nonlinearity ε",
            ),
            Field::new(
                "breath_noise",
                self.breath_noise,
                "0..1",
                (0.0, 1.0),
                "noise on the pressure",
            ),
            Field::new(
                "jitter",
                self.jitter,
                "0..1",
                (0.0, 0.5),
                "per-chirp variation",
            ),
            Field::new(
                "tract_hz",
                self.tract_hz,
                "Hz",
                (200.0, 20000.0),
                "vocal-tract resonance",
            ),
            Field::new("tract_q", self.tract_q, "", (0.5, 30.0), "resonance Q"),
            Field::new(
                "tract_mix",
                self.tract_mix,
                "0..1",
                (0.0, 1.0),
                "share through the tract",
            ),
        ]
    }

    fn render(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        let rate = ctx.sample_rate;
        let frames = ctx.frames();
        let syllables = self.syllables(rate, rng);
        let noise: Vec<f64> = (0..frames)
            .map(|_| 2.0 * rng.random::<f64>() - 1.0)
            .collect();
        let mut state = Syrinx::new(
            self,
            rate,
            Self::oversampling(ctx.quality),
            syllables,
            noise,
        );
        let mut out = vec![0.0f32; frames];
        for block in out.chunks_mut(BLOCK) {
            state.process(block);
        }
        Ok(vec![Take {
            suffix: None,
            clip: Clip {
                name: "bird".to_owned(),
                sample_rate: rate,
                channels: vec![out],
                loop_points: None,
            },
        }])
    }
}

/// The running syrinx and tract. Allocated in `new`; `process` does not allocate.
struct Syrinx {
    s: Settings,
    rate: f64,
    os: usize,
    syllables: Vec<Syllable>,
    noise: Vec<f64>,
    frame: usize,
    /// Labium displacement and velocity.
    x: f64,
    v: f64,
    /// Tract band-pass (TPT state-variable filter): coefficients a1..a3, 1/Q, state.
    a: [f64; 3],
    k: f64,
    ic1: f64,
    ic2: f64,
}

/// States below this are zeroed between syllables (no denormal tails).
const TINY: f64 = 1e-12;

/// Largest turn (radians) or damping exponent of one oscillator step.
const MAX_CHANGE_PER_STEP: f64 = 1.0;
/// Most oscillator steps per output sample (a cost bound, reached only at the top of
/// every range at once at a low output rate).
const MAX_STEPS: usize = 256;

impl Syrinx {
    fn new(s: &Settings, rate: f64, os: usize, syllables: Vec<Syllable>, noise: Vec<f64>) -> Self {
        let fc = s.tract_hz.min(0.45 * rate);
        let g = (std::f64::consts::PI * fc / rate).tan();
        let k = 1.0 / s.tract_q;
        let a1 = 1.0 / (1.0 + g * (g + k));
        Self {
            s: s.clone(),
            rate,
            os,
            syllables,
            noise,
            frame: 0,
            x: 0.0,
            v: 0.0,
            a: [a1, g * a1, g * g * a1],
            k,
            ic1: 0.0,
            ic2: 0.0,
        }
    }

    /// Pitch (Hz) and pressure of the syllable sounding at `frame`, if any.
    fn control(&self, frame: usize) -> Option<(f64, f64)> {
        let syl = self
            .syllables
            .iter()
            .find(|y| frame >= y.start_frame && frame < y.start_frame + y.frames)?;
        let u = (frame - syl.start_frame) as f64 / syl.frames as f64;
        let bent = u.powf((-1.5 * self.s.sweep_curve).exp());
        let t = (frame - syl.start_frame) as f64 / self.rate;
        let trill = self.s.trill_depth * (2.0 * std::f64::consts::PI * self.s.trill_hz * t).sin();
        let f = syl.f_start * (syl.f_end / syl.f_start).powf(bent) * trill.exp2();
        let p = syl.pressure * (std::f64::consts::PI * u).sin().powi(2);
        Some((f.min(0.45 * self.rate), p))
    }

    /// Oscillator steps for this output sample: the tier's oversampling, raised
    /// where a step would turn the oscillation by more than a radian, or where the
    /// nonlinear damping, at most about `ε·ω·3(p − 1)` on the limit cycle (x² up to
    /// 4(p − 1)), would change the velocity by more than e per step. High pressure
    /// and nonlinearity make a relaxation oscillator whose fast jumps a coarse step
    /// overshoots, to where the damping then freezes the labium for good (the draft
    /// tier fell exactly silent); gentler settings keep the tier's own step.
    fn steps(&self, f: f64, a: f64) -> usize {
        let turn = std::f64::consts::TAU * f / self.rate;
        let stiff = (3.0 * self.s.nonlinearity * a.max(0.0)).max(1.0);
        let need = (turn * stiff / MAX_CHANGE_PER_STEP).ceil() as usize;
        need.clamp(self.os, MAX_STEPS)
    }

    fn process(&mut self, out: &mut [f32]) {
        let eps = self.s.nonlinearity;
        for o in out.iter_mut() {
            let frame = self.frame;
            self.frame += 1;
            let mut acc = 0.0;
            if let Some((f, p)) = self.control(frame) {
                let p = p * (1.0 + self.s.breath_noise * self.noise[frame]);
                let a = p - 1.0;
                let os = self.steps(f, a);
                let h = 1.0 / (self.rate * os as f64);
                // Pre-warp: semi-implicit Euler rings at (2/h)·asin(ωh/2).
                let w = 2.0 / h * (std::f64::consts::PI * f * h).sin();
                // The breath noise also nudges the labium, so it can start from rest.
                self.v += 1e-3 * w * self.s.breath_noise.max(1e-3) * self.noise[frame];
                for _ in 0..os {
                    // The damping acts on v through its exact exponential, so a
                    // strongly damped (or strongly driven) step can never overshoot:
                    // explicit damping goes unstable once h·damping > 2, which high
                    // pressures reach on the limit cycle.
                    let damping = eps * w * (self.x * self.x - a);
                    self.v = (self.v - h * w * w * self.x) * (-h * damping).exp();
                    self.x += h * self.v;
                    acc += self.v / w;
                }
                acc /= os as f64;
            } else {
                // Between syllables the labium is held shut.
                self.x = 0.0;
                self.v = 0.0;
            }
            // Tract resonance: band-pass of a TPT state-variable filter.
            let [a1, a2, a3] = self.a;
            let v3 = acc - self.ic2;
            let v1 = a1 * self.ic1 + a2 * v3;
            let v2 = self.ic2 + a2 * self.ic1 + a3 * v3;
            self.ic1 = 2.0 * v1 - self.ic1;
            self.ic2 = 2.0 * v2 - self.ic2;
            if self.ic1.abs() < TINY && self.ic2.abs() < TINY {
                self.ic1 = 0.0;
                self.ic2 = 0.0;
            }
            let band = self.k * v1;
            let y = self.s.tract_mix * band + (1.0 - self.s.tract_mix) * acc;
            *o = (0.3 * y) as f32;
        }
    }
}
