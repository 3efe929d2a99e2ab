//! Digital waveguide tubes: a pair of fractional delay lines with a reflection at
//! each end and lumped wall losses — the exhaust of the engine, the barrel of a gun.

use super::filters::OnePole;
use super::resonator::Precision;

/// A tube for a [`Waveguide`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tube {
    /// Sample rate in Hz.
    pub sample_rate: f64,
    /// Length, metres (> 0).
    pub length_m: f64,
    /// Speed of sound inside, m/s (> 0).
    pub speed_m_s: f64,
    /// Low-frequency reflection of the open end, 0..=1 (applied inverted).
    pub end_reflection: f64,
    /// Reflection of the closed (source) end, 0..=1.
    pub valve_reflection: f64,
    /// Corner of the open end's reflection low-pass, Hz; at or above 0.45 × rate
    /// the end reflects every frequency alike.
    pub end_cutoff_hz: f64,
    /// Corner of the wall-loss low-pass per round trip, Hz; at or above 0.45 ×
    /// rate the walls are lossless.
    pub loss_hz: f64,
}

impl Tube {
    /// One-way delay in samples.
    pub fn delay_samples(&self) -> f64 {
        self.length_m / self.speed_m_s * self.sample_rate
    }

    /// Frames until a pulse inside has decayed to `fraction` of its size (infinite
    /// for a lossless tube).
    pub fn settle_frames(&self, fraction: f64) -> f64 {
        let g = self.end_reflection * self.valve_reflection;
        let round_trip = 2.0 * self.delay_samples();
        if g <= 1e-12 {
            round_trip
        } else if g >= 1.0 {
            f64::INFINITY
        } else {
            round_trip * (fraction.ln() / g.ln()).max(1.0)
        }
    }
}

/// A digital waveguide tube: two delay lines (towards the open end and back), a
/// reflection at each end and lumped wall losses.
///
/// The input enters at the source (valve) end; the output is the pressure wave
/// leaving the open end, `a·(1 − R·LP)` for an arriving wave `a`. Fractional
/// delays use Lagrange interpolation of odd order with the delay in the central
/// interval, where its gain never exceeds 1 at any frequency (Välimäki, 1995), and
/// the reflection and loss filters are one-pole low-passes with unity DC gain, so
/// with reflections ≤ 1 the loop gain never exceeds 1: the tube is passive.
#[derive(Debug, Clone)]
pub struct Waveguide {
    towards_end: DelayLine,
    towards_source: DelayLine,
    end_reflection: f64,
    valve_reflection: f64,
    end_filter: OnePole,
    loss_filter: OnePole,
    f32_state: bool,
}

impl Waveguide {
    /// A tube with fractional delays interpolated at `order` (1, 3, 5 or 7; other
    /// values take the next odd order up to 7). The one-way delay must be at least
    /// `(order + 3) / 2` samples.
    pub fn new(tube: &Tube, order: usize, precision: Precision) -> Self {
        let order = (order.clamp(1, 7)) | 1;
        let d = tube.delay_samples().max((order + 3) as f64 / 2.0);
        Self {
            towards_end: DelayLine::new(d, order),
            towards_source: DelayLine::new(d, order),
            end_reflection: tube.end_reflection,
            valve_reflection: tube.valve_reflection,
            end_filter: OnePole::new(tube.end_cutoff_hz, tube.sample_rate),
            loss_filter: OnePole::new(tube.loss_hz, tube.sample_rate),
            f32_state: precision == Precision::F32,
        }
    }

    /// One sample: `x` enters at the source end; returns the wave leaving the open end.
    pub fn step(&mut self, x: f64) -> f64 {
        let a = self.towards_end.read();
        let b = self.towards_source.read();
        let reflected = -self.end_reflection * self.end_filter.step(a);
        let into = x + self.valve_reflection * self.loss_filter.step(b);
        let (into, reflected) = if self.f32_state {
            self.end_filter.y = f64::from(self.end_filter.y as f32);
            self.loss_filter.y = f64::from(self.loss_filter.y as f32);
            (f64::from(into as f32), f64::from(reflected as f32))
        } else {
            (into, reflected)
        };
        self.towards_end.write(into);
        self.towards_source.write(reflected);
        a + reflected
    }

    /// Sum of squares of the samples travelling in the tube (in both directions).
    pub fn energy(&self) -> f64 {
        self.towards_end.energy() + self.towards_source.energy()
    }

    /// Largest magnitude travelling in the tube (or held in its filters).
    pub fn peak(&self) -> f64 {
        self.towards_end
            .peak()
            .max(self.towards_source.peak())
            .max(self.end_filter.y.abs())
            .max(self.loss_filter.y.abs())
    }

    /// Zero the whole state exactly once nothing in it is above `threshold`, so a
    /// silent tube never decays into denormals. Returns whether it is silent.
    pub fn flush_below(&mut self, threshold: f64) -> bool {
        if self.peak() >= threshold {
            return false;
        }
        self.towards_end.clear();
        self.towards_source.clear();
        self.end_filter.y = 0.0;
        self.loss_filter.y = 0.0;
        true
    }
}

/// A delay line read at a fixed fractional delay through Lagrange weights.
#[derive(Debug, Clone)]
struct DelayLine {
    buf: Vec<f64>,
    mask: usize,
    pos: usize,
    /// Samples between the newest written sample and the first tap.
    base: usize,
    /// Samples in flight: the newest `ceil(delay)` (older ones have been read out).
    span: usize,
    weights: Vec<f64>,
}

impl DelayLine {
    fn new(delay: f64, order: usize) -> Self {
        // Taps x[n − base − k], k = 0..=order, with the interpolation point in the
        // central interval [(order−1)/2, (order+1)/2).
        let base = (delay.floor() as usize)
            .saturating_sub((order - 1) / 2)
            .max(1);
        let x = delay - base as f64;
        let weights = (0..=order)
            .map(|k| {
                (0..=order)
                    .filter(|&j| j != k)
                    .map(|j| (x - j as f64) / (k as f64 - j as f64))
                    .product()
            })
            .collect();
        let size = (base + order + 2).next_power_of_two();
        Self {
            buf: vec![0.0; size],
            mask: size - 1,
            pos: 0,
            base,
            span: delay.ceil() as usize,
            weights,
        }
    }

    /// The sample `delay` samples before the next one to be written.
    fn read(&self) -> f64 {
        let newest = self.pos + self.buf.len() - self.base;
        self.weights
            .iter()
            .enumerate()
            .map(|(k, w)| w * self.buf[(newest - k) & self.mask])
            .sum()
    }

    fn write(&mut self, x: f64) {
        self.buf[self.pos] = x;
        self.pos = (self.pos + 1) & self.mask;
    }

    /// The samples in flight.
    fn in_flight(&self) -> impl Iterator<Item = f64> + '_ {
        let newest = self.pos + self.buf.len() - 1;
        (0..self.span).map(move |k| self.buf[(newest - k) & self.mask])
    }

    fn energy(&self) -> f64 {
        self.in_flight().map(|x| x * x).sum()
    }

    fn peak(&self) -> f64 {
        self.in_flight().fold(0.0, |m, x| m.max(x.abs()))
    }

    fn clear(&mut self) {
        self.buf.fill(0.0);
    }
}
