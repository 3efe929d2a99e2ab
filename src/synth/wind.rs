//! Wind: filtered noise with gusts and a speed parameter; a whoosh driven by an
//! object's speed.
//!
//! Turbulence is white noise through a band-pass whose centre rises with the air
//! speed (`base_hz + hz_per_mps · v`) and whose level follows `(v / 10 m/s)^level_exponent`.
//! Wires, twigs and edges in the flow shed vortices and whistle (Aeolian tones) at
//! the Strouhal frequency `f = St · v / d` with `St ≈ 0.2` for a cylinder of diameter
//! `d` over a wide range of Reynolds numbers; each whistle is a narrow band-pass of
//! the same noise at that frequency.
//!
//! - **wind**: the speed drifts with gusts, slow smooth random excursions of relative
//!   depth `gust.depth` on the time scale `gust.period_s` (two layers: the period and
//!   a third of it).
//! - **whoosh**: an object flies past the listener on a straight line. Its speed
//!   rises and falls as a bell of width `pass.width_s` around `pass.time_s`, when it
//!   is closest (`pass.distance_m`). The air speed seen by the noise is the object's
//!   speed; the level also falls with distance, and every frequency is shifted by
//!   the Doppler factor `c / (c + v_radial)` — high while it approaches, low as it
//!   recedes.
//!
//! Beds are made seamless by the patch's `loop_crossfade`.

use rand::{Rng, RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};
use crate::clip::Clip;
use crate::Quality;

/// Frames per processing block.
const BLOCK: usize = 256;
/// Strouhal number of a cylinder in cross-flow (Re ≈ 300 … 2·10⁵).
const STROUHAL: f64 = 0.2;
/// Speed of sound in air at 20 °C, m/s.
const SPEED_OF_SOUND: f64 = 343.0;
/// Reference air speed for levels, m/s.
const REF_SPEED: f64 = 10.0;
/// Most whistles.
pub const MAX_WHISTLES: usize = 8;

/// Which sound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// Steady wind with gusts.
    #[default]
    Wind,
    /// An object flying past.
    Whoosh,
}

/// Gusts: slow random changes of the wind speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gust {
    /// Relative depth of the speed excursions, 0..=1 (0: steady).
    pub depth: f64,
    /// Typical time between gusts, 0.05..=60 s.
    pub period_s: f64,
}

impl Default for Gust {
    fn default() -> Self {
        Self {
            depth: 0.4,
            period_s: 1.5,
        }
    }
}

/// The fly-by of a whoosh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Pass {
    /// Peak speed of the object, 0.1..=150 m/s.
    pub speed_mps: f64,
    /// When it is closest to the listener (and fastest), 0..=600 s.
    pub time_s: f64,
    /// Width (standard deviation) of the speed bell, 0.01..=10 s.
    pub width_s: f64,
    /// Closest distance to the listener, 0.05..=1000 m.
    pub distance_m: f64,
}

impl Default for Pass {
    fn default() -> Self {
        Self {
            speed_mps: 40.0,
            time_s: 0.5,
            width_s: 0.15,
            distance_m: 1.0,
        }
    }
}

/// A whistling obstacle in the flow.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Whistle {
    /// Diameter of the wire or twig, 0.1..=500 mm.
    pub diameter_mm: f64,
    /// Level relative to the turbulence, 0..=100.
    pub gain: f64,
}

