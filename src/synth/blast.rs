//! A gunshot: a combustion blast through a barrel, the mechanism's click and a tail.
//!
//! The *muzzle blast* is a Friedlander pressure pulse, the classic idealised blast
//! wave: `p(t) = P·(1 − t/t₊)·e^(−b·t/t₊)` — a near-instant rise to the peak
//! overpressure `P`, a fall through zero at the positive-phase duration `t₊` and a
//! shallower negative phase (Friedlander, 1946; Kinney & Graham, *Explosive Shocks
//! in Air*, 1985). The shock front is a step, so the pulse is generated oversampled
//! and decimated through a band-limiting filter. It excites the *barrel*, a short
//! `Waveguide` (breech reflecting, muzzle open), whose output is mixed with the
//! pulse itself. The *mechanism* (hammer, bolt) is a few metal modes in a
//! `ResonatorBank` at the ratios of a free–free bar (1 : 2.756 : 5.404 : 8.933,
//! Euler–Bernoulli beam theory). The *tail* is what the surroundings send back:
//! slap-back echoes of the low-passed blast (a wall or tree line tens of metres
//! away) and a diffuse decaying noise (the ground, the terrain), low-passed
//! because air absorbs highs over distance. A rough surface scatters what it
//! reflects over tens of milliseconds, so the echoes pass through a chain of
//! Schroeder all-pass diffusers (M. R. Schroeder, "Natural sounding artificial
//! reverberation", JAES 10(3), 1962): each echo arrives as a dense decaying
//! cluster, not a sub-millisecond tick standing 30–50 dB out of the tail.
//!
//! An explosion is the same model with a far longer, lower pulse, no barrel and a
//! long rumbling tail; a tail alone is the model with the dry sound off.
//!
//! # Quality tiers
//! | tier | pulse oversampling | barrel fractional delay | arithmetic |
//! |---|---|---|---|
//! | draft | 1× | linear | f32 state |
//! | game | 4× | Lagrange order 3 | f32 state |
//! | reference | 16× | Lagrange order 5 | f64 |
//!
//! Random numbers are drawn identically at every tier.

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::filters::{DcBlocker, Decimator, OnePole, Svf, DECIMATE_HALF};
use super::resonator::{ModeSpec, Precision, ResonatorBank};
use super::waveguide::{Tube, Waveguide};
use super::{Field, Model, Problem, SynthContext, SynthRng, Take};
use crate::clip::Clip;
use crate::Quality;

/// Settings of the blast model.
///
/// Quality tiers map to the oversampling of the shock front, the barrel's
/// interpolation order and f32/f64 state (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Level of the dry sound (muzzle blast and click), 0..=4; 0 leaves the tail alone.
    pub dry: f64,
    /// The muzzle blast.
    pub muzzle: Muzzle,
    /// The barrel.
    pub barrel: Barrel,
    /// The mechanism's click.
    pub click: Click,
    /// The surroundings' answer.
    pub tail: Tail,
}

/// The Friedlander pulse of the muzzle blast.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Muzzle {
    /// Peak overpressure, relative, 0.01..=10.
    pub peak: f64,
    /// Positive-phase duration t₊, milliseconds, 0.05..=500.
    pub duration_ms: f64,
    /// Decay constant b of the Friedlander form, 0.1..=20.
    pub decay: f64,
    /// Rise time constant of the shock front, milliseconds, 0.001..=50.
    pub rise_ms: f64,
    /// Time from the click to the blast, milliseconds, 0..=100.
    pub delay_ms: f64,
}

/// The barrel as a waveguide.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Barrel {
    /// Share of the barrel's resonance in the blast, 0 (none: an open-air
    /// explosion) ..= 1.
    pub mix: f64,
    /// Length, metres, 0.05..=3.
    pub length_m: f64,
    /// Speed of sound in the propellant gas, m/s, 200..=2000.
    pub speed_m_s: f64,
    /// Reflection at the breech, 0..=0.99.
    pub breech_reflection: f64,
    /// Low-frequency reflection at the open muzzle, 0..=0.99 (inverting).
    pub muzzle_reflection: f64,
    /// Corner of the muzzle's reflection low-pass, Hz, 20..=40000.
    pub muzzle_cutoff_hz: f64,
    /// Corner of the wall-loss low-pass, Hz, 100..=40000.
    pub loss_hz: f64,
}

