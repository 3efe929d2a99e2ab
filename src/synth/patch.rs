//! Patch files: a model, its settings, how its clips vary and where they go.
//!
//! ```toml
//! model = "modal"            # which model; its settings are in the table of that name
//! name = "wood_step"         # output stem (default: the file stem)
//! output = "../footsteps"    # bank directory the clips are written to, relative to the patch
//! variations = 8             # clips per render (name_01 … name_08)
//! seed = 1
//! seconds = 0.5
//! quality = "reference"      # draft | game | reference
//! peak_db = -1.0             # normalise each variation's peak (all its takes together)
//! loudness_lufs = -20.0      # or its integrated loudness (BS.1770); peak_db is then a ceiling
//! low_cut_hz = 20.0          # high-pass below this (the default); 0 = off, say why
//!
//! [modal]
//! material = "wood"
//!
//! [vary]                     # per variation, draw a setting uniformly from a range
//! "strike.position" = [0.2, 0.8]
//! ```

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use super::{
    bird, blast, check_fields, combustion, friction, mass_spring, modal, stochastic, string, wind,
    Field, Model, ModelKind, Problem, SynthContext, SynthRng, Take, TakeJob,
};
use crate::clip::Clip;
use crate::clip::{encode_wav, SampleFormat};
use crate::diagnostic::{name_or_stem, Diagnostic, FieldPath, Report};
use crate::dsp::loudness::LoudnessMeter;
use crate::Quality;

/// A patch file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatchFile {
    /// The model.
    pub model: ModelKind,
    /// Output stem; defaults to the file stem.
    #[serde(default)]
    pub name: Option<String>,
    /// Bank directory the clips are written to by the bank generator, relative to
    /// the patch file.
    #[serde(default)]
    pub output: Option<String>,
    /// Number of variations rendered (1..=999).
    #[serde(default = "one")]
    pub variations: u32,
    /// Seed of the variations.
    #[serde(default)]
    pub seed: u64,
    /// Length of each take in seconds (0 < s ≤ 600).
    #[serde(default = "one_second")]
    pub seconds: f64,
    /// Output rate in Hz.
    #[serde(default = "rate_48k")]
    pub sample_rate: u32,
    /// Tier used when the command line does not choose one.
    #[serde(default = "game")]
    pub quality: QualityName,
    /// Normalise each variation so that its loudest sample (over all its takes) is
    /// at this level in dBFS (−60..=0). None keeps the model's own level.
    #[serde(default)]
    pub peak_db: Option<f64>,
    /// Normalise each variation so that its integrated loudness (ITU-R BS.1770-4,
    /// over all its takes) is this many LUFS (−60..=0). With `peak_db` too, the
    /// peak is a ceiling: the gain is the smaller of the two. None: `peak_db` alone.
    #[serde(default)]
    pub loudness_lufs: Option<f64>,
    /// Corner of the second-order high-pass every take goes through, Hz (0..=200;
    /// 20 by default, 0 turns it off): no listener hears below 20 Hz and no game
    /// speaker plays it, while it eats headroom and reads as DC. What is left of
    /// the mean afterwards is removed too. A patch that turns it off says why.
    #[serde(default = "twenty_hz")]
    pub low_cut_hz: f64,
    /// Make each take a seamless loop: render this many seconds more and crossfade
    /// them (equal power) into the start (0 < s ≤ seconds / 2). For beds under a
    /// crossfader or flow (wind, rain). None leaves one-shots as they are.
    #[serde(default)]
    pub loop_crossfade: Option<f64>,
    /// Settings that vary per variation: setting path → `[low, high]`, drawn uniformly.
    #[serde(default)]
    pub vary: BTreeMap<String, [f64; 2]>,
    /// Settings of the modal model.
    #[serde(default)]
    pub modal: Option<modal::Settings>,
    /// Settings of the string model.
    #[serde(default)]
    pub string: Option<string::Settings>,
    /// Settings of the mass–spring model.
    #[serde(default)]
    pub mass_spring: Option<mass_spring::Settings>,
    /// Settings of the stochastic particle model.
    #[serde(default)]
    pub stochastic: Option<stochastic::Settings>,
    /// Settings of the friction model.
    #[serde(default)]
    pub friction: Option<friction::Settings>,
    /// Settings of the wind model.
    #[serde(default)]
    pub wind: Option<wind::Settings>,
    /// Settings of the combustion-engine model.
    #[serde(default)]
    pub combustion: Option<combustion::Settings>,
    /// Settings of the blast (gunshot) model.
    #[serde(default)]
    pub blast: Option<blast::Settings>,
    /// Settings of the bird model.
    #[serde(default)]
    pub bird: Option<bird::Settings>,
}

