//! A bank of exact damped resonators: the body of modal, stochastic and friction models.
//!
//! Each mode is a complex phasor `z ← p·z + g·x` with pole `p = r·e^{iθ}`,
//! `θ = 2πf/fs` and `r = 10^(−3/(T60·fs))`; the output is `Σ Im(z)`. This is the
//! impulse-invariant form of a damped sinusoid, so frequency and decay are exact at
//! any rate (no bilinear warping). Changing a mode's frequency or decay changes only
//! its pole, never its state, so the energy of a ringing mode is continuous across a
//! change.
//!
//! # Precision
//!
//! [`Precision::F64`] runs every mode in f64. [`Precision::F32`] runs a mode in f32
//! where f32 holds its pole: the pole is rounded to f32 (towards zero until its radius
//! is below 1) and the mode stays in f32 only if the rounded pole's decay rate is
//! within 0.1 % and its frequency within 1 ppm of the exact ones; otherwise (low
//! modes with long decays, where `1 − r` is close to f32's resolution) it runs in f64.
//! An f64 pole's radius is at most `1 − 2⁻⁴⁰` (a T60 of years), so no rounded pole
//! ever reaches the unit circle.
//!
//! # Cost
//!
//! Active modes are packed into lanes (16 f32 or 8 f64 per group); the kernels in
//! `x86.rs` (AVX2, AVX-512F, chosen at run time) and the reference in `scalar.rs`
//! compute bit-identical results. Modes at or above Nyquist are dropped when set; a
//! strike that would excite a mode below the threshold leaves it off; every
//! 64 samples of the bank's own clock (so results do not depend
//! on block sizes), modes whose amplitude |z| is below the threshold are zeroed
//! exactly and removed from the packed set, so silent modes cost nothing and no state
//! lingers in denormals.
//!
//! API contract (used by several models): `set_modes`, `strike`, `process`,
//! `ring`, `step`, the counters and `is_silent`.
//!
//! ```
//! use animaudio::synth::resonator::{ModeSpec, Precision, ResonatorBank};
//!
//! let mut bank = ResonatorBank::new(48_000.0, Precision::F32);
//! bank.set_modes(&[ModeSpec { freq_hz: 440.0, t60_s: 0.5, gain: 1.0 }]);
//! bank.strike(0.5);
//! let mut out = vec![0.0f32; 48_000];
//! bank.ring(&mut out); // real-time safe: no allocation
//! // After 1 s the mode is 120 dB down, below the threshold: zeroed and skipped.
//! assert!(bank.is_silent() && bank.energy() == 0.0);
//! ```

mod scalar;
#[cfg(target_arch = "x86_64")]
mod x86;

use crate::dsp::simd::Isa;
use scalar::{Lanes, Real, CHUNK, W32, W64};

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
    /// f32 state and coefficients where f32 holds the pole, f64 for the modes where
    /// it does not (see the module documentation).
    F32,
    /// f64 state and coefficients for every mode.
    F64,
}

/// The pole a mode actually runs with, after rounding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pole {
    /// |p|, computed in f64 from the coefficients used.
    pub radius: f64,
    /// Angle in radians per sample.
    pub angle: f64,
    /// The arithmetic the mode runs in.
    pub precision: Precision,
}

/// Default audibility threshold of a mode's amplitude (−120 dB re full scale).
pub const DEFAULT_THRESHOLD: f64 = 1e-6;

/// Largest pole radius of an f64 mode.
const MAX_RADIUS: f64 = 1.0 - 1.0 / (1u64 << 40) as f64;
/// Largest relative error of a rounded f32 pole's decay rate (ln r) that f32 may keep.
const F32_DECAY_TOLERANCE: f64 = 1e-3;
/// Largest relative error of a rounded f32 pole's angle that f32 may keep.
const F32_ANGLE_TOLERANCE: f64 = 1e-6;
/// Marks a mode that is not in a packed set.
const OFF: u32 = u32::MAX;

/// A declared mode.
#[derive(Debug, Clone, Copy)]
struct Mode {
    /// Exact pole (f64) and the input gain.
    pr: f64,
    pi: f64,
    gain: f64,
    /// Below Nyquist and well-formed.
    kept: bool,
    /// Runs in f64.
    wide: bool,
    /// Slot in its packed set, or [`OFF`].
    slot: u32,
}

impl Default for Mode {
    fn default() -> Self {
        Self {
            pr: 0.0,
            pi: 0.0,
            gain: 0.0,
            kept: false,
            wide: false,
            slot: OFF,
        }
    }
}