/// A few metal modes struck by the mechanism.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Click {
    /// Level, 0..=4.
    pub level: f64,
    /// Lowest mode, Hz, 100..=20000 (modes at or above Nyquist are dropped).
    pub freq_hz: f64,
    /// Decay time of the lowest mode, seconds, 0.001..=2 (higher modes decay faster).
    pub t60_s: f64,
}

/// Slap-back echoes and a diffuse decaying tail.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Tail {
    /// Level of the diffuse tail, 0..=4.
    pub level: f64,
    /// Time for the diffuse tail to decay by 60 dB, seconds, 0.01..=10.
    pub t60_s: f64,
    /// Swell of the diffuse tail (its rise time constant), milliseconds, 0.1..=1000.
    pub attack_ms: f64,
    /// Low-pass corner of the tail and echoes (air absorption), Hz, 20..=20000.
    pub cutoff_hz: f64,
    /// Delay of the first slap-back echo, milliseconds, 1..=2000.
    pub slap_ms: f64,
    /// Gain of the first echo, 0..=1; later echoes are weaker.
    pub slap_gain: f64,
    /// Number of echoes, 0..=16.
    pub echoes: u32,
    /// How much each echo is scattered: the gain of the all-pass diffusers,
    /// 0 (discrete echoes, each a copy of the blast) ..= 0.85.
    pub diffusion: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            dry: 1.0,
            muzzle: Muzzle::default(),
            barrel: Barrel::default(),
            click: Click::default(),
            tail: Tail::default(),
        }
    }
}

impl Default for Muzzle {
    fn default() -> Self {
        Self {
            peak: 1.0,
            duration_ms: 0.8,
            decay: 1.5,
            rise_ms: 0.01,
            delay_ms: 0.3,
        }
    }
}

impl Default for Barrel {
    fn default() -> Self {
        Self {
            mix: 0.5,
            length_m: 0.5,
            speed_m_s: 900.0,
            breech_reflection: 0.8,
            muzzle_reflection: 0.6,
            muzzle_cutoff_hz: 2500.0,
            loss_hz: 9000.0,
        }
    }
}

impl Default for Click {
    fn default() -> Self {
        Self {
            level: 0.15,
            freq_hz: 2900.0,
            t60_s: 0.04,
        }
    }
}

impl Default for Tail {
    fn default() -> Self {
        Self {
            level: 0.05,
            t60_s: 0.3,
            attack_ms: 8.0,
            cutoff_hz: 3000.0,
            slap_ms: 120.0,
            slap_gain: 0.2,
            echoes: 3,
            diffusion: 0.6,
        }
    }
}