fn one() -> u32 {
    1
}
fn one_second() -> f64 {
    1.0
}
fn twenty_hz() -> f64 {
    20.0
}
fn rate_48k() -> u32 {
    48_000
}
fn game() -> QualityName {
    QualityName::Game
}

/// A quality tier as written in a patch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum QualityName {
    /// [`Quality::Draft`].
    Draft,
    /// [`Quality::Game`].
    Game,
    /// [`Quality::Reference`].
    Reference,
}

impl From<QualityName> for Quality {
    fn from(q: QualityName) -> Self {
        match q {
            QualityName::Draft => Quality::Draft,
            QualityName::Game => Quality::Game,
            QualityName::Reference => Quality::Reference,
        }
    }
}

/// The settings of whichever model a patch uses, as the table it was read from.
fn model_value(f: &PatchFile) -> Option<toml::Value> {
    fn v<T: Serialize>(t: &Option<T>) -> Option<toml::Value> {
        t.as_ref().and_then(|t| toml::Value::try_from(t).ok())
    }
    match f.model {
        ModelKind::Modal => v(&f.modal),
        ModelKind::String => v(&f.string),
        ModelKind::MassSpring => v(&f.mass_spring),
        ModelKind::Stochastic => v(&f.stochastic),
        ModelKind::Friction => v(&f.friction),
        ModelKind::Wind => v(&f.wind),
        ModelKind::Combustion => v(&f.combustion),
        ModelKind::Blast => v(&f.blast),
        ModelKind::Bird => v(&f.bird),
    }
}

/// A model's settings, built from its table.
fn model_from(kind: ModelKind, table: toml::Value) -> Result<Box<dyn Model>, String> {
    fn de<T: Model + for<'de> Deserialize<'de> + 'static>(
        t: toml::Value,
    ) -> Result<Box<dyn Model>, String> {
        T::deserialize(t)
            .map(|m| Box::new(m) as Box<dyn Model>)
            .map_err(|e| e.to_string())
    }
    match kind {
        ModelKind::Modal => de::<modal::Settings>(table),
        ModelKind::String => de::<string::Settings>(table),
        ModelKind::MassSpring => de::<mass_spring::Settings>(table),
        ModelKind::Stochastic => de::<stochastic::Settings>(table),
        ModelKind::Friction => de::<friction::Settings>(table),
        ModelKind::Wind => de::<wind::Settings>(table),
        ModelKind::Combustion => de::<combustion::Settings>(table),
        ModelKind::Blast => de::<blast::Settings>(table),
        ModelKind::Bird => de::<bird::Settings>(table),
    }
}

/// Why a patch could not be loaded or rendered.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PatchError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file has problems; each diagnostic names file, line and field.
    #[error("{}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n"))]
    Invalid(Vec<Diagnostic>),
}

impl PatchError {
    /// The diagnostics (one for a read error).
    pub fn diagnostics(&self) -> Vec<Diagnostic> {
        match self {
            PatchError::Read { path, source } => vec![Diagnostic {
                file: path.clone(),
                line: None,
                field: String::new(),
                message: source.to_string(),
                ..Diagnostic::default()
            }],
            PatchError::Invalid(d) => d.clone(),
        }
    }
}

/// How to render a patch; `None` fields take the patch's own values.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SynthOptions {
    /// Number of variations.
    pub variations: Option<u32>,
    /// Seed.
    pub seed: Option<u64>,
    /// Tier.
    pub quality: Option<Quality>,
    /// Keep the model's own level, ignoring the patch's `peak_db` (so that tiers
    /// can be compared sample by sample).
    pub model_level: bool,
}

/// One rendered clip and the file stem it is written under.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// `name`, `name_03`, `name_on_3000` or `name_03_on_3000`.
    pub stem: String,
    /// The audio.
    pub clip: Clip,
}

/// A bank file: where it goes and the bytes of its WAV.
pub type BankFile = (PathBuf, Vec<u8>);

/// A loaded, validated patch.
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    /// The file it was read from.
    pub path: PathBuf,
    /// Output stem.
    pub name: String,
    /// The parsed file.
    pub file: PatchFile,
    source: String,
}

/// Largest `seconds` a patch may ask for.
const MAX_SECONDS: f64 = 600.0;

/// Most variations a patch or `--variations` may ask for.
pub const MAX_VARIATIONS: u32 = 999;

/// Most frames a take may have (`seconds × sample_rate`): 600 s at 48 kHz. A take
/// and its model's working buffers are held in memory while it renders.
pub const MAX_TAKE_FRAMES: f64 = 28_800_000.0;

