//! The flow algorithm: soundscapes and ambience (rain, forest, city, crowd murmur).
//!
//! Particles arrive as a Poisson process whose `rate` (per second) may follow a
//! parameter; an arrival may bring a cluster of further particles close behind it
//! (`cluster_probability`, `cluster_size`, `cluster_spread_ms`). The pool's
//! `[[flow.pool.scale]]` entries let parameters move the particles' gain, pitch,
//! stereo spread and cutoff. An optional `[flow.bed]` runs beneath: it is a whole
//! crossfader (the same settings, compiled and rendered by the same code), e.g. a
//! light and a heavy rain loop crossfaded by intensity. The bed never repeats: it is
//! played in random stretches from random points of its loops, handed over
//! through equal-power crossfades (`bed.rs`). The particle cap bounds the cost
//! whatever the rate.

mod bed;
mod program;
mod settings;
mod state;

use std::collections::BTreeMap;
use std::sync::Arc;

use crate::behavior::algorithm::{
    AlgorithmSettings, CompiledAlgorithm, Described, Rng, RunningAlgorithm,
};
use crate::behavior::compile::Compiler;
use crate::behavior::crossfader;
use crate::diagnostic::{FieldPath, Report};
use crate::param::ParamSpec;

pub(crate) use program::{compile, FlowProgram};
pub use settings::FlowSettings;
pub(crate) use state::FlowState;

impl AlgorithmSettings for FlowSettings {
    fn validate(&self, params: &BTreeMap<String, ParamSpec>, at: &FieldPath, r: &mut Report<'_>) {
        self.check(params, at, r);
    }

    fn compile(&self, cx: &mut Compiler<'_>) -> Option<Arc<dyn CompiledAlgorithm>> {
        Some(Arc::new(compile(self, cx)?))
    }
}

impl CompiledAlgorithm for FlowProgram {
    fn start(self: Arc<Self>, rng: &mut Rng) -> Box<dyn RunningAlgorithm> {
        Box::new(FlowState::new(self, rng))
    }

    fn describe(&self, cx: &Described<'_>, out: &mut String) {
        self.describe_to(cx.params, out);
        if let Some(bed) = &self.bed {
            crossfader::describe(bed, cx, out);
        }
    }

    fn never_finishes(&self) -> bool {
        true
    }
}
