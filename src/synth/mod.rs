//! Physical-modelling synthesis: patches that render clips.
//!
//! A *patch* (a TOML file under `samples/synth/`) names a model, its settings and
//! where its clips go. Each model lives in its own file and has a plain-data
//! `Settings` struct whose every field documents its unit and valid range; the
//! [`Model`] trait is how a patch validates, describes and renders it.
//!
//! Models render in fixed blocks through a state that does not allocate, and stop
//! computing what has become inaudible: modes at or above Nyquist are dropped when a
//! body is built, modes whose amplitude has fallen below the audibility threshold are
//! zeroed (exactly — no denormal tails) and skipped, and a state with no energy left
//! stops costing anything.
//!
//! Randomness comes only from the [`SynthRng`] a model is handed, and a model draws
//! from it identically at every [`Quality`] tier, so that tiers can be compared
//! sample by sample against the reference tier.

mod field;
pub(crate) mod filters;
mod patch;
internal! { mod resonator; }
internal! { mod waveguide; }

pub mod bird;
pub mod blast;
pub mod combustion;
pub mod friction;
pub mod mass_spring;
pub mod modal;
pub mod stochastic;
pub mod string;
pub mod wind;

pub use field::{check_fields, Field, Problem};
pub use patch::{BankFile, FinishVariation, Patch, PatchError, PatchFile, Rendered, SynthOptions};

use serde::{Deserialize, Serialize};

use crate::clip::Clip;
use crate::Quality;

/// The random generator handed to models (seeded per patch, variation and take).
pub type SynthRng = rand_pcg::Pcg64Mcg;

/// What a model renders for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthContext {
    /// Output sample rate in Hz.
    pub sample_rate: f64,
    /// Accuracy tier: each model maps it to its own knobs (integrator, number of
    /// modes, oversampling of nonlinear parts, f32/f64) and documents the mapping.
    pub quality: Quality,
    /// Requested length in seconds. Models whose length is set by the sound (an
    /// engine loop of whole cycles) round it to their own grid.
    pub seconds: f64,
}

impl SynthContext {
    /// Number of output frames for the requested length.
    pub fn frames(&self) -> usize {
        (self.seconds * self.sample_rate).round().max(1.0) as usize
    }

    /// Nyquist frequency in Hz.
    pub fn nyquist(&self) -> f64 {
        0.5 * self.sample_rate
    }
}

/// One clip a model rendered. Most models render one take; the engine renders a
/// whole RPM × load loop set, one take per loop, told apart by `suffix`.
#[derive(Debug, Clone, PartialEq)]
pub struct Take {
    /// Appended to the output name with an underscore (`engine` + `on_3000` →
    /// `engine_on_3000.wav`); `None` for a model's single take.
    pub suffix: Option<String>,
    /// The audio, at [`SynthContext::sample_rate`]. Loop points are kept.
    pub clip: Clip,
}

/// A physical model, as a patch sees it.
pub trait Model: Send + Sync {
    /// Every numeric setting with its unit and valid range, in the form the patch
    /// file writes it (`strike.position`, `modes[2].ratio`). Patches check these
    /// (finite, within range) before [`Model::check`] and [`Model::render`] run,
    /// and `inspect` lists them.
    fn fields(&self) -> Vec<Field>;

    /// Checks beyond per-field ranges (settings that contradict each other, an
    /// integrator asked to run beyond its stability bound with sub-stepping off).
    /// Only called once every field is finite and in range.
    fn check(&self, _ctx: &SynthContext) -> Vec<Problem> {
        Vec::new()
    }

    /// Render the takes. `rng` is this variation's generator.
    ///
    /// # Errors
    /// A [`Problem`] naming the field, for what only rendering can discover.
    fn render(&self, ctx: &SynthContext, rng: &mut SynthRng) -> Result<Vec<Take>, Problem>;

    /// The takes as independent jobs, every random number already drawn from `rng`
    /// in the order [`Model::render`] draws them, so that the jobs give the same
    /// samples run in any order on any thread, and the same as `render`. `None`
    /// (the default) keeps the model's takes one job: a patch then runs
    /// [`Model::render`] as that job. Worth it only for a model whose one variation
    /// is several costly takes (the engine's loop set).
    ///
    /// # Errors
    /// As [`Model::render`].
    fn plan(
        &self,
        _ctx: &SynthContext,
        _rng: &mut SynthRng,
    ) -> Result<Option<Vec<TakeJob>>, Problem> {
        Ok(None)
    }
}

/// A piece of a variation's rendering with everything it needs, random numbers
/// included: one take of a [`Model::plan`], or a whole [`Model::render`].
pub struct TakeJob {
    /// What it costs: the frames it simulates, so that a runner can start the
    /// heaviest first.
    pub cost: f64,
    work: Box<dyn FnOnce() -> Result<Vec<Take>, Problem> + Send>,
}

impl TakeJob {
    /// A job that makes one take.
    pub fn new(cost: f64, work: impl FnOnce() -> Result<Take, Problem> + Send + 'static) -> Self {
        Self::many(cost, move || work().map(|t| vec![t]))
    }

    /// A job that makes several takes, in order.
    pub(crate) fn many(
        cost: f64,
        work: impl FnOnce() -> Result<Vec<Take>, Problem> + Send + 'static,
    ) -> Self {
        Self {
            cost,
            work: Box::new(work),
        }
    }

    /// Render the take(s).
    ///
    /// # Errors
    /// As [`Model::render`].
    pub fn run(self) -> Result<Vec<Take>, Problem> {
        (self.work)()
    }
}

impl std::fmt::Debug for TakeJob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TakeJob").field("cost", &self.cost).finish()
    }
}

/// Which model a patch uses; its settings are in the table of the same name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// Modal impacts: material presets, strike position, contact.
    Modal,
    /// Plucked or struck strings (Karplus–Strong family).
    String,
    /// Mass–spring networks that creak and break.
    MassSpring,
    /// Stochastic particle collisions (PhISEM): shakers, rain, gravel, sand.
    Stochastic,
    /// Scraping and rolling: friction driving a modal body.
    Friction,
    /// Wind and whooshes: filtered noise with gusts.
    Wind,
    /// A combustion engine rendering a crossfader's RPM × load loop set.
    Combustion,
    /// A gunshot: a combustion blast through a barrel, the mechanism and a tail.
    Blast,
    /// Bird-like chirps from a syrinx model (a driven oscillating membrane).
    Bird,
}

impl ModelKind {
    /// The name of the settings table (`mass-spring` → `mass_spring`).
    pub fn table(self) -> &'static str {
        match self {
            ModelKind::Modal => "modal",
            ModelKind::String => "string",
            ModelKind::MassSpring => "mass_spring",
            ModelKind::Stochastic => "stochastic",
            ModelKind::Friction => "friction",
            ModelKind::Wind => "wind",
            ModelKind::Combustion => "combustion",
            ModelKind::Blast => "blast",
            ModelKind::Bird => "bird",
        }
    }
}

impl std::fmt::Display for ModelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ModelKind::MassSpring => "mass-spring",
            other => other.table(),
        })
    }
}
