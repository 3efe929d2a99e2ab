//! Stochastic particle collisions (PhISEM, after Perry Cook's published model,
//! "Physically Informed Sonic Modeling", Computer Music Journal 21(3), 1997):
//! shakers, rain on a surface, gravel and sand footsteps, leaves.
//!
//! A *system energy* E decays exponentially and is replenished by pushes (a shake, a
//! heel then a toe) or held at a floor (`sustain`, for rain that never stops). Every
//! sample a collision happens with probability `rate_hz · E / fs`, so the collision
//! rate follows the energy. Each push makes one collision at once (the heel always
//! sounds). A collision strikes the next of a small pool of particle grains: a
//! `ResonatorBank` with the particle's modes, each retuned by a random jitter for
//! this collision, struck with an impulse of size √E (the particle speed) times a
//! random spread. A collision may also release an air bubble (rain): a damped
//! sinusoid at the Minnaert frequency of its radius whose pitch rises as it rings.
//!
//! Randomness: the system generator decides *when* collisions happen; every particle
//! grain has its own generator, seeded from the render's generator, that decides
//! *how* it sounds. Every tier draws the same numbers in the same order.

use rand::{Rng, RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use super::filters::DcBlocker;
use super::resonator::{ModeSpec, Precision, ResonatorBank};
use super::{Field, Model, Problem, SynthContext, SynthRng, Take};
use crate::clip::Clip;
use crate::Quality;

/// Frames per processing block.
const BLOCK: usize = 256;
/// Silent modes are culled every this many frames (on the grain's own clock, so
/// the output does not depend on how it is split into blocks).
/// Frames scanned per pass (bounds the collisions held at once).
const SCAN: usize = 256;
/// Most modes a particle may have.
pub const MAX_MODES: usize = 8;
/// Bubbles ringing at once; a new bubble replaces the oldest.
const MAX_BUBBLES: usize = 16;
/// System energy below this (with no sustain) is zero: no more collisions.
const ENERGY_FLOOR: f64 = 1e-6;
/// A bubble whose amplitude falls below this is released.
const BUBBLE_FLOOR: f64 = 1e-6;

/// Which sound the defaults describe; every setting below overrides its preset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// A maraca: one resonance near 3.2 kHz (Cook's maraca), four even shakes.
    Shaker,
    /// Rain on a surface: sustained energy, short taps and bubbles.
    Rain,
    /// A footstep on gravel: heel and toe, bright stone clicks.
    #[default]
    Gravel,
    /// A footstep on sand: many tiny, dark, heavily damped grains.
    Sand,
    /// Leaves rustling: three pushes, bright, very short crackles.
    Leaves,
}

/// One resonance of a particle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleMode {
    /// Centre frequency in Hz, 1..=100000 (modes at or above Nyquist are dropped).
    pub freq_hz: f64,
    /// Decay time to −60 dB in seconds, 0.0001..=30.
    pub t60_s: f64,
    /// Relative level, 0..=100.
    pub gain: f64,
}

/// Settings of the stochastic model: a preset, and any setting written overrides it.
///
/// Quality tiers:
/// - `draft`: f32 resonators, only the first mode of each particle, collisions on
///   the sample grid.
/// - `game`: f32 resonators, every mode, collisions on the sample grid.
/// - `reference`: f64 resonators, every mode, each collision at its sub-sample time
///   (its impulse split linearly between the two samples around it).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// The sound whose values fill every setting not written.
    pub preset: Preset,
    /// Collisions per second at system energy 1, 0..=50000 Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Time for the system energy to fall by 60 dB, 0.001..=60 s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub system_t60_s: Option<f64>,
    /// Energy floor the system is held at (rain beds: 1), 0..=1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sustain: Option<f64>,
    /// Number of pushes (shakes, heel and toe), 0..=64.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pushes: Option<u32>,
    /// Time between pushes, 0.001..=10 s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub push_period_s: Option<f64>,
    /// Energy of each push relative to the one before (the first adds 1), 0..=1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub push_decay: Option<f64>,
    /// How much a collision's impulse varies: it is √E·(1 − spread·u), 0..=1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude_spread: Option<f64>,
    /// Relative frequency jitter per collision: f·(1 ± jitter), 0..=0.9.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jitter: Option<f64>,
    /// Particle grains ringing at once (round robin), 1..=64.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grains: Option<u32>,
    /// Probability that a collision releases an air bubble, 0..=1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bubbles: Option<f64>,
    /// Smallest bubble radius in mm, 0.05..=20 (log-uniform between min and max).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bubble_radius_min_mm: Option<f64>,
    /// Largest bubble radius in mm, 0.05..=20.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bubble_radius_max_mm: Option<f64>,
    /// Level of bubbles relative to the particles' impulses, 0..=100.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bubble_gain: Option<f64>,
    /// Output gain, 0..=1000.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain: Option<f64>,
    /// The particle's resonances, 1..=8 of them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modes: Option<Vec<ParticleMode>>,
}

