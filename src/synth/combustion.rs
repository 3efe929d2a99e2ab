//! A combustion engine: firing pulses at the RPM through an exhaust waveguide, rendering a
//! crossfader's RPM × load loop set of whole engine cycles.
//!
//! Each cylinder fires once per four-stroke cycle (720° of crank angle) at its own
//! firing angle, so uneven engines (a 45° V-twin at 0°/315°, a 90° V-twin at
//! 0°/270°, a big-bang four) are as easy as even ones. (A crossplane V8 fires evenly
//! into a joined exhaust; its burble comes from the uneven firing *per bank*, which
//! would need one pipe per bank — this model has one pipe.) A firing opens the exhaust valve and sends a *blowdown* pressure
//! pulse into the exhaust: a fast rise and an exponential fall whose widths are in
//! crank degrees, so they shrink as the engine revs. The valve's flow saturates when
//! it chokes (sonic flow once the pressure ratio passes ≈ 1.9 for γ ≈ 1.35), modelled
//! as a tanh whose drive grows with load: on-throttle pulses are sharper and stronger,
//! off-throttle ones softer, with more intake hiss and the odd overrun crackle
//! (unburnt fuel igniting in the hot pipe).
//!
//! The exhaust is a `Waveguide`: a tube of given length and speed of sound with a
//! reflecting valve end and an open end whose reflection is low-passed (an open pipe
//! end reflects long wavelengths and radiates short ones). What leaves the open end
//! is high-passed (radiation) and low-passed (muffler).
//!
//! # Loops
//! Each take is a whole number of engine cycles: `seconds` is rounded to whole cycles
//! of the key rpm and the frame count to whole frames; the engine then runs at the
//! rpm that fits those cycles into those frames exactly (for the default keys
//! 1000…7000 and 0.96 s that is the key itself). Every source of sound is periodic
//! over the loop: the firings, the per-cylinder variation (drawn once per engine) and
//! the cycle-to-cycle variation (drawn per cycle of the loop), and noise is filtered
//! circularly. The exhaust is linear and time-invariant, so running it on the
//! periodic excitation until its transient has decayed below −140 dB and then
//! capturing one period gives a loop whose seam is the same as any other instant.
//! Cylinder 1 fires at frame 0 of every take, so neighbouring keys are phase-aligned.
//!
//! # Quality tiers
//! | tier | waveguide fractional delay | pulse oversampling | arithmetic |
//! |---|---|---|---|
//! | draft | linear (order 1) | 1× | f32 state |
//! | game | Lagrange order 3 | 2× | f32 state |
//! | reference | Lagrange order 5 | 8× | f64 |
//!
//! Random numbers are drawn identically at every tier.

use std::collections::BTreeMap;
use std::f64::consts::TAU;
use std::sync::Arc;

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::filters::{Decimator, OnePole, Svf};
use super::resonator::Precision;
use super::waveguide::{Tube, Waveguide};
use super::{Field, Model, Problem, SynthContext, SynthRng, Take, TakeJob};
use crate::clip::{Clip, LoopPoints};
use crate::Quality;

/// Settings of the engine model.
///
/// Quality tiers map to the waveguide's interpolation order, the oversampling of the
/// pulse nonlinearity and f32/f64 state (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Number of cylinders, 1..=16.
    pub cylinders: u32,
    /// Crank angle at which each cylinder fires, in degrees of the 720° cycle
    /// (0 ≤ a < 720), one per cylinder. Cylinder 1's angle is frame 0. Empty: evenly
    /// spaced, 720°/cylinders apart. A 45° V-twin is `[0, 315]`; firing order is
    /// implied by the angles.
    pub firing_angles_deg: Vec<f64>,
    /// Key rpm of the loops, each 100..=20000.
    pub rpms: Vec<f64>,
    /// Load of each loop set: name (the take prefix, `on` → `on_3000`) → load,
    /// 0 (off-throttle) ..= 1 (on-throttle). Names are lowercase letters, digits
    /// and underscores.
    pub loads: BTreeMap<String, f64>,
    /// The blowdown pulse of one firing.
    pub pulse: Pulse,
    /// Per-cylinder and cycle-to-cycle variation.
    pub variation: Variation,
    /// The exhaust pipe.
    pub exhaust: Exhaust,
    /// Intake noise.
    pub intake: Intake,
    /// Overrun crackle (off-throttle).
    pub crackle: Crackle,
}

