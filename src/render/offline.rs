//! Offline rendering: run an instance for a duration under parameter automation.

use crate::param::{Automation, ParamError};
use crate::program::{ParamId, Program};

use crate::clip::CONTROL_FRAMES;

/// What to render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Length in seconds (> 0, finite).
    pub seconds: f64,
    /// Seed of the instance's random stream.
    pub seed: u64,
    /// Parameter automation by name.
    pub automation: Vec<(String, Automation)>,
    /// Triggers fired during the render.
    pub triggers: Vec<Trigger>,
}

/// A trigger fired at a time during an offline render (`--trigger [NAME@]S[:I]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Trigger {
    /// The trigger's name; `None` for the behaviour's first trigger.
    pub name: Option<String>,
    /// When, in seconds from the start (≥ 0).
    pub seconds: f64,
    /// Intensity 0..=1 (default 1; 0 releases a hold trigger).
    pub intensity: f64,
}

impl Trigger {
    /// Parse `[NAME@]SECONDS[:INTENSITY]`.
    ///
    /// # Errors
    /// A message naming the argument when it does not parse, a number is not finite
    /// or the time is negative.
    pub fn parse(text: &str) -> Result<Self, String> {
        let (name, rest) = match text.split_once('@') {
            Some((n, r)) if !n.trim().is_empty() => (Some(n.trim().to_owned()), r),
            Some(_) => return Err(format!("{text:?}: empty trigger name before '@'")),
            None => (None, text),
        };
        let (t, i) = match rest.split_once(':') {
            Some((t, i)) => (t, Some(i)),
            None => (rest, None),
        };
        let num = |s: &str, what: &str| {
            match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!(
                "{text:?}: {what} {s:?} is not a finite number (expected [NAME@]SECONDS[:INTENSITY])"
            )),
        }
        };
        let seconds = num(t, "time")?;
        if seconds < 0.0 {
            return Err(format!("{text:?}: the time must be ≥ 0"));
        }
        let intensity = match i {
            Some(i) => num(i, "intensity")?,
            None => 1.0,
        };
        if !(0.0..=1.0).contains(&intensity) {
            return Err(format!("{text:?}: the intensity must be within 0..=1"));
        }
        Ok(Self {
            name,
            seconds,
            intensity,
        })
    }
}

/// Why an offline render could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// An automated parameter does not exist or a value was refused.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A trigger names no trigger of the behaviour, or it has none.
    #[error("--trigger: {0}")]
    Trigger(String),
    /// The duration is not a positive finite number of seconds (or over 24 h).
    #[error("--seconds {0}: must be a positive number of seconds, at most 86400")]
    Duration(f64),
}

/// Render `opts.seconds` of `program` to interleaved stereo f32.
///
/// Automation is evaluated at every control period (every [`CONTROL_FRAMES`]
/// frames) and followed through each parameter's smoothing; at time 0 parameters
/// start at their automated value. `progress` is called now and then with
/// `(frames done, frames total)`.
///
/// # Errors
/// [`RenderError`] for an unknown parameter, a non-finite value or a bad duration.
pub fn render_offline(
    program: &Program,
    opts: &RenderOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Vec<f32>, RenderError> {
    if !(opts.seconds.is_finite() && opts.seconds > 0.0 && opts.seconds <= 86_400.0) {
        return Err(RenderError::Duration(opts.seconds));
    }
    let rate = program.options().sample_rate;
    let total = (opts.seconds * rate).round() as u64;
    let automation: Vec<(ParamId, &Automation)> = opts
        .automation
        .iter()
        .map(|(n, a)| Ok((program.param_id(n)?, a)))
        .collect::<Result<_, ParamError>>()?;
    let mut triggers: Vec<(u64, crate::TriggerId, f64)> = Vec::with_capacity(opts.triggers.len());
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
    triggers.sort_by_key(|t| t.0);
    let mut next_trigger = 0;
    let mut inst = program.instance(opts.seed);
    for (id, a) in &automation {
        inst.jump_param(*id, a.value_at(0.0, opts.seconds))?;
    }
    let mut out = vec![0.0f32; total as usize * 2];
    let mut done = 0u64;
    for chunk in out.chunks_mut(2 * CONTROL_FRAMES) {
        let t = done as f64 / rate;
        for (id, a) in &automation {
            inst.set_param(*id, a.value_at(t, opts.seconds))?;
        }
        let end = done + (chunk.len() / 2) as u64;
        while next_trigger < triggers.len() && triggers[next_trigger].0 < end {
            let (at, id, intensity) = triggers[next_trigger];
            inst.trigger_at(id, at, intensity)
                .map_err(|e| RenderError::Trigger(e.to_string()))?;
            next_trigger += 1;
        }
        inst.process(chunk);
        done += (chunk.len() / 2) as u64;
        if done.is_multiple_of(CONTROL_FRAMES as u64 * 256) || done == total {
            progress(done, total);
        }
    }
    Ok(out)
}
