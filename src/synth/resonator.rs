//! A bank of exact damped resonators: the body of modal, stochastic and friction models.
//!
//! Each mode is a complex phasor `z ← p·z + g·x` with pole `p = r·e^{iθ}`,
//! `θ = 2πf/fs` and `r = 10^(−3/(T60·fs))`; the output is `Σ Im(z)`. This is the
//! impulse-invariant form of a damped sinusoid, so frequency and decay are exact at
//! any rate (no bilinear warping). Changing a mode's frequency or decay changes only
//! its pole, never its state, so the energy of a ringing mode is continuous across a
//! change.
//!
//! Culling: modes at or above Nyquist are dropped when set; a mode whose amplitude
//! |z| falls below the threshold is zeroed exactly and skipped until struck again, so
//! silent modes cost nothing and no state ever decays into denormals.
//!
//! API contract (used by several models): `set_modes`, `strike`, `process`,
//! `ring`, `step`, the counters and `is_silent`.

/// One mode as declared by a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeSpec {
    /// Frequency in Hz (> 0). Modes at or above Nyquist are dropped.
    pub freq_hz: f64,
    /// Time for the mode to decay by 60 dB, in seconds (> 0).
    pub t60_s: f64,
    /// Input gain: how strongly an input (force) excites this mode, including the
    /// mode shape at the strike and pickup points.
    pub gain: f64,
}

/// Arithmetic precision of the resonator state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// f32 state and coefficients (fast; the pole radius is rounded down so it
    /// stays below 1).
    F32,
    /// f64 state and coefficients (exact decay for very long, low modes).
    F64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Mode {
    /// Pole, real and imaginary part.
    pr: f64,
    pi: f64,
    /// State, real and imaginary part.
    zr: f64,
    zi: f64,
    gain: f64,
    /// Below Nyquist and well-formed.
    kept: bool,
    /// Above the threshold.
    active: bool,
}

/// A bank of damped resonators.
#[derive(Debug, Clone)]
pub struct ResonatorBank {
    sample_rate: f64,
    precision: Precision,
    threshold: f64,
    modes: Vec<Mode>,
}

/// Default audibility threshold of a mode's amplitude (−120 dB re full scale).
pub const DEFAULT_THRESHOLD: f64 = 1e-6;

impl ResonatorBank {
    /// An empty bank at `sample_rate` Hz.
    pub fn new(sample_rate: f64, precision: Precision) -> Self {
        Self {
            sample_rate,
            precision,
            threshold: DEFAULT_THRESHOLD,
            modes: Vec::new(),
        }
    }

    /// Set the amplitude below which a mode is zeroed and skipped.
    pub fn set_threshold(&mut self, amplitude: f64) {
        self.threshold = amplitude.max(0.0);
    }

    /// Declare the modes. Modes keep their state by index, so calling this while
    /// the bank rings retunes it without a jump in energy. Modes at or above
    /// Nyquist, or with a non-positive or non-finite frequency or T60, are dropped.
    pub fn set_modes(&mut self, specs: &[ModeSpec]) {
        self.modes.resize(specs.len(), Mode::default());
        let nyquist = 0.5 * self.sample_rate;
        for (m, s) in self.modes.iter_mut().zip(specs) {
            let ok = s.freq_hz.is_finite()
                && s.t60_s.is_finite()
                && s.gain.is_finite()
                && s.freq_hz > 0.0
                && s.freq_hz < nyquist
                && s.t60_s > 0.0;
            m.kept = ok;
            if !ok {
                *m = Mode::default();
                continue;
            }
            let theta = std::f64::consts::TAU * s.freq_hz / self.sample_rate;
            let r = 10f64.powf(-3.0 / (s.t60_s * self.sample_rate));
            m.pr = r * theta.cos();
            m.pi = r * theta.sin();
            if self.precision == Precision::F32 {
                // Round the pole to f32 and make sure its radius stays below 1.
                let (mut pr, mut pi) = (m.pr as f32, m.pi as f32);
                while f64::from(pr).hypot(f64::from(pi)) >= 1.0 {
                    pr = f32::from_bits(pr.to_bits() - 1);
                    pi = f32::from_bits(pi.to_bits().saturating_sub(1));
                }
                m.pr = f64::from(pr);
                m.pi = f64::from(pi);
            }
            m.gain = s.gain;
        }
    }

    /// An impulse of size `impulse` into every kept mode.
    pub fn strike(&mut self, impulse: f64) {
        for m in self.modes.iter_mut().filter(|m| m.kept) {
            m.zr += m.gain * impulse;
            m.active = true;
        }
    }

    /// One sample with input `x`; returns the output sample.
    pub fn step(&mut self, x: f64) -> f64 {
        let mut y = 0.0;
        let f32_state = self.precision == Precision::F32;
        for m in self.modes.iter_mut().filter(|m| m.kept) {
            let drive = m.gain * x;
            if !m.active && drive == 0.0 {
                continue;
            }
            m.active = true;
            let zr = m.pr * m.zr - m.pi * m.zi + drive;
            let zi = m.pr * m.zi + m.pi * m.zr;
            m.zr = zr;
            m.zi = zi;
            if f32_state {
                m.zr = f64::from(m.zr as f32);
                m.zi = f64::from(m.zi as f32);
            }
            y += m.zi;
        }
        y
    }

    /// Drive every mode with `input` and add the response to `out` (same length).
    pub fn process(&mut self, input: &[f32], out: &mut [f32]) {
        for (x, o) in input.iter().zip(out.iter_mut()) {
            *o += self.step(f64::from(*x)) as f32;
        }
        self.cull();
    }

    /// Let the bank ring freely, adding its output to `out`.
    pub fn ring(&mut self, out: &mut [f32]) {
        if self.is_silent() {
            return;
        }
        for o in out.iter_mut() {
            *o += self.step(0.0) as f32;
        }
        self.cull();
    }

    /// Zero and deactivate modes below the threshold (call at block ends).
    pub fn cull(&mut self) {
        let t2 = self.threshold * self.threshold;
        for m in self.modes.iter_mut().filter(|m| m.active) {
            if (m.zr * m.zr + m.zi * m.zi) * m.gain.abs().max(1.0) < t2 {
                m.zr = 0.0;
                m.zi = 0.0;
                m.active = false;
            }
        }
    }

    /// Modes declared.
    pub fn declared(&self) -> usize {
        self.modes.len()
    }

    /// Modes kept (below Nyquist, well-formed).
    pub fn kept(&self) -> usize {
        self.modes.iter().filter(|m| m.kept).count()
    }

    /// Modes currently above the threshold.
    pub fn active(&self) -> usize {
        self.modes.iter().filter(|m| m.active).count()
    }

    /// No mode is above the threshold: processing without input costs nothing.
    pub fn is_silent(&self) -> bool {
        !self.modes.iter().any(|m| m.active)
    }

    /// Sum of every mode's energy (|z|²), for passivity checks.
    pub fn energy(&self) -> f64 {
        self.modes.iter().map(|m| m.zr * m.zr + m.zi * m.zi).sum()
    }
}