/// The blowdown pressure pulse: `(1 − e^(−t/rise)) · e^(−t/width)`, peak-normalised,
/// then saturated by the choking valve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Pulse {
    /// Rise time constant at full load, crank degrees, 0.1..=90.
    pub rise_deg: f64,
    /// Decay time constant at full load, crank degrees, 1..=360.
    pub width_deg: f64,
    /// Saturation drive of the choking valve at full load, 0.1..=10 (higher is
    /// flatter-topped and sharper).
    pub drive: f64,
    /// Pulse amplitude at zero load relative to full load, 0.01..=1.
    pub off_gain: f64,
    /// Factor on rise and width at zero load (softer, rounder pulses), 1..=8.
    pub off_soften: f64,
}

/// Variation between cylinders (fixed per engine) and between cycles (periodic
/// over the loop).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Variation {
    /// Standard deviation of each cylinder's timing offset, crank degrees, 0..=20.
    pub timing_deg: f64,
    /// Standard deviation of each cylinder's relative gain, 0..=0.5.
    pub gain: f64,
    /// Standard deviation of each firing's relative gain, cycle to cycle, 0..=0.5.
    pub cycle: f64,
}

/// The exhaust pipe as a waveguide.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Exhaust {
    /// Length from the valve to the open end, metres, 0.1..=10.
    pub length_m: f64,
    /// Speed of sound in the exhaust gas, m/s, 200..=1500 (≈ 470 m/s at 300 °C:
    /// c = √(γRT) with γ = 1.35, R = 287 J/(kg·K)).
    pub speed_m_s: f64,
    /// Low-frequency reflection of the open end, 0..=0.99 (inverting).
    pub end_reflection: f64,
    /// Reflection of the valve end, 0..=0.99.
    pub valve_reflection: f64,
    /// Corner of the open end's reflection low-pass, Hz, 20..=40000 (above it the
    /// end radiates rather than reflects).
    pub end_cutoff_hz: f64,
    /// Corner of the pipe-wall loss low-pass per round trip, Hz, 100..=40000.
    pub loss_hz: f64,
    /// Corner of the muffler low-pass (12 dB/octave), Hz, 100..=40000.
    pub muffler_hz: f64,
    /// Corner of the radiation high-pass (6 dB/octave), Hz, 1..=1000.
    pub radiation_hz: f64,
}

/// Intake noise: band-passed noise, gated by each cylinder's intake stroke.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Intake {
    /// Level at full load relative to the pulses, 0..=4; zero load doubles it.
    pub level: f64,
    /// Centre of the band, Hz, 20..=20000.
    pub freq_hz: f64,
    /// Quality factor of the band, 0.1..=20.
    pub q: f64,
}

/// Overrun crackle: short noise bursts in the exhaust after some firings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Crackle {
    /// Chance that a firing at zero load is followed by a crackle, 0..=1 (scaled by
    /// 1 − load).
    pub probability: f64,
    /// Level relative to a full-load pulse, 0..=4.
    pub level: f64,
    /// Decay time constant of a burst, milliseconds, 0.1..=50.
    pub length_ms: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            cylinders: 4,
            firing_angles_deg: Vec::new(),
            rpms: (1..=7).map(|k| f64::from(k) * 1000.0).collect(),
            loads: [("off".to_owned(), 0.0), ("on".to_owned(), 1.0)].into(),
            pulse: Pulse::default(),
            variation: Variation::default(),
            exhaust: Exhaust::default(),
            intake: Intake::default(),
            crackle: Crackle::default(),
        }
    }
}

