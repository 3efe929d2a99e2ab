//! A playing flow.

use std::sync::Arc;

use super::bed::Bed;
use super::program::FlowProgram;
use crate::behavior::algorithm::{Rng, RunningAlgorithm};
use crate::behavior::particles::{PoolState, Scheduler};
use crate::clip::CONTROL_FRAMES;
use crate::dsp::random::unit;
use crate::interp::Interpolator;

/// A playing flow.
#[derive(Debug, Clone)]
pub(crate) struct FlowState {
    prog: Arc<FlowProgram>,
    pub(crate) scheduler: Scheduler,
    pool: PoolState,
    /// Expected-arrival units left before the next arrival (an Exp(1) draw used up
    /// by `rate · dt`, so a changing rate is followed exactly).
    need: f64,
    pub(crate) bed: Option<Bed>,
}

/// Arrivals one control period can hold at most (a bound that valid rates never reach).
const MAX_ARRIVALS_PER_PERIOD: u32 = 4096;

fn exp1(rng: &mut impl rand::Rng) -> f64 {
    -(1.0 - unit(rng)).ln()
}

impl FlowState {
    pub(crate) fn new(prog: Arc<FlowProgram>, rng: &mut impl rand::Rng) -> Self {
        let bed = prog
            .bed
            .as_ref()
            .map(|b| Bed::new(Arc::clone(b), prog.particles.sample_rate, rng));
        Self {
            scheduler: Scheduler::new(Arc::clone(&prog.particles)),
            pool: PoolState::new(&prog.pool),
            need: exp1(rng),
            bed,
            prog,
        }
    }

    pub(crate) fn restart(&mut self, rng: &mut impl rand::Rng) {
        if let Some(b) = &mut self.bed {
            b.restart(rng);
        }
        self.scheduler.reset();
        self.pool.reset();
        self.need = exp1(rng);
    }
}

impl RunningAlgorithm for FlowState {
    fn reset(&mut self, rng: &mut Rng) {
        self.restart(rng);
    }

    fn render_period(
        &mut self,
        now: u64,
        params: &[f64],
        interp: &Interpolator,
        rng: &mut Rng,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        self.render_block_period(now, params, interp, rng, out_l, out_r, 0);
    }

    fn render_block_period(
        &mut self,
        now: u64,
        params: &[f64],
        interp: &Interpolator,
        rng: &mut Rng,
        block_l: &mut [f32],
        block_r: &mut [f32],
        period: usize,
    ) {
        let lo = period * CONTROL_FRAMES;
        let hi = (lo + CONTROL_FRAMES).min(block_l.len());
        let p = Arc::clone(&self.prog);
        let frames = (hi - lo) as f64;
        let per_frame = p.rate.eval(params) / p.particles.sample_rate;
        let mut t = 0.0;
        // Validation bounds the rate (≤ 10,000 per second, at an output rate of at
        // least 8 kHz: at most 80 arrivals in a period); the budget makes the loop end
        // whatever the rate is, even a non-finite one.
        let mut budget = MAX_ARRIVALS_PER_PERIOD;
        while per_frame > 0.0 && per_frame.is_finite() && t <= frames && budget > 0 {
            budget -= 1;
            let left = frames - t;
            if per_frame * left < self.need {
                self.need -= per_frame * left;
                break;
            }
            t += self.need / per_frame;
            self.need = exp1(rng);
            let at = now + (t.floor() as u64).min((hi - lo) as u64 - 1);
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
            b.render(
                params,
                interp,
                rng,
                &mut block_l[lo..hi],
                &mut block_r[lo..hi],
            );
        }
        self.scheduler
            .render_block_period(now, interp, block_l, block_r, period);
    }

    fn end_block(&mut self, interp: &Interpolator, left: &mut [f32], right: &mut [f32]) {
        self.scheduler.end_block(interp, left, right);
    }

    fn skip(&mut self, now: u64, params: &[f64], frames: u64) {
        if let Some(bed) = &mut self.bed {
            bed.advance(params, frames);
        }
        self.scheduler.skip(now, frames);
    }

    fn is_finished(&self) -> bool {
        false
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
