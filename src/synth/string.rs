//! Plucked and struck strings (Karplus–Strong family) with fractional-delay tuning that
//! accounts for every filter's phase delay.
//!
//! The loop is `y[n] = e[n] + F(z)·z^−N·y[n]`: an integer delay line of `N` samples, a
//! symmetric three-tap loop low-pass (damping and brightness; linear phase, so its
//! phase delay is exactly one sample at every frequency), a cascade of first-order
//! allpasses (stiffness: low partials are delayed more than high ones, so the partials
//! are stretched sharp as in a stiff string) and a fractional-delay filter. The
//! fractional delay is *solved* so that the loop's total phase delay at the
//! fundamental — `N` + 1 (low-pass) + the allpasses' phase delay at ω0 + the
//! fractional filter's phase delay at ω0 (not its nominal delay) — equals `fs/f0`
//! exactly; that is what keeps the tuning within a cent up to 4 kHz, where the naive
//! designs (forgetting the low-pass's sample, or using a filter's DC delay) go tens of
//! cents flat.
//!
//! The excitation (a noise burst for a pluck, a raised-cosine pulse for a strike) is
//! shaped by a one-pole low-pass (hardness) and a comb `e[n] − e[n−βP]` (pick
//! position β: harmonics with a node there are missing).
//!
//! Quality tiers:
//! - draft: f32 state, linear-interpolation fractional delay (its magnitude droop is
//!   compensated at f0, but high partials die faster and vary with the note); for
//!   notes whose second partial the droop would kill (above about 1.2 kHz at 48 kHz:
//!   more than 0.1 dB a turn), and where the droop is more than the loop can make
//!   up (long decays of high notes), the first-order Thiran allpass instead;
//! - game: f32 state, first-order Thiran allpass;
//! - reference: f64 state, third-order Thiran allpass (lower orders where a short
//!   period leaves no room for it).
//!
//! The loop gain is set per group delay of the loop at f0 (the time a resonance
//! takes to go round), which is what makes the fundamental's T60 exact with
//! stiffness too, where the dispersion's group and phase delays part.
//!
//! Every tier draws the same random numbers (the pluck's noise burst).

use std::ops::{Add, Mul, Sub};

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};
use crate::clip::Clip;
use crate::Quality;

/// How the string is set moving.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Excitation {
    /// A noise burst one period long (a plectrum or finger).
    #[default]
    Pluck,
    /// A short raised-cosine pulse (a hammer).
    Strike,
}

/// Settings of the string model.
///
/// Tiers: draft = f32 + linear interpolation, game = f32 + first-order Thiran,
/// reference = f64 + third-order Thiran (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Fundamental in Hz, before `transpose` (20..=5000; the transposed pitch must stay
    /// within 20..=5000 Hz and below a quarter of the sample rate).
    pub freq_hz: f64,
    /// Transposition in whole semitones (−36..=36). An integer, so a `[vary]` range
    /// draws whole semitones.
    pub transpose: i32,
    /// Time for the fundamental to decay by 60 dB, in seconds (0.02..=60). Exact at
    /// f0; the loop low-pass is brightened where needed so that this holds.
    pub decay_s: f64,
    /// Loop low-pass gain at Nyquist relative to DC, 0..=1 (0 = dark, high partials
    /// die fast; 1 = all partials decay alike).
    pub brightness: f64,
    /// Pick or strike position as a fraction of the length from the bridge
    /// (0.02..=0.5).
    pub pick_position: f64,
    /// Stiffness 0..=0.9: coefficient magnitude of the four dispersion allpasses
    /// (0 = ideal string, larger = partials stretched sharp, as in piano wire).
    pub stiffness: f64,
    /// Pluck or strike.
    pub excitation: Excitation,
    /// Hardness of the plectrum or hammer, 0..=1 (0 = soft and dull, 1 = bright).
    pub hardness: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            freq_hz: 220.0,
            transpose: 0,
            decay_s: 3.0,
            brightness: 0.5,
            pick_position: 0.2,
            stiffness: 0.0,
            excitation: Excitation::Pluck,
            hardness: 0.7,
        }
    }
}