impl Default for Pulse {
    fn default() -> Self {
        Self {
            rise_deg: 3.0,
            width_deg: 35.0,
            drive: 2.5,
            off_gain: 0.4,
            off_soften: 2.5,
        }
    }
}

impl Default for Variation {
    fn default() -> Self {
        Self {
            timing_deg: 2.0,
            gain: 0.08,
            cycle: 0.05,
        }
    }
}

impl Default for Exhaust {
    fn default() -> Self {
        Self {
            length_m: 1.8,
            speed_m_s: 470.0,
            end_reflection: 0.7,
            valve_reflection: 0.6,
            end_cutoff_hz: 1500.0,
            loss_hz: 6000.0,
            muffler_hz: 4000.0,
            radiation_hz: 40.0,
        }
    }
}

impl Default for Intake {
    fn default() -> Self {
        Self {
            level: 0.04,
            freq_hz: 1200.0,
            q: 1.2,
        }
    }
}

impl Default for Crackle {
    fn default() -> Self {
        Self {
            probability: 0.12,
            level: 0.5,
            length_ms: 2.0,
        }
    }
}

/// Longest loop rendered (a crossfader layer rarely needs more than a few seconds).
const MAX_LOOP_S: f64 = 30.0;
/// Longest time the exhaust may take to settle before a loop is captured. Every
/// setting within the documented ranges settles within it: the slowest corner (a
/// 10 m pipe at 200 m/s with both reflections at 0.99, 802 round trips of 0.1 s to
/// −140 dB) takes about 80 s, which the warm-up simulates in a fraction of a
/// second. It stays as a guard, not as a limit a valid patch can reach.
const MAX_SETTLE_S: f64 = 100.0;
/// Settled: the transient has decayed to this fraction (−140 dB).
const SETTLED: f64 = 1e-7;
/// Length of the crackle noise table (independent of rate and tier).
const CRACKLE_TABLE: usize = 4096;
/// Frames per processing block.
const BLOCK: usize = 256;

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        let mut f = vec![Field::new(
            "cylinders",
            f64::from(self.cylinders),
            "",
            (1.0, 16.0),
            "number of cylinders",
        )];
        for (i, a) in self.firing_angles_deg.iter().enumerate() {
            f.push(Field::new(
                format!("firing_angles_deg[{i}]"),
                *a,
                "°",
                (0.0, 719.999),
                "crank angle of this cylinder's firing in the 720° cycle",
            ));
        }
        for (i, r) in self.rpms.iter().enumerate() {
            f.push(Field::new(
                format!("rpms[{i}]"),
                *r,
                "rpm",
                (100.0, 20_000.0),
                "key rpm of a loop",
            ));
        }
        for (name, l) in &self.loads {
            f.push(Field::new(
                format!("loads.{name}"),
                *l,
                "0..1",
                (0.0, 1.0),
                "load of this loop set (0 off-throttle, 1 on-throttle)",
            ));
        }
        let p = &self.pulse;
        let v = &self.variation;
        let e = &self.exhaust;
        let i = &self.intake;
        let c = &self.crackle;
        f.extend([
            Field::new(
                "pulse.rise_deg",
                p.rise_deg,
                "°",
                (0.1, 90.0),
                "rise of the blowdown pulse at full load",
            ),
            Field::new(
                "pulse.width_deg",
                p.width_deg,
                "°",
                (1.0, 360.0),
                "decay of the blowdown pulse at full load",
            ),
            Field::new(
                "pulse.drive",
                p.drive,
                "×",
                (0.1, 10.0),
                "valve saturation drive at full load",
            ),
            Field::new(
                "pulse.off_gain",
                p.off_gain,
                "×",
                (0.01, 1.0),
                "pulse amplitude at zero load",
            ),
            Field::new(
                "pulse.off_soften",
                p.off_soften,
                "×",
                (1.0, 8.0),
                "rise and width factor at zero load",
            ),
            Field::new(
                "variation.timing_deg",
                v.timing_deg,
                "°",
                (0.0, 20.0),
                "per-cylinder timing spread (std dev)",
            ),
            Field::new(
                "variation.gain",
                v.gain,
                "×",
                (0.0, 0.5),
                "per-cylinder gain spread (std dev)",
            ),
            Field::new(
                "variation.cycle",
                v.cycle,
                "×",
                (0.0, 0.5),
                "cycle-to-cycle gain spread (std dev)",
            ),
            Field::new(
                "exhaust.length_m",
                e.length_m,
                "m",
                (0.1, 10.0),
                "pipe length, valve to open end",
            ),
            Field::new(
                "exhaust.speed_m_s",
                e.speed_m_s,
                "m/s",
                (200.0, 1500.0),
                "speed of sound in the exhaust gas",
            ),
            Field::new(
                "exhaust.end_reflection",
                e.end_reflection,
                "0..1",
                (0.0, 0.99),
                "open-end reflection (inverting)",
            ),
            Field::new(
                "exhaust.valve_reflection",
                e.valve_reflection,
                "0..1",
                (0.0, 0.99),
                "valve-end reflection",
            ),
            Field::new(
                "exhaust.end_cutoff_hz",
                e.end_cutoff_hz,
                "Hz",
                (20.0, 40_000.0),
                "open end reflects below, radiates above",
            ),
            Field::new(
                "exhaust.loss_hz",
                e.loss_hz,
                "Hz",
                (100.0, 40_000.0),
                "pipe-wall loss low-pass",
            ),
            Field::new(
                "exhaust.muffler_hz",
                e.muffler_hz,
                "Hz",
                (100.0, 40_000.0),
                "muffler low-pass",
            ),
            Field::new(
                "exhaust.radiation_hz",
                e.radiation_hz,
                "Hz",
                (1.0, 1000.0),
                "radiation high-pass",
            ),
            Field::new(
                "intake.level",
                i.level,
                "×",
                (0.0, 4.0),
                "intake noise level at full load",
            ),
            Field::new(
                "intake.freq_hz",
                i.freq_hz,
                "Hz",
                (20.0, 20_000.0),
                "intake noise band centre",
            ),
            Field::new("intake.q", i.q, "", (0.1, 20.0), "intake noise band Q"),
            Field::new(
                "crackle.probability",
                c.probability,
                "0..1",
                (0.0, 1.0),
                "chance of a crackle per firing at zero load",
            ),
            Field::new("crackle.level", c.level, "×", (0.0, 4.0), "crackle level"),
            Field::new(
                "crackle.length_ms",
                c.length_ms,
                "ms",
                (0.1, 50.0),
                "crackle burst decay",
            ),
        ]);
        f
    }

    fn check(&self, ctx: &SynthContext) -> Vec<Problem> {
        let mut p = Vec::new();
        if !self.firing_angles_deg.is_empty()
            && self.firing_angles_deg.len() != self.cylinders as usize
        {
            p.push(Problem::new(
                "firing_angles_deg",
                format!(
                    "has {} angles for {} cylinders; give one per cylinder or none for even firing",
                    self.firing_angles_deg.len(),
                    self.cylinders
                ),
            ));
        }
        if ctx.seconds > MAX_LOOP_S {
            p.push(Problem::new(
                "",
                format!(
                    "engine loops are at most {MAX_LOOP_S} s long (the patch asks for {} s)",
                    ctx.seconds
                ),
            ));
        }
        if self.rpms.is_empty() {
            p.push(Problem::new("rpms", "needs at least one key rpm"));
        }
        if self.rpms.len() > 64 {
            p.push(Problem::new("rpms", "at most 64 key rpms"));
        }
        // Takes are named by their rpm: two alike would write the same file.
        for (i, r) in self.rpms.iter().enumerate() {
            if let Some(j) = self.rpms[..i]
                .iter()
                .position(|q| rpm_label(*q) == rpm_label(*r))
            {
                p.push(Problem::new(
                    format!("rpms[{i}]"),
                    format!("{r} rpm repeats rpms[{j}] (takes are named by their rpm)"),
                ));
            }
        }
        if self.loads.is_empty() {
            p.push(Problem::new("loads", "needs at least one load set"));
        }
        for name in self.loads.keys() {
            let ok = !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
            if !ok {
                p.push(Problem::new(
                    format!("loads.{name}"),
                    "a load name is lowercase letters, digits and underscores (it names files)",
                ));
            }
        }
        let tube = self.tube(ctx.sample_rate);
        if tube.delay_samples() < MIN_DELAY {
            p.push(Problem::new(
                "exhaust.length_m",
                format!(
                    "the pipe is {:.2} samples long at {} Hz; it must be at least {MIN_DELAY}",
                    tube.delay_samples(),
                    ctx.sample_rate
                ),
            ));
        } else if self.settle_frames(ctx.sample_rate) > MAX_SETTLE_S * ctx.sample_rate {
            p.push(Problem::new(
                "exhaust.end_reflection",
                format!(
                    "the exhaust would ring for more than {MAX_SETTLE_S} s before a loop can be captured; lower end_reflection or valve_reflection"
                ),
            ));
        }
        p
    }

    fn render(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        let jobs = self.plan(ctx, rng)?.unwrap_or_default();
        let mut takes = Vec::with_capacity(jobs.len());
        for job in jobs {
            takes.extend(job.run()?);
        }
        Ok(takes)
    }

    /// All the loop set's random numbers are drawn first, take by take, in the order
    /// one simulation after another would draw them; then each take's simulation is
    /// a job of its own (the set is one variation, so without this a bank generator
    /// could not spread it over cores).
    fn plan(
        &self,
        ctx: &SynthContext,
        rng: &mut SynthRng,
    ) -> Result<Option<Vec<TakeJob>>, Problem> {
        let tier = Tier::of(ctx.quality);
        let fs = ctx.sample_rate;
        let n_cyl = self.cylinders.clamp(1, 16) as usize;
        // The engine: firing angle, timing offset and gain per cylinder, drawn once.
        let cylinders: Vec<Cylinder> = (0..n_cyl)
            .map(|i| {
                let angle = match self.firing_angles_deg.get(i) {
                    Some(a) => (a - self.firing_angles_deg[0]).rem_euclid(720.0),
                    None => 720.0 * i as f64 / n_cyl as f64,
                };
                let timing = self.variation.timing_deg * gauss(rng);
                let gain = (1.0 + self.variation.gain * gauss(rng)).max(0.1);
                Cylinder {
                    angle_deg: if i == 0 { 0.0 } else { angle + timing },
                    gain,
                }
            })
            .collect();
        let crackle_noise: Arc<[f64]> = (0..CRACKLE_TABLE).map(|_| uniform(rng)).collect();
        let cylinders: Arc<[Cylinder]> = cylinders.into();
        let settings = Arc::new(self.clone());
        let settle = self.settle_frames(fs);
        let mut jobs = Vec::new();
        for (load_name, &load) in &self.loads {
            for &rpm in &self.rpms {
                let loop_ = LoopShape::new(rpm, ctx.seconds, fs);
                let firings = self.draw_firings(&loop_, n_cyl, rng);
                let white: Vec<f64> = (0..loop_.frames).map(|_| uniform(rng)).collect();
                let warm_periods = (settle / loop_.frames as f64).ceil().max(1.0) as usize;
                let cost = ((warm_periods + 1) * loop_.frames) as f64;
                let name = format!("{load_name}_{}", rpm_label(rpm));
                let (s, cylinders, crackle_noise) =
                    (settings.clone(), cylinders.clone(), crackle_noise.clone());
                jobs.push(TakeJob::new(cost, move || {
                    let decimator = Decimator::new(tier.oversample);
                    let mut excitation = vec![0.0; loop_.frames];
                    s.add_firings(
                        &mut excitation,
                        &loop_,
                        load,
                        &cylinders,
                        &decimator,
                        &crackle_noise,
                        &firings,
                        tier,
                    );
                    let intake = s.intake_noise(&loop_, load, &cylinders, fs, &white);
                    let mut state = State::new(&s, fs, tier);
                    let mut out = vec![0.0f32; loop_.frames];
                    // Run the exhaust past its transient on the periodic excitation,
                    // then capture one period.
                    for _ in 0..=warm_periods {
                        for (x, o) in excitation.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
                            state.process(x, o);
                        }
                    }
                    for (o, n) in out.iter_mut().zip(&intake) {
                        *o += *n as f32;
                    }
                    Ok(Take {
                        suffix: Some(name.clone()),
                        clip: Clip {
                            name,
                            sample_rate: fs,
                            channels: vec![out],
                            loop_points: Some(LoopPoints {
                                start: 0,
                                end: loop_.frames,
                            }),
                        },
                    })
                }));
            }
        }
        Ok(Some(jobs))
    }
}

