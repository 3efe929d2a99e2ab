//! The compiled flow.

use std::fmt::Write as _;
use std::sync::Arc;

use super::settings::FlowSettings;
use crate::behavior::compile::{param_index, Compiler};
use crate::behavior::crossfader::{self, CrossfaderProgram};
use crate::behavior::particles::{curve_range, Particles, PoolProgram, Rate, RateProgram};
use crate::diagnostic::FieldPath;
use crate::param::ParamSpec;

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
    pub(crate) fn describe_to(&self, params: &[(String, ParamSpec)], s: &mut String) {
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

/// Load the pool's clips and the bed's layers and build the program; `None` once
/// a problem is reported.
pub(crate) fn compile(s: &FlowSettings, cx: &mut Compiler<'_>) -> Option<FlowProgram> {
    let at = FieldPath::key("flow");
    cx.loader.load_pool(&s.pool, &at.k("pool"), &mut cx.report);
    let index = param_index(cx.params);
    let bed = s
        .bed
        .as_ref()
        .and_then(|b| crossfader::compile(b, &at.k("bed"), &mut cx.loader, &index, &mut cx.report));
    if !cx.ok() {
        return None;
    }
    let max_rate = match &s.rate {
        Rate::Fixed(v) => *v,
        Rate::Driven { curve, .. } => curve_range(curve).1,
    };
    let rate = cx.sample_rate;
    Some(FlowProgram {
        pool: cx.loader.build_pool(&s.pool, &index),
        rate: s.rate.build(&index),
        cluster_probability: s.cluster_probability,
        cluster_size: s.cluster_size,
        cluster_spread: s.cluster_spread_ms * 1e-3 * rate,
        gain_db: s.gain_db,
        bed: bed.map(Arc::new),
        // Room for a second of arrivals (with clusters) waiting on jitter.
        particles: Arc::new(Particles::new(
            cx.loader.one_shots.clone(),
            &s.cap(),
            rate,
            (max_rate * f64::from(1 + s.cluster_size[1])) as usize + 256,
        )),
    })
}