/// Number of first-order allpasses that make up the stiffness.
const DISPERSION_SECTIONS: usize = 4;
/// ln 1000: a T60 in amplitude decay rates.
const LN_1000: f64 = 6.907_755_278_982_137;
/// Largest loop gain at DC, so the loop always loses energy.
const MAX_LOOP_GAIN: f64 = 0.999_999;
/// A state whose recent output peak falls below this is finished (−140 dBFS).
const SILENCE: f64 = 1e-7;
/// Frames per processing block.
const BLOCK: usize = 256;

impl Settings {
    /// The fundamental after transposition, in Hz.
    pub fn pitch_hz(&self) -> f64 {
        self.freq_hz * 2f64.powf(f64::from(self.transpose) / 12.0)
    }
}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        vec![
            Field::new("freq_hz", self.freq_hz, "Hz", (20.0, 5000.0), "fundamental"),
            Field::new(
                "transpose",
                f64::from(self.transpose),
                "st",
                (-36.0, 36.0),
                "transposition in semitones",
            ),
            Field::new("decay_s", self.decay_s, "s", (0.02, 60.0), "T60 of f0"),
            Field::new(
                "brightness",
                self.brightness,
                "0..1",
                (0.0, 1.0),
                "loop low-pass at Nyquist",
            ),
            Field::new(
                "pick_position",
                self.pick_position,
                "0..1",
                (0.02, 0.5),
                "pick point from the bridge",
            ),
            Field::new(
                "stiffness",
                self.stiffness,
                "0..1",
                (0.0, 0.9),
                "dispersion",
            ),
            Field::new(
                "hardness",
                self.hardness,
                "0..1",
                (0.0, 1.0),
                "plectrum hardness",
            ),
        ]
    }

    fn check(&self, ctx: &SynthContext) -> Vec<Problem> {
        let f0 = self.pitch_hz();
        if !(20.0..=5000.0).contains(&f0) || f0 > 0.25 * ctx.sample_rate {
            return vec![Problem::new(
                "transpose",
                format!(
                    "the transposed pitch {f0:.1} Hz must be within 20..=5000 Hz and below a \
                     quarter of the sample rate"
                ),
            )];
        }
        match LoopDesign::new(self, ctx.sample_rate, ctx.quality) {
            Ok(_) => Vec::new(),
            Err(p) => vec![p],
        }
    }

    fn render(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        if let Some(p) = self.check(ctx).into_iter().next() {
            return Err(p);
        }
        let design = LoopDesign::new(self, ctx.sample_rate, ctx.quality)?;
        let excitation = self.excitation_signal(ctx.sample_rate, rng);
        let mut out = vec![0.0f32; ctx.frames()];
        match ctx.quality {
            Quality::Reference => StringState::<f64>::new(&design, excitation).render(&mut out),
            Quality::Draft | Quality::Game => {
                StringState::<f32>::new(&design, excitation).render(&mut out);
            }
        }
        Ok(vec![Take {
            suffix: None,
            clip: Clip {
                name: "string".to_owned(),
                sample_rate: ctx.sample_rate,
                channels: vec![out],
                loop_points: None,
            },
        }])
    }
}