/// Free–free bar mode ratios and their relative gains and decay factors.
const CLICK_MODES: [(f64, f64, f64); 4] = [
    (1.0, 1.0, 1.0),
    (2.756, 0.6, 0.7),
    (5.404, 0.4, 0.5),
    (8.933, 0.25, 0.35),
];
/// Most echoes, drawn whether used or not (identical draws for any count).
const MAX_ECHOES: usize = 16;
/// Below this every part of the sound is silent.
const SILENT: f64 = 1e-7;
/// Delays of the echo diffusers, milliseconds (mutually prime in samples at
/// common rates, so their echoes do not pile up); each is scaled by a random
/// 0.85..1.15 per variation.
const DIFFUSER_MS: [f64; 6] = [1.3, 2.9, 4.7, 7.1, 11.3, 17.9];
/// Length of the fade applied when `seconds` ends a sound that still rings.
const END_FADE_S: f64 = 0.02;
/// Frames per processing block.
const BLOCK: usize = 256;

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        let m = &self.muzzle;
        let b = &self.barrel;
        let c = &self.click;
        let t = &self.tail;
        vec![
            Field::new(
                "dry",
                self.dry,
                "×",
                (0.0, 4.0),
                "level of the muzzle blast and click",
            ),
            Field::new(
                "muzzle.peak",
                m.peak,
                "×",
                (0.01, 10.0),
                "peak overpressure",
            ),
            Field::new(
                "muzzle.duration_ms",
                m.duration_ms,
                "ms",
                (0.05, 500.0),
                "positive-phase duration",
            ),
            Field::new(
                "muzzle.decay",
                m.decay,
                "",
                (0.1, 20.0),
                "Friedlander decay constant b",
            ),
            Field::new(
                "muzzle.rise_ms",
                m.rise_ms,
                "ms",
                (0.001, 50.0),
                "shock front rise",
            ),
            Field::new(
                "muzzle.delay_ms",
                m.delay_ms,
                "ms",
                (0.0, 100.0),
                "click to blast",
            ),
            Field::new(
                "barrel.mix",
                b.mix,
                "0..1",
                (0.0, 1.0),
                "share of the barrel resonance",
            ),
            Field::new(
                "barrel.length_m",
                b.length_m,
                "m",
                (0.05, 3.0),
                "barrel length",
            ),
            Field::new(
                "barrel.speed_m_s",
                b.speed_m_s,
                "m/s",
                (200.0, 2000.0),
                "speed of sound in the gas",
            ),
            Field::new(
                "barrel.breech_reflection",
                b.breech_reflection,
                "0..1",
                (0.0, 0.99),
                "breech reflection",
            ),
            Field::new(
                "barrel.muzzle_reflection",
                b.muzzle_reflection,
                "0..1",
                (0.0, 0.99),
                "muzzle reflection (inverting)",
            ),
            Field::new(
                "barrel.muzzle_cutoff_hz",
                b.muzzle_cutoff_hz,
                "Hz",
                (20.0, 40_000.0),
                "muzzle reflects below, radiates above",
            ),
            Field::new(
                "barrel.loss_hz",
                b.loss_hz,
                "Hz",
                (100.0, 40_000.0),
                "wall-loss low-pass",
            ),
            Field::new(
                "click.level",
                c.level,
                "×",
                (0.0, 4.0),
                "mechanism click level",
            ),
            Field::new(
                "click.freq_hz",
                c.freq_hz,
                "Hz",
                (100.0, 20_000.0),
                "lowest click mode",
            ),
            Field::new("click.t60_s", c.t60_s, "s", (0.001, 2.0), "click decay"),
            Field::new("tail.level", t.level, "×", (0.0, 4.0), "diffuse tail level"),
            Field::new(
                "tail.t60_s",
                t.t60_s,
                "s",
                (0.01, 10.0),
                "diffuse tail decay to −60 dB",
            ),
            Field::new(
                "tail.attack_ms",
                t.attack_ms,
                "ms",
                (0.1, 1000.0),
                "diffuse tail swell",
            ),
            Field::new(
                "tail.cutoff_hz",
                t.cutoff_hz,
                "Hz",
                (20.0, 20_000.0),
                "air absorption low-pass",
            ),
            Field::new(
                "tail.slap_ms",
                t.slap_ms,
                "ms",
                (1.0, 2000.0),
                "first echo delay",
            ),
            Field::new(
                "tail.slap_gain",
                t.slap_gain,
                "0..1",
                (0.0, 1.0),
                "first echo gain",
            ),
            Field::new(
                "tail.echoes",
                f64::from(t.echoes),
                "",
                (0.0, MAX_ECHOES as f64),
                "number of echoes",
            ),
            Field::new(
                "tail.diffusion",
                t.diffusion,
                "0..1",
                (0.0, 0.85),
                "scattering of each echo (all-pass gain)",
            ),
        ]
    }

    fn check(&self, ctx: &SynthContext) -> Vec<Problem> {
        let b = &self.barrel;
        let delay = b.length_m / b.speed_m_s * ctx.sample_rate;
        if b.mix > 0.0 && delay < 4.0 {
            return vec![Problem::new(
                "barrel.length_m",
                format!("the barrel is {delay:.2} samples long at {} Hz; it must be at least 4 (or set barrel.mix = 0)", ctx.sample_rate),
            )];
        }
        Vec::new()
    }

    fn render(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        let frames = ctx.frames();
        let mut state = State::new(self, ctx, rng);
        let mut out = vec![0.0f32; frames];
        for block in out.chunks_mut(BLOCK) {
            if state.is_done() {
                break;
            }
            state.process(rng, block);
        }
        if !state.is_done() {
            // Cut short by `seconds`: fade the last few milliseconds rather than
            // stopping on a step.
            let fade = ((END_FADE_S * ctx.sample_rate) as usize).min(frames);
            for (i, o) in out[frames - fade..].iter_mut().enumerate() {
                *o *= (1.0 - (i + 1) as f64 / fade as f64) as f32;
            }
        }
        Ok(vec![Take {
            suffix: None,
            clip: Clip {
                name: String::from("blast"),
                sample_rate: ctx.sample_rate,
                channels: vec![out],
                loop_points: None,
            },
        }])
    }
}

