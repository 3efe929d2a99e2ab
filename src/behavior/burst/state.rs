//! A playing burst.

use std::sync::Arc;

use super::program::BurstProgram;
use super::settings::Envelope;
use crate::behavior::algorithm::{Rng, RunningAlgorithm};
use crate::behavior::particles::{PoolState, Scheduler};
use crate::dsp::random::unit;
use crate::interp::Interpolator;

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

    fn skip(&mut self, now: u64, _params: &[f64], frames: u64) {
        self.scheduler.skip(now, frames);
    }

    fn is_finished(&self) -> bool {
        self.scheduler.is_idle()
    }

    fn scheduler(&self) -> Option<&Scheduler> {
        Some(&self.scheduler)
    }

    fn clone_box(&self) -> Box<dyn RunningAlgorithm> {
        Box::new(self.clone())
    }
}