impl Settings {
    /// The excitation: one period of noise (pluck) or a pulse (strike), low-passed by
    /// the hardness, without DC, combed at the pick position. Draws the same numbers
    /// at every tier.
    fn excitation_signal(&self, rate: f64, rng: &mut SynthRng) -> Vec<f64> {
        let period = rate / self.pitch_hz();
        let len = period.round().max(2.0) as usize;
        let mut e: Vec<f64> = match self.excitation {
            Excitation::Pluck => (0..len).map(|_| 2.0 * rng.random::<f64>() - 1.0).collect(),
            Excitation::Strike => {
                let width = (1.0 + (1.0 - self.hardness) * 0.5 * period).max(2.0);
                let n = width.ceil() as usize;
                (0..n)
                    .map(|i| {
                        let t = (i as f64 + 0.5) / width;
                        0.5 - 0.5 * (2.0 * std::f64::consts::PI * t).cos()
                    })
                    .collect()
            }
        };
        // Hardness: one-pole low-pass, pole at 0 (hard) … 0.95 (soft).
        let pole = 0.95 * (1.0 - self.hardness);
        let mut s = 0.0;
        for x in &mut e {
            s = (1.0 - pole) * *x + pole * s;
            *x = s;
        }
        if self.excitation == Excitation::Pluck {
            let mean = e.iter().sum::<f64>() / e.len() as f64;
            e.iter_mut().for_each(|x| *x -= mean);
        }
        // Pick position: the reflection from the nearer end arrives βP later, inverted.
        let d = (self.pick_position * period).round().max(1.0) as usize;
        let mut combed = vec![0.0; e.len() + d];
        for (i, c) in combed.iter_mut().enumerate() {
            let a = e.get(i).copied().unwrap_or(0.0);
            let b = i
                .checked_sub(d)
                .and_then(|j| e.get(j))
                .copied()
                .unwrap_or(0.0);
            *c = 0.5 * (a - b);
        }
        combed
    }
}

/// The draft tier's linear interpolator gives way to the first-order allpass when
/// its worst droop at the fundamental's double, cos(ω0), is below this (−0.1 dB).
const DRAFT_DROOP: f64 = 0.988_553_094_656_938;

/// The fractional-delay filter of a tier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FractionalDelay {
    /// `y = (1−d)·x[n] + d·x[n−1]`, d in 0..1.
    Linear,
    /// Thiran allpass of this order (maximally flat group delay), d near the order.
    Thiran(usize),
}

impl FractionalDelay {
    /// The filter for a tier.
    pub fn for_quality(q: Quality) -> Self {
        match q {
            Quality::Draft => FractionalDelay::Linear,
            Quality::Game => FractionalDelay::Thiran(1),
            Quality::Reference => FractionalDelay::Thiran(3),
        }
    }

    /// Nominal delays this filter is designed for: (lowest, highest) usable d.
    fn range(self) -> (f64, f64) {
        match self {
            FractionalDelay::Linear => (0.0, 1.0),
            // Thiran is stable for d > order − 1; the best phase flatness is near d = order.
            FractionalDelay::Thiran(n) => (n as f64 - 0.5, n as f64 + 0.5),
        }
    }

    /// Numerator and denominator coefficients (in powers of z^−1) for nominal delay `d`.
    fn coefficients(self, d: f64) -> (Vec<f64>, Vec<f64>) {
        match self {
            FractionalDelay::Linear => (vec![1.0 - d, d], vec![1.0]),
            FractionalDelay::Thiran(order) => {
                // a_k = (−1)^k C(N,k) Π_{n=0}^{N} (d−N+n)/(d−N+k+n)  (Thiran, 1971).
                let nf = order as f64;
                let mut a = vec![1.0; order + 1];
                for (k, ak) in a.iter_mut().enumerate().skip(1) {
                    let mut c = binomial(order, k) * if k % 2 == 1 { -1.0 } else { 1.0 };
                    for n in 0..=order {
                        let n = n as f64;
                        c *= (d - nf + n) / (d - nf + k as f64 + n);
                    }
                    *ak = c;
                }
                let b = a.iter().rev().copied().collect();
                (b, a)
            }
        }
    }
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |c, i| c * (n - i) as f64 / (i + 1) as f64)
}