/// Settings with the preset's values filled in (see [`Settings`] for units).
#[derive(Debug, Clone, PartialEq)]
#[allow(missing_docs)] // each field is documented on `Settings`
pub struct Params {
    pub rate_hz: f64,
    pub system_t60_s: f64,
    pub sustain: f64,
    pub pushes: u32,
    pub push_period_s: f64,
    pub push_decay: f64,
    pub amplitude_spread: f64,
    pub jitter: f64,
    pub grains: u32,
    pub bubbles: f64,
    pub bubble_radius_min_mm: f64,
    pub bubble_radius_max_mm: f64,
    pub bubble_gain: f64,
    pub gain: f64,
    pub modes: Vec<ParticleMode>,
}

fn modes(list: &[(f64, f64, f64)]) -> Vec<ParticleMode> {
    list.iter()
        .map(|&(freq_hz, t60_s, gain)| ParticleMode {
            freq_hz,
            t60_s,
            gain,
        })
        .collect()
}

impl Params {
    /// The values of a preset.
    pub fn preset(preset: Preset) -> Self {
        let base = Params {
            rate_hz: 900.0,
            system_t60_s: 0.22,
            sustain: 0.0,
            pushes: 2,
            push_period_s: 0.11,
            push_decay: 0.7,
            amplitude_spread: 0.9,
            jitter: 0.35,
            grains: 12,
            bubbles: 0.0,
            bubble_radius_min_mm: 0.5,
            bubble_radius_max_mm: 3.0,
            bubble_gain: 1.0,
            gain: 0.5,
            modes: Vec::new(),
        };
        match preset {
            // Stone clicks: a few kHz, ringing 10–30 ms.
            Preset::Gravel => Params {
                modes: modes(&[
                    (1900.0, 0.03, 1.0),
                    (3300.0, 0.02, 0.7),
                    (5200.0, 0.012, 0.5),
                    (7800.0, 0.008, 0.3),
                ]),
                ..base
            },
            // Grains are small and the bed absorbs them: low, heavily damped, dense.
            Preset::Sand => Params {
                rate_hz: 4000.0,
                system_t60_s: 0.2,
                push_period_s: 0.12,
                push_decay: 0.6,
                amplitude_spread: 0.7,
                jitter: 0.5,
                grains: 16,
                gain: 0.15,
                modes: modes(&[
                    (550.0, 0.006, 1.0),
                    (1100.0, 0.004, 0.6),
                    (1900.0, 0.003, 0.3),
                    (3000.0, 0.002, 0.1),
                ]),
                ..base
            },
            Preset::Leaves => Params {
                rate_hz: 1500.0,
                system_t60_s: 0.35,
                pushes: 3,
                push_period_s: 0.14,
                push_decay: 0.85,
                jitter: 0.6,
                grains: 16,
                gain: 0.3,
                modes: modes(&[
                    (2500.0, 0.004, 1.0),
                    (4200.0, 0.003, 0.8),
                    (6500.0, 0.002, 0.6),
                    (9000.0, 0.0015, 0.4),
                ]),
                ..base
            },
            // Cook's maraca: one gourd resonance near 3.2 kHz.
            Preset::Shaker => Params {
                rate_hz: 1000.0,
                system_t60_s: 0.15,
                pushes: 4,
                push_period_s: 0.25,
                push_decay: 1.0,
                amplitude_spread: 0.5,
                jitter: 0.05,
                grains: 8,
                modes: modes(&[(3200.0, 0.008, 1.0)]),
                ..base
            },
            Preset::Rain => Params {
                rate_hz: 60.0,
                system_t60_s: 1.0,
                sustain: 1.0,
                pushes: 0,
                jitter: 0.4,
                grains: 16,
                bubbles: 0.4,
                bubble_radius_min_mm: 0.4,
                bubble_radius_max_mm: 2.5,
                modes: modes(&[
                    (900.0, 0.012, 0.6),
                    (2100.0, 0.008, 0.4),
                    (4000.0, 0.004, 0.3),
                ]),
                ..base
            },
        }
    }
}

