//! The burst algorithm: non-repetitive one-shots (explosions, glass, debris).
//!
//! A trigger with an intensity in `0..=1` spawns `count(intensity)` particles from
//! the `pool`, their start times drawn from a time envelope lasting
//! `duration_ms(intensity)` — a linear rise over `attack_ms`, then an exponentially
//! decaying density (or uniform) — each louder or softer by `loudness_db(intensity)`.
//! Optional `body` and `tail` pools add one particle each per trigger (the boom
//! under the debris, the ring after it). When every particle has played the instance
//! reports [`finished`](crate::Instance::is_finished) and costs nothing more.

mod program;
mod settings;
mod state;

use std::collections::BTreeMap;
use std::sync::Arc;

use crate::behavior::algorithm::{
    AlgorithmSettings, CompiledAlgorithm, Described, Rng, RunningAlgorithm,
};
use crate::behavior::compile::Compiler;
use crate::behavior::particles::Scheduler;
use crate::diagnostic::{FieldPath, Report};
use crate::interp::Interpolator;
use crate::param::ParamSpec;

pub(crate) use program::{compile, BurstProgram};
pub use settings::{BurstSettings, Envelope};
pub(crate) use state::BurstState;

impl AlgorithmSettings for BurstSettings {
    fn validate(&self, params: &BTreeMap<String, ParamSpec>, at: &FieldPath, r: &mut Report<'_>) {
        self.check(params, at, r);
    }

    fn compile(&self, cx: &mut Compiler<'_>) -> Option<Arc<dyn CompiledAlgorithm>> {
        Some(Arc::new(compile(self, cx)?))
    }
}

impl CompiledAlgorithm for BurstProgram {
    fn start(self: Arc<Self>, _rng: &mut Rng) -> Box<dyn RunningAlgorithm> {
        Box::new(BurstState::new(self))
    }

    fn describe(&self, cx: &Described<'_>, out: &mut String) {
        self.describe_to(cx.params, out);
    }

    fn never_finishes(&self) -> bool {
        false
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