/// H(e^{iω}) of a rational filter in z^−1, as (re, im).
fn response(b: &[f64], a: &[f64], w: f64) -> (f64, f64) {
    let eval = |c: &[f64]| {
        c.iter().enumerate().fold((0.0, 0.0), |(re, im), (k, &ck)| {
            let p = -w * k as f64;
            (re + ck * p.cos(), im + ck * p.sin())
        })
    };
    let (br, bi) = eval(b);
    let (ar, ai) = eval(a);
    let den = ar * ar + ai * ai;
    ((br * ar + bi * ai) / den, (bi * ar - br * ai) / den)
}

/// Phase delay −arg H / ω in samples, unwrapped to the branch nearest `nominal`.
fn phase_delay(b: &[f64], a: &[f64], w: f64, nominal: f64) -> f64 {
    let (re, im) = response(b, a, w);
    let tau = -im.atan2(re) / w;
    let turn = 2.0 * std::f64::consts::PI / w;
    tau + ((nominal - tau) / turn).round() * turn
}

/// Everything about the loop that is computed once: delays, gains and coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopDesign {
    /// Integer delay-line length N (≥ 1).
    pub delay: usize,
    /// Fractional filter and its solved nominal delay.
    pub fractional: FractionalDelay,
    /// Nominal delay `d` of the fractional filter.
    pub fraction: f64,
    frac_b: Vec<f64>,
    frac_a: Vec<f64>,
    /// Dispersion allpass coefficient (≤ 0).
    pub dispersion: f64,
    /// Dispersion sections in the loop (none at zero stiffness).
    pub sections: usize,
    /// Whether the loop gain reaches the set decay at f0 (false only if no
    /// fractional filter of the tier could, which the filter choice avoids).
    reaches_decay: bool,
    /// Loop low-pass taps `[t0, t1, t0]` times the loop gain.
    lowpass: [f64; 2],
    /// Total loop phase delay at f0, in samples: equals `rate / f0` by construction.
    pub loop_delay: f64,
}