/// The random numbers of one firing: cycle-to-cycle jitter, then whether it
/// crackles, the crackle's delay, level and noise-table offset.
#[derive(Debug, Clone, Copy)]
struct FiringDraws {
    jitter: f64,
    u: f64,
    delay: f64,
    level: f64,
    offset: f64,
}

/// Shortest one-way pipe delay in samples (the order-5 interpolator needs three).
const MIN_DELAY: f64 = 4.0;

impl Settings {
    fn tube(&self, sample_rate: f64) -> Tube {
        let e = &self.exhaust;
        Tube {
            sample_rate,
            length_m: e.length_m,
            speed_m_s: e.speed_m_s,
            end_reflection: e.end_reflection,
            valve_reflection: e.valve_reflection,
            end_cutoff_hz: e.end_cutoff_hz,
            loss_hz: e.loss_hz,
        }
    }

    /// Frames for the exhaust's transient to decay to [`SETTLED`]: the waveguide's
    /// round trips plus the output filters' time constants.
    fn settle_frames(&self, fs: f64) -> f64 {
        let e = &self.exhaust;
        let filters = -SETTLED.ln() * fs / (TAU * e.radiation_hz.min(e.muffler_hz));
        self.tube(fs).settle_frames(SETTLED) + filters + 64.0
    }

