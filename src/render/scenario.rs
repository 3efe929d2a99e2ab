//! A scenario: what a render or a live session does to one instance over time —
//! parameter automation, evaluated once per control period, and triggers at their
//! frames — as a time-ordered stream of [`Cue`]s.
//!
//! The offline renderer applies cues to an [`Instance`] just before rendering the
//! period they fall in; `animaudio play` sends the same cues through the engine,
//! stamped with their frames, a little ahead of the device. Both deliver the same
//! commands at the same frames, so what plays is what renders.

use crate::param::{Automation, ParamError};
use crate::{Instance, ParamId, Program, TriggerId, CONTROL_FRAMES};

use super::offline::{RenderError, RenderOptions};

/// One command of a scenario, due at a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cue {
    /// The frame it is due at, counted from the start of the scenario. Parameter
    /// cues fall on control-period boundaries (multiples of [`CONTROL_FRAMES`]).
    pub frame: u64,
    /// What to do.
    pub action: Action,
}

/// What a [`Cue`] does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// Move a parameter towards a value (through its smoothing) from this period on.
    SetParam(ParamId, f64),
    /// Fire a trigger with an intensity (0 releases a hold trigger).
    Trigger(TriggerId, f64),
}

/// Automation and triggers resolved against a [`Program`], and how far they have
/// been delivered. Building one checks everything a render could refuse up front
/// (names, duration), so nothing is written before an error would be found.
#[derive(Debug, Clone)]
pub struct Scenario {
    seconds: f64,
    rate: f64,
    automation: Vec<(ParamId, Automation)>,
    /// Sorted by frame; equal frames keep the order they were given in.
    triggers: Vec<(u64, TriggerId, f64)>,
    next_trigger: usize,
    /// The next control period whose automation has not been delivered.
    next_period: u64,
    /// How many of `next_period`'s parameters have been delivered.
    next_param: usize,
}

impl Scenario {
    /// Resolve `opts` against `program`. Automation ramps span `opts.seconds`; the
    /// scenario itself goes on past them (the automation holds its last value).
    ///
    /// # Errors
    /// [`RenderError`] for an unknown parameter or trigger, a behaviour without
    /// triggers asked to fire one, or a duration that is not positive and finite
    /// (at most 24 h).
    pub fn new(program: &Program, opts: &RenderOptions) -> Result<Self, RenderError> {
        if !(opts.seconds.is_finite() && opts.seconds > 0.0 && opts.seconds <= 86_400.0) {
            return Err(RenderError::Duration(opts.seconds));
        }
        let rate = program.options().sample_rate;
        if (opts.seconds * rate).round() < 1.0 {
            return Err(RenderError::TooShort(opts.seconds, rate));
        }
        let automation = opts
            .automation
            .iter()
            .map(|(n, a)| Ok((program.param_id(n)?, a.clone())))
            .collect::<Result<_, ParamError>>()?;
        let mut triggers = Vec::with_capacity(opts.triggers.len());
        for t in &opts.triggers {
            let id = match &t.name {
                Some(n) => program.trigger_id(n)?,
                None => match program.triggers().first() {
                    Some(first) => program.trigger_id(first)?,
                    None => {
                        return Err(RenderError::Trigger(format!(
                            "behaviour {} has no triggers",
                            program.name()
                        )))
                    }
                },
            };
            triggers.push(((t.seconds * rate).round() as u64, id, t.intensity));
        }
        // Stable: triggers at one frame fire in the order given.
        triggers.sort_by_key(|t| t.0);
        Ok(Self {
            seconds: opts.seconds,
            rate,
            automation,
            triggers,
            next_trigger: 0,
            next_period: 0,
            next_param: 0,
        })
    }

    /// The scenario's length in frames (`seconds × rate`, rounded).
    pub fn frames(&self) -> u64 {
        (self.seconds * self.rate).round() as u64
    }

    /// Each automated parameter's value at `seconds` into the scenario.
    pub fn values_at(&self, seconds: f64) -> impl Iterator<Item = (ParamId, f64)> + '_ {
        self.automation
            .iter()
            .map(move |(id, a)| (*id, a.value_at(seconds, self.seconds)))
    }

    /// Where automated parameters start (apply them unsmoothed, before frame 0).
    pub fn initial_values(&self) -> impl Iterator<Item = (ParamId, f64)> + '_ {
        self.values_at(0.0)
    }

    /// The next cue due before frame `until`, in time order: a period's parameter
    /// cues come before the triggers inside that period. `None` once everything
    /// before `until` has been delivered; a later call with a larger `until` goes on
    /// from there. Never allocates.
    pub fn next_cue(&mut self, until: u64) -> Option<Cue> {
        let trigger = self.triggers.get(self.next_trigger).copied();
        let params_due = !self.automation.is_empty() && self.next_period < until;
        match trigger {
            Some((at, id, intensity)) if at < until && !(params_due && self.next_period <= at) => {
                self.next_trigger += 1;
                Some(Cue {
                    frame: at,
                    action: Action::Trigger(id, intensity),
                })
            }
            _ if params_due => {
                let frame = self.next_period;
                let (id, a) = &self.automation[self.next_param];
                let value = a.value_at(frame as f64 / self.rate, self.seconds);
                self.next_param += 1;
                if self.next_param == self.automation.len() {
                    self.next_param = 0;
                    self.next_period += CONTROL_FRAMES as u64;
                }
                Some(Cue {
                    frame,
                    action: Action::SetParam(*id, value),
                })
            }
            _ => None,
        }
    }

    /// Apply to `inst` every cue due before frame `until` (the end of the period
    /// about to be rendered). Real-time safe.
    ///
    /// # Errors
    /// [`RenderError`] for a refused value or a full trigger queue.
    pub fn apply(&mut self, inst: &mut Instance, until: u64) -> Result<(), RenderError> {
        while let Some(cue) = self.next_cue(until) {
            match cue.action {
                Action::SetParam(id, v) => inst.set_param(id, v)?,
                Action::Trigger(id, i) => inst
                    .trigger_at(id, cue.frame, i)
                    .map_err(|e| RenderError::Trigger(e.to_string()))?,
            }
        }
        Ok(())
    }
}