/// Accuracy knobs of a tier.
fn tier(q: Quality) -> (usize, usize, Precision) {
    match q {
        Quality::Draft => (1, 1, Precision::F32),
        Quality::Game => (4, 3, Precision::F32),
        Quality::Reference => (16, 5, Precision::F64),
    }
}

/// The Friedlander pulse with a finite rise, starting `delay_ms` after frame 0,
/// generated `os` times per frame and decimated to the output rate.
fn muzzle_pulse(m: &Muzzle, fs: f64, os: usize, max_frames: usize) -> Vec<f64> {
    let t_plus = m.duration_ms * 1e-3 * fs;
    let rise = m.rise_ms * 1e-3 * fs;
    let start = m.delay_ms * 1e-3 * fs;
    // Long enough for e^(−b·t/t₊)·|1 − t/t₊| to fall below SILENT.
    let length = t_plus * (2.0 + (-SILENT.ln() + 3.0) / m.decay);
    // Room for the decimation filter on both sides, so its circular form is linear.
    let pad = DECIMATE_HALF + 1;
    // Never longer than the render (a slow decay of a long pulse could be minutes).
    let frames = ((start + length).ceil() as usize).min(max_frames) + 2 * pad;
    let mut hi = vec![0.0; frames * os];
    let osf = os as f64;
    let t0 = start + pad as f64;
    for (j, h) in hi.iter_mut().enumerate() {
        let t = j as f64 / osf - t0;
        if t >= 0.0 {
            let x = t / t_plus;
            *h = m.peak * (1.0 - (-t / rise).exp()) * (1.0 - x) * (-m.decay * x).exp();
        }
    }
    let mut out = vec![0.0; frames];
    Decimator::new(os).add_into(&hi, &mut out);
    out.drain(..pad);
    out
}

/// The gunshot's running state. `process` does not allocate.
struct State {
    frame: usize,
    dry: f64,
    pulse: Vec<f64>,
    barrel: Option<(Waveguide, f64)>,
    barrel_live: bool,
    click: ResonatorBank,
    /// The low-passed dry sound, for the echoes to read back.
    history: Vec<f64>,
    echo_lp: OnePole,
    echoes: Vec<(usize, f64)>,
    /// The echoes' diffusers, in series.
    diffusers: Vec<AllPass>,
    /// Whether the diffusers may still hold sound.
    diffusers_live: bool,
    /// Last frame that wrote anything into `history`.
    last_dry: usize,
    tail_lp: Svf,
    tail_level: f64,
    tail_decay: f64,
    tail_env: f64,
    tail_rise: f64,
    tail_swell: f64,
    f32_state: bool,
    /// A Friedlander pulse with a slow decay has a long negative phase whose
    /// integral far outweighs the positive one: at a listener that is DC (and a
    /// rising RMS while it lasts). Removed at the output.
    dc: DcBlocker,
}

