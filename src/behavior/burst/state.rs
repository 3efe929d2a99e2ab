//! A playing burst.

use std::sync::Arc;

use super::program::BurstProgram;
use super::settings::Envelope;
use crate::behavior::algorithm::{Rng, RunningAlgorithm};
use crate::behavior::particles::{PoolState, Scheduler};
use crate::dsp::random::unit;
use crate::interp::Interpolator;

/// Particles one burst can spawn at most (the `count` curve's validated bound).
const MAX_COUNT: f64 = 1000.0;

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

    pub(crate) fn restart(&mut self) {
        self.scheduler.reset();
        self.pool.reset();
        self.body.iter_mut().for_each(PoolState::reset);
        self.tail.iter_mut().for_each(PoolState::reset);
    }

    /// Fire a burst at absolute frame `at`. Real-time safe.
    pub(crate) fn fire(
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
        // Validation keeps `count` within 0..=1000 and `duration_ms` finite; the
        // bounds here only make a burst end whatever the curves say.
        let count = p.count.eval(x).round().clamp(0.0, MAX_COUNT) as usize;
        let dur = p.duration_ms.eval(x).max(0.0) * 1e-3 * p.particles.sample_rate;
        let dur = if dur.is_finite() { dur } else { 0.0 };
        let tau = (dur / 3.0).max(1.0);
        for _ in 0..count {
            let rise = p.attack * unit(rng);
            let u = unit(rng);
            let (t, taper_db) = match p.envelope {
                // Inverse CDF of an exponential truncated at twice the duration,
                // and later particles quieter (energy e^(−t/τ)): the energy
                // envelope, density times energy, falls 26 dB by the duration and
                // 52 dB by the truncation, so it dies away instead of stopping
                // on a cliff (cut at the duration, it ended 13 dB down).
                Envelope::Exponential => {
                    let t = -tau * (1.0 - u * (1.0 - (-2.0 * dur / tau).exp())).ln();
                    (t, -10.0 * std::f64::consts::LOG10_E * t / tau)
                }
                Envelope::Uniform => (u * dur, 0.0),
            };
            let offset = (rise + t).round() as u64;
            self.scheduler.schedule(
                &p.pool,
                &mut self.pool,
                at + offset,
                db + taper_db,
                params,
                rng,
            );
        }
        if let (Some(pool), Some(st)) = (&p.tail, &mut self.tail) {
            self.scheduler.schedule(pool, st, at, db, params, rng);
        }
    }
}

impl RunningAlgorithm for BurstState {
    fn reset(&mut self, _rng: &mut Rng) {
        self.restart();
    }

    fn trigger(
        &mut self,
        _id: usize,
        at: u64,
        _now: u64,
        intensity: f64,
        params: &[f64],
        rng: &mut Rng,
    ) {
        self.fire(at, intensity, params, rng);
    }

    fn render_period(
        &mut self,
        now: u64,
        _params: &[f64],
        interp: &Interpolator,
        _rng: &mut Rng,
        left: &mut [f32],
        right: &mut [f32],
    ) {
        self.scheduler.render_period(now, interp, left, right);
    }

    fn render_block_period(
        &mut self,
        now: u64,
        _params: &[f64],
        interp: &Interpolator,
        _rng: &mut Rng,
        left: &mut [f32],
        right: &mut [f32],
        p: usize,
    ) {
        self.scheduler
            .render_block_period(now, interp, left, right, p);
    }

    fn end_block(&mut self, interp: &Interpolator, left: &mut [f32], right: &mut [f32]) {
        self.scheduler.end_block(interp, left, right);
    }

    fn skip(&mut self, now: u64, _params: &[f64], frames: u64) {
        self.scheduler.skip(now, frames);
    }

    fn is_finished(&self) -> bool {
        self.scheduler.is_idle()
    }

    fn scheduler(&self) -> Option<&Scheduler> {
        Some(&self.scheduler)
    }

    fn hot_data(&self) -> [(*const u8, usize); 3] {
        self.scheduler.hot_data()
    }

    fn clone_box(&self) -> Box<dyn RunningAlgorithm> {
        Box::new(self.clone())
    }
}
