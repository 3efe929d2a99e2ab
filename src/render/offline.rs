//! Offline rendering: run an instance for a duration under parameter automation.

use crate::param::{Automation, ParamError};
use crate::program::{ParamId, Program};

use super::CONTROL_FRAMES;

/// What to render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Length in seconds (> 0, finite).
    pub seconds: f64,
    /// Seed of the instance's random stream.
    pub seed: u64,
    /// Parameter automation by name.
    pub automation: Vec<(String, Automation)>,
}

/// Why an offline render could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// An automated parameter does not exist or a value was refused.
    #[error(transparent)]
    Param(#[from] ParamError),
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
    let rate = program.config().sample_rate;
    let total = (opts.seconds * rate).round() as u64;
    let automation: Vec<(ParamId, &Automation)> = opts
        .automation
        .iter()
        .map(|(n, a)| Ok((program.param_id(n)?, a)))
        .collect::<Result<_, ParamError>>()?;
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
        inst.process(chunk);
        done += (chunk.len() / 2) as u64;
        if done.is_multiple_of(CONTROL_FRAMES as u64 * 256) || done == total {
            progress(done, total);
        }
    }
    Ok(out)
}