impl Settings {
    /// The preset with every written setting applied.
    pub fn params(&self) -> Params {
        let p = Params::preset(self.preset);
        Params {
            rate_hz: self.rate_hz.unwrap_or(p.rate_hz),
            system_t60_s: self.system_t60_s.unwrap_or(p.system_t60_s),
            sustain: self.sustain.unwrap_or(p.sustain),
            pushes: self.pushes.unwrap_or(p.pushes),
            push_period_s: self.push_period_s.unwrap_or(p.push_period_s),
            push_decay: self.push_decay.unwrap_or(p.push_decay),
            amplitude_spread: self.amplitude_spread.unwrap_or(p.amplitude_spread),
            jitter: self.jitter.unwrap_or(p.jitter),
            grains: self.grains.unwrap_or(p.grains),
            bubbles: self.bubbles.unwrap_or(p.bubbles),
            bubble_radius_min_mm: self.bubble_radius_min_mm.unwrap_or(p.bubble_radius_min_mm),
            bubble_radius_max_mm: self.bubble_radius_max_mm.unwrap_or(p.bubble_radius_max_mm),
            bubble_gain: self.bubble_gain.unwrap_or(p.bubble_gain),
            gain: self.gain.unwrap_or(p.gain),
            modes: self.modes.clone().unwrap_or(p.modes),
        }
    }
}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        let p = self.params();
        let mut f = vec![
            Field::new(
                "rate_hz",
                p.rate_hz,
                "Hz",
                (0.0, 50_000.0),
                "collisions per second at energy 1",
            ),
            Field::new(
                "system_t60_s",
                p.system_t60_s,
                "s",
                (0.001, 60.0),
                "system energy decay to −60 dB",
            ),
            Field::new(
                "sustain",
                p.sustain,
                "0..1",
                (0.0, 1.0),
                "energy floor held (rain)",
            ),
            Field::new(
                "pushes",
                f64::from(p.pushes),
                "",
                (0.0, 64.0),
                "shakes / heel and toe",
            ),
            Field::new(
                "push_period_s",
                p.push_period_s,
                "s",
                (0.001, 10.0),
                "time between pushes",
            ),
            Field::new(
                "push_decay",
                p.push_decay,
                "0..1",
                (0.0, 1.0),
                "energy of a push relative to the previous one",
            ),
            Field::new(
                "amplitude_spread",
                p.amplitude_spread,
                "0..1",
                (0.0, 1.0),
                "random spread of collision impulses",
            ),
            Field::new(
                "jitter",
                p.jitter,
                "0..1",
                (0.0, 0.9),
                "relative frequency jitter per collision",
            ),
            Field::new(
                "grains",
                f64::from(p.grains),
                "",
                (1.0, 64.0),
                "particle grains ringing at once",
            ),
            Field::new(
                "bubbles",
                p.bubbles,
                "0..1",
                (0.0, 1.0),
                "probability a collision releases a bubble",
            ),
            Field::new(
                "bubble_radius_min_mm",
                p.bubble_radius_min_mm,
                "mm",
                (0.05, 20.0),
                "smallest bubble radius",
            ),
            Field::new(
                "bubble_radius_max_mm",
                p.bubble_radius_max_mm,
                "mm",
                (0.05, 20.0),
                "largest bubble radius",
            ),
            Field::new(
                "bubble_gain",
                p.bubble_gain,
                "×",
                (0.0, 100.0),
                "bubble level",
            ),
            Field::new("gain", p.gain, "×", (0.0, 1000.0), "output gain"),
        ];
        for (i, m) in p.modes.iter().enumerate() {
            f.push(Field::new(
                format!("modes[{i}].freq_hz"),
                m.freq_hz,
                "Hz",
                (1.0, 100_000.0),
                "particle resonance",
            ));
            f.push(Field::new(
                format!("modes[{i}].t60_s"),
                m.t60_s,
                "s",
                (1e-4, 30.0),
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
        let p = self.params();
        let mut out = Vec::new();
        if p.modes.is_empty() || p.modes.len() > MAX_MODES {
            out.push(Problem::new(
                "modes",
                format!("a particle needs 1..={MAX_MODES} modes"),
            ));
        }
        if p.bubble_radius_min_mm > p.bubble_radius_max_mm {
            out.push(Problem::new(
                "bubble_radius_min_mm",
                "must not exceed bubble_radius_max_mm",
            ));
        }
        out
    }

    fn render(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        let mut particles = Particles::new(&self.params(), ctx, rng);
        let mut samples = vec![0.0f32; ctx.frames()];
        for block in samples.chunks_mut(BLOCK) {
            particles.process(block);
        }
        Ok(vec![Take {
            suffix: None,
            clip: Clip {
                name: "stochastic".into(),
                sample_rate: ctx.sample_rate,
                channels: vec![samples],
                loop_points: None,
            },
        }])
    }
}

/// One particle (grain): a resonator bank and its own generator.
#[derive(Debug, Clone)]
struct Grain {
    bank: ResonatorBank,
    rng: SynthRng,
    specs: Vec<ModeSpec>,
    /// The share of a sub-sample collision at a block's last frame that falls on
    /// the next block's first.
    next: f64,
}

/// A collision found while scanning a block: which grain, where, how hard, and the
/// grain's jittered mode frequencies from then on.
#[derive(Debug, Clone, Copy)]
struct Hit {
    frame: usize,
    grain: usize,
    now: f64,
    next: f64,
    freqs: [f64; MAX_MODES],
}

/// A bubble: `amp·sin(φ)`, pitch `f0·(1 + σt)`, amplitude decaying at `d` per second.
/// The sine runs as a phasor `z = e^{iφ}` turned by `w = e^{i·step}`, itself turned
/// by `e^{i·rise}` each sample (the linear pitch rise): two complex products a
/// sample instead of a `sin`.
#[derive(Debug, Clone, Copy, Default)]
struct Bubble {
    amp: f64,
    decay: f64,
    /// Phasor (real, imaginary), its per-sample turn, and the turn's own turn.
    z: (f64, f64),
    w: (f64, f64),
    rise: (f64, f64),
    /// Phase increment per sample (tracked to release the bubble before it aliases).
    step: f64,
    step_rise: f64,
}

fn turn(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

/// A running particle system (the model's grain). Allocates only in [`Particles::new`].
#[derive(Debug, Clone)]
pub struct Particles {
    rate_per_sample: f64,
    decay: f64,
    sustain: f64,
    energy: f64,
    pushes: u32,
    next_push: u32,
    push_energy: f64,
    push_ratio: f64,
    push_period: f64,
    frame: u64,
    spread: f64,
    jitter: f64,
    gain: f64,
    sub_sample: bool,
    modes: Vec<ParticleMode>,
    grains: Vec<Grain>,
    next_voice: usize,
    bubble_chance: f64,
    radius_min_m: f64,
    radius_ratio: f64,
    bubble_gain: f64,
    bubbles: [Bubble; MAX_BUBBLES],
    next_bubble: usize,
    sample_rate: f64,
    rng: SynthRng,
    collisions: u64,
    /// What DC is left (a bubble's damped sine has a mean; a few collisions of one
    /// sign in a row) is removed at the output.
    dc: DcBlocker,
    /// Collisions of the block being rendered (at most one per frame).
    hits: Vec<Hit>,
    /// One grain's input for the block being rendered.
    input: Vec<f32>,
}

impl Particles {
    /// A system ready to run; generators are seeded from `rng` (system first, then
    /// one per grain).
    pub fn new(p: &Params, ctx: &SynthContext, rng: &mut SynthRng) -> Self {
        let fs = ctx.sample_rate;
        let (precision, used_modes, sub_sample) = match ctx.quality {
            Quality::Draft => (Precision::F32, 1, false),
            Quality::Game => (Precision::F32, MAX_MODES, false),
            Quality::Reference => (Precision::F64, MAX_MODES, true),
        };
        let used = used_modes.min(p.modes.len());
        let system = SynthRng::seed_from_u64(rng.next_u64());
        let specs: Vec<ModeSpec> = p.modes[..used]
            .iter()
            .map(|m| ModeSpec {
                freq_hz: m.freq_hz,
                t60_s: m.t60_s,
                gain: m.gain,
            })
            .collect();
        let grains = (0..p.grains.max(1))
            .map(|_| {
                // Declared now, so retuning on a collision never allocates.
                let mut bank = ResonatorBank::new(fs, precision);
                bank.set_modes(&specs);
                Grain {
                    bank,
                    rng: SynthRng::seed_from_u64(rng.next_u64()),
                    specs: specs.clone(),
                    next: 0.0,
                }
            })
            .collect();
        Self {
            rate_per_sample: p.rate_hz / fs,
            decay: 10f64.powf(-3.0 / (p.system_t60_s * fs)),
            sustain: p.sustain,
            energy: p.sustain,
            pushes: p.pushes,
            next_push: 0,
            push_energy: 1.0,
            push_ratio: p.push_decay,
            push_period: p.push_period_s * fs,
            frame: 0,
            spread: p.amplitude_spread,
            jitter: p.jitter,
            gain: p.gain,
            sub_sample,
            modes: p.modes.clone(),
            grains,
            next_voice: 0,
            bubble_chance: p.bubbles,
            radius_min_m: p.bubble_radius_min_mm * 1e-3,
            radius_ratio: p.bubble_radius_max_mm / p.bubble_radius_min_mm,
            bubble_gain: p.bubble_gain,
            bubbles: [Bubble::default(); MAX_BUBBLES],
            next_bubble: 0,
            sample_rate: fs,
            rng: system,
            collisions: 0,
            dc: DcBlocker::new(fs),
            hits: Vec::with_capacity(SCAN),
            input: vec![0.0; SCAN],
        }
    }

    /// Collisions so far.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// Current system energy (1 after the first push).
    pub fn energy(&self) -> f64 {
        self.energy
    }

    /// Nothing left to sound: no energy, no pushes to come, every grain silent.
    pub fn is_finished(&self) -> bool {
        self.energy == 0.0
            && self.next_push >= self.pushes
            && self
                .grains
                .iter()
                .all(|v| v.bank.is_silent() && v.next == 0.0)
            && self.bubbles.iter().all(|b| b.amp == 0.0)
            && self.dc.is_silent()
    }

    /// Render the next `out.len()` frames into `out` (overwriting it). Real-time
    /// safe: no allocation. The output does not depend on the block sizes.
    pub fn process(&mut self, out: &mut [f32]) {
        if self.is_finished() {
            out.fill(0.0);
            self.frame += out.len() as u64;
            return;
        }
        for chunk in out.chunks_mut(SCAN) {
            self.process_chunk(chunk);
        }
    }

    /// Two passes over at most [`SCAN`] frames: first the system (energy, pushes,
    /// collisions, bubbles) sample by sample, noting each collision; then each
    /// grain's resonators over the whole chunk at once, split only where a
    /// collision retunes and strikes it. Grains cost a block call, not a call per
    /// sample, and a silent grain with no hit costs nothing.
    fn process_chunk(&mut self, out: &mut [f32]) {
        self.hits.clear();
        for (n, o) in out.iter_mut().enumerate() {
            let mut forced = false;
            if self.next_push < self.pushes
                && self.frame as f64 >= f64::from(self.next_push) * self.push_period
            {
                self.energy += self.push_energy;
                self.push_energy *= self.push_ratio;
                self.next_push += 1;
                forced = true;
            }
            if forced
                || (self.energy > 0.0
                    && self.rng.random::<f64>() < self.rate_per_sample * self.energy)
            {
                self.collide(n);
            }
            self.energy = self.sustain + (self.energy - self.sustain) * self.decay;
            if self.sustain == 0.0 && self.energy < ENERGY_FLOOR {
                self.energy = 0.0;
            }
            let mut y = 0.0;
            for b in &mut self.bubbles {
                if b.amp == 0.0 {
                    continue;
                }
                y += b.amp * b.z.1;
                b.z = turn(b.z, b.w);
                b.w = turn(b.w, b.rise);
                b.step += b.step_rise;
                b.amp *= b.decay;
                // Released when inaudible, or before its rising pitch would alias.
                if b.amp < BUBBLE_FLOOR || b.step > 0.9 * std::f64::consts::PI {
                    b.amp = 0.0;
                }
            }
            *o = y as f32;
            self.frame += 1;
        }
        let len = out.len();
        let input = &mut self.input[..len];
        for (index, v) in self.grains.iter_mut().enumerate() {
            let carry = std::mem::take(&mut v.next);
            let mut hits = self.hits.iter().filter(|h| h.grain == index).peekable();
            if carry == 0.0 && hits.peek().is_none() {
                v.bank.ring(out);
                continue;
            }
            input.fill(0.0);
            input[0] = carry as f32;
            let mut from = 0;
            for h in hits {
                v.bank
                    .process(&input[from..h.frame], &mut out[from..h.frame]);
                for (s, f) in v.specs.iter_mut().zip(&h.freqs) {
                    s.freq_hz = *f;
                }
                v.bank.set_modes(&v.specs);
                input[h.frame] += h.now as f32;
                match input.get_mut(h.frame + 1) {
                    Some(x) => *x += h.next as f32,
                    None => v.next += h.next,
                }
                from = h.frame;
            }
            v.bank.process(&input[from..], &mut out[from..]);
        }
        for o in out.iter_mut() {
            *o = self.dc.step(f64::from(*o)) as f32;
        }
    }

    fn collide(&mut self, frame: usize) {
        self.collisions += 1;
        // When within the sample the collision happens (drawn at every tier).
        let delta = self.rng.random::<f64>();
        let amp = self.energy.sqrt() * self.gain;
        let index = self.next_voice;
        self.next_voice = (index + 1) % self.grains.len();
        let v = &mut self.grains[index];
        // Either sign, as in Cook's PhISEM (its input is noise scaled by the
        // energy): one-sided impulses into heavily damped grains add up to a
        // low-frequency swell following the energy, which is DC to a listener.
        let sign = if v.rng.random::<bool>() { 1.0 } else { -1.0 };
        let impulse = sign * amp * (1.0 - self.spread * v.rng.random::<f64>());
        let mut hit = Hit {
            frame,
            grain: index,
            now: impulse,
            next: 0.0,
            freqs: [0.0; MAX_MODES],
        };
        for (i, m) in self.modes.iter().enumerate() {
            let u = v.rng.random::<f64>();
            if let Some(f) = hit.freqs.get_mut(i) {
                *f = m.freq_hz * (1.0 + self.jitter * (2.0 * u - 1.0));
            }
        }
        if self.sub_sample {
            hit.now = impulse * (1.0 - delta);
            hit.next = impulse * delta;
        }
        self.hits.push(hit);
        let chance = v.rng.random::<f64>();
        let size = v.rng.random::<f64>();
        if chance < self.bubble_chance {
            let r = self.radius_min_m * self.radius_ratio.powf(size);
            self.spawn_bubble(r, impulse);
        }
    }

    fn spawn_bubble(&mut self, radius_m: f64, impulse: f64) {
        let fs = self.sample_rate;
        // Minnaert resonance of an air bubble in water at 1 atm:
        // f0 = √(3γP0/ρ)/(2πr) ≈ 3.29/r Hz (γ = 1.4, P0 = 101325 Pa, ρ = 998 kg/m³).
        let f0 = 3.29 / radius_m;
        // Damping and pitch rise after van den Doel, "Physically based models for
        // liquid sounds" (ACM TAP 2005): d = 0.13 + 0.0072·r^(−3/2) per second,
        // f(t) = f0·(1 + σt) with σ = ξ·d, ξ = 0.1.
        let d = 0.13 + 0.0072 * radius_m.powf(-1.5);
        let sigma = 0.1 * d;
        let step = std::f64::consts::TAU * f0 / fs;
        if step > 0.9 * std::f64::consts::PI {
            return;
        }
        // Larger bubbles ring louder: amplitude ∝ √(r / 1 mm).
        // The bubble's sign follows its collision's, so bubbles leave no DC either.
        let amp = self.bubble_gain * impulse.abs() * (radius_m * 1e3).sqrt();
        let phase = if impulse < 0.0 { -1.0 } else { 1.0 };
        if amp < BUBBLE_FLOOR {
            return;
        }
        self.bubbles[self.next_bubble] = Bubble {
            amp,
            decay: (-d / fs).exp(),
            z: (phase, 0.0),
            w: (step.cos(), step.sin()),
            rise: ((step * sigma / fs).cos(), (step * sigma / fs).sin()),
            step,
            step_rise: step * sigma / fs,
        };
        self.next_bubble = (self.next_bubble + 1) % MAX_BUBBLES;
    }
}
