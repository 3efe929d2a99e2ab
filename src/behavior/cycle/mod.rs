//! The cycle algorithm: non-repetitive cyclical sounds (footsteps, gunfire, ratchets).
//!
//! Events come at `rate` per second (a number or a parameter through a curve) and on
//! every `step` trigger. With a `hold` trigger, rate-driven events run only while it
//! is held (intensity > 0 presses, 0 releases): a press plays the `start` pool and
//! fires at once, a release plays the `stop` pool (the tail) once. Without one, the
//! cycle runs whenever the rate is above zero, and `start`/`stop` mark the
//! transitions. Each event plays one particle from the current set — chosen by the
//! `switch` parameter (`surface = gravel`) at the moment of the event — taking the
//! set's `side`s in turn (left foot, right foot); every `accent_every`-th event is
//! `accent_gain_db` louder. Event times are sample-accurate; jitter comes from the
//! pools' `start_jitter_ms`.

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

pub(crate) use program::{compile, CycleProgram};
pub use settings::{CycleSet, CycleSettings};
pub(crate) use state::CycleState;

impl AlgorithmSettings for CycleSettings {
    fn validate(&self, params: &BTreeMap<String, ParamSpec>, at: &FieldPath, r: &mut Report<'_>) {
        self.check(params, at, r);
    }

    fn compile(&self, cx: &mut Compiler<'_>) -> Option<Arc<dyn CompiledAlgorithm>> {
        Some(Arc::new(compile(self, cx)?))
    }
}

impl CompiledAlgorithm for CycleProgram {
    fn start(self: Arc<Self>, _rng: &mut Rng) -> Box<dyn RunningAlgorithm> {
        Box::new(CycleState::new(self))
    }

    fn describe(&self, cx: &Described<'_>, out: &mut String) {
        self.describe_to(cx.params, out);
    }

    fn hold_trigger(&self) -> Option<usize> {
        self.hold_trigger
    }

    fn never_finishes(&self) -> bool {
        false
    }
}
