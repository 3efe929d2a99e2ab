//! The compiled cycle.

use std::fmt::Write as _;
use std::sync::Arc;

use super::settings::CycleSettings;
use crate::behavior::compile::{param_index, Compiler};
use crate::behavior::particles::{Particles, PoolProgram, RateProgram};
use crate::diagnostic::FieldPath;
use crate::param::ParamSpec;

/// A compiled set.
#[derive(Debug, Clone)]
pub(crate) struct SetProgram {
    pub(crate) value: String,
    pub(crate) sides: Vec<PoolProgram>,
}

/// A compiled cycle.
#[derive(Debug, Clone)]
pub(crate) struct CycleProgram {
    pub(crate) particles: Arc<Particles>,
    pub(crate) rate: Option<RateProgram>,
    pub(crate) step: String,
    pub(crate) hold: Option<String>,
    /// The hold trigger's index among the program's triggers.
    pub(crate) hold_trigger: Option<usize>,
    pub(crate) switch: Option<usize>,
    /// Switch value index → set index.
    pub(crate) set_of_value: Vec<usize>,
    pub(crate) sets: Vec<SetProgram>,
    pub(crate) start: Option<PoolProgram>,
    pub(crate) stop: Option<PoolProgram>,
    pub(crate) accent_every: u32,
    pub(crate) accent_db: f64,
    pub(crate) gain_db: f64,
}

impl CycleProgram {
    pub(crate) fn describe_to(&self, params: &[(String, ParamSpec)], s: &mut String) {
        let rate = self
            .rate
            .as_ref()
            .map_or("none (triggered only)".to_owned(), |r| r.describe(params));
        let _ = writeln!(s, "algorithm: cycle, rate {rate}");
        let _ = writeln!(
            s,
            "  triggers: step {:?}{}",
            self.step,
            self.hold
                .as_ref()
                .map_or(String::new(), |h| format!(", hold {h:?} (gates the rate)"))
        );
        if let Some(sw) = self.switch {
            let _ = writeln!(s, "  switch: {} chooses the set", params[sw].0);
        }
        if self.accent_every > 0 {
            let _ = writeln!(
                s,
                "  accent: every {} events {:+} dB",
                self.accent_every, self.accent_db
            );
        }
        let _ = writeln!(s, "  {}", self.particles.describe());
        for set in &self.sets {
            let _ = writeln!(
                s,
                "  set {}: {} side(s)",
                if set.value.is_empty() {
                    "-"
                } else {
                    &set.value
                },
                set.sides.len()
            );
            for (i, p) in set.sides.iter().enumerate() {
                let _ = writeln!(s, "    side {i}: {}", p.describe(params));
            }
        }
        if let Some(p) = &self.start {
            let _ = writeln!(s, "  start: {}", p.describe(params));
        }
        if let Some(p) = &self.stop {
            let _ = writeln!(s, "  stop: {}", p.describe(params));
        }
    }
}

/// Load every set's and the start/stop pools' clips and build the program; `None`
/// once a problem is reported.
pub(crate) fn compile(s: &CycleSettings, cx: &mut Compiler<'_>) -> Option<CycleProgram> {
    let at = FieldPath::key("cycle");
    for (pa, pool) in s.pools(&at) {
        cx.loader.load_pool(pool, &pa, &mut cx.report);
    }
    if !cx.ok() {
        return None;
    }
    let params = cx.params;
    let index = param_index(params);
    let loader = &cx.loader;
    let switch = s.switch.as_ref().map(|n| index(n));
    let values: Vec<String> = switch.map_or(Vec::new(), |i| params[i].1.values.clone());
    let sets: Vec<SetProgram> = s
        .set
        .iter()
        .map(|set| SetProgram {
            value: set.value.clone().unwrap_or_default(),
            sides: set
                .side
                .iter()
                .map(|p| loader.build_pool(p, &index))
                .collect(),
        })
        .collect();
    let set_of_value = if values.is_empty() {
        vec![0]
    } else {
        values
            .iter()
            .map(|v| sets.iter().position(|s| &s.value == v).expect("validated"))
            .collect()
    };
    cx.triggers.push(s.step.clone());
    cx.triggers.extend(s.hold.clone());
    let hold_trigger = s
        .hold
        .as_ref()
        .and_then(|h| cx.triggers.iter().position(|t| t == h));
    let loader = &cx.loader;
    Some(CycleProgram {
        rate: s.rate.as_ref().map(|r| r.build(&index)),
        step: s.step.clone(),
        hold: s.hold.clone(),
        hold_trigger,
        switch,
        set_of_value,
        sets,
        start: s.start.as_ref().map(|p| loader.build_pool(p, &index)),
        stop: s.stop.as_ref().map(|p| loader.build_pool(p, &index)),
        accent_every: s.accent_every,
        accent_db: s.accent_gain_db,
        gain_db: s.gain_db,
        particles: Arc::new(Particles::new(
            loader.one_shots.clone(),
            &s.cap(),
            cx.sample_rate,
            1024,
        )),
    })
}