/// The active modes of one precision, packed into lanes; entries from `len` up to
/// the next whole group are zero.
#[derive(Debug, Clone, Default)]
struct Set<T> {
    pr: Vec<T>,
    pi: Vec<T>,
    g: Vec<T>,
    re: Vec<T>,
    im: Vec<T>,
    /// Declared index of each slot.
    index: Vec<u32>,
    len: usize,
}

impl<T: Real + Into<f64>> Set<T> {
    /// Room for `n` modes without allocating.
    fn reserve(&mut self, n: usize, width: usize) {
        let cap = n.div_ceil(width) * width;
        for v in [
            &mut self.pr,
            &mut self.pi,
            &mut self.g,
            &mut self.re,
            &mut self.im,
        ] {
            if v.len() < cap {
                v.resize(cap, T::ZERO);
            }
        }
        if self.index.len() < cap {
            self.index.resize(cap, OFF);
        }
    }

    /// Lanes in use, rounded up to whole groups.
    fn padded(&self, width: usize) -> usize {
        self.len.div_ceil(width) * width
    }

    fn push(&mut self, index: usize, (pr, pi, g): (T, T, T), (re, im): (T, T)) -> u32 {
        let s = self.len;
        self.pr[s] = pr;
        self.pi[s] = pi;
        self.g[s] = g;
        self.re[s] = re;
        self.im[s] = im;
        self.index[s] = index as u32;
        self.len += 1;
        s as u32
    }

    fn clear_slot(&mut self, s: usize) {
        self.pr[s] = T::ZERO;
        self.pi[s] = T::ZERO;
        self.g[s] = T::ZERO;
        self.re[s] = T::ZERO;
        self.im[s] = T::ZERO;
        self.index[s] = OFF;
    }

    /// Keep the slots for which `keep(slot)` holds, in order; update the modes' slots
    /// and zero what is left behind.
    fn retain(&mut self, modes: &mut [Mode], mut keep: impl FnMut(&Self, usize) -> bool) {
        let mut w = 0;
        for r in 0..self.len {
            let index = self.index[r] as usize;
            if keep(self, r) {
                if w != r {
                    self.pr[w] = self.pr[r];
                    self.pi[w] = self.pi[r];
                    self.g[w] = self.g[r];
                    self.re[w] = self.re[r];
                    self.im[w] = self.im[r];
                    self.index[w] = self.index[r];
                }
                modes[index].slot = w as u32;
                w += 1;
            } else {
                modes[index].slot = OFF;
            }
        }
        for s in w..self.len {
            self.clear_slot(s);
        }
        self.len = w;
    }

    /// Active modes whose |z|² is below `t2` (the count as a plain loop over the
    /// state, which vectorises: it runs every 64 samples).
    fn quiet(&self, t2: T) -> usize
    where
        T: PartialOrd,
    {
        let (re, im) = (&self.re[..self.len], &self.im[..self.len]);
        re.iter()
            .zip(im)
            .filter(|&(&r, &i)| r * r + i * i < t2)
            .count()
    }

    fn energy(&self) -> f64 {
        (0..self.len)
            .map(|s| {
                let (re, im): (f64, f64) = (self.re[s].into(), self.im[s].into());
                re * re + im * im
            })
            .sum()
    }

    fn lanes(&mut self, width: usize) -> Lanes<'_, T> {
        let n = self.padded(width);
        Lanes {
            pr: &self.pr[..n],
            pi: &self.pi[..n],
            g: &self.g[..n],
            re: &mut self.re[..n],
            im: &mut self.im[..n],
        }
    }
}

/// A bank of damped resonators.
#[derive(Debug, Clone)]
pub struct ResonatorBank {
    sample_rate: f64,
    precision: Precision,
    threshold: f64,
    isa: Isa,
    modes: Vec<Mode>,
    narrow: Set<f32>,
    wide: Set<f64>,
    /// Kept modes with a non-zero gain that are not active (an input switches them on).
    idle_driven: usize,
    /// Samples since the last cull (the culling grid).
    phase: usize,
    /// Scratch for the kernels' lane accumulators, one chunk's worth.
    acc32: Vec<f32>,
    acc64: Vec<f64>,
}