impl LoopDesign {
    /// Design the loop for `s` at `rate` and tier `q`.
    ///
    /// The tier's fractional filter is used where it fits: a Thiran allpass of order
    /// n needs about n − ½ samples of the period, so a short period (a high note at a
    /// low rate, or much of it taken by the dispersion) steps down to a lower order,
    /// and the draft tier's linear interpolation, whose magnitude droops at f0, gives
    /// way to the first-order allpass where the droop is more than the loop gain can
    /// make up (long decays of high notes). Each step down is less accurate for the
    /// high partials, never for the pitch or the decay of the fundamental.
    ///
    /// # Errors
    /// A [`Problem`] on `stiffness` when the dispersion alone leaves no room in the
    /// period for any fractional filter; it names the largest stiffness that fits.
    pub fn new(s: &Settings, rate: f64, q: Quality) -> Result<Self, Problem> {
        let candidates: &[FractionalDelay] = match q {
            // Linear interpolation droops by up to cos(ω) a turn at ω (d = ½). Above
            // about 1.2 kHz at 48 kHz that is more than 0.1 dB a turn at the second
            // partial, which then dies within tens of milliseconds (at 3.52 kHz it was
            // gone too soon to be heard in tune; measured, it read 214 cents off):
            // high notes take the first-order allpass, as the game tier does.
            Quality::Draft
                if (2.0 * std::f64::consts::PI * s.pitch_hz() / rate).cos() < DRAFT_DROOP =>
            {
                &[FractionalDelay::Thiran(1), FractionalDelay::Linear]
            }
            Quality::Draft => &[FractionalDelay::Linear, FractionalDelay::Thiran(1)],
            Quality::Game => &[FractionalDelay::Thiran(1), FractionalDelay::Linear],
            Quality::Reference => &[
                FractionalDelay::Thiran(3),
                FractionalDelay::Thiran(2),
                FractionalDelay::Thiran(1),
                FractionalDelay::Linear,
            ],
        };
        let mut fitted = None;
        for &f in candidates {
            if let Some(d) = Self::with_filter(s, rate, f) {
                if d.reaches_decay || fitted.is_none() {
                    let done = d.reaches_decay;
                    fitted = Some(d);
                    if done {
                        break;
                    }
                }
            }
        }
        fitted.ok_or_else(|| {
            let f0 = s.pitch_hz();
            // The largest stiffness that leaves room for the linear interpolator.
            let (mut lo, mut hi) = (0.0, s.stiffness);
            for _ in 0..40 {
                let m = 0.5 * (lo + hi);
                let probe = Settings {
                    stiffness: m,
                    ..s.clone()
                };
                if Self::with_filter(&probe, rate, FractionalDelay::Linear).is_some() {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            Problem::new(
                "stiffness",
                format!(
                    "{} is too stiff for {f0:.1} Hz at {rate} Hz: the dispersion filters alone \
                     fill the {:.2} samples of one period; at most {:.3} fits",
                    s.stiffness,
                    rate / f0,
                    (lo * 1000.0).floor() / 1000.0
                ),
            )
        })
    }

    /// The loop with fractional filter `fractional`, or `None` if it does not fit
    /// in the period.
    fn with_filter(s: &Settings, rate: f64, fractional: FractionalDelay) -> Option<Self> {
        let f0 = s.pitch_hz();
        let period = rate / f0;
        let w0 = 2.0 * std::f64::consts::PI * f0 / rate;
        let c = -s.stiffness;
        // At zero stiffness each section is a plain unit delay: it joins the line,
        // which leaves the short periods of high notes room for the fractional filter.
        let sections = if c == 0.0 { 0 } else { DISPERSION_SECTIONS };
        let ap_b = [c, 1.0];
        let ap_a = [1.0, c];
        let ap_nominal = (1.0 - c) / (1.0 + c);
        let tau_disp = sections as f64 * phase_delay(&ap_b, &ap_a, w0, ap_nominal);
        // The symmetric low-pass delays exactly one sample.
        let rest = period - 1.0 - tau_disp;
        let (lo, hi) = fractional.range();
        let delay = (rest - lo).floor();
        if delay < 1.0 {
            return None;
        }
        let target = rest - delay;
        // Solve τ_frac(d, ω0) = target by bisection (τ grows with d).
        let tau = |d: f64| {
            let (b, a) = fractional.coefficients(d);
            phase_delay(&b, &a, w0, d)
        };
        let (mut a, mut b) = match fractional {
            FractionalDelay::Linear => (0.0, 1.0),
            FractionalDelay::Thiran(n) => (n as f64 - 1.0 + 1e-6, hi + 1.0),
        };
        if tau(b) < target {
            b = hi + 2.0;
        }
        for _ in 0..80 {
            let m = 0.5 * (a + b);
            if tau(m) < target {
                a = m;
            } else {
                b = m;
            }
        }
        let fraction = 0.5 * (a + b);
        let (frac_b, frac_a) = fractional.coefficients(fraction);
        let loop_delay = delay + 1.0 + tau_disp + tau(fraction);

        // Gains. A loop's resonance decays by its gain once per *group* delay of the
        // loop at f0, not per period: where the dispersion's group delay is below its
        // phase delay (a stiff string) a gain set per period decays too fast. So the
        // gain at f0 is e^(−σ·τ_g) with σ = ln 1000 / (T60·rate) per sample.
        let group = |b: &[f64], a: &[f64], nominal: f64| {
            let dw = 1e-5 * w0;
            let (lo_w, hi_w) = (w0 - dw, w0 + dw);
            (phase_delay(b, a, hi_w, nominal) * hi_w - phase_delay(b, a, lo_w, nominal) * lo_w)
                / (2.0 * dw)
        };
        let tau_g = delay
            + 1.0
            + sections as f64 * group(&ap_b, &ap_a, ap_nominal)
            + group(&frac_b, &frac_a, fraction);
        let rho = (-LN_1000 * tau_g / (s.decay_s * rate)).exp();
        let (fr, fi) = response(&frac_b, &frac_a, w0);
        let frac_mag = (fr * fr + fi * fi).sqrt();
        let cw = w0.cos();
        let lp_mag = |bright: f64| 0.5 * (1.0 + cw) + bright * 0.5 * (1.0 - cw);
        let mut bright = s.brightness;
        if rho / (lp_mag(bright) * frac_mag) > MAX_LOOP_GAIN {
            // Brighten just enough for the decay to be reachable.
            let need = rho / (MAX_LOOP_GAIN * frac_mag);
            bright = ((need - 0.5 * (1.0 + cw)) / (0.5 * (1.0 - cw))).clamp(0.0, 1.0);
        }
        let reaches_decay = rho / (lp_mag(bright) * frac_mag) <= MAX_LOOP_GAIN;
        let g = (rho / (lp_mag(bright) * frac_mag)).min(MAX_LOOP_GAIN);
        // Taps [t0, t1, t0] with t1 + 2·t0 = 1 (DC gain 1) and t1 − 2·t0 = bright.
        let t0 = 0.25 * (1.0 - bright);
        let t1 = 0.5 * (1.0 + bright);
        Some(Self {
            delay: delay as usize,
            fractional,
            fraction,
            frac_b,
            frac_a,
            dispersion: c,
            sections,
            lowpass: [g * t0, g * t1],
            loop_delay,
            reaches_decay,
        })
    }
}

/// f32 or f64 arithmetic for the loop state.
trait Real: Copy + Default + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    fn of(x: f64) -> Self;
    fn to_f64(self) -> f64;
}

impl Real for f32 {
    fn of(x: f64) -> Self {
        x as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

impl Real for f64 {
    fn of(x: f64) -> Self {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
}

/// Most taps of a fractional filter (third-order Thiran).
const MAX_TAPS: usize = 4;

/// A running string. All buffers are allocated in `new`; `process` does not allocate.
struct StringState<T: Real> {
    line: Vec<T>,
    pos: usize,
    /// Low-pass: taps and the two previous inputs.
    lp: [T; 2],
    lp_x: [T; 2],
    /// Dispersion allpasses: coefficient, previous input and output per section.
    ap_c: T,
    sections: usize,
    ap_x: [T; DISPERSION_SECTIONS],
    ap_y: [T; DISPERSION_SECTIONS],
    /// Fractional filter: b, a (a[0] = 1), input and output history.
    fb: [T; MAX_TAPS],
    fa: [T; MAX_TAPS],
    taps: usize,
    fx: [T; MAX_TAPS],
    fy: [T; MAX_TAPS],
    excitation: Vec<T>,
    at: usize,
    finished: bool,
}

impl<T: Real> StringState<T> {
    fn new(d: &LoopDesign, excitation: Vec<f64>) -> Self {
        let mut fb = [T::default(); MAX_TAPS];
        let mut fa = [T::default(); MAX_TAPS];
        for (i, &x) in d.frac_b.iter().enumerate() {
            fb[i] = T::of(x);
        }
        for (i, &x) in d.frac_a.iter().enumerate() {
            fa[i] = T::of(x);
        }
        Self {
            line: vec![T::default(); d.delay],
            pos: 0,
            lp: [T::of(d.lowpass[0]), T::of(d.lowpass[1])],
            lp_x: [T::default(); 2],
            ap_c: T::of(d.dispersion),
            sections: d.sections,
            ap_x: [T::default(); DISPERSION_SECTIONS],
            ap_y: [T::default(); DISPERSION_SECTIONS],
            fb,
            fa,
            taps: d.frac_b.len().max(d.frac_a.len()),
            fx: [T::default(); MAX_TAPS],
            fy: [T::default(); MAX_TAPS],
            excitation: excitation.into_iter().map(T::of).collect(),
            at: 0,
            finished: false,
        }
    }

    fn render(mut self, out: &mut [f32]) {
        for block in out.chunks_mut(BLOCK) {
            self.process(block);
        }
    }

    /// One block. Real-time safe: no allocation.
    fn process(&mut self, out: &mut [f32]) {
        if self.finished {
            out.fill(0.0);
            return;
        }
        let n = self.line.len();
        for o in out.iter_mut() {
            // y[n−N]
            let v = self.line[self.pos];
            // Loop low-pass: symmetric taps, exactly one sample of delay.
            let mut w = self.lp[0] * (v + self.lp_x[1]) + self.lp[1] * self.lp_x[0];
            self.lp_x[1] = self.lp_x[0];
            self.lp_x[0] = v;
            // Dispersion: y = c·x + x[−1] − c·y[−1].
            for k in 0..self.sections {
                let y = self.ap_c * (w - self.ap_y[k]) + self.ap_x[k];
                self.ap_x[k] = w;
                self.ap_y[k] = y;
                w = y;
            }
            // Fractional delay (direct form I).
            for k in (1..self.taps).rev() {
                self.fx[k] = self.fx[k - 1];
            }
            self.fx[0] = w;
            let mut y = T::default();
            for k in 0..self.taps {
                y = y + self.fb[k] * self.fx[k];
            }
            for k in 1..self.taps {
                y = y - self.fa[k] * self.fy[k - 1];
            }
            for k in (1..self.taps).rev() {
                self.fy[k] = self.fy[k - 1];
            }
            self.fy[0] = y;
            if self.at < self.excitation.len() {
                y = y + self.excitation[self.at];
                self.at += 1;
            }
            self.line[self.pos] = y;
            self.pos = if self.pos + 1 == n { 0 } else { self.pos + 1 };
            *o = y.to_f64() as f32;
        }
        // The line holds the last N outputs: once the excitation is over and all of
        // them are inaudible the state stops (and its state is left, not decayed into
        // denormals).
        if self.at >= self.excitation.len() && self.line.iter().all(|v| v.to_f64().abs() < SILENCE)
        {
            self.finished = true;
        }
    }
}

/// The frequency of the strongest component near `guess_hz` in `x`, in Hz, measured
/// from the phase advance of a Hann-windowed DFT bin between windows a growing
/// distance apart (coarse to fine, so no phase wrap is ambiguous). A damped
/// sinusoid gives the same window-shape bias in both windows, so decay does not bias
/// it. Used by the tests and the benchmark's tuning table; `x` should hold at least
/// half a second.
pub fn measure_pitch_hz(x: &[f32], rate: f64, guess_hz: f64) -> f64 {
    let win = ((0.25 * rate) as usize).min(x.len() / 2);
    let bin = |f: f64, start: usize| {
        let w = 2.0 * std::f64::consts::PI * f / rate;
        let (mut re, mut im) = (0.0, 0.0);
        for i in 0..win {
            let h = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * (i as f64 + 0.5) / win as f64).cos();
            let s = f64::from(x[start + i]) * h;
            let p = w * (start + i) as f64;
            re += s * p.cos();
            im -= s * p.sin();
        }
        im.atan2(re)
    };
    let mut f = guess_hz;
    let max_gap = x.len() - win - 1;
    let start = (0.05 * rate) as usize;
    for gap_s in [0.001, 0.01, 0.1, 1.0] {
        let gap = ((gap_s * rate) as usize).min(max_gap.saturating_sub(start));
        if gap == 0 {
            break;
        }
        for _ in 0..2 {
            let a = bin(f, start);
            let b = bin(f, start + gap);
            let mut d = b - a;
            d -= (d / (2.0 * std::f64::consts::PI)).round() * 2.0 * std::f64::consts::PI;
            f += d * rate / (2.0 * std::f64::consts::PI * gap as f64);
        }
    }
    f
}
