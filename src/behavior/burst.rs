//! The burst algorithm: non-repetitive one-shots (explosions, glass, debris).
//!
//! A trigger with an intensity in `0..=1` spawns `count(intensity)` particles from
//! the `pool`, their start times drawn from a time envelope lasting
//! `duration_ms(intensity)` — a linear rise over `attack_ms`, then an exponentially
//! decaying density (or uniform) — each louder or softer by `loudness_db(intensity)`.
//! Optional `body` and `tail` pools add one particle each per trigger (the boom
//! under the debris, the ring after it). When every particle has played the instance
//! reports [`finished`](crate::Instance::is_finished) and costs nothing more.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::particles::{
    curve_range, default_max_particles, default_steal_fade_ms, finite, unit, CapSettings,
    Particles, PoolProgram, PoolSettings, PoolState, Scheduler, Steal,
};
use super::{FieldPath, Report};
use crate::interp::Interpolator;
use crate::param::{Curve, ParamSpec};

/// How particle start times are spread over a burst.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Envelope {
    /// Linear rise over `attack_ms`, then density decaying exponentially (time
    /// constant a third of the duration, truncated at the duration).
    #[default]
    Exponential,
    /// Evenly likely anywhere in the duration (after the attack's rise).
    Uniform,
}

/// Settings of a burst behaviour (`[burst]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BurstSettings {
    /// Name of the trigger that fires a burst. Default `"hit"`.
    #[serde(default = "default_trigger")]
    pub trigger: String,
    /// Intensity (0..1) → number of particles (rounded; 0..=1000).
    pub count: Curve,
    /// Intensity → duration of the time envelope in ms (> 0). Default 500 ms.
    #[serde(default = "default_duration")]
    pub duration_ms: Curve,
    /// Intensity → dB added to every particle, body and tail. Default 0 dB.
    #[serde(default)]
    pub loudness_db: Option<Curve>,
    /// Rise of the particle density at the start of a burst, ms ≥ 0. Default 5.
    #[serde(default = "default_attack")]
    pub attack_ms: f64,
    /// Shape of the density after the attack. Default `exponential`.
    #[serde(default)]
    pub envelope: Envelope,
    /// Output gain in dB, −120..=24. Default 0.
    #[serde(default)]
    pub gain_db: f64,
    /// Concurrent particles at most, 1..=1024. Default 32.
    #[serde(default = "default_max_particles")]
    pub max_particles: usize,
    /// Which particle a full cap cuts. Default `quietest`.
    #[serde(default)]
    pub steal: Steal,
    /// Fade of a stolen particle, ms (0..=1000). Default 5.
    #[serde(default = "default_steal_fade_ms")]
    pub steal_fade_ms: f64,
    /// The particles (debris, shards).
    pub pool: PoolSettings,
    /// One particle per trigger at the start (the boom); optional.
    #[serde(default)]
    pub body: Option<PoolSettings>,
    /// One particle per trigger, usually delayed (`delay_ms`); optional.
    #[serde(default)]
    pub tail: Option<PoolSettings>,
}

fn default_trigger() -> String {
    "hit".to_owned()
}
fn default_duration() -> Curve {
    Curve::linear([0.0, 1.0], [500.0, 500.0])
}
fn default_attack() -> f64 {
    5.0
}

impl BurstSettings {
    pub(crate) fn cap(&self) -> CapSettings {
        CapSettings {
            max_particles: self.max_particles,
            steal: self.steal,
            steal_fade_ms: self.steal_fade_ms,
        }
    }

    /// Every pool, with its field name.
    pub(crate) fn pools(&self) -> Vec<(&'static str, &PoolSettings)> {
        let mut v = vec![("pool", &self.pool)];
        v.extend(self.body.as_ref().map(|p| ("body", p)));
        v.extend(self.tail.as_ref().map(|p| ("tail", p)));
        v
    }

    pub(crate) fn validate(
        &self,
        params: &BTreeMap<String, ParamSpec>,
        at: &FieldPath,
        r: &mut Report<'_>,
    ) {
        if self.trigger.trim().is_empty() {
            r.error(&at.k("trigger"), "trigger name is empty");
        }
        for (field, c, lo, hi) in [
            ("count", &self.count, 0.0, 1000.0),
            ("duration_ms", &self.duration_ms, 0.0, 60_000.0),
        ] {
            match c.validate() {
                Err(e) => r.error(&at.k(field), e.to_string()),
                Ok(()) => {
                    let (a, b) = curve_range(c);
                    if a < lo || b > hi {
                        r.error(&at.k(field), format!("must stay within {lo}..={hi}"));
                    }
                }
            }
        }
        if let Some(c) = &self.loudness_db {
            if let Err(e) = c.validate() {
                r.error(&at.k("loudness_db"), e.to_string());
            }
        }
        if finite(r, &at.k("attack_ms"), self.attack_ms)
            && !(0.0..=10_000.0).contains(&self.attack_ms)
        {
            r.error(&at.k("attack_ms"), "must be within 0..=10000 ms");
        }
        if finite(r, &at.k("gain_db"), self.gain_db) && !(-120.0..=24.0).contains(&self.gain_db) {
            r.error(&at.k("gain_db"), "must be within −120..=24 dB");
        }
        self.cap().validate(at, r);
        for (field, p) in self.pools() {
            p.validate(params, &at.k(field), r);
        }
    }
}

