//! The flow algorithm: soundscapes and ambience (rain, forest, city, crowd murmur).
//!
//! Particles arrive as a Poisson process whose `rate` (per second) may follow a
//! parameter; an arrival may bring a cluster of further particles close behind it
//! (`cluster_probability`, `cluster_size`, `cluster_spread_ms`). The pool's
//! `[[flow.pool.scale]]` entries let parameters move the particles' gain, pitch,
//! stereo spread and cutoff. An optional `[flow.bed]` runs beneath: it is a whole
//! crossfader (the same settings, compiled and rendered by the same code), e.g. a
//! light and a heavy rain loop crossfaded by intensity. The particle cap bounds the
//! cost whatever the rate.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::crossfader::{CrossfaderProgram, CrossfaderSettings, CrossfaderState};
use super::particles::{
    default_max_particles, default_steal_fade_ms, finite, unit, CapSettings, Particles,
    PoolProgram, PoolSettings, PoolState, Rate, RateProgram, Scheduler, Steal,
};
use super::{FieldPath, Report};
use crate::interp::Interpolator;
use crate::param::ParamSpec;

/// Settings of a flow behaviour (`[flow]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSettings {
    /// Arrivals per second: a number, or `{ parameter, curve }` (0..=10000).
    pub rate: Rate,
    /// Chance (0..=1) that an arrival brings a cluster. Default 0.
    #[serde(default)]
    pub cluster_probability: f64,
    /// Extra particles in a cluster `[min, max]`. Default `[1, 3]`.
    #[serde(default = "default_cluster_size")]
    pub cluster_size: [u32; 2],
    /// A cluster's particles follow within this many ms (> 0). Default 100.
    #[serde(default = "default_cluster_spread")]
    pub cluster_spread_ms: f64,
    /// Output gain of the particles in dB, −120..=24. Default 0.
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
    /// The particles.
    pub pool: PoolSettings,
    /// Loops underneath: a crossfader, with all of its settings.
    #[serde(default)]
    pub bed: Option<CrossfaderSettings>,
}

fn default_cluster_size() -> [u32; 2] {
    [1, 3]
}
fn default_cluster_spread() -> f64 {
    100.0
}

impl FlowSettings {
    pub(crate) fn cap(&self) -> CapSettings {
        CapSettings {
            max_particles: self.max_particles,
            steal: self.steal,
            steal_fade_ms: self.steal_fade_ms,
        }
    }

    pub(crate) fn validate(
        &self,
        params: &BTreeMap<String, ParamSpec>,
        at: &FieldPath,
        r: &mut Report<'_>,
    ) {
        self.rate.validate(params, &at.k("rate"), r);
        if finite(r, &at.k("cluster_probability"), self.cluster_probability)
            && !(0.0..=1.0).contains(&self.cluster_probability)
        {
            r.error(&at.k("cluster_probability"), "must be within 0..=1");
        }
        let [a, b] = self.cluster_size;
        if a > b || b > 64 {
            r.error(&at.k("cluster_size"), "must satisfy min ≤ max ≤ 64");
        }
        if finite(r, &at.k("cluster_spread_ms"), self.cluster_spread_ms)
            && !(self.cluster_spread_ms > 0.0 && self.cluster_spread_ms <= 10_000.0)
        {
            r.error(&at.k("cluster_spread_ms"), "must be within (0, 10000] ms");
        }
        if finite(r, &at.k("gain_db"), self.gain_db) && !(-120.0..=24.0).contains(&self.gain_db) {
            r.error(&at.k("gain_db"), "must be within −120..=24 dB");
        }
        self.cap().validate(at, r);
        self.pool.validate(params, &at.k("pool"), r);
        if let Some(bed) = &self.bed {
            bed.validate(params, &at.k("bed"), r);
        }
    }
}