impl State {
    fn new(s: &Settings, ctx: &SynthContext, rng: &mut SynthRng) -> Self {
        let fs = ctx.sample_rate;
        let (os, order, precision) = tier(ctx.quality);
        let b = &s.barrel;
        let barrel = (b.mix > 0.0).then(|| {
            let tube = Tube {
                sample_rate: fs,
                length_m: b.length_m,
                speed_m_s: b.speed_m_s,
                end_reflection: b.muzzle_reflection,
                valve_reflection: b.breech_reflection,
                end_cutoff_hz: b.muzzle_cutoff_hz,
                loss_hz: b.loss_hz,
            };
            (Waveguide::new(&tube, order, precision), b.mix)
        });
        let mut click = ResonatorBank::new(fs, precision);
        let c = &s.click;
        let modes: Vec<ModeSpec> = CLICK_MODES
            .iter()
            .map(|&(ratio, gain, decay)| ModeSpec {
                freq_hz: c.freq_hz * ratio,
                t60_s: c.t60_s * decay,
                gain: gain * c.level,
            })
            .collect();
        click.set_modes(&modes);
        click.set_threshold(SILENT);
        if c.level > 0.0 {
            click.strike(1.0);
        }
        // Echoes: each later, weaker and a little spread; always MAX_ECHOES × 2 draws.
        let t = &s.tail;
        let mut echoes = Vec::with_capacity(MAX_ECHOES);
        let mut delay_ms = t.slap_ms;
        let mut gain = t.slap_gain;
        for k in 0..MAX_ECHOES {
            let (u, v) = (rng.random::<f64>(), rng.random::<f64>());
            if k < t.echoes as usize && gain > 0.0 {
                echoes.push((
                    (delay_ms * 1e-3 * fs).round() as usize,
                    gain * (0.7 + 0.3 * v),
                ));
            }
            delay_ms *= 1.25 + 0.5 * u;
            gain *= 0.55;
        }
        let longest = echoes.iter().map(|e| e.0).max().unwrap_or(0);
        // Always one draw per diffuser, used or not.
        let diffusers = DIFFUSER_MS
            .iter()
            .map(|ms| {
                let u = rng.random::<f64>();
                let d = (ms * (0.85 + 0.3 * u) * 1e-3 * fs).round().max(1.0) as usize;
                AllPass::new(d, t.diffusion)
            })
            .filter(|_| t.diffusion > 0.0)
            .collect();
        Self {
            frame: 0,
            dry: s.dry,
            pulse: muzzle_pulse(&s.muzzle, fs, os, ctx.frames()),
            barrel,
            barrel_live: true,
            click,
            history: vec![0.0; longest + 1],
            echo_lp: OnePole::new(t.cutoff_hz, fs),
            echoes,
            diffusers,
            diffusers_live: false,
            last_dry: 0,
            tail_lp: Svf::new(t.cutoff_hz, std::f64::consts::FRAC_1_SQRT_2, fs),
            tail_level: t.level,
            tail_decay: 10f64.powf(-3.0 / (t.t60_s * fs)),
            tail_env: 1.0,
            tail_rise: (-1.0 / (t.attack_ms * 1e-3 * fs)).exp(),
            tail_swell: 1.0,
            f32_state: precision == Precision::F32,
            dc: DcBlocker::new(fs),
        }
    }

    fn tail_live(&self) -> bool {
        self.tail_level > 0.0 && self.tail_env * self.tail_level > SILENT
    }

    fn echoes_live(&self) -> bool {
        let longest = self.history.len() - 1;
        !self.echoes.is_empty() && self.frame <= self.last_dry + longest
    }

    fn dry_live(&self) -> bool {
        self.frame < self.pulse.len() || self.barrel_live || !self.click.is_silent()
    }

