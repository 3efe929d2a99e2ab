//! The compiled burst.

use std::fmt::Write as _;
use std::sync::Arc;

use super::settings::{BurstSettings, Envelope};
use crate::behavior::compile::{param_index, Compiler};
use crate::behavior::particles::{curve_range, Particles, PoolProgram, PoolSettings};
use crate::diagnostic::FieldPath;
use crate::param::{Curve, ParamSpec};

/// A compiled burst.
#[derive(Debug, Clone)]
pub(crate) struct BurstProgram {
    pub(crate) particles: Arc<Particles>,
    pub(crate) trigger: String,
    pub(crate) pool: PoolProgram,
    pub(crate) body: Option<PoolProgram>,
    pub(crate) tail: Option<PoolProgram>,
    pub(crate) count: Curve,
    pub(crate) duration_ms: Curve,
    pub(crate) loudness_db: Option<Curve>,
    /// Frames.
    pub(crate) attack: f64,
    pub(crate) envelope: Envelope,
    pub(crate) gain_db: f64,
}

impl BurstProgram {
    pub(crate) fn describe_to(&self, params: &[(String, ParamSpec)], s: &mut String) {
        let _ = writeln!(
            s,
            "algorithm: burst on trigger {:?}: {}..{} particles over {}..{} ms ({:?}, attack {} ms)",
            self.trigger,
            self.count.eval(0.0).round(),
            self.count.eval(1.0).round(),
            self.duration_ms.eval(0.0),
            self.duration_ms.eval(1.0),
            self.envelope,
            self.attack / self.particles.sample_rate * 1e3
        );
        if let Some(c) = &self.loudness_db {
            let _ = writeln!(
                s,
                "  loudness {:+.1}..{:+.1} dB with intensity",
                c.eval(0.0),
                c.eval(1.0)
            );
        }
        let _ = writeln!(s, "  {}", self.particles.describe());
        let _ = writeln!(s, "  pool: {}", self.pool.describe(params));
        if let Some(b) = &self.body {
            let _ = writeln!(s, "  body: {}", b.describe(params));
        }
        if let Some(t) = &self.tail {
            let _ = writeln!(s, "  tail: {}", t.describe(params));
        }
    }
}

/// Load the pools' clips and build the program; `None` once a problem is reported.
pub(crate) fn compile(s: &BurstSettings, cx: &mut Compiler<'_>) -> Option<BurstProgram> {
    let at = FieldPath::key("burst");
    for (field, pool) in s.pools() {
        cx.loader.load_pool(pool, &at.k(field), &mut cx.report);
    }
    if !cx.ok() {
        return None;
    }
    let index = param_index(cx.params);
    let loader = &cx.loader;
    let build = |p: &PoolSettings| loader.build_pool(p, &index);
    let max_count = s
        .count
        .eval(0.0)
        .max(s.count.eval(1.0))
        .max(curve_range(&s.count).1);
    let rate = cx.sample_rate;
    let prog = BurstProgram {
        pool: build(&s.pool),
        body: s.body.as_ref().map(build),
        tail: s.tail.as_ref().map(build),
        trigger: s.trigger.clone(),
        count: s.count.clone(),
        duration_ms: s.duration_ms.clone(),
        loudness_db: s.loudness_db.clone(),
        attack: s.attack_ms * 1e-3 * rate,
        envelope: s.envelope,
        gain_db: s.gain_db,
        particles: Arc::new(Particles::new(
            loader.one_shots.clone(),
            &s.cap(),
            rate,
            (8.0 * max_count) as usize + 64,
        )),
    };
    cx.triggers.push(s.trigger.clone());
    Some(prog)
}
