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

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::particles::{
    default_max_particles, default_steal_fade_ms, finite, CapSettings, Particles, PoolProgram,
    PoolSettings, PoolState, Rate, RateProgram, Scheduler, Steal,
};
use super::{check_param, FieldPath, Report};
use crate::interp::Interpolator;
use crate::param::ParamSpec;

/// One clip set (`[[cycle.set]]`): what plays for one value of the switch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CycleSet {
    /// The switch value this set plays for (a name from the switch parameter's
    /// `values`); required with a `switch`, not allowed without.
    #[serde(default)]
    pub value: Option<String>,
    /// Pools taken in turn, event by event (left, right, left …). At least one.
    #[serde(default)]
    pub side: Vec<PoolSettings>,
}

/// Settings of a cycle behaviour (`[cycle]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CycleSettings {
    /// Events per second: a number or `{ parameter, curve }`; none for triggered
    /// events only.
    #[serde(default)]
    pub rate: Option<Rate>,
    /// Name of the trigger that fires one event. Default `"step"`.
    #[serde(default = "default_step")]
    pub step: String,
    /// Name of a held trigger gating the rate (a gun's trigger); optional.
    #[serde(default)]
    pub hold: Option<String>,
    /// A switch parameter (one with `values`) choosing the set; optional.
    #[serde(default)]
    pub switch: Option<String>,
    /// Every n-th event is accented (0: none). Default 0.
    #[serde(default)]
    pub accent_every: u32,
    /// dB added to accented events, −60..=24. Default 3.
    #[serde(default = "default_accent")]
    pub accent_gain_db: f64,
    /// Output gain in dB, −120..=24. Default 0.
    #[serde(default)]
    pub gain_db: f64,
    /// Concurrent particles at most, 1..=1024. Default 32.
    #[serde(default = "default_max_particles")]
    pub max_particles: usize,
    /// Which particle a full cap cuts. Default `oldest`.
    #[serde(default = "oldest")]
    pub steal: Steal,
    /// Fade of a stolen particle, ms (0..=1000). Default 5.
    #[serde(default = "default_steal_fade_ms")]
    pub steal_fade_ms: f64,
    /// The clip sets; one per switch value, or a single one without a switch.
    #[serde(default)]
    pub set: Vec<CycleSet>,
    /// Played when the cycle starts (press, or the rate rising above 0).
    #[serde(default)]
    pub start: Option<PoolSettings>,
    /// Played once when it stops (release, or the rate falling to 0): the tail.
    #[serde(default)]
    pub stop: Option<PoolSettings>,
}

fn default_step() -> String {
    "step".to_owned()
}
fn default_accent() -> f64 {
    3.0
}
fn oldest() -> Steal {
    Steal::Oldest
}

impl CycleSettings {
    pub(crate) fn cap(&self) -> CapSettings {
        CapSettings {
            max_particles: self.max_particles,
            steal: self.steal,
            steal_fade_ms: self.steal_fade_ms,
        }
    }

    /// Every pool, with its field path.
    pub(crate) fn pools(&self, at: &FieldPath) -> Vec<(FieldPath, &PoolSettings)> {
        let mut v = Vec::new();
        for (i, s) in self.set.iter().enumerate() {
            for (j, p) in s.side.iter().enumerate() {
                v.push((at.k("set").i(i).k("side").i(j), p));
            }
        }
        v.extend(self.start.as_ref().map(|p| (at.k("start"), p)));
        v.extend(self.stop.as_ref().map(|p| (at.k("stop"), p)));
        v
    }