/// A compiled burst.
#[derive(Debug, Clone)]
pub(crate) struct BurstProgram {
    pub(crate) particles: Arc<Particles>,
    pub(crate) trigger: String,
    pub(crate) pool: PoolProgram,
    pub(crate) body: Option<PoolProgram>,
    pub(crate) tail: Option<PoolProgram>,
    pub(crate) count: Curve,
    pub(crate) duration_ms: Curve,
    pub(crate) loudness_db: Option<Curve>,
    /// Frames.
    pub(crate) attack: f64,
    pub(crate) envelope: Envelope,
    pub(crate) gain_db: f64,
}

impl BurstProgram {
    pub(crate) fn describe(&self, params: &[(String, ParamSpec)], s: &mut String) {
        let _ = writeln!(
            s,
            "algorithm: burst on trigger {:?}: {}..{} particles over {}..{} ms ({:?}, attack {} ms)",
            self.trigger,
            self.count.eval(0.0).round(),
            self.count.eval(1.0).round(),
            self.duration_ms.eval(0.0),
            self.duration_ms.eval(1.0),
            self.envelope,
            self.attack / self.particles.sample_rate * 1e3
        );
        if let Some(c) = &self.loudness_db {
            let _ = writeln!(
                s,
                "  loudness {:+.1}..{:+.1} dB with intensity",
                c.eval(0.0),
                c.eval(1.0)
            );
        }
        let _ = writeln!(s, "  {}", self.particles.describe());
        let _ = writeln!(s, "  pool: {}", self.pool.describe(params));
        if let Some(b) = &self.body {
            let _ = writeln!(s, "  body: {}", b.describe(params));
        }
        if let Some(t) = &self.tail {
            let _ = writeln!(s, "  tail: {}", t.describe(params));
        }
    }
}

/// A playing burst.
#[derive(Debug, Clone)]
pub(crate) struct BurstState {
    prog: Arc<BurstProgram>,
    pub(crate) scheduler: Scheduler,
    pool: PoolState,
    body: Option<PoolState>,
    tail: Option<PoolState>,
}

impl BurstState {
    pub(crate) fn new(prog: Arc<BurstProgram>) -> Self {
        Self {
            scheduler: Scheduler::new(Arc::clone(&prog.particles)),
            pool: PoolState::new(&prog.pool),
            body: prog.body.as_ref().map(PoolState::new),
            tail: prog.tail.as_ref().map(PoolState::new),
            prog,
        }
    }

    pub(crate) fn reset(&mut self) {
        self.scheduler.reset();
        self.pool.reset();
        self.body.iter_mut().for_each(PoolState::reset);
        self.tail.iter_mut().for_each(PoolState::reset);
    }

    /// Fire a burst at absolute frame `at`. Real-time safe.
    pub(crate) fn trigger(
        &mut self,
        at: u64,
        intensity: f64,
        params: &[f64],
        rng: &mut impl rand::Rng,
    ) {
        let p = Arc::clone(&self.prog);
        let x = intensity.clamp(0.0, 1.0);
        let db = p.gain_db + p.loudness_db.as_ref().map_or(0.0, |c| c.eval(x));
        if let (Some(pool), Some(st)) = (&p.body, &mut self.body) {
            self.scheduler.schedule(pool, st, at, db, params, rng);
        }
        let count = p.count.eval(x).round().max(0.0) as usize;
        let dur = p.duration_ms.eval(x).max(0.0) * 1e-3 * p.particles.sample_rate;
        let tau = (dur / 3.0).max(1.0);
        for _ in 0..count {
            let rise = p.attack * unit(rng);
            let u = unit(rng);
            let t = match p.envelope {
                // Inverse CDF of an exponential truncated at the duration.
                Envelope::Exponential => -tau * (1.0 - u * (1.0 - (-dur / tau).exp())).ln(),
                Envelope::Uniform => u * dur,
            };
            let offset = (rise + t).round() as u64;
            self.scheduler
                .schedule(&p.pool, &mut self.pool, at + offset, db, params, rng);
        }
        if let (Some(pool), Some(st)) = (&p.tail, &mut self.tail) {
            self.scheduler.schedule(pool, st, at, db, params, rng);
        }
    }

    pub(crate) fn render_period(
        &mut self,
        now: u64,
        interp: &Interpolator,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        self.scheduler.render_period(now, interp, out_l, out_r);
    }
}
