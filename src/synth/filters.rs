//! Small f64 filters shared by the synthesis models: a one-pole low-pass, a DC
//! blocker, a TPT state-variable filter and a circular decimator for oversampled
//! parts.

use std::f64::consts::TAU;

use crate::dsp::window::{kaiser, kaiser_beta, sinc};

/// A one-pole low-pass with unity DC gain, `y += a·(x − y)`; a pass-through at or
/// above 0.45 × rate.
#[derive(Debug, Clone, Copy)]
pub(crate) struct OnePole {
    a: f64,
    pub(crate) y: f64,
}

impl OnePole {
    pub(crate) fn new(cutoff_hz: f64, fs: f64) -> Self {
        let a = if cutoff_hz >= 0.45 * fs {
            1.0
        } else {
            1.0 - (-TAU * cutoff_hz / fs).exp()
        };
        Self { a, y: 0.0 }
    }

    pub(crate) fn step(&mut self, x: f64) -> f64 {
        // A pass-through is exact (y + (x − y) need not round back to x).
        self.y = if self.a == 1.0 {
            x
        } else {
            self.y + self.a * (x - self.y)
        };
        self.y
    }
}

/// Corner of the models' DC blocker, Hz: below hearing, and well below the lowest
/// sound any model is meant to make, so it only removes what a listener cannot hear
/// but a mix pays for in headroom.
pub(crate) const DC_CUTOFF_HZ: f64 = 5.0;

/// Below this a DC blocker fed silence has nothing left (−200 dBFS): it stops
/// exactly, so a model's tail still ends in exact zeros.
const DC_FLUSH: f64 = 1e-10;

/// One first-order section of [`DcBlocker`], `y = g·(x − x[−1]) + r·y[−1]`.
#[derive(Debug, Clone, Copy)]
struct DcSection {
    x1: f64,
    y1: f64,
}

impl DcSection {
    fn step(&mut self, x: f64, g: f64, r: f64) -> f64 {
        let y = g * (x - self.x1) + r * self.y1;
        self.x1 = x;
        // Fed silence, the tail stops exactly instead of decaying into denormals.
        self.y1 = if x == 0.0 && y.abs() < DC_FLUSH {
            0.0
        } else {
            y
        };
        self.y1
    }
}

/// A DC blocker: two first-order sections `y = g·(x − x[−1]) + r·y[−1]`, so two
/// zeros at DC (a constant input, and a steadily ramping one, give exactly nothing
/// once settled) and unity gain at Nyquist. A pressure signal at a listener has no
/// DC; models whose sources are one-sided (bubbles that all start in the same phase,
/// a bristle force ramping while the probe sticks, more so while the drive speeds
/// up, a Friedlander pulse's long negative phase) put their output through one.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DcBlocker {
    g: f64,
    r: f64,
    sections: [DcSection; 2],
}

impl DcBlocker {
    pub(crate) fn new(fs: f64) -> Self {
        let r = (-TAU * DC_CUTOFF_HZ / fs).exp();
        Self {
            g: 0.5 * (1.0 + r),
            r,
            sections: [DcSection { x1: 0.0, y1: 0.0 }; 2],
        }
    }

    pub(crate) fn step(&mut self, x: f64) -> f64 {
        let (g, r) = (self.g, self.r);
        let y = self.sections[0].step(x, g, r);
        self.sections[1].step(y, g, r)
    }

    /// Nothing stored: fed zeros it gives exact zeros.
    pub(crate) fn is_silent(&self) -> bool {
        self.sections.iter().all(|s| s.x1 == 0.0 && s.y1 == 0.0)
    }
}

/// A topology-preserving state-variable filter in f64 (Zavalishin's TPT form):
/// low-pass and band-pass outputs.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Svf {
    a1: f64,
    a2: f64,
    a3: f64,
    k: f64,
    ic1: f64,
    ic2: f64,
    g: f64,
}

impl Svf {
    pub(crate) fn new(cutoff_hz: f64, q: f64, fs: f64) -> Self {
        let fc = cutoff_hz.min(0.49 * fs);
        let g = (std::f64::consts::PI * fc / fs).tan();
        let k = 1.0 / q;
        let a1 = 1.0 / (1.0 + g * (g + k));
        let a2 = g * a1;
        Self {
            a1,
            a2,
            a3: g * a2,
            k,
            ic1: 0.0,
            ic2: 0.0,
            g,
        }
    }

    /// One sample; returns (low-pass, band-pass). The band-pass has unity peak gain.
    pub(crate) fn step(&mut self, x: f64) -> (f64, f64) {
        let v3 = x - self.ic2;
        let v1 = self.a1 * self.ic1 + self.a2 * v3;
        let v2 = self.ic2 + self.a2 * self.ic1 + self.a3 * v3;
        self.ic1 = 2.0 * v1 - self.ic1;
        self.ic2 = 2.0 * v2 - self.ic2;
        (v2, self.k * v1)
    }

    /// Round the state to f32 (the f32 tiers).
    pub(crate) fn round_f32(&mut self) {
        self.ic1 = f64::from(self.ic1 as f32);
        self.ic2 = f64::from(self.ic2 as f32);
    }

    /// Frames for the filter's transient to decay to `fraction`: its poles decay
    /// at a rate of at least min(ω/(2Q), …); bounded by the slower of the two.
    pub(crate) fn settle_frames(&self, fraction: f64) -> f64 {
        // Analog prototype poles: s = ω(−k/2 ± √(k²/4 − 1)); the slowest decay rate
        // is ω·(k/2 − √(k²/4 − 1)) when overdamped, ω·k/2 otherwise. ω in rad/sample
        // follows from the prewarped g = tan(ω/2).
        let w = 2.0 * self.g.atan();
        let half_k = 0.5 * self.k;
        let rate = if half_k > 1.0 {
            w * (half_k - (half_k * half_k - 1.0).sqrt())
        } else {
            w * half_k
        };
        -fraction.ln() / rate.max(1e-9)
    }
}

/// Circular decimation by an integer factor through a Kaiser-windowed sinc
/// low-pass at 0.45 of the output rate (80 dB stop band).
#[derive(Debug, Clone)]
pub(crate) struct Decimator {
    factor: usize,
    taps: Vec<f64>,
}

/// Half-length of the decimation filter in output samples.
pub(crate) const DECIMATE_HALF: usize = 8;

impl Decimator {
    pub(crate) fn new(factor: usize) -> Self {
        if factor == 1 {
            return Self {
                factor,
                taps: vec![1.0],
            };
        }
        let half = (DECIMATE_HALF * factor) as i64;
        let cutoff = 0.9 / factor as f64; // of the oversampled Nyquist
        let beta = kaiser_beta(80.0);
        let mut taps: Vec<f64> = (-half..=half)
            .map(|k| cutoff * sinc(cutoff * k as f64) * kaiser(k as f64 / half as f64, beta))
            .collect();
        let sum: f64 = taps.iter().sum();
        for t in &mut taps {
            *t /= sum;
        }
        Self { factor, taps }
    }

    /// Filter the periodic `hi` and add every `factor`-th sample into `out`.
    pub(crate) fn add_into(&self, hi: &[f64], out: &mut [f64]) {
        let n = hi.len() as i64;
        let half = (self.taps.len() / 2) as i64;
        for (m, o) in out.iter_mut().enumerate() {
            let first = (m * self.factor) as i64 - half;
            let acc: f64 = self
                .taps
                .iter()
                .enumerate()
                .map(|(k, h)| h * hi[(first + k as i64).rem_euclid(n) as usize])
                .sum();
            *o += acc;
        }
    }
}
