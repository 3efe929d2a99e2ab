//! Arguments shared by `render` and `play`: the behaviour, its seed, automation,
//! triggers and quality, and how they become [`RenderOptions`].

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::ValueEnum;

use animaudio::{
    Behavior, CompileOptions, LimiterSettings, Program, Quality, RenderOptions, Trigger,
};

use animaudio::bundle::Bundle;
use animaudio::scene::{CompiledScene, Scene};

use super::behavior_error;

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum QualityArg {
    /// Linear interpolation.
    Draft,
    /// Cubic Hermite interpolation.
    Game,
    /// Band-limited windowed sinc.
    Reference,
}

impl From<QualityArg> for Quality {
    fn from(q: QualityArg) -> Self {
        match q {
            QualityArg::Draft => Quality::Draft,
            QualityArg::Game => Quality::Game,
            QualityArg::Reference => Quality::Reference,
        }
    }
}

#[derive(clap::Args)]
pub(crate) struct ScenarioArgs {
    /// The behaviour file, or a bundle (`animaudio export`).
    pub(crate) behaviour: PathBuf,
    /// With a bundle: which of its scenes or behaviours (default: its only scene,
    /// else its only behaviour).
    #[arg(long, value_name = "NAME")]
    pub(crate) pick: Option<String>,
    /// Seed of the random stream.
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u64,
    /// Parameter automation: NAME=V (constant), NAME=A..B (ramp over --seconds)
    /// or NAME=T:V,T:V,... (breakpoints, T in seconds). Switch parameters take
    /// their value names: surface=gravel or surface=0:gravel,4:metal. Repeatable.
    #[arg(long = "param", value_name = "NAME=SPEC")]
    pub(crate) params: Vec<String>,
    /// Fire a trigger: [NAME@]SECONDS[:INTENSITY] (default: the behaviour's first
    /// trigger, intensity 1; intensity 0 releases a hold trigger). Repeatable.
    #[arg(long = "trigger", value_name = "[NAME@]S[:I]")]
    pub(crate) triggers: Vec<String>,
    /// Interpolation quality.
    #[arg(long, value_enum, default_value = "game")]
    pub(crate) quality: QualityArg,
    /// Ceiling of the output limiter in dBTP (true peak, 4x oversampled), -60 to 0.
    #[arg(long, value_name = "DBTP", default_value_t = -1.0, allow_negative_numbers = true)]
    pub(crate) ceiling: f32,
    /// Turn the output limiter off (`render` then reports how many samples clipped).
    #[arg(long, conflicts_with = "ceiling")]
    pub(crate) no_limiter: bool,
}

impl ScenarioArgs {
    /// The `--trigger`s, parsed (before anything is loaded, so a typo is reported
    /// first).
    pub(crate) fn parse_triggers(&self) -> Result<Vec<Trigger>> {
        self.triggers
            .iter()
            .map(|t| Trigger::parse(t).map_err(anyhow::Error::msg))
            .collect::<Result<Vec<_>>>()
            .context("--trigger")
    }

    /// The output limiter's settings from `--ceiling` and `--no-limiter`.
    pub(crate) fn limiter(&self) -> Result<LimiterSettings> {
        let settings = LimiterSettings {
            ceiling_dbtp: self.ceiling,
            enabled: !self.no_limiter,
            ..LimiterSettings::default()
        };
        settings
            .validate()
            .map_err(|e| anyhow::anyhow!("--ceiling {}: {}", self.ceiling, e.message))?;
        Ok(settings)
    }

    /// Load the behaviour and compile it for `rate` Hz at the chosen quality.
    pub(crate) fn compile(&self, rate: u32) -> Result<Program> {
        if super::is_bundle(&self.behaviour) {
            return self.compile_bundle(rate);
        }
        let behavior = Behavior::load(&self.behaviour).map_err(behavior_error)?;
        let options = CompileOptions {
            sample_rate: f64::from(rate),
            quality: self.quality.into(),
        };
        Program::compile(&behavior, &options).map_err(behavior_error)
    }

    /// The `--pick`ed behaviour of a bundle, compiled for `rate` Hz (its clips kept
    /// encoded and decoded as they play, at the ratio of their rate to `rate`).
    fn compile_bundle(&self, rate: u32) -> Result<Program> {
        let bundle = animaudio::bundle::Bundle::open(&self.behaviour)?;
        let name = match (&self.pick, bundle.behaviours()) {
            (Some(n), _) => n.clone(),
            (None, [only]) => only.name.clone(),
            (None, all) => anyhow::bail!(
                "{}: the bundle holds {} behaviours{}; choose one with --pick NAME ({})",
                self.behaviour.display(),
                all.len(),
                if bundle.scenes().is_empty() {
                    ""
                } else {
                    " and several scenes"
                },
                all.iter()
                    .map(|b| b.name.as_str())
                    .chain(bundle.scenes().iter().map(|s| s.name.as_str()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        Ok(bundle.program_at(&name, self.quality.into(), f64::from(rate))?)
    }

    /// The scene of a bundle that `--pick` names, or its only scene without
    /// `--pick`; `None` when a behaviour is meant.
    fn bundle_scene(&self, bundle: &Bundle) -> Option<String> {
        match (&self.pick, bundle.scenes()) {
            (Some(n), all) => all.iter().find(|s| &s.name == n).map(|s| s.name.clone()),
            (None, [only]) => Some(only.name.clone()),
            (None, _) => None,
        }
    }

    /// Whether this plays a scene: a scene file, or a bundle's scene.
    pub(crate) fn is_scene(&self) -> bool {
        if Scene::is_scene_file(&self.behaviour) {
            return true;
        }
        // A bundle that does not open is reported by `compile`.
        super::is_bundle(&self.behaviour)
            && Bundle::open(&self.behaviour).is_ok_and(|b| self.bundle_scene(&b).is_some())
    }

    /// The scene, compiled for `options`: from its file (its behaviours from
    /// theirs), or from a bundle (its behaviours from the bundle's).
    pub(crate) fn compile_scene(&self, options: &CompileOptions) -> Result<CompiledScene> {
        if super::is_bundle(&self.behaviour) {
            let bundle = Bundle::open(&self.behaviour)?;
            let Some(name) = self.bundle_scene(&bundle) else {
                anyhow::bail!("{}: no scene picked", self.behaviour.display());
            };
            return CompiledScene::from_bundle(&bundle, &name, options)
                .map_err(|e| anyhow::anyhow!("{e}"));
        }
        Scene::load(&self.behaviour)
            .and_then(|s| s.compile(options))
            .map_err(|e| anyhow::anyhow!("{e}"))
    }

    /// What to render or play: automation spans `seconds`.
    pub(crate) fn options(
        &self,
        program: &Program,
        seconds: f64,
        triggers: Vec<Trigger>,
    ) -> Result<RenderOptions> {
        let automation = self
            .params
            .iter()
            .map(|p| program.parse_automation(p))
            .collect::<Result<Vec<_>, _>>()
            .context("--param")?;
        Ok(RenderOptions {
            seconds,
            seed: self.seed,
            automation,
            triggers,
        })
    }
}
