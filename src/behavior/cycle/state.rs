//! A playing cycle.

use std::sync::Arc;

use super::program::CycleProgram;
use crate::behavior::algorithm::{Rng, RunningAlgorithm};
use crate::behavior::particles::{PoolState, Scheduler};
use crate::clip::CONTROL_FRAMES;
use crate::interp::Interpolator;

/// Events one control period can hold at most (a bound that valid rates never reach).
const MAX_EVENTS_PER_PERIOD: u32 = 4096;

/// A playing cycle.
#[derive(Debug, Clone)]
pub(crate) struct CycleState {
    pub(super) prog: Arc<CycleProgram>,
    pub(crate) scheduler: Scheduler,
    sides: Vec<Vec<PoolState>>,
    start: Option<PoolState>,
    stop: Option<PoolState>,
    /// Fraction of the way to the next rate-driven event (1 = due now).
    phase: f64,
    held: bool,
    running: bool,
    events: u64,
    /// Frames of the current period already walked (triggers split a period).
    walked: f64,
    /// Events per frame for the current period.
    per_frame: f64,
}

impl CycleState {
    pub(crate) fn new(prog: Arc<CycleProgram>) -> Self {
        Self {
            scheduler: Scheduler::new(Arc::clone(&prog.particles)),
            sides: prog
                .sets
                .iter()
                .map(|s| s.sides.iter().map(PoolState::new).collect())
                .collect(),
            start: prog.start.as_ref().map(PoolState::new),
            stop: prog.stop.as_ref().map(PoolState::new),
            phase: 1.0,
            held: false,
            running: false,
            events: 0,
            walked: 0.0,
            per_frame: 0.0,
            prog,
        }
    }

    pub(crate) fn restart(&mut self) {
        self.scheduler.reset();
        self.sides.iter_mut().flatten().for_each(PoolState::reset);
        self.start.iter_mut().for_each(PoolState::reset);
        self.stop.iter_mut().for_each(PoolState::reset);
        self.phase = 1.0;
        self.held = false;
        self.running = false;
        self.events = 0;
        self.walked = 0.0;
        self.per_frame = 0.0;
    }

    /// Whether the cycle is neither running nor held.
    pub(crate) fn is_stopped(&self) -> bool {
        !self.running && !self.held
    }

    /// One event at absolute frame `at`.
    fn event(&mut self, at: u64, params: &[f64], rng: &mut impl rand::Rng) {
        let p = Arc::clone(&self.prog);
        let set = match p.switch {
            Some(sw) => {
                let i = params[sw].round().max(0.0) as usize;
                p.set_of_value[i.min(p.set_of_value.len() - 1)]
            }
            None => 0,
        };
        let sides = &p.sets[set].sides;
        let side = (self.events % sides.len() as u64) as usize;
        let accent = p.accent_every > 0 && self.events.is_multiple_of(u64::from(p.accent_every));
        let db = p.gain_db + if accent { p.accent_db } else { 0.0 };
        self.scheduler.schedule(
            &sides[side],
            &mut self.sides[set][side],
            at,
            db,
            params,
            rng,
        );
        self.events += 1;
    }

    fn edge(&mut self, starting: bool, at: u64, params: &[f64], rng: &mut impl rand::Rng) {
        let p = Arc::clone(&self.prog);
        let (pool, state) = if starting {
            (&p.start, &mut self.start)
        } else {
            (&p.stop, &mut self.stop)
        };
        if let (Some(pool), Some(st)) = (pool, state) {
            self.scheduler
                .schedule(pool, st, at, p.gain_db, params, rng);
        }
        if starting {
            self.phase = 1.0;
            self.events = 0;
        }
    }

    /// Walk the rate-driven events of `[walked, until)` in the period at `now`.
    fn walk(&mut self, now: u64, until: f64, params: &[f64], rng: &mut impl rand::Rng) {
        let gated = self.prog.hold.is_none() || self.held;
        let should_run = gated && self.per_frame > 0.0;
        let at = |t: f64| now + (t - 1e-6).ceil().max(0.0) as u64;
        if should_run != self.running {
            self.running = should_run;
            // Without a hold trigger the rate's own rise and fall are the edges.
            if self.prog.hold.is_none() {
                self.edge(should_run, at(self.walked), params, rng);
            }
        }
        if !self.running {
            self.walked = until;
            return;
        }
        let mut t = self.walked;
        // Valid rates (≤ 10,000 per second at ≥ 8 kHz) give at most 80 events per
        // period; the budget ends the walk whatever the rate, even a non-finite one.
        let mut budget = MAX_EVENTS_PER_PERIOD;
        loop {
            if budget == 0 || !self.per_frame.is_finite() {
                self.phase = 0.0;
                break;
            }
            budget -= 1;
            if self.phase >= 1.0 - 1e-9 {
                self.event(at(t), params, rng);
                self.phase = 0.0;
            }
            let need = (1.0 - self.phase) / self.per_frame;
            if t + need >= until {
                self.phase += self.per_frame * (until - t);
                break;
            }
            t += need;
            self.phase = 1.0;
        }
        self.walked = until;
    }

    /// A trigger at `offset` frames into the period at `now`: `step` fires an event,
    /// `hold` presses (intensity > 0) or releases. Real-time safe.
    pub(crate) fn fire(
        &mut self,
        is_hold: bool,
        now: u64,
        offset: usize,
        intensity: f64,
        params: &[f64],
        rng: &mut impl rand::Rng,
    ) {
        self.walk(now, offset as f64, params, rng);
        let at = now + offset as u64;
        if !is_hold {
            self.event(at, params, rng);
            return;
        }
        let press = intensity > 0.0;
        if press == self.held {
            return;
        }
        self.held = press;
        self.edge(press, at, params, rng);
        // The walk from here on sees the new state; a press fires at once.
        self.running = press && self.per_frame > 0.0;
    }
}

impl RunningAlgorithm for CycleState {
    fn reset(&mut self, _rng: &mut Rng) {
        self.restart();
    }

    fn begin_period(&mut self, params: &[f64]) {
        self.walked = 0.0;
        self.per_frame = self
            .prog
            .rate
            .as_ref()
            .map_or(0.0, |r| r.eval(params) / self.prog.particles.sample_rate);
    }

    fn trigger(
        &mut self,
        id: usize,
        at: u64,
        now: u64,
        intensity: f64,
        params: &[f64],
        rng: &mut Rng,
    ) {
        let hold = Some(id) == self.prog.hold_trigger;
        self.fire(hold, now, (at - now) as usize, intensity, params, rng);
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
        self.walk(now, out_l.len() as f64, params, rng);
        self.scheduler.render_period(now, interp, out_l, out_r);
    }

    fn render_block_period(
        &mut self,
        now: u64,
        params: &[f64],
        interp: &Interpolator,
        rng: &mut Rng,
        left: &mut [f32],
        right: &mut [f32],
        p: usize,
    ) {
        self.walk(now, CONTROL_FRAMES as f64, params, rng);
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
        self.is_stopped() && self.scheduler.is_idle()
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