    /// Nothing is left to hear.
    fn is_done(&self) -> bool {
        !self.dry_live()
            && !self.echoes_live()
            && !self.diffusers_live
            && !self.tail_live()
            && self.dc.is_silent()
    }

    /// Render the next `out.len()` frames into `out`.
    fn process(&mut self, rng: &mut SynthRng, out: &mut [f32]) {
        let dry_live = self.dry_live();
        let mut click = [0.0f32; BLOCK];
        let click = &mut click[..out.len()];
        self.click.ring(click);
        let n_hist = self.history.len();
        for (i, o) in out.iter_mut().enumerate() {
            let n = self.frame + i;
            // The dry sound: the blast, through the barrel, and the click.
            let mut dry = f64::from(click[i]);
            if dry_live {
                let p = self.pulse.get(n).copied().unwrap_or(0.0);
                dry += match &mut self.barrel {
                    Some((wg, mix)) if self.barrel_live => (1.0 - *mix) * p + *mix * wg.step(p),
                    _ => p,
                };
            }
            // Echoes read the low-passed dry sound back.
            let lp = self.echo_lp.step(dry);
            if self.f32_state {
                self.echo_lp.y = f64::from(self.echo_lp.y as f32);
            }
            if dry != 0.0 {
                self.last_dry = n;
            }
            self.history[n % n_hist] = lp;
            let mut y = self.dry * dry;
            let mut echo = 0.0;
            for &(d, g) in &self.echoes {
                if n >= d {
                    echo += g * self.history[(n - d) % n_hist];
                }
            }
            if echo != 0.0 || self.diffusers_live {
                self.diffusers_live = true;
                for a in &mut self.diffusers {
                    echo = a.step(echo);
                }
            }
            y += echo;
            // The diffuse tail: noise with a swell and an exponential decay.
            if self.tail_level > 0.0 {
                let noise = 2.0 * rng.random::<f64>() - 1.0;
                let env = self.tail_env * (1.0 - self.tail_swell);
                let (low, _) = self.tail_lp.step(noise);
                if self.f32_state {
                    self.tail_lp.round_f32();
                }
                y += self.tail_level * env * low;
                self.tail_env *= self.tail_decay;
                self.tail_swell *= self.tail_rise;
            }
            *o += self.dc.step(y) as f32;
        }
        self.frame += out.len();
        self.click.cull();
        if self.frame >= self.pulse.len() {
            if let Some((wg, _)) = &mut self.barrel {
                self.barrel_live = !wg.flush_below(SILENT);
            } else {
                self.barrel_live = false;
            }
        }
        if !self.echoes_live() {
            self.history.fill(0.0);
            self.echo_lp.y = 0.0;
            if self.diffusers_live && self.diffusers.iter().all(|a| a.peak() < SILENT) {
                self.diffusers.iter_mut().for_each(AllPass::clear);
                self.diffusers_live = false;
            }
        }
        if !self.tail_live() {
            self.tail_level = 0.0;
        }
    }
}

/// A Schroeder all-pass: `y = −g·x + x[−d] + g·y[−d]`, flat in magnitude, so it
/// spreads an impulse over time without colouring it. Allocates only in `new`.
struct AllPass {
    /// The delay line holds `x + g·y`, which is `x[−d] + g·y[−d]` `d` frames later.
    line: Vec<f64>,
    at: usize,
    g: f64,
}

impl AllPass {
    fn new(delay: usize, g: f64) -> Self {
        Self {
            line: vec![0.0; delay],
            at: 0,
            g,
        }
    }

    fn step(&mut self, x: f64) -> f64 {
        let w = self.line[self.at];
        let v = x + self.g * w;
        let y = w - self.g * v;
        self.line[self.at] = v;
        self.at = (self.at + 1) % self.line.len();
        y
    }

    fn peak(&self) -> f64 {
        self.line.iter().fold(0.0, |m, v| m.max(v.abs()))
    }

    fn clear(&mut self) {
        self.line.fill(0.0);
    }
}
