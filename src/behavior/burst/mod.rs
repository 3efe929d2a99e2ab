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
use crate::diagnostic::{FieldPath, Report};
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