    /// The draws of every firing of the loop, cycle by cycle, cylinder by cylinder:
    /// the same five per firing at every load and tier.
    fn draw_firings(
        &self,
        loop_: &LoopShape,
        n_cyl: usize,
        rng: &mut SynthRng,
    ) -> Vec<FiringDraws> {
        (0..loop_.cycles * n_cyl)
            .map(|_| FiringDraws {
                jitter: 1.0 + self.variation.cycle * gauss(rng),
                u: rng.random::<f64>(),
                delay: rng.random::<f64>(),
                level: rng.random::<f64>(),
                offset: rng.random::<f64>(),
            })
            .collect()
    }

    /// Add every firing of the loop (and its crackle, if any) to `out`, circularly.
    #[allow(clippy::too_many_arguments)]
    fn add_firings(
        &self,
        out: &mut [f64],
        loop_: &LoopShape,
        load: f64,
        cylinders: &[Cylinder],
        decimator: &Decimator,
        crackle_noise: &[f64],
        firings: &[FiringDraws],
        tier: Tier,
    ) {
        let p = &self.pulse;
        let soften = 1.0 + (p.off_soften - 1.0) * (1.0 - load);
        let gain = p.off_gain + (1.0 - p.off_gain) * load;
        let shape = PulseShape::new(
            p.rise_deg * soften * loop_.frames_per_deg,
            p.width_deg * soften * loop_.frames_per_deg,
            p.drive * gain,
        );
        let os = tier.oversample;
        let mut hi = vec![0.0; out.len() * os];
        let crackle_p = self.crackle.probability * (1.0 - load);
        let crackle_tau = self.crackle.length_ms * 1e-3 * loop_.sample_rate;
        let interval = loop_.cycle_frames / cylinders.len() as f64;
        let mut draws = firings.iter();
        for cycle in 0..loop_.cycles {
            for c in cylinders {
                let &FiringDraws {
                    jitter,
                    u,
                    delay,
                    level,
                    offset,
                } = draws.next().expect("one draw per firing");
                let t0 = (cycle as f64 * 720.0 + c.angle_deg) * loop_.frames_per_deg;
                shape.add(&mut hi, t0, os, gain * c.gain * jitter.max(0.0));
                if u < crackle_p {
                    let start = t0 + (0.2 + 0.6 * delay) * interval;
                    let table_at = (offset * CRACKLE_TABLE as f64) as usize;
                    let g = self.crackle.level * (0.4 + 0.6 * level);
                    add_burst(out, start, crackle_tau, g, crackle_noise, table_at);
                }
            }
        }
        decimator.add_into(&hi, out);
    }