/// Settings of the wind model.
///
/// Quality tiers:
/// - `draft`: f32 filter state, coefficients updated every 64 samples, no whistles.
/// - `game`: f32 filter state, coefficients every 16 samples, whistles.
/// - `reference`: f64 filter state, coefficients every sample, whistles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Wind or whoosh.
    pub kind: Kind,
    /// Mean wind speed, 0.1..=100 m/s (wind only; a whoosh uses `pass.speed_mps`).
    pub speed_mps: f64,
    /// Gusts (both kinds).
    pub gust: Gust,
    /// Fly-by (whoosh only).
    pub pass: Pass,
    /// Band centre at zero speed, 20..=20000 Hz.
    pub base_hz: f64,
    /// How far the band centre rises per m/s, 0..=2000 Hz/(m/s).
    pub hz_per_mps: f64,
    /// Quality factor of the turbulence band, 0.1..=50.
    pub q: f64,
    /// Level ∝ (speed / 10 m/s)^this, 0..=4.
    pub level_exponent: f64,
    /// Quality factor of the whistles, 1..=500.
    pub whistle_q: f64,
    /// Whistling obstacles, 0..=8 of them.
    pub whistles: Vec<Whistle>,
    /// Output gain, 0..=1000.
    pub gain: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            kind: Kind::Wind,
            speed_mps: 8.0,
            gust: Gust::default(),
            pass: Pass::default(),
            base_hz: 150.0,
            hz_per_mps: 60.0,
            q: 0.8,
            level_exponent: 1.5,
            whistle_q: 40.0,
            whistles: vec![
                Whistle {
                    diameter_mm: 6.0,
                    gain: 0.08,
                },
                Whistle {
                    diameter_mm: 11.0,
                    gain: 0.05,
                },
            ],
            gain: 0.5,
        }
    }
}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        let mut f = vec![
            Field::new(
                "speed_mps",
                self.speed_mps,
                "m/s",
                (0.1, 100.0),
                "mean wind speed",
            ),
            Field::new(
                "gust.depth",
                self.gust.depth,
                "0..1",
                (0.0, 1.0),
                "relative gust depth",
            ),
            Field::new(
                "gust.period_s",
                self.gust.period_s,
                "s",
                (0.05, 60.0),
                "time between gusts",
            ),
            Field::new(
                "pass.speed_mps",
                self.pass.speed_mps,
                "m/s",
                (0.1, 150.0),
                "peak speed of a fly-by",
            ),
            Field::new(
                "pass.time_s",
                self.pass.time_s,
                "s",
                (0.0, 600.0),
                "when the object is closest",
            ),
            Field::new(
                "pass.width_s",
                self.pass.width_s,
                "s",
                (0.01, 10.0),
                "width of the speed bell",
            ),
            Field::new(
                "pass.distance_m",
                self.pass.distance_m,
                "m",
                (0.05, 1000.0),
                "closest distance",
            ),
            Field::new(
                "base_hz",
                self.base_hz,
                "Hz",
                (20.0, 20_000.0),
                "band centre at zero speed",
            ),
            Field::new(
                "hz_per_mps",
                self.hz_per_mps,
                "Hz/m/s",
                (0.0, 2000.0),
                "band centre rise with speed",
            ),
            Field::new("q", self.q, "", (0.1, 50.0), "turbulence band Q"),
            Field::new(
                "level_exponent",
                self.level_exponent,
                "",
                (0.0, 4.0),
                "level ∝ speed^this",
            ),
            Field::new(
                "whistle_q",
                self.whistle_q,
                "",
                (1.0, 500.0),
                "whistle band Q",
            ),
            Field::new("gain", self.gain, "×", (0.0, 1000.0), "output gain"),
        ];
        for (i, w) in self.whistles.iter().enumerate() {
            f.push(Field::new(
                format!("whistles[{i}].diameter_mm"),
                w.diameter_mm,
                "mm",
                (0.1, 500.0),
                "obstacle diameter",
            ));
            f.push(Field::new(
                format!("whistles[{i}].gain"),
                w.gain,
                "×",
                (0.0, 100.0),
                "whistle level",
            ));
        }
        f
    }

    fn check(&self, _ctx: &SynthContext) -> Vec<Problem> {
        if self.whistles.len() > MAX_WHISTLES {
            vec![Problem::new(
                "whistles",
                format!("at most {MAX_WHISTLES} whistles"),
            )]
        } else {
            Vec::new()
        }
    }

    fn render(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        let mut state = WindState::new(self, ctx, rng);
        let mut samples = vec![0.0f32; ctx.frames()];
        for block in samples.chunks_mut(BLOCK) {
            state.process(block);
        }
        Ok(vec![Take {
            suffix: None,
            clip: Clip {
                name: "wind".into(),
                sample_rate: ctx.sample_rate,
                channels: vec![samples],
                loop_points: None,
            },
        }])
    }
}