impl Patch {
    /// Read, parse and validate a patch.
    ///
    /// # Errors
    /// [`PatchError::Read`] if the file cannot be read; [`PatchError::Invalid`] with
    /// every problem found otherwise.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, PatchError> {
        let path = path.as_ref();
        let source = crate::diagnostic::read_source(path).map_err(|source| PatchError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&source, path)
    }

    /// Parse and validate patch text; `path` names it in diagnostics.
    ///
    /// # Errors
    /// [`PatchError::Invalid`] with every problem found.
    pub fn parse(source: &str, path: &Path) -> Result<Self, PatchError> {
        let mut report = Report::new(path, source);
        let Some(file) = report.parse::<PatchFile>() else {
            return Err(PatchError::Invalid(report.diagnostics));
        };
        let name = name_or_stem(file.name.as_ref(), path, "patch");
        let patch = Self {
            path: path.to_owned(),
            name,
            file,
            source: source.to_owned(),
        };
        patch.validate(&mut report);
        report.finish(patch).map_err(PatchError::Invalid)
    }

    /// The bank directory the clips belong in, resolved against the patch's directory.
    pub fn output_dir(&self) -> Option<PathBuf> {
        let dir = self.path.parent().unwrap_or_else(|| Path::new("."));
        self.file.output.as_ref().map(|o| dir.join(o))
    }

    fn context(&self, quality: Quality) -> SynthContext {
        SynthContext {
            sample_rate: f64::from(self.file.sample_rate),
            quality,
            seconds: self.file.seconds,
        }
    }

    fn validate(&self, r: &mut Report<'_>) {
        let f = &self.file;
        if !(1..=MAX_VARIATIONS).contains(&f.variations) {
            r.error(
                &FieldPath::key("variations"),
                format!("must be in 1..={MAX_VARIATIONS}"),
            );
        }
        if f.seconds * f64::from(f.sample_rate) > MAX_TAKE_FRAMES {
            r.error(
                &FieldPath::key("seconds"),
                format!(
                    "{} s at {} Hz is {:.0} frames a take: at most {MAX_TAKE_FRAMES} (600 s at 48 kHz)",
                    f.seconds,
                    f.sample_rate,
                    f.seconds * f64::from(f.sample_rate)
                ),
            );
        }
        if !(f.seconds.is_finite() && f.seconds > 0.0 && f.seconds <= MAX_SECONDS) {
            r.error(
                &FieldPath::key("seconds"),
                format!(
                    "{} must be a number of seconds in (0, {MAX_SECONDS}]",
                    f.seconds
                ),
            );
        }
        if !(8_000..=384_000).contains(&f.sample_rate) {
            r.error(
                &FieldPath::key("sample_rate"),
                "must be in 8000..=384000 Hz",
            );
        }
        if let Some(p) = f.peak_db {
            if !(p.is_finite() && (-60.0..=0.0).contains(&p)) {
                r.error(
                    &FieldPath::key("peak_db"),
                    format!("{p} must be in -60..=0 dBFS"),
                );
            }
        }
        if let Some(l) = f.loudness_lufs {
            if !(l.is_finite() && (-60.0..=0.0).contains(&l)) {
                r.error(
                    &FieldPath::key("loudness_lufs"),
                    format!("{l} must be in -60..=0 LUFS"),
                );
            }
        }
        let nyquist = f64::from(f.sample_rate) / 2.0;
        if !(f.low_cut_hz.is_finite() && (0.0..=200.0).contains(&f.low_cut_hz))
            || f.low_cut_hz >= nyquist
        {
            r.error(
                &FieldPath::key("low_cut_hz"),
                format!("{} must be in 0..=200 Hz (0 turns it off)", f.low_cut_hz),
            );
        }
        if let Some(x) = f.loop_crossfade {
            if !(x.is_finite() && x > 0.0 && x <= f.seconds / 2.0) {
                r.error(
                    &FieldPath::key("loop_crossfade"),
                    format!("{x} must be seconds in (0, seconds / 2]"),
                );
            }
        }
        let table = FieldPath::key(f.model.table());
        let Some(value) = model_value(f) else {
            r.error(
                &FieldPath::key("model"),
                format!(
                    "model = \"{}\" needs a [{}] table with its settings",
                    f.model,
                    f.model.table()
                ),
            );
            return;
        };
        // Settings are checked as written, and at both ends of every varied range.
        let mut seen = std::collections::BTreeSet::new();
        let mut as_written = std::collections::BTreeSet::new();
        let mut variants = vec![(None, value.clone())];
        for (key, range) in &f.vary {
            let at = FieldPath::key("vary").k(key);
            if !(range[0].is_finite() && range[1].is_finite() && range[0] <= range[1]) {
                r.error(&at, "must be [low, high] with finite low ≤ high");
                continue;
            }
            for end in range {
                let mut v = value.clone();
                match set_number(&mut v, key, *end) {
                    Ok(()) => variants.push((Some(at.clone()), v)),
                    Err(msg) => {
                        r.error(&at, msg);
                        break;
                    }
                }
            }
        }
        let ctx = self.context(f.quality.into());
        for (varied, v) in variants {
            let model = match model_from(f.model, v) {
                Ok(m) => m,
                Err(msg) => {
                    r.error(&table, msg.trim());
                    continue;
                }
            };
            let mut problems = check_fields(&model.fields());
            if problems.is_empty() {
                problems = model.check(&ctx);
            }
            for p in problems {
                // A problem the settings have as written is reported once, under
                // its own field, not again under every varied key.
                let own = (p.field.clone(), p.message.clone());
                if varied.is_none() {
                    as_written.insert(own);
                } else if as_written.contains(&own) {
                    continue;
                }
                let (at, msg) = match &varied {
                    None => (table.join(&p.field), p.message),
                    Some(at) => (
                        at.clone(),
                        format!("at this end of the range: {}", p.message),
                    ),
                };
                if seen.insert((at.to_string(), msg.clone())) {
                    r.error(&at, msg);
                }
            }
        }
    }

    /// The model with this variation's settings and its generator.
    fn variation(&self, seed: u64, index: u32) -> Result<(Box<dyn Model>, SynthRng), PatchError> {
        let mut value = model_value(&self.file).expect("validated");
        // Two generators per variation: one draws the varied settings, one is the
        // model's own, so varying one more setting leaves the model's noise alone.
        let mut vary_rng = SynthRng::seed_from_u64(mix(seed, u64::from(index), 1));
        for (key, [lo, hi]) in &self.file.vary {
            let x = lo + (hi - lo) * vary_rng.random::<f64>();
            set_number(&mut value, key, x).expect("validated");
        }
        let model = model_from(self.file.model, value).map_err(|m| self.invalid("", m))?;
        Ok((
            model,
            SynthRng::seed_from_u64(mix(seed, u64::from(index), 2)),
        ))
    }

    fn invalid(&self, field: &str, message: String) -> PatchError {
        let mut r = Report::new(&self.path, &self.source);
        r.error(
            &FieldPath::key(self.file.model.table()).join(field),
            message,
        );
        PatchError::Invalid(r.diagnostics)
    }

    /// Render every variation. Deterministic: the same patch and options give the
    /// same samples.
    ///
    /// # Errors
    /// [`PatchError::Invalid`] for what only rendering can discover (named by field).
    pub fn render(&self, opts: &SynthOptions) -> Result<Vec<Rendered>, PatchError> {
        let mut out = Vec::new();
        self.render_each(opts, &mut |r| -> Result<(), PatchError> {
            out.push(r);
            Ok(())
        })?;
        Ok(out)
    }

    /// Render every variation, handing each clip to `emit` as soon as its
    /// variation is done, so that only one variation's takes are in memory at a
    /// time. Stops at the first error, `emit`'s included.
    ///
    /// # Errors
    /// As [`Patch::render`], or what `emit` returns.
    pub fn render_each<E: From<PatchError>>(
        &self,
        opts: &SynthOptions,
        emit: &mut dyn FnMut(Rendered) -> Result<(), E>,
    ) -> Result<(), E> {
        self.render_variations(opts, None, emit)
    }

    /// [`Patch::render_each`] for every variation, or for variation `only` (0-based)
    /// alone: variations draw from seeds of their own, so rendering one alone gives
    /// the same clips as rendering it among the others.
    fn render_variations<E: From<PatchError>>(
        &self,
        opts: &SynthOptions,
        only: Option<u32>,
        emit: &mut dyn FnMut(Rendered) -> Result<(), E>,
    ) -> Result<(), E> {
        let variations = self.setup(opts)?.variations;
        for index in (0..variations).filter(|i| only.is_none_or(|o| o == *i)) {
            let (jobs, finish) = self.plan_variation(opts, index)?;
            for r in finish.rendered(jobs.into_iter().map(TakeJob::run))? {
                emit(r)?;
            }
        }
        Ok(())
    }

    /// What every variation of a render shares: the options checked and resolved.
    fn setup(&self, opts: &SynthOptions) -> Result<Setup, PatchError> {
        if let Some(v) = opts.variations {
            if !(1..=MAX_VARIATIONS).contains(&v) {
                let mut r = Report::new(&self.path, &self.source);
                r.error(
                    &FieldPath::key("variations"),
                    format!("--variations {v} must be in 1..={MAX_VARIATIONS}"),
                );
                return Err(PatchError::Invalid(r.diagnostics));
            }
        }
        let mut ctx = self.context(opts.quality.unwrap_or(self.file.quality.into()));
        let crossfade = self
            .file
            .loop_crossfade
            .map(|x| (x * ctx.sample_rate).round() as usize);
        if let Some(x) = crossfade {
            ctx.seconds += x as f64 / ctx.sample_rate;
        }
        Ok(Setup {
            variations: opts.variations.unwrap_or(self.file.variations).max(1),
            seed: opts.seed.unwrap_or(self.file.seed),
            ctx,
            crossfade,
            model_level: opts.model_level,
        })
    }

    /// Variation `index` (0-based) as jobs that render its takes, in take order,
    /// and what is left once they have run ([`FinishVariation`]: the loop
    /// crossfade, low cut, normalisation and trimming, over all the variation's
    /// takes together). The jobs hold their random numbers (see [`Model::plan`]),
    /// so run on any threads in any order they give the samples
    /// [`Patch::render`] gives.
    ///
    /// # Errors
    /// As [`Patch::render`]; `index` beyond the variations rendered is refused.
    pub fn plan_variation(
        &self,
        opts: &SynthOptions,
        index: u32,
    ) -> Result<(Vec<TakeJob>, FinishVariation<'_>), PatchError> {
        let setup = self.setup(opts)?;
        if index >= setup.variations {
            return Err(self.invalid(
                "",
                format!(
                    "there is no variation {} of {}",
                    index + 1,
                    setup.variations
                ),
            ));
        }
        let (model, mut rng) = self.variation(setup.seed, index)?;
        let ctx = setup.ctx;
        if let Some(p) = model.check(&ctx).into_iter().next() {
            return Err(self.invalid(&p.field, p.message));
        }
        let jobs = match model
            .plan(&ctx, &mut rng)
            .map_err(|p| self.invalid(&p.field, p.message))?
        {
            Some(jobs) => jobs,
            // The model renders all its takes at once: that is the one job.
            None => vec![TakeJob::many(ctx.frames() as f64, move || {
                model.render(&ctx, &mut rng)
            })],
        };
        Ok((
            jobs,
            FinishVariation {
                patch: self,
                index,
                setup,
            },
        ))
    }

    /// [`Patch::plan_variation`] for the bank generator: the default options, and
    /// `None` if the patch names no output directory.
    ///
    /// # Errors
    /// As [`Patch::plan_variation`].
    pub fn plan_bank_variation(
        &self,
        index: u32,
    ) -> Result<Option<(Vec<TakeJob>, FinishVariation<'_>)>, PatchError> {
        if self.output_dir().is_none() {
            return Ok(None);
        }
        self.plan_variation(&SynthOptions::default(), index)
            .map(Some)
    }

    /// The gain that brings a variation's takes to the patch's loudness target
    /// (`loudness_lufs`) or peak (`peak_db`), the peak being a ceiling when both
    /// are given; `None` when neither is (or the takes are silent).
    fn normalising_gain(&self, takes: &[Take]) -> Option<f64> {
        let peak = takes.iter().map(|t| t.clip.peak()).fold(0.0f32, f32::max);
        if peak <= 0.0 {
            return None;
        }
        let by_peak = self
            .file
            .peak_db
            .map(|db| 10f64.powf(db / 20.0) / f64::from(peak));
        let by_loudness = self.file.loudness_lufs.and_then(|target| {
            let mut meter = LoudnessMeter::new(f64::from(self.file.sample_rate));
            for t in takes {
                let ch: Vec<&[f32]> = t.clip.channels.iter().map(Vec::as_slice).collect();
                meter.add(&ch);
            }
            meter
                .loudness()
                .map(|lufs| 10f64.powf((target - lufs) / 20.0))
        });
        match (by_loudness, by_peak) {
            (Some(l), Some(p)) => Some(l.min(p)),
            (l, p) => l.or(p),
        }
    }

    /// The bank files this patch makes: each clip's path in [`Patch::output_dir`]
    /// and the bytes of its 16-bit WAV, exactly as the bank generator writes them.
    /// `None` if the patch names no output directory.
    ///
    /// # Errors
    /// As [`Patch::render`].
    pub fn bank_files(&self) -> Result<Option<Vec<BankFile>>, PatchError> {
        self.bank_files_of(None)
    }

    /// The bank files of variation `index` (0-based, below `file.variations`) alone:
    /// the same bytes [`Patch::bank_files`] makes for it, so that a generator may
    /// make a bank's variations in parallel.
    ///
    /// # Errors
    /// As [`Patch::render`].
    pub fn variation_bank_files(&self, index: u32) -> Result<Option<Vec<BankFile>>, PatchError> {
        self.bank_files_of(Some(index))
    }

    fn bank_files_of(&self, only: Option<u32>) -> Result<Option<Vec<BankFile>>, PatchError> {
        if self.output_dir().is_none() {
            return Ok(None);
        }
        let mut rendered = Vec::new();
        self.render_variations(&SynthOptions::default(), only, &mut |r| -> Result<
            (),
            PatchError,
        > {
            rendered.push(r);
            Ok(())
        })?;
        rendered
            .into_iter()
            .map(|r| self.bank_file(r))
            .collect::<Result<_, _>>()
            .map(Some)
    }

    /// A rendered clip's path in [`Patch::output_dir`] and its 16-bit WAV bytes.
    fn bank_file(&self, r: Rendered) -> Result<BankFile, PatchError> {
        let dir = self.output_dir().unwrap_or_default();
        let bytes = encode_wav(
            &r.clip.interleaved(),
            r.clip.channels.len() as u16,
            r.clip.sample_rate.round() as u32,
            SampleFormat::Pcm16,
        )
        .map_err(|e| self.invalid("", format!("cannot encode {}: {e}", r.stem)))?;
        Ok((dir.join(format!("{}.wav", r.stem)), bytes))
    }

    /// The model's settings as written (before any `vary`), with units and ranges.
    pub fn fields(&self) -> Vec<Field> {
        model_value(&self.file)
            .and_then(|v| model_from(self.file.model, v).ok())
            .map(|m| m.fields())
            .unwrap_or_default()
    }

    /// The patch's settings with units and ranges, for `inspect`.
    pub fn describe(&self) -> String {
        let f = &self.file;
        let mut s = String::new();
        let _ = writeln!(s, "patch {} ({})", self.name, self.path.display());
        let _ = writeln!(s, "  model        {}", f.model);
        if let Some(dir) = self.output_dir() {
            let _ = writeln!(s, "  output       {}", dir.display());
        }
        let _ = writeln!(
            s,
            "  takes        {} variation(s) × {} s at {} Hz, seed {}, quality {:?}",
            f.variations, f.seconds, f.sample_rate, f.seed, f.quality
        );
        if let Some(p) = f.peak_db {
            let ceiling = if f.loudness_lufs.is_some() {
                " (ceiling)"
            } else {
                ""
            };
            let _ = writeln!(s, "  peak         {p} dBFS{ceiling}");
        }
        if let Some(l) = f.loudness_lufs {
            let _ = writeln!(s, "  loudness     {l} LUFS (integrated, ITU-R BS.1770-4)");
        }
        if f.low_cut_hz > 0.0 {
            let _ = writeln!(s, "  low cut      {} Hz", f.low_cut_hz);
        } else {
            let _ = writeln!(s, "  low cut      off");
        }
        let _ = writeln!(s, "  settings [{}]:", f.model.table());
        for field in self.fields() {
            let _ = writeln!(s, "    {field}");
        }
        for (k, [lo, hi]) in &f.vary {
            let _ = writeln!(s, "  vary         {k} in [{lo}, {hi}]");
        }
        s
    }
}

