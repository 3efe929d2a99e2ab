//! Offline rendering: run an instance for a duration under a [`Scenario`], block
//! by block through the output [`Limiter`] into a [`Sink`].

use crate::dsp::limiter::{Limiter, LimiterSettings, LimiterSettingsError};
use crate::param::{Automation, ParamError};
use crate::{Program, CONTROL_FRAMES};

use super::scenario::Scenario;
use super::sink::{Sink, SinkError};

/// Control periods rendered between two writes to the sink: 64 periods are 4096
/// stereo frames, 32 KiB of f32 — small enough to stay in cache, large enough that
/// a file sink's per-call cost does not show.
const BLOCK_PERIODS: usize = 64;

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
    /// The duration is shorter than one frame at the output rate.
    #[error("--seconds {0}: shorter than one frame at {1} Hz")]
    TooShort(f64, f64),
    /// The sink refused the audio (a file could not be written, …).
    #[error(transparent)]
    Sink(#[from] SinkError),
    /// A limiter setting is out of range.
    #[error("limiter: {0}")]
    Limiter(#[from] LimiterSettingsError),
}

/// What an offline render measured on its way out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub struct RenderSummary {
    /// Samples written whose magnitude was over 1.0 (full scale): what a 16-bit
    /// file clips. With the limiter on (ceiling ≤ 0 dBTP) it is 0.
    pub clipped_samples: u64,
}

/// Render `opts.seconds` of `program` into `sink`, as interleaved stereo f32
/// written block by block (memory use does not grow with the length), then
/// [`finish`](Sink::finish) the sink. The output limiter runs last, with its
/// default settings (−1 dBTP); [`render_with`] chooses them.
///
/// Automation is evaluated at every control period (every [`CONTROL_FRAMES`]
/// frames) and followed through each parameter's smoothing; at time 0 parameters
/// start at their automated value. `progress` is called now and then with
/// `(frames done, frames total)`.
///
/// Everything the options could be refused for is checked before the first write,
/// so a bad argument never reaches the sink.
///
/// # Errors
/// [`RenderError`] for an unknown parameter, a non-finite value, a bad duration,
/// or a sink that refuses (the sink is then not finished).
pub fn render(
    program: &Program,
    opts: &RenderOptions,
    sink: &mut dyn Sink,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(), RenderError> {
    render_with(program, opts, &LimiterSettings::default(), sink, progress).map(drop)
}

/// [`render`] with the output limiter's settings given (`enabled: false` turns
/// it off), returning what the render measured: with the limiter off, how many
/// samples clipped.
///
/// The limiter's lookahead delay is compensated: the instance renders
/// [`Limiter::latency_frames`] frames past the end and the first that many are
/// dropped, so the output lines up with the instance's (under the threshold it is
/// the instance's output bit for bit), and the last frames are limited knowing what
/// follows them, as in the [`Renderer`](crate::Renderer).
///
/// # Errors
/// As [`render`], and [`RenderError::Limiter`] for a setting out of range.
pub fn render_with(
    program: &Program,
    opts: &RenderOptions,
    limiter: &LimiterSettings,
    sink: &mut dyn Sink,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RenderSummary, RenderError> {
    limiter.validate()?;
    let mut scenario = Scenario::new(program, opts)?;
    let total = scenario.frames();
    let mut inst = program.instance(opts.seed);
    for (id, v) in scenario.initial_values() {
        inst.jump_param(id, v)?;
    }
    limited(
        program.options().sample_rate,
        limiter,
        total,
        sink,
        progress,
        |end, chunk| {
            scenario.apply(&mut inst, end)?;
            inst.process(chunk);
            Ok(())
        },
    )
}

/// The tail every offline render ends in (programs and scenes): `period(end,
/// chunk)` renders the next control period (at most [`CONTROL_FRAMES`] frames,
/// ending at frame `end`) into `chunk`, block after block, for `total` frames plus
/// the output limiter's lookahead; the limiter runs over each block, its delay is
/// removed by dropping the first [`Limiter::latency_frames`] frames, and the rest go
/// to `sink`, which is then finished. Memory use does not grow with the length.
pub(crate) fn limited<E: From<SinkError>>(
    rate: f64,
    limiter: &LimiterSettings,
    total: u64,
    sink: &mut dyn Sink,
    progress: &mut dyn FnMut(u64, u64),
    mut period: impl FnMut(u64, &mut [f32]) -> Result<(), E>,
) -> Result<RenderSummary, E> {
    let mut lim = Limiter::new(rate, 2, limiter);
    let latency = lim.latency_frames() as u64;
    let mut skip = latency;
    let mut block = vec![0.0f32; 2 * CONTROL_FRAMES * BLOCK_PERIODS];
    let mut done = 0u64;
    while done < total + latency {
        let frames = (total + latency - done).min((CONTROL_FRAMES * BLOCK_PERIODS) as u64) as usize;
        let out = &mut block[..2 * frames];
        for chunk in out.chunks_mut(2 * CONTROL_FRAMES) {
            let end = done + (chunk.len() / 2) as u64;
            period(end, chunk)?;
            done = end;
            if done.is_multiple_of(CONTROL_FRAMES as u64 * 256) && done < total {
                progress(done, total);
            }
        }
        lim.process(out);
        let dropped = skip.min(frames as u64) as usize;
        skip -= dropped as u64;
        if dropped < frames {
            sink.write(&out[2 * dropped..])?;
        }
    }
    progress(total, total);
    sink.finish()?;
    Ok(RenderSummary {
        clipped_samples: lim.clipped_samples(),
    })
}

/// Render `opts.seconds` of `program` to interleaved stereo f32 in memory: the
/// convenience form of [`render`] with a `Vec` as the sink.
///
/// # Errors
/// As [`render`].
pub fn render_offline(
    program: &Program,
    opts: &RenderOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Vec<f32>, RenderError> {
    let frames = if opts.seconds.is_finite() && (0.0..=86_400.0).contains(&opts.seconds) {
        (opts.seconds * program.options().sample_rate).round() as usize
    } else {
        0
    };
    let mut out = Vec::with_capacity(2 * frames);
    render(program, opts, &mut out, progress)?;
    Ok(out)
}