    /// Band-passed noise gated by the intake strokes, periodic over the loop.
    fn intake_noise(
        &self,
        loop_: &LoopShape,
        load: f64,
        cylinders: &[Cylinder],
        fs: f64,
        white: &[f64],
    ) -> Vec<f64> {
        let n = loop_.frames;
        let level = self.intake.level * (2.0 - load);
        if level == 0.0 {
            return vec![0.0; n];
        }
        let mut band = Svf::new(self.intake.freq_hz, self.intake.q, fs);
        // Two passes over the periodic input: the second is the filter's periodic
        // steady state (its transient is milliseconds long; loops are ≥ one cycle).
        let passes = 1 + (band.settle_frames(SETTLED) / n as f64).ceil() as usize;
        let mut out = vec![0.0; n];
        for _ in 0..passes {
            for (o, w) in out.iter_mut().zip(white) {
                *o = band.step(*w).1;
            }
        }
        // Each cylinder draws air from 360° to 540° after its firing (the intake
        // stroke); a raised cosine over that half revolution gates the noise.
        for (i, o) in out.iter_mut().enumerate() {
            let deg = (i as f64 / loop_.frames_per_deg).rem_euclid(720.0);
            let gate: f64 = cylinders
                .iter()
                .map(|c| {
                    let x = (deg - c.angle_deg - 360.0).rem_euclid(720.0) / 180.0;
                    if x < 1.0 {
                        0.5 - 0.5 * (TAU * x).cos()
                    } else {
                        0.0
                    }
                })
                .sum();
            *o *= level * (0.3 + gate.min(1.0));
        }
        out
    }
}