/// What every variation of one render shares.
#[derive(Debug, Clone, Copy)]
struct Setup {
    variations: u32,
    seed: u64,
    ctx: SynthContext,
    crossfade: Option<usize>,
    model_level: bool,
}

/// What is left of a variation once its [`TakeJob`]s have run (see
/// [`Patch::plan_variation`]): everything the patch does over all its takes.
#[derive(Debug)]
pub struct FinishVariation<'a> {
    patch: &'a Patch,
    index: u32,
    setup: Setup,
}

impl FinishVariation<'_> {
    /// The variation's clips from what its jobs returned, in the jobs' order.
    ///
    /// # Errors
    /// The first job's problem (named by field), or a non-finite sample.
    pub fn rendered(
        self,
        jobs: impl IntoIterator<Item = Result<Vec<Take>, Problem>>,
    ) -> Result<Vec<Rendered>, PatchError> {
        let patch = self.patch;
        let file = &patch.file;
        let mut takes = Vec::new();
        for job in jobs {
            takes.extend(job.map_err(|p| patch.invalid(&p.field, p.message))?);
        }
        for t in &mut takes {
            if t.clip.channels.iter().flatten().any(|s| !s.is_finite()) {
                return Err(patch.invalid(
                    "",
                    "the model produced a non-finite sample (a bug in the model: please report it)"
                        .to_owned(),
                ));
            }
            if let Some(x) = self.setup.crossfade {
                make_loop(&mut t.clip, x);
            }
        }
        for t in &mut takes {
            low_cut(&mut t.clip, file.low_cut_hz);
        }
        if !self.setup.model_level {
            if let Some(g) = patch.normalising_gain(&takes) {
                apply_gain(&mut takes, g);
            }
        }
        // Silence is judged on the level that is written: trimmed before the
        // peak is set, a quiet model lost everything below its own half step
        // (a whole quiet wind, or a tail still at −52 dBFS once normalised).
        for t in &mut takes {
            trim_silence(&mut t.clip);
            // The release and the trim may leave a trace of a mean behind.
            if file.low_cut_hz > 0.0 && t.clip.loop_points.is_none() {
                let rate = t.clip.sample_rate;
                t.clip
                    .channels
                    .iter_mut()
                    .for_each(|c| remove_mean(c, false, rate));
            }
        }
        // Gated loudness depends on where the blocks fall, so a one-shot is
        // measured again as it is written (trimmed) and brought to the target.
        if !self.setup.model_level && file.loudness_lufs.is_some() {
            if let Some(g) = patch.normalising_gain(&takes) {
                apply_gain(&mut takes, g);
            }
        }
        Ok(takes
            .into_iter()
            .map(|t| {
                let mut stem = patch.name.clone();
                if self.setup.variations > 1 {
                    let _ = write!(stem, "_{:02}", self.index + 1);
                }
                if let Some(s) = &t.suffix {
                    let _ = write!(stem, "_{s}");
                }
                Rendered { stem, clip: t.clip }
            })
            .collect())
    }

    /// [`FinishVariation::rendered`] as bank files: each clip's path in
    /// [`Patch::output_dir`] and the bytes of its 16-bit WAV, exactly as
    /// [`Patch::bank_files`] makes them.
    ///
    /// # Errors
    /// As [`FinishVariation::rendered`], or a clip that cannot be encoded.
    pub fn bank_files(
        self,
        jobs: impl IntoIterator<Item = Result<Vec<Take>, Problem>>,
    ) -> Result<Vec<BankFile>, PatchError> {
        let patch = self.patch;
        self.rendered(jobs)?
            .into_iter()
            .map(|r| patch.bank_file(r))
            .collect()
    }
}