/// A topology-preserving state-variable band-pass (unity gain at the centre), so
/// its centre can move every sample without blowing up. At f32 tiers its state is
/// rounded to f32 after every step.
#[derive(Debug, Clone, Copy, Default)]
struct BandPass {
    a1: f64,
    a2: f64,
    a3: f64,
    k: f64,
    ic1: f64,
    ic2: f64,
}

impl BandPass {
    fn tune(&mut self, centre_hz: f64, q: f64, sample_rate: f64) {
        let fc = centre_hz.clamp(10.0, 0.45 * sample_rate);
        let g = (std::f64::consts::PI * fc / sample_rate).tan();
        self.k = 1.0 / q;
        self.a1 = 1.0 / (1.0 + g * (g + self.k));
        self.a2 = g * self.a1;
        self.a3 = g * self.a2;
    }

    fn step(&mut self, x: f64, f32_state: bool) -> f64 {
        let v3 = x - self.ic2;
        let v1 = self.a1 * self.ic1 + self.a2 * v3;
        let v2 = self.ic2 + self.a2 * self.ic1 + self.a3 * v3;
        self.ic1 = 2.0 * v1 - self.ic1;
        self.ic2 = 2.0 * v2 - self.ic2;
        if f32_state {
            self.ic1 = f64::from(self.ic1 as f32);
            self.ic2 = f64::from(self.ic2 as f32);
        }
        self.k * v1
    }
}

/// Smooth random values, one per `period` samples, cosine-interpolated.
#[derive(Debug, Clone)]
struct SmoothNoise {
    points: Vec<f64>,
    period: f64,
}

impl SmoothNoise {
    fn new(frames: usize, period: f64, rng: &mut SynthRng) -> Self {
        let n = (frames as f64 / period).ceil() as usize + 2;
        Self {
            points: (0..n).map(|_| 2.0 * rng.random::<f64>() - 1.0).collect(),
            period,
        }
    }

    fn at(&self, frame: u64) -> f64 {
        let x = frame as f64 / self.period;
        let i = (x as usize).min(self.points.len() - 2);
        let t = (x - i as f64).min(1.0);
        let w = 0.5 - 0.5 * (std::f64::consts::PI * t).cos();
        self.points[i] + w * (self.points[i + 1] - self.points[i])
    }
}

/// A running wind or whoosh (the model's running state). Allocates only in [`WindState::new`].
#[derive(Debug, Clone)]
pub struct WindState {
    settings: Settings,
    sample_rate: f64,
    control_every: u64,
    f32_state: bool,
    whistles_on: bool,
    gust_slow: SmoothNoise,
    gust_fast: SmoothNoise,
    band: BandPass,
    whistles: Vec<BandPass>,
    /// Object position along its path (whoosh), m; 0 when closest.
    position_m: f64,
    speed: f64,
    level: f64,
    whistle_levels: Vec<f64>,
    frame: u64,
    rng: SynthRng,
}

impl WindState {
    /// A state for `ctx`: the gust shapes are drawn from `rng`, then the noise
    /// generator is seeded from it.
    pub fn new(settings: &Settings, ctx: &SynthContext, rng: &mut SynthRng) -> Self {
        let fs = ctx.sample_rate;
        let frames = ctx.frames();
        let (control_every, f32_state, whistles_on) = match ctx.quality {
            Quality::Draft => (64, true, false),
            Quality::Game => (16, true, true),
            Quality::Reference => (1, false, true),
        };
        let period = settings.gust.period_s * fs;
        let gust_slow = SmoothNoise::new(frames, period, rng);
        let gust_fast = SmoothNoise::new(frames, period / 3.0, rng);
        let mut state = Self {
            settings: settings.clone(),
            sample_rate: fs,
            control_every,
            f32_state,
            whistles_on,
            gust_slow,
            gust_fast,
            band: BandPass::default(),
            whistles: vec![BandPass::default(); settings.whistles.len()],
            position_m: 0.0,
            speed: 0.0,
            level: 0.0,
            whistle_levels: vec![0.0; settings.whistles.len()],
            frame: 0,
            rng: SynthRng::seed_from_u64(rng.next_u64()),
        };
        state.position_m = state.start_position();
        state.control();
        state
    }