/// One cylinder of an engine.
#[derive(Debug, Clone, Copy)]
struct Cylinder {
    /// Firing angle in the cycle, including its timing offset, degrees.
    angle_deg: f64,
    /// Relative gain.
    gain: f64,
}

/// The length of one loop: whole cycles in whole frames.
#[derive(Debug, Clone, Copy)]
struct LoopShape {
    sample_rate: f64,
    cycles: usize,
    frames: usize,
    cycle_frames: f64,
    frames_per_deg: f64,
}

impl LoopShape {
    fn new(rpm: f64, seconds: f64, fs: f64) -> Self {
        let cycle_s = 120.0 / rpm;
        let cycles = (seconds / cycle_s).round().max(1.0) as usize;
        let frames = (cycles as f64 * cycle_s * fs).round().max(1.0) as usize;
        let cycle_frames = frames as f64 / cycles as f64;
        Self {
            sample_rate: fs,
            cycles,
            frames,
            cycle_frames,
            frames_per_deg: cycle_frames / 720.0,
        }
    }
}

/// `1000` for whole rpm, `1500.5` otherwise.
fn rpm_label(rpm: f64) -> String {
    if rpm.fract() == 0.0 {
        format!("{}", rpm as i64)
    } else {
        format!("{rpm}")
    }
}

/// Accuracy knobs of a tier.
#[derive(Debug, Clone, Copy)]
struct Tier {
    order: usize,
    oversample: usize,
    precision: Precision,
}