/// A compiled flow.
#[derive(Debug, Clone)]
pub(crate) struct FlowProgram {
    pub(crate) particles: Arc<Particles>,
    pub(crate) pool: PoolProgram,
    pub(crate) rate: RateProgram,
    pub(crate) cluster_probability: f64,
    pub(crate) cluster_size: [u32; 2],
    /// Frames.
    pub(crate) cluster_spread: f64,
    pub(crate) gain_db: f64,
    pub(crate) bed: Option<Arc<CrossfaderProgram>>,
}

impl FlowProgram {
    pub(crate) fn describe(&self, params: &[(String, ParamSpec)], s: &mut String) {
        let _ = writeln!(
            s,
            "algorithm: flow, Poisson arrivals at {}",
            self.rate.describe(params)
        );
        if self.cluster_probability > 0.0 {
            let _ = writeln!(
                s,
                "  clusters: p = {}, {}..{} more within {:.0} frames",
                self.cluster_probability,
                self.cluster_size[0],
                self.cluster_size[1],
                self.cluster_spread
            );
        }
        let _ = writeln!(s, "  {}", self.particles.describe());
        let _ = writeln!(s, "  pool: {}", self.pool.describe(params));
        if self.bed.is_some() {
            let _ = writeln!(s, "bed (a crossfader beneath the particles):");
        }
    }
}

/// A playing flow.
#[derive(Debug, Clone)]
pub(crate) struct FlowState {
    prog: Arc<FlowProgram>,
    pub(crate) scheduler: Scheduler,
    pool: PoolState,
    /// Expected-arrival units left before the next arrival (an Exp(1) draw used up
    /// by `rate · dt`, so a changing rate is followed exactly).
    need: f64,
    pub(crate) bed: Option<CrossfaderState>,
}

fn exp1(rng: &mut impl rand::Rng) -> f64 {
    -(1.0 - unit(rng)).ln()
}

impl FlowState {
    pub(crate) fn new(prog: Arc<FlowProgram>, rng: &mut impl rand::Rng) -> Self {
        let bed = prog
            .bed
            .as_ref()
            .map(|b| CrossfaderState::new(Arc::clone(b), rng));
        Self {
            scheduler: Scheduler::new(Arc::clone(&prog.particles)),
            pool: PoolState::new(&prog.pool),
            need: exp1(rng),
            bed,
            prog,
        }
    }

    pub(crate) fn reset(&mut self, rng: &mut impl rand::Rng) {
        if let Some(b) = &mut self.bed {
            b.reset(rng);
        }
        self.scheduler.reset();
        self.pool.reset();
        self.need = exp1(rng);
    }

    /// Render `[now, now + out_l.len())`. Real-time safe.
    pub(crate) fn render_period(
        &mut self,
        now: u64,
        params: &[f64],
        interp: &Interpolator,
        rng: &mut impl rand::Rng,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        let p = Arc::clone(&self.prog);
        let frames = out_l.len() as f64;
        let per_frame = p.rate.eval(params) / p.particles.sample_rate;
        let mut t = 0.0;
        while per_frame > 0.0 && t <= frames {
            let left = frames - t;
            if per_frame * left < self.need {
                self.need -= per_frame * left;
                break;
            }
            t += self.need / per_frame;
            self.need = exp1(rng);
            let at = now + (t.floor() as u64).min(out_l.len() as u64 - 1);
            self.scheduler
                .schedule(&p.pool, &mut self.pool, at, p.gain_db, params, rng);
            if p.cluster_probability > 0.0 && unit(rng) < p.cluster_probability {
                let [a, b] = p.cluster_size;
                let n = a + (unit(rng) * f64::from(b - a + 1)) as u32;
                for _ in 0..n.min(b) {
                    let dt = (unit(rng) * p.cluster_spread) as u64;
                    self.scheduler.schedule(
                        &p.pool,
                        &mut self.pool,
                        at + dt,
                        p.gain_db,
                        params,
                        rng,
                    );
                }
            }
        }
        if let Some(b) = &mut self.bed {
            b.render_period(params, interp, out_l, out_r);
        }
        self.scheduler.render_period(now, interp, out_l, out_r);
    }
}