impl ResonatorBank {
    /// An empty bank at `sample_rate` Hz, on the fastest kernels this CPU runs.
    pub fn new(sample_rate: f64, precision: Precision) -> Self {
        Self {
            sample_rate,
            precision,
            threshold: DEFAULT_THRESHOLD,
            isa: Isa::detect(),
            modes: Vec::new(),
            narrow: Set::default(),
            wide: Set::default(),
            idle_driven: 0,
            phase: 0,
            acc32: vec![0.0; CHUNK * W32],
            acc64: vec![0.0; CHUNK * W64],
        }
    }

    /// An empty bank on a named kernel family — `"scalar"` (the reference), `"avx2"`
    /// or `"avx512f"` — or `None` if this CPU or build lacks it. Every family gives
    /// bit-identical output; this exists for tests and benchmarks.
    pub fn with_backend(sample_rate: f64, precision: Precision, backend: &str) -> Option<Self> {
        let isa = Isa::from_name(backend)?;
        let mut bank = Self::new(sample_rate, precision);
        bank.isa = isa;
        Some(bank)
    }

    /// The kernel family in use: `"scalar"`, `"avx2"` or `"avx512f"`.
    pub fn backend(&self) -> &'static str {
        self.isa.name()
    }

    /// Set the amplitude below which a mode is zeroed and skipped.
    pub fn set_threshold(&mut self, amplitude: f64) {
        self.threshold = amplitude.max(0.0);
    }

    /// Declare the modes. Modes keep their state by index, so calling this while
    /// the bank rings retunes it without a jump in energy. Modes at or above
    /// Nyquist, or with a non-positive or non-finite frequency or T60, are dropped
    /// (and silenced if they were ringing).
    ///
    /// Allocates only when the number of declared modes grows.
    pub fn set_modes(&mut self, specs: &[ModeSpec]) {
        // Modes beyond the new count leave their sets.
        if specs.len() < self.modes.len() {
            let cut = specs.len();
            let modes = &mut self.modes;
            self.narrow
                .retain(modes, |s, r| (s.index[r] as usize) < cut);
            self.wide.retain(modes, |s, r| (s.index[r] as usize) < cut);
        }
        self.modes.resize(specs.len(), Mode::default());
        self.narrow.reserve(specs.len(), W32);
        self.wide.reserve(specs.len(), W64);
        let nyquist = 0.5 * self.sample_rate;
        for (i, s) in specs.iter().enumerate() {
            let ok = s.freq_hz.is_finite()
                && s.t60_s.is_finite()
                && s.gain.is_finite()
                && s.freq_hz > 0.0
                && s.freq_hz < nyquist
                && s.t60_s > 0.0;
            let old = self.modes[i];
            if !ok {
                self.deactivate(i);
                self.modes[i] = Mode::default();
                continue;
            }
            let theta = std::f64::consts::TAU * s.freq_hz / self.sample_rate;
            let r = 10f64
                .powf(-3.0 / (s.t60_s * self.sample_rate))
                .min(MAX_RADIUS);
            let (pr, pi) = (r * theta.cos(), r * theta.sin());
            let wide = self.precision == Precision::F64 || !f32_holds(pr, pi);
            let m = Mode {
                pr,
                pi,
                gain: s.gain,
                kept: true,
                wide,
                slot: old.slot,
            };
            if old.slot != OFF && old.wide != wide {
                // Move the ringing state to the other precision.
                let (re, im) = self.state(i);
                self.deactivate(i);
                self.modes[i] = Mode { slot: OFF, ..m };
                self.activate(i, (re, im));
                continue;
            }
            self.modes[i] = m;
            if m.slot != OFF {
                let slot = m.slot as usize;
                if wide {
                    self.wide.pr[slot] = pr;
                    self.wide.pi[slot] = pi;
                    self.wide.g[slot] = m.gain;
                } else {
                    let (pr, pi) = round_pole(pr, pi);
                    self.narrow.pr[slot] = pr;
                    self.narrow.pi[slot] = pi;
                    self.narrow.g[slot] = m.gain as f32;
                }
            }
        }
        self.count_idle();
    }

    /// The pole mode `index` runs with, or `None` if it was dropped.
    pub fn pole(&self, index: usize) -> Option<Pole> {
        let m = self.modes.get(index).filter(|m| m.kept)?;
        let (pr, pi, precision) = if m.wide {
            (m.pr, m.pi, Precision::F64)
        } else {
            let (pr, pi) = round_pole(m.pr, m.pi);
            (f64::from(pr), f64::from(pi), Precision::F32)
        };
        Some(Pole {
            radius: (pr * pr + pi * pi).sqrt(),
            angle: pi.atan2(pr),
            precision,
        })
    }

    /// An impulse of size `impulse` into every kept mode. A mode that is not ringing
    /// and that the impulse would excite below the threshold stays off.
    pub fn strike(&mut self, impulse: f64) {
        for i in 0..self.modes.len() {
            let m = self.modes[i];
            if !m.kept {
                continue;
            }
            let kick = m.gain * impulse;
            if m.slot == OFF {
                if kick.abs() >= self.threshold && kick != 0.0 {
                    self.activate(i, (kick, 0.0));
                }
            } else if m.wide {
                self.wide.re[m.slot as usize] += kick;
            } else {
                self.narrow.re[m.slot as usize] += kick as f32;
            }
        }
        self.count_idle();
    }

    /// One sample with input `x`; returns the output sample.
    pub fn step(&mut self, x: f64) -> f64 {
        let mut y = [0.0];
        self.run((x != 0.0).then_some(&[x]), &mut y);
        y[0]
    }

    /// Drive every mode with `input` and add the response to `out` (same length).
    pub fn process(&mut self, input: &[f32], out: &mut [f32]) {
        let n = input.len().min(out.len());
        let mut done = 0;
        let mut x = [0.0f64; CHUNK];
        let mut y = [0.0f64; CHUNK];
        while done < n {
            let len = (CHUNK - self.phase).min(n - done);
            for (x, i) in x.iter_mut().zip(&input[done..done + len]) {
                *x = f64::from(*i);
            }
            let driven = x[..len].iter().any(|&v| v != 0.0);
            if driven {
                self.wake();
            }
            if len > 1 && self.wide.len == 0 {
                let input = &input[done..done + len];
                self.run_narrow(driven.then_some(input), &mut out[done..done + len]);
            } else {
                self.run(driven.then_some(&x[..len]), &mut y[..len]);
                for (o, y) in out[done..done + len].iter_mut().zip(&y[..len]) {
                    *o += *y as f32;
                }
            }
            done += len;
        }
    }

    /// Let the bank ring freely, adding its output to `out`.
    pub fn ring(&mut self, out: &mut [f32]) {
        let mut done = 0;
        let mut y = [0.0f64; CHUNK];
        while done < out.len() {
            let len = (CHUNK - self.phase).min(out.len() - done);
            if self.is_silent() {
                // Nothing rings: only the clock moves.
                self.advance(len);
            } else if len > 1 && self.wide.len == 0 {
                self.run_narrow(None, &mut out[done..done + len]);
            } else {
                self.run(None, &mut y[..len]);
                for (o, y) in out[done..done + len].iter_mut().zip(&y[..len]) {
                    *o += *y as f32;
                }
            }
            done += len;
        }
    }

    /// Zero and deactivate modes below the threshold. `ring`, `process` and `step`
    /// do this on their own every 64 samples of the bank's clock.
    pub fn cull(&mut self) {
        let t2 = self.threshold * self.threshold;
        let modes = &mut self.modes;
        // The test runs in each set's own precision; a cheap count first, since
        // usually nothing falls below.
        let t2_32 = t2 as f32;
        let quiet32 = |s: &Set<f32>, r: usize| s.re[r] * s.re[r] + s.im[r] * s.im[r] < t2_32;
        let quiet64 = |s: &Set<f64>, r: usize| s.re[r] * s.re[r] + s.im[r] * s.im[r] < t2;
        let n32 = self.narrow.quiet(t2_32);
        if n32 > 0 {
            self.narrow.retain(modes, |s, r| !quiet32(s, r));
        }
        let n64 = self.wide.quiet(t2);
        if n64 > 0 {
            self.wide.retain(modes, |s, r| !quiet64(s, r));
        }
        if n32 + n64 > 0 {
            self.count_idle();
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

    /// Modes currently above the threshold (the ones that cost time).
    pub fn active(&self) -> usize {
        self.narrow.len + self.wide.len
    }

    /// Active modes running in f64.
    pub fn active_f64(&self) -> usize {
        self.wide.len
    }

    /// No mode is above the threshold: processing without input costs nothing.
    pub fn is_silent(&self) -> bool {
        self.active() == 0
    }

    /// Sum of every mode's energy (|z|²), for passivity checks.
    pub fn energy(&self) -> f64 {
        self.narrow.energy() + self.wide.energy()
    }

    /// Run one span (within the culling grid) of `y.len()` samples, driven by `x`
    /// or ringing, writing the output to `y`; cull at the grid.
    fn run(&mut self, x: Option<&[f64]>, y: &mut [f64]) {
        let n = y.len();
        debug_assert!(self.phase + n <= CHUNK);
        if x.is_some() {
            self.wake();
        }
        if n == 1 {
            // One sample (`step`): the reference itself, which every kernel matches.
            let mut y1 = 0.0;
            if self.wide.len > 0 {
                y1 = scalar::run1::<f64, W64>(self.wide.lanes(W64), x.map(|x| x[0]));
            }
            let mut y32 = 0.0f32;
            if self.narrow.len > 0 {
                let x32 = x.map(|x| x[0] as f32);
                y32 = scalar::run1::<f32, W32>(self.narrow.lanes(W32), x32);
            }
            y[0] = y1 + f64::from(y32);
            self.advance(1);
            return;
        }
        let mut y32 = [0.0f32; CHUNK];
        let mut x32 = [0.0f32; CHUNK];
        if let Some(x) = x {
            for (a, b) in x32.iter_mut().zip(x) {
                *a = *b as f32;
            }
        }
        let x32 = x.map(|_| &x32[..n]);
        let isa = self.isa;
        if self.narrow.len > 0 {
            run_kernel::<f32, W32>(
                isa,
                self.narrow.lanes(W32),
                x32,
                &mut y32[..n],
                &mut self.acc32,
            );
        }
        if self.wide.len > 0 {
            run_kernel::<f64, W64>(isa, self.wide.lanes(W64), x, y, &mut self.acc64);
        } else {
            y.fill(0.0);
        }
        for (y, a) in y.iter_mut().zip(&y32) {
            *y += f64::from(*a);
        }
        self.advance(n);
    }

    /// Switch on the kept modes with a gain that are not active: an input reaches
    /// them.
    fn wake(&mut self) {
        if self.idle_driven == 0 {
            return;
        }
        for i in 0..self.modes.len() {
            let m = self.modes[i];
            if m.kept && m.slot == OFF && m.gain != 0.0 {
                self.activate(i, (0.0, 0.0));
            }
        }
        self.idle_driven = 0;
    }

    /// [`Self::run`] when no mode runs in f64 (`wide` is empty), over `out.len()`
    /// samples (2 to the rest of the culling grid), adding the output to `out`
    /// without the round trip through f64. The modes the input reaches are already
    /// awake.
    fn run_narrow(&mut self, x: Option<&[f32]>, out: &mut [f32]) {
        let n = out.len();
        debug_assert!(n > 1 && self.phase + n <= CHUNK && self.wide.len == 0);
        if self.narrow.len > 0 {
            let mut y32 = [0.0f32; CHUNK];
            let isa = self.isa;
            run_kernel::<f32, W32>(
                isa,
                self.narrow.lanes(W32),
                x,
                &mut y32[..n],
                &mut self.acc32,
            );
            // `run` adds the f32 sum to an f64 zero and rounds the sum back to f32:
            // exactly adding +0.0 in f32 (it turns −0.0 into +0.0, nothing else).
            for (o, y) in out.iter_mut().zip(&y32[..n]) {
                *o += *y + 0.0;
            }
        } else {
            // Nothing active: `run` adds a zero.
            for o in out.iter_mut() {
                *o += 0.0;
            }
        }
        self.advance(n);
    }

    /// Move the culling clock by `n` samples.
    fn advance(&mut self, n: usize) {
        self.phase += n;
        if self.phase == CHUNK {
            self.phase = 0;
            if !self.is_silent() {
                self.cull();
            }
        }
    }

    /// Put mode `i` (kept, not active) into its set with state `(re, im)`.
    fn activate(&mut self, i: usize, (re, im): (f64, f64)) {
        let m = self.modes[i];
        let slot = if m.wide {
            self.wide.push(i, (m.pr, m.pi, m.gain), (re, im))
        } else {
            let (pr, pi) = round_pole(m.pr, m.pi);
            self.narrow
                .push(i, (pr, pi, m.gain as f32), (re as f32, im as f32))
        };
        self.modes[i].slot = slot;
    }

    /// Take mode `i` out of its set (zeroing its state).
    fn deactivate(&mut self, i: usize) {
        let m = self.modes[i];
        if m.slot == OFF {
            return;
        }
        let modes = &mut self.modes;
        let target = m.slot as usize;
        if m.wide {
            self.wide.retain(modes, |_, r| r != target);
        } else {
            self.narrow.retain(modes, |_, r| r != target);
        }
    }

    /// The state of active mode `i`, in f64.
    fn state(&self, i: usize) -> (f64, f64) {
        let m = self.modes[i];
        let s = m.slot as usize;
        if m.wide {
            (self.wide.re[s], self.wide.im[s])
        } else {
            (f64::from(self.narrow.re[s]), f64::from(self.narrow.im[s]))
        }
    }

    fn count_idle(&mut self) {
        self.idle_driven = self
            .modes
            .iter()
            .filter(|m| m.kept && m.slot == OFF && m.gain != 0.0)
            .count();
    }
}

/// Run the kernel family `isa` on one set.
fn run_kernel<T: KernelType, const W: usize>(
    isa: Isa,
    lanes: Lanes<'_, T>,
    x: Option<&[T]>,
    y: &mut [T],
    acc: &mut [T],
) {
    match isa {
        Isa::Scalar => scalar::run::<T, W>(lanes, x, y, acc),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => T::avx2(lanes, x, y, acc),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => T::avx512(lanes, x, y, acc),
    }
}

/// The SIMD kernels of an element type.
trait KernelType: Real + Sized {
    #[cfg(target_arch = "x86_64")]
    fn avx2(lanes: Lanes<'_, Self>, x: Option<&[Self]>, y: &mut [Self], acc: &mut [Self]);
    #[cfg(target_arch = "x86_64")]
    fn avx512(lanes: Lanes<'_, Self>, x: Option<&[Self]>, y: &mut [Self], acc: &mut [Self]);
}

impl KernelType for f32 {
    #[cfg(target_arch = "x86_64")]
    fn avx2(lanes: Lanes<'_, f32>, x: Option<&[f32]>, y: &mut [f32], acc: &mut [f32]) {
        // SAFETY: `Isa::Avx2` is only chosen when the CPU has AVX2; the set's slices are
        // padded to whole groups, `y` and `x` are at most one chunk and `acc` holds a
        // chunk of lanes.
        unsafe { x86::run_f32_avx2(lanes, x, y, acc) }
    }
    #[cfg(target_arch = "x86_64")]
    fn avx512(lanes: Lanes<'_, f32>, x: Option<&[f32]>, y: &mut [f32], acc: &mut [f32]) {
        // SAFETY: as above, for AVX-512F and AVX2.
        unsafe { x86::run_f32_avx512(lanes, x, y, acc) }
    }
}

impl KernelType for f64 {
    #[cfg(target_arch = "x86_64")]
    fn avx2(lanes: Lanes<'_, f64>, x: Option<&[f64]>, y: &mut [f64], acc: &mut [f64]) {
        // SAFETY: as for f32.
        unsafe { x86::run_f64_avx2(lanes, x, y, acc) }
    }
    #[cfg(target_arch = "x86_64")]
    fn avx512(lanes: Lanes<'_, f64>, x: Option<&[f64]>, y: &mut [f64], acc: &mut [f64]) {
        // SAFETY: as for f32.
        unsafe { x86::run_f64_avx512(lanes, x, y, acc) }
    }
}

/// The f32 pole: each part rounded to nearest, then the larger part moved towards
/// zero one step at a time until the radius (exact in f64 for f32 inputs: the
/// squares are exact and rounding the sum is monotonic) is below 1.
fn round_pole(pr: f64, pi: f64) -> (f32, f32) {
    let (mut a, mut b) = (pr as f32, pi as f32);
    while f64::from(a) * f64::from(a) + f64::from(b) * f64::from(b) >= 1.0 {
        if a.abs() >= b.abs() {
            a = toward_zero(a);
        } else {
            b = toward_zero(b);
        }
    }
    (a, b)
}

/// The next f32 towards zero (zero stays zero).
fn toward_zero(x: f32) -> f32 {
    if x == 0.0 {
        x
    } else {
        f32::from_bits(x.to_bits() - 1)
    }
}

/// f32 holds the pole `(pr, pi)`: its rounded decay rate and angle are close enough.
fn f32_holds(pr: f64, pi: f64) -> bool {
    let (a, b) = round_pole(pr, pi);
    let (a, b) = (f64::from(a), f64::from(b));
    let decay = 0.5 * (pr * pr + pi * pi).ln();
    let decay32 = 0.5 * (a * a + b * b).ln();
    let angle = pi.atan2(pr);
    let angle32 = b.atan2(a);
    (decay32 / decay - 1.0).abs() <= F32_DECAY_TOLERANCE
        && ((angle32 - angle) / angle).abs() <= F32_ANGLE_TOLERANCE
}