impl Tier {
    fn of(q: Quality) -> Self {
        match q {
            Quality::Draft => Self {
                order: 1,
                oversample: 1,
                precision: Precision::F32,
            },
            Quality::Game => Self {
                order: 3,
                oversample: 2,
                precision: Precision::F32,
            },
            Quality::Reference => Self {
                order: 5,
                oversample: 8,
                precision: Precision::F64,
            },
        }
    }
}

/// A uniform draw in −1..1.
fn uniform(rng: &mut SynthRng) -> f64 {
    2.0 * rng.random::<f64>() - 1.0
}

/// An approximately normal draw (sum of four uniforms, unit variance): always four
/// draws, so every tier consumes the generator identically.
fn gauss(rng: &mut SynthRng) -> f64 {
    let s: f64 = (0..4).map(|_| rng.random::<f64>()).sum();
    (s - 2.0) * 3f64.sqrt()
}

/// The blowdown pulse in frames, with its saturation.
#[derive(Debug, Clone, Copy)]
struct PulseShape {
    rise: f64,
    width: f64,
    drive: f64,
    norm: f64,
    length: f64,
}

impl PulseShape {
    fn new(rise: f64, width: f64, drive: f64) -> Self {
        // Peak of (1 − e^(−t/r))·e^(−t/w) is at t = r·ln(1 + w/r).
        let t = rise * (1.0 + width / rise).ln();
        let peak = (1.0 - (-t / rise).exp()) * (-t / width).exp();
        Self {
            rise,
            width,
            drive,
            norm: 1.0 / (peak * drive.tanh()),
            length: width * -SETTLED.ln(),
        }
    }

    /// Add the pulse starting at `t0` frames, scaled by `gain`, into `hi` (sampled
    /// `os` times per frame), circularly.
    fn add(&self, hi: &mut [f64], t0: f64, os: usize, gain: f64) {
        let n = hi.len() as i64;
        let osf = os as f64;
        let first = (t0 * osf).ceil() as i64;
        let last = ((t0 + self.length) * osf).floor() as i64;
        for j in first..=last {
            let t = j as f64 / osf - t0;
            let p = (1.0 - (-t / self.rise).exp()) * (-t / self.width).exp();
            hi[j.rem_euclid(n) as usize] += gain * (self.drive * p).tanh() * self.norm;
        }
    }
}

/// Add a decaying noise burst from `table` starting at `start` frames, circularly.
fn add_burst(out: &mut [f64], start: f64, tau: f64, gain: f64, table: &[f64], at: usize) {
    let n = out.len() as i64;
    let first = start.ceil() as i64;
    let len = (tau * -SETTLED.ln()).ceil() as i64;
    for j in 0..len {
        let t = (first + j) as f64 - start;
        let x = table[(at + j as usize) % table.len()];
        out[(first + j).rem_euclid(n) as usize] += gain * x * (-t / tau).exp();
    }
}

/// The exhaust and its output filters: one state per take. `process` does not allocate.
#[derive(Debug, Clone)]
struct State {
    pipe: Waveguide,
    radiation: OnePole,
    muffler: Svf,
    f32_state: bool,
}

impl State {
    fn new(s: &Settings, fs: f64, tier: Tier) -> Self {
        Self {
            pipe: Waveguide::new(&s.tube(fs), tier.order, tier.precision),
            radiation: OnePole::new(s.exhaust.radiation_hz, fs),
            muffler: Svf::new(s.exhaust.muffler_hz, std::f64::consts::FRAC_1_SQRT_2, fs),
            f32_state: tier.precision == Precision::F32,
        }
    }

    /// Process a block of excitation into `out` (same length).
    fn process(&mut self, input: &[f64], out: &mut [f32]) {
        for (x, o) in input.iter().zip(out.iter_mut()) {
            let p = self.pipe.step(*x);
            let radiated = p - self.radiation.step(p);
            let mut y = self.muffler.step(radiated).0;
            if self.f32_state {
                self.radiation.y = f64::from(self.radiation.y as f32);
                self.muffler.round_f32();
                y = f64::from(y as f32);
            }
            *o = y as f32;
        }
    }
}