    pub(crate) fn validate(
        &self,
        params: &BTreeMap<String, ParamSpec>,
        at: &FieldPath,
        r: &mut Report<'_>,
    ) {
        if let Some(rate) = &self.rate {
            rate.validate(params, &at.k("rate"), r);
        }
        if self.step.trim().is_empty() {
            r.error(&at.k("step"), "trigger name is empty");
        }
        if let Some(h) = &self.hold {
            if h.trim().is_empty() || *h == self.step {
                r.error(
                    &at.k("hold"),
                    "needs a name of its own, not the step trigger's",
                );
            }
            if self.rate.is_none() {
                r.error(&at.k("hold"), "a hold trigger gates the rate: give a rate");
            }
        }
        if finite(r, &at.k("accent_gain_db"), self.accent_gain_db)
            && !(-60.0..=24.0).contains(&self.accent_gain_db)
        {
            r.error(&at.k("accent_gain_db"), "must be within −60..=24 dB");
        }
        if finite(r, &at.k("gain_db"), self.gain_db) && !(-120.0..=24.0).contains(&self.gain_db) {
            r.error(&at.k("gain_db"), "must be within −120..=24 dB");
        }
        self.cap().validate(at, r);
        if self.set.is_empty() {
            r.error(&at.k("set"), "a cycle needs at least one [[cycle.set]]");
        }
        let values: Option<&Vec<String>> = match &self.switch {
            Some(sw) if check_param(params, sw, &at.k("switch"), r) => {
                let v = &params[sw].values;
                if v.is_empty() {
                    r.error(
                        &at.k("switch"),
                        format!("parameter {sw:?} is not a switch: give it `values = [...]`"),
                    );
                    None
                } else {
                    Some(v)
                }
            }
            _ => None,
        };
        for (i, s) in self.set.iter().enumerate() {
            let sa = at.k("set").i(i);
            if s.side.is_empty() {
                r.error(
                    &sa.k("side"),
                    "a set needs at least one [[cycle.set.side]] pool",
                );
            }
            match (&self.switch, &s.value, values) {
                (Some(_), None, _) => r.error(&sa, "with a switch every set needs a value"),
                (None, Some(_), _) => r.error(&sa.k("value"), "value given but there is no switch"),
                (Some(sw), Some(v), Some(values)) if !values.contains(v) => r.error(
                    &sa.k("value"),
                    format!(
                        "switch {sw:?} has no value {v:?} (values: {})",
                        values.join(", ")
                    ),
                ),
                _ => {}
            }
            if let Some(v) = &s.value {
                if self.set[..i].iter().any(|o| o.value.as_ref() == Some(v)) {
                    r.error(&sa.k("value"), format!("two sets for value {v:?}"));
                }
            }
        }
        if let (Some(sw), Some(values)) = (&self.switch, values) {
            for v in values {
                if !self.set.iter().any(|s| s.value.as_ref() == Some(v)) {
                    r.error(
                        &at.k("switch"),
                        format!("switch {sw:?} value {v:?} has no [[cycle.set]]"),
                    );
                }
            }
        }
        if self.switch.is_none() && self.set.len() > 1 {
            r.error(
                &at.k("set"),
                "several sets need a switch to choose between them",
            );
        }
        for (pa, p) in self.pools(at) {
            p.validate(params, &pa, r);
        }
    }
}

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
    pub(crate) fn describe(&self, params: &[(String, ParamSpec)], s: &mut String) {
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

/// A playing cycle.
#[derive(Debug, Clone)]
pub(crate) struct CycleState {
    prog: Arc<CycleProgram>,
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

    pub(crate) fn reset(&mut self) {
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

    /// Start a period at absolute frame `now`: take the rate for it. Call before
    /// any trigger of the period.
    pub(crate) fn begin_period(&mut self, params: &[f64]) {
        self.walked = 0.0;
        self.per_frame = self
            .prog
            .rate
            .as_ref()
            .map_or(0.0, |r| r.eval(params) / self.prog.particles.sample_rate);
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
        loop {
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
    pub(crate) fn trigger(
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

    pub(crate) fn render_period(
        &mut self,
        now: u64,
        params: &[f64],
        interp: &Interpolator,
        rng: &mut impl rand::Rng,
        out_l: &mut [f32],
        out_r: &mut [f32],
    ) {
        self.walk(now, out_l.len() as f64, params, rng);
        self.scheduler.render_period(now, interp, out_l, out_r);
    }
}
