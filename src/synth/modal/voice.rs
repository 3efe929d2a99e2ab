//! A modal sound as it renders: a tier's knobs, the bodies and their hits drawn
//! from the settings, and the state that rings them.

use super::super::resonator::{ModeSpec, Precision, ResonatorBank};
use super::super::{Problem, SynthContext, SynthRng};
use super::settings::{Preset, BELL};
use super::{
    mode_weight, shape_ratios, BodyMode, ContactKind, HuntCrossley, Pattern, Settings, Shape,
    BLOCK, LN_1000, MAX_MODES, MIN_T60_S,
};
use crate::Quality;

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
    pub(super) fn preset(&self) -> Preset {
        self.material.preset()
    }

    pub(super) fn shape(&self) -> Shape {
        self.shape.unwrap_or(self.preset().shape)
    }

    pub(super) fn decay(&self) -> f64 {
        self.decay_s.unwrap_or(self.preset().decay_s)
    }

    pub(super) fn hf(&self) -> f64 {
        self.hf_damping.unwrap_or(self.preset().hf_damping)
    }

    pub(super) fn roll(&self) -> f64 {
        self.rolloff.unwrap_or(self.preset().rolloff)
    }

    pub(super) fn contact_time(&self) -> f64 {
        self.contact.time_s.unwrap_or(self.preset().contact_time_s)
    }

    pub(super) fn stiffness(&self) -> f64 {
        self.contact.stiffness.unwrap_or(self.preset().stiffness)
    }

    /// Number of declared modes.
    pub(super) fn declared(&self) -> usize {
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