    /// Air speed now, m/s.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Where the object starts so that it is closest (position 0) at `pass.time_s`:
    /// minus the distance its speed bell covers before then.
    fn start_position(&self) -> f64 {
        let p = &self.settings.pass;
        let dt = 1.0 / self.sample_rate;
        let steps = (p.time_s * self.sample_rate).round() as u64;
        -(0..steps)
            .map(|n| self.object_speed(n as f64 * dt) * dt)
            .sum::<f64>()
    }

    fn object_speed(&self, t: f64) -> f64 {
        let p = &self.settings.pass;
        let u = (t - p.time_s) / p.width_s;
        p.speed_mps * (-0.5 * u * u).exp()
    }

    /// Update speed, levels and filter centres for the coming control period.
    fn control(&mut self) {
        let s = &self.settings;
        let fs = self.sample_rate;
        let t = self.frame as f64 / fs;
        let gust = 0.75 * self.gust_slow.at(self.frame) + 0.25 * self.gust_fast.at(self.frame);
        let gust = (1.0 + s.gust.depth * gust).max(0.05);
        let (speed, doppler, proximity) = match s.kind {
            Kind::Wind => (s.speed_mps * gust, 1.0, 1.0),
            Kind::Whoosh => {
                let v = self.object_speed(t);
                let d = s.pass.distance_m;
                let r = self.position_m.hypot(d);
                let v_radial = v * self.position_m / r;
                (
                    v * gust,
                    SPEED_OF_SOUND / (SPEED_OF_SOUND + v_radial),
                    d / r,
                )
            }
        };
        self.speed = speed;
        let rel = speed / REF_SPEED;
        self.level = s.gain * rel.powf(s.level_exponent) * proximity;
        let centre = (s.base_hz + s.hz_per_mps * speed) * doppler;
        self.band.tune(centre, s.q, fs);
        for ((bp, w), lvl) in self
            .whistles
            .iter_mut()
            .zip(&s.whistles)
            .zip(&mut self.whistle_levels)
        {
            let f = STROUHAL * speed / (w.diameter_mm * 1e-3) * doppler;
            bp.tune(f, s.whistle_q, fs);
            // A whistle outside the audible, unaliased range is silent; its narrow
            // band is scaled by √Q so `gain` compares with the broad band. Aeolian
            // tones grow faster with speed than the broadband noise.
            *lvl = if (40.0..0.45 * fs).contains(&f) {
                w.gain * s.gain * s.whistle_q.sqrt() * rel.powf(s.level_exponent + 1.0) * proximity
            } else {
                0.0
            };
        }
    }

    /// Render the next `out.len()` frames into `out` (overwriting it). Real-time
    /// safe: no allocation.
    pub fn process(&mut self, out: &mut [f32]) {
        let dt = 1.0 / self.sample_rate;
        for o in out.iter_mut() {
            if self.frame.is_multiple_of(self.control_every) {
                self.control();
            }
            let x = 2.0 * self.rng.random::<f64>() - 1.0;
            let mut y = self.level * self.band.step(x, self.f32_state);
            if self.whistles_on {
                for (bp, lvl) in self.whistles.iter_mut().zip(&self.whistle_levels) {
                    let w = bp.step(x, self.f32_state);
                    y += lvl * w;
                }
            }
            *o = y as f32;
            if self.settings.kind == Kind::Whoosh {
                self.position_m += self.object_speed(self.frame as f64 * dt) * dt;
            }
            self.frame += 1;
        }
    }
}