/// Every sample of the takes times `g` (in f64, rounded once to f32).
fn apply_gain(takes: &mut [Take], g: f64) {
    for s in takes
        .iter_mut()
        .flat_map(|t| t.clip.channels.iter_mut().flatten())
    {
        *s = (f64::from(*s) * g) as f32;
    }
}

/// A seed for stream `stream` of variation `index` (splitmix64 finaliser, so
/// neighbouring indices give unrelated generators).
fn mix(seed: u64, index: u64, stream: u64) -> u64 {
    let mut z = seed
        .wrapping_add(index.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Set the number at `path` (`strike.position`, `modes[2].ratio`) in a settings table.
fn set_number(v: &mut toml::Value, path: &str, x: f64) -> Result<(), String> {
    let full = FieldPath::default().join(path);
    let mut node = v;
    for seg in &full.0 {
        node = match seg {
            crate::diagnostic::Seg::Key(k) => node
                .as_table_mut()
                .and_then(|t| t.get_mut(k))
                .ok_or_else(|| format!("the model's table has no setting {path:?}"))?,
            crate::diagnostic::Seg::Index(i) => node
                .as_array_mut()
                .and_then(|a| a.get_mut(*i))
                .ok_or_else(|| format!("the model's table has no setting {path:?}"))?,
        };
    }
    match node {
        toml::Value::Float(f) => *f = x,
        toml::Value::Integer(_) => *node = toml::Value::Integer(x.round() as i64),
        _ => return Err(format!("{path:?} is not a number, so it cannot vary")),
    }
    Ok(())
}

/// Longest fade-out given to a trimmed one-shot, seconds.
const TRIM_FADE_S: f64 = 0.005;
/// A one-shot must end quieter than this (−60 dBFS) over its last [`END_S`]: a
/// clip stopping on a step clicks wherever it is played.
const END_LEVEL: f32 = 1e-3;
/// The stretch at the end of a one-shot that must be below [`END_LEVEL`], seconds.
const END_S: f64 = 0.005;
/// The release given to a one-shot still sounding at its end, seconds: −60 dB
/// over the first 25 ms (as a damped ring dies), then to zero over the last 5.
const RELEASE_S: f64 = 0.03;

/// Drop a one-shot's trailing samples that are below half a 16-bit step at the level
/// written (they would be written as zeros anyway), and fade the last few
/// milliseconds kept (at most a quarter of what is left) so that the cut lands on
/// zero whatever the model was doing there. A one-shot whose model was still
/// sounding when its `seconds` ran out (a body ringing after the motion stopped)
/// gets a short release instead, so that its last 5 ms are below −60 dBFS. Loops
/// keep their length.
fn trim_silence(clip: &mut Clip) {
    if clip.loop_points.is_some() {
        return;
    }
    let quiet = 0.5 / 32768.0;
    let last = (0..clip.frames())
        .rev()
        .find(|&i| clip.channels.iter().any(|c| c[i].abs() >= quiet))
        .map_or(1, |i| i + 1);
    let end = ((END_S * clip.sample_rate) as usize).min(last);
    let loud_end = clip
        .channels
        .iter()
        .any(|c| c[last - end..last].iter().any(|s| s.abs() >= END_LEVEL));
    if last == clip.frames() && !loud_end {
        // Nothing to cut: the model's own end is kept as it is.
        return;
    }
    for c in &mut clip.channels {
        c.truncate(last);
    }
    if loud_end {
        release(clip);
        return;
    }
    let fade = ((TRIM_FADE_S * clip.sample_rate) as usize).min(last / 4);
    for c in &mut clip.channels {
        for (i, s) in c[last - fade..].iter_mut().enumerate() {
            let g = 0.5 + 0.5 * (std::f64::consts::PI * (i + 1) as f64 / (fade + 1) as f64).cos();
            *s = (f64::from(*s) * g) as f32;
        }
    }
}

/// Fade a one-shot's last [`RELEASE_S`] (at most a quarter of it): an exponential
/// fall of 60 dB over the first 5/6 of it, then a straight line to zero.
fn release(clip: &mut Clip) {
    let frames = clip.frames();
    let len = ((RELEASE_S * clip.sample_rate) as usize)
        .min(frames / 4)
        .max(1);
    let knee = len as f64 * (1.0 - END_S / RELEASE_S);
    for c in &mut clip.channels {
        for (i, s) in c[frames - len..].iter_mut().enumerate() {
            let t = (i + 1) as f64;
            let g = if t < knee {
                10f64.powf(-3.0 * t / knee)
            } else {
                1e-3 * (len as f64 - t) / (len as f64 - knee)
            };
            *s = (f64::from(*s) * g) as f32;
        }
    }
}

/// A second-order Butterworth high-pass at `hz` (bilinear, pre-warped), then the
/// mean that is left removed. A loop is filtered as the periodic signal it is
/// (one turn to settle the filter, a second one kept) and its mean subtracted, so
/// the seam stays seamless. A one-shot is filtered from silence; its remaining
/// mean is taken out in proportion to its own smoothed level, so that nothing is
/// added where it is silent and its start and end stay at zero.
fn low_cut(clip: &mut Clip, hz: f64) {
    if hz <= 0.0 || clip.frames() == 0 {
        return;
    }
    let k = (std::f64::consts::PI * hz / clip.sample_rate).tan();
    let q = std::f64::consts::FRAC_1_SQRT_2;
    let a0 = 1.0 + k / q + k * k;
    let b = [1.0 / a0, -2.0 / a0, 1.0 / a0];
    let a = [2.0 * (k * k - 1.0) / a0, (1.0 - k / q + k * k) / a0];
    let looped = clip.loop_points.is_some();
    for c in &mut clip.channels {
        let (mut x1, mut x2, mut y1, mut y2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        // A loop's first turn only settles the filter; the second is kept.
        let passes = if looped { 2 } else { 1 };
        for pass in 0..passes {
            for s in c.iter_mut() {
                let x = f64::from(*s);
                let y = b[0] * x + b[1] * x1 + b[2] * x2 - a[0] * y1 - a[1] * y2;
                (x2, x1, y2, y1) = (x1, x, y1, y);
                if pass + 1 == passes {
                    *s = y as f32;
                }
            }
        }
        remove_mean(c, looped, clip.sample_rate);
    }
}

/// Subtract a channel's mean: as a constant from a loop, in proportion to the
/// smoothed magnitude (10 ms, forward and back) from a one-shot.
fn remove_mean(c: &mut [f32], looped: bool, rate: f64) {
    if c.is_empty() {
        return;
    }
    let n = c.len() as f64;
    let mean = c.iter().map(|&s| f64::from(s)).sum::<f64>() / n;
    if mean == 0.0 {
        return;
    }
    if looped {
        c.iter_mut()
            .for_each(|s| *s = (f64::from(*s) - mean) as f32);
        return;
    }
    let r = (-1.0 / (0.01 * rate)).exp();
    let mut env: Vec<f64> = Vec::with_capacity(c.len());
    let mut y = 0.0;
    for &s in c.iter() {
        y = r * y + (1.0 - r) * f64::from(s).abs();
        env.push(y);
    }
    y = 0.0;
    for e in env.iter_mut().rev() {
        y = r * y + (1.0 - r) * *e;
        *e = y;
    }
    let total: f64 = env.iter().sum();
    if total <= 0.0 {
        return;
    }
    let scale = mean * n / total;
    for (s, e) in c.iter_mut().zip(&env) {
        *s = (f64::from(*s) - scale * e) as f32;
    }
}

/// Fold the last `x` frames into the first `x` with an equal-power crossfade and
/// loop the whole clip: frame `len−1` is followed by what the model rendered next,
/// which is where the blended start begins.
fn make_loop(clip: &mut Clip, x: usize) {
    let frames = clip.frames();
    if x == 0 || frames <= 2 * x {
        return;
    }
    let len = frames - x;
    for c in &mut clip.channels {
        for i in 0..x {
            let t = (i as f64 + 0.5) / x as f64 * std::f64::consts::FRAC_PI_2;
            c[i] = (f64::from(c[i]) * t.sin() + f64::from(c[len + i]) * t.cos()) as f32;
        }
        c.truncate(len);
    }
    clip.loop_points = Some(crate::clip::LoopPoints { start: 0, end: len });
}
