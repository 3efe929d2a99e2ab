//! Offline rendering of a scene: a [`RunningScene`](super::RunningScene) for a
//! duration, with path overrides and parameter automation, block by block into a
//! [`Sink`].

use crate::dsp::limiter::LimiterSettings;
use crate::param::Automation;
use crate::program::ParamId;
use crate::{RenderSummary, Sink};

use super::compile::{CompiledScene, EmitterId};
use super::running::SceneCommand;
use super::space::Vec3;
use super::SceneError;

/// An emitter's path given on the command line:
/// `NAME.position=T:X,Y,Z;T:X,Y,Z;...` (seconds, metres).
#[derive(Debug, Clone, PartialEq)]
pub struct EmitterPath {
    /// The emitter.
    pub emitter: String,
    /// `(seconds, position)` keys.
    pub keys: Vec<(f64, Vec3)>,
}

impl EmitterPath {
    /// Parse `NAME.position=T:X,Y,Z;...`.
    ///
    /// # Errors
    /// A message quoting the argument when it does not parse.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad =
            |why: &str| format!("{text:?}: {why} (expected NAME.position=T:X,Y,Z;T:X,Y,Z;...)");
        let (lhs, spec) = text.split_once('=').ok_or_else(|| bad("no '='"))?;
        let (name, field) = lhs.split_once('.').ok_or_else(|| bad("no '.position'"))?;
        if field.trim() != "position" {
            return Err(bad(&format!("unknown emitter field {:?}", field.trim())));
        }
        let mut keys = Vec::new();
        for key in spec.split(';').filter(|k| !k.trim().is_empty()) {
            let (t, xyz) = key
                .split_once(':')
                .ok_or_else(|| bad("a key without 'T:'"))?;
            let num = |s: &str| s.trim().parse::<f64>().ok().filter(|v| v.is_finite());
            let t = num(t).ok_or_else(|| bad("a time that is not a finite number"))?;
            let c: Vec<f64> = xyz.split(',').filter_map(num).collect();
            if c.len() != 3 || xyz.split(',').count() != 3 {
                return Err(bad("a position that is not three finite numbers"));
            }
            keys.push((t, Vec3::new(c[0], c[1], c[2])));
        }
        if keys.is_empty() {
            return Err(bad("no keys"));
        }
        if keys[0].0 < 0.0 || keys.windows(2).any(|w| w[1].0 <= w[0].0) {
            return Err(bad("times must start at ≥ 0 and increase"));
        }
        Ok(Self {
            emitter: name.trim().to_owned(),
            keys,
        })
    }
}

/// What to render.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRenderOptions {
    /// Length in seconds (> 0, at most a day).
    pub seconds: f64,
    /// Paths replacing emitters' motion.
    pub paths: Vec<EmitterPath>,
    /// Parameter automation, `EMITTER.PARAM=SPEC` as [`CompiledScene::parse_param`] reads it.
    pub automation: Vec<(EmitterId, ParamId, Automation)>,
    /// The output limiter's settings (`None`: the scene's `[master.limiter]`).
    pub limiter: Option<LimiterSettings>,
}

impl SceneRenderOptions {
    /// `seconds` of the scene as its file says.
    pub fn seconds(seconds: f64) -> Self {
        Self {
            seconds,
            paths: Vec::new(),
            automation: Vec::new(),
            limiter: None,
        }
    }
}

impl CompiledScene {
    /// Parse `EMITTER.PARAM=SPEC` automation (`SPEC` as for behaviours: `V`,
    /// `A..B`, `T:V,T:V,...`, switch value names).
    ///
    /// # Errors
    /// [`SceneError::Option`] for an unknown emitter or parameter, or bad syntax.
    pub fn parse_param(&self, text: &str) -> Result<(EmitterId, ParamId, Automation), SceneError> {
        let (name, rest) = text.split_once('.').ok_or_else(|| {
            SceneError::Option(format!("{text:?}: a scene's --param is EMITTER.PARAM=SPEC"))
        })?;
        let id = self
            .emitter_id(name.trim())
            .ok_or_else(|| self.unknown(name))?;
        let program = self.program(id);
        let (param, a) = program
            .parse_automation(rest)
            .map_err(|e| SceneError::Option(format!("{text:?}: emitter {name}: {e}")))?;
        let p = program
            .param_id(&param)
            .map_err(|e| SceneError::Option(format!("{text:?}: {e}")))?;
        Ok((id, p, a))
    }

    fn unknown(&self, name: &str) -> SceneError {
        SceneError::Option(format!(
            "no emitter {name:?} in scene {} (it has: {})",
            self.name,
            self.emitter_names().collect::<Vec<_>>().join(", ")
        ))
    }
}

/// Render the scene for `opts.seconds` into `sink`, block by block; `progress`
/// gets `(frames done, frames total)`. Options are checked before the first write.
/// The master bus ends in the output limiter; its lookahead is compensated
/// (rendered past the end and dropped at the start), so the output is not shifted.
///
/// # Errors
/// [`SceneError::Option`] for a bad duration, path, emitter name or limiter
/// setting; [`SceneError::Sink`] when the sink refuses (it is then not finished).
pub fn render(
    scene: &CompiledScene,
    opts: &SceneRenderOptions,
    sink: &mut dyn Sink,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RenderSummary, SceneError> {
    let limiter = opts.limiter.unwrap_or(scene.limiter);
    limiter
        .validate()
        .map_err(|e| SceneError::Option(format!("limiter: {e}")))?;
    if !(opts.seconds.is_finite() && opts.seconds > 0.0 && opts.seconds <= super::MAX_TIME_S) {
        return Err(SceneError::Option(format!(
            "length {} s must be > 0 and at most {} s",
            opts.seconds,
            super::MAX_TIME_S
        )));
    }
    let mut scene = scene.clone();
    for p in &opts.paths {
        let id = scene
            .emitter_id(&p.emitter)
            .ok_or_else(|| scene.unknown(&p.emitter))?;
        scene.set_path(id, p.keys.clone())?;
    }
    let mut running = scene.start();
    let rate = scene.rate;
    let total = ((opts.seconds * rate).round() as u64).max(1);
    crate::render::limited(rate, &limiter, total, sink, progress, |end, chunk| {
        let t = (end - (chunk.len() / 2) as u64) as f64 / rate;
        for (e, p, a) in &opts.automation {
            running.apply(
                SceneCommand::SetParam {
                    emitter: *e,
                    param: *p,
                    value: a.value_at(t, opts.seconds),
                },
                0,
            );
        }
        running.process(chunk);
        Ok::<(), SceneError>(())
    })
}
