//! Export: behaviours and their clips → one bundle per platform.
//!
//! For each platform, [`export`] compiles every behaviour for the platform's rate
//! (which validates it and finds the clips it uses, and how: one-shot or looped at
//! which points; without the compile-time analysis, such as a crossfader's
//! alignment, that only playing the program needs — the bundle keeps the source,
//! and whoever plays it compiles it again), checks the memory budget (degrading as
//! the profile allows, or failing with the largest clips and what would fit),
//! resamples each clip to the rate it ships at (the profile's, or an override's),
//! mixes it to mono where the profile says so, encodes it with the profile's codec
//! for one-shots or loops — behaviours and clips in parallel (rayon, feature
//! `parallel`), the longest clips first — and writes the bundle atomically. The
//! inputs are hashed beside the encoding: when the bundle on disk was exported from
//! the same inputs, the clips not yet started are skipped and nothing is written
//! (on one thread the hash comes first, so nothing is encoded). The bytes do not
//! depend on the thread count. With `loose`, every clip is
//! also written in its platform's own file format (`codec::container`), each file
//! only when its bytes change. A [`Tracer`] sees each stage begin and end.
//!
//! A scene file among the inputs brings its emitters' behaviours (each file once,
//! however many emitters or scenes play it, and once if it is also given itself)
//! and is packed too, with the behaviour each emitter plays, so that
//! `scene::CompiledScene::from_bundle` plays it from the bundle.

mod budget;
mod loose;
mod record;
mod trace;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

pub use budget::BudgetError;
pub use trace::{Stage, TraceFn, Tracer};

use crate::behavior::compile::ClipUse;
use crate::behavior::{Behavior, BehaviorError};
use crate::bundle::{
    self, BundlePlatform, BundledBehavior, BundledClip, BundledScene, ContentHash, Contents,
    BUNDLE_FILE,
};
use crate::clip::{resample, Bank, Clip, LoopPoints};
use crate::codec::{self, Codec, CodecError, EncodeOptions, Encoded};
use crate::parallel;
use crate::platform::{ClipTarget, Platform};
use crate::program::{CompileOptions, Program};
use crate::scene::{Scene, SceneError};
use crate::Quality;
use record::Recording;
use trace::Span;

/// How to export.
#[derive(Debug, Clone, Default)]
pub struct ExportOptions {
    /// Also write every clip as a standalone file in its platform's format, under
    /// `loose/` beside the bundle.
    pub loose: bool,
    /// Encoding threads: 0 for one per core. Ignored without the `parallel` feature.
    pub threads: usize,
    /// Encoder settings.
    pub encode: EncodeOptions,
    /// Told as each stage begins and ends (for a timeline; the output does not
    /// depend on it).
    pub trace: Option<Tracer>,
}

/// What one platform's export did.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportReport {
    /// Platform name.
    pub platform: String,
    /// The bundle file.
    pub bundle: PathBuf,
    /// Whether the bundle was written (false: it was up to date).
    pub written: bool,
    /// Clips in the bundle.
    pub clips: usize,
    /// Sound memory its clips use, padding included.
    pub memory_bytes: u64,
    /// Sound memory the profile makes available (budget less reservation).
    pub usable_bytes: u64,
    /// What was degraded to fit, for people ("rate halved to 24000 Hz").
    pub degraded: Vec<String>,
    /// Loose files written (only those whose bytes changed).
    pub loose_written: usize,
}

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    /// A behaviour does not load or compile; diagnostics name file, line and field.
    #[error("{0}")]
    Behaviour(#[source] BehaviorError),
    /// A scene file does not load.
    #[error("{0}")]
    Scene(#[source] SceneError),
    /// Two behaviours (or two scenes) have the same name, which a bundle looks
    /// them up by.
    #[error("{first} and {second} are both named {name:?}; a bundle needs distinct names (set `name` in one)")]
    DuplicateName {
        /// The name.
        name: String,
        /// The first file.
        first: PathBuf,
        /// The second.
        second: PathBuf,
    },
    /// The clips do not fit the platform's memory and it may not degrade further.
    #[error("{0}")]
    OverBudget(#[source] Box<BudgetError>),
    /// A clip could not be encoded.
    #[error("{platform}: clip {clip:?} ({bank}): {source}")]
    Codec {
        /// Platform.
        platform: String,
        /// Clip key.
        clip: String,
        /// Its bank.
        bank: String,
        /// The codec's error.
        #[source]
        source: CodecError,
    },
    /// A file could not be written.
    #[error("{}: cannot write it: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// No behaviours given (nor a scene with emitters).
    #[error("nothing to export: no behaviours")]
    Empty,
}

/// Progress of one platform's export: `done` of `total` clips encoded.
pub type Progress<'a> = &'a (dyn Fn(&str, usize, usize) + Sync);

/// One clip to ship: which behaviours use it, what it is and how it is exported.
#[derive(Debug, Clone)]
pub(crate) struct Item {
    pub(crate) key: String,
    /// Bank folder name (for overrides, loose file paths and messages).
    pub(crate) bank: String,
    pub(crate) bank_dir: PathBuf,
    pub(crate) how: ClipUse,
    /// As the bank holds it (loop applied).
    pub(crate) source: Clip,
    /// Resampled to the platform's rate.
    pub(crate) converted: std::sync::Arc<Clip>,
    pub(crate) target: ClipTarget,
    /// Behaviours using it.
    pub(crate) users: Vec<String>,
}

impl Item {
    fn looped(&self) -> bool {
        matches!(self.how, ClipUse::Loop(_))
    }

    /// Frames it has at `rate`, estimated as resampling gives them.
    fn frames_at(&self, rate: u32) -> usize {
        let ratio = f64::from(rate) / self.source.sample_rate;
        ((self.source.frames() as f64 * ratio).round() as usize).max(1)
    }

    /// What encoding it costs, roughly: samples as shipped (frames × channels at
    /// its target).
    fn encode_cost(&self) -> u64 {
        let channels = self
            .source
            .channels
            .len()
            .min(usize::from(self.target.channels));
        (self.frames_at(self.target.rate) * channels) as u64
    }

    /// Payload bytes it would take with `target`.
    pub(crate) fn estimate(&self, target: ClipTarget) -> u64 {
        let channels = self.source.channels.len().min(usize::from(target.channels));
        target
            .codec
            .payload_bytes(channels, self.frames_at(target.rate), self.looped()) as u64
    }
}

/// A scene to pack, with the index of each emitter's behaviour in the file list.
type SceneUses = (Scene, Vec<u32>);

/// The behaviour files to export and the scenes among `inputs`: each scene's
/// emitters' behaviours are added after the files given (once each, compared by
/// canonical path), and each scene lists, per emitter, its behaviour's index.
fn expand_scenes(inputs: &[PathBuf]) -> Result<(Vec<PathBuf>, Vec<SceneUses>), ExportError> {
    let canonical = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_owned());
    let mut files = Vec::new();
    let mut scene_files = Vec::new();
    for p in inputs {
        if Scene::is_scene_file(p) {
            scene_files.push(p);
        } else {
            files.push(p.clone());
        }
    }
    let mut index: BTreeMap<PathBuf, u32> = files
        .iter()
        .enumerate()
        .map(|(i, p)| (canonical(p), i as u32))
        .collect();
    let mut scenes = Vec::new();
    let mut names: BTreeMap<String, PathBuf> = BTreeMap::new();
    for p in scene_files {
        let scene = Scene::load(p).map_err(ExportError::Scene)?;
        if let Some(first) = names.insert(scene.name.clone(), scene.path.clone()) {
            return Err(ExportError::DuplicateName {
                name: scene.name.clone(),
                first,
                second: scene.path.clone(),
            });
        }
        // As `Scene::compile` resolves them: relative to the scene's folder.
        let dir = scene.path.parent().map(PathBuf::from).unwrap_or_default();
        let uses = scene
            .file
            .emitters
            .iter()
            .map(|e| {
                let file = dir.join(&e.behaviour);
                *index.entry(canonical(&file)).or_insert_with(|| {
                    files.push(file);
                    files.len() as u32 - 1
                })
            })
            .collect();
        scenes.push((scene, uses));
    }
    Ok((files, scenes))
}

/// Export behaviour and scene files (`inputs`) for `platform` into `dir`
/// (`dir/animaudio.bundle`, and `dir/loose/…` with [`ExportOptions::loose`]). A
/// scene brings the behaviours its emitters play.
///
/// # Errors
/// [`ExportError`]: a behaviour or scene that does not load or compile, clips over
/// the budget, a codec or write failure. A failed export leaves an existing bundle
/// untouched.
pub fn export(
    inputs: &[PathBuf],
    platform: &Platform,
    dir: &Path,
    opts: &ExportOptions,
    progress: Progress<'_>,
) -> Result<ExportReport, ExportError> {
    let (behaviours, scenes) = expand_scenes(inputs)?;
    if behaviours.is_empty() {
        return Err(ExportError::Empty);
    }
    let pool = pool(opts.threads);
    let tracer = opts.trace.as_ref();
    let loaded = in_pool(&pool, || {
        parallel::par_map(behaviours.iter().collect(), |p| {
            compile_one(p, platform, tracer)
        })
    })
    .into_iter()
    .collect::<Result<Vec<_>, _>>()?;
    let mut names: BTreeMap<&str, &Path> = BTreeMap::new();
    for (b, _) in &loaded {
        if let Some(first) = names.insert(&b.name, &b.path) {
            return Err(ExportError::DuplicateName {
                name: b.name.clone(),
                first: first.to_owned(),
                second: b.path.clone(),
            });
        }
    }
    let scenes: Vec<BundledScene> = scenes
        .into_iter()
        .map(|(sc, uses)| BundledScene {
            name: sc.name.clone(),
            path: sc.path.display().to_string(),
            source: sc.source,
            behaviours: uses,
        })
        .collect();
    let plan = Span::begin(tracer, Stage::Plan, &platform.name);
    // One item per (bank, key, target); behaviours list the items they use.
    let mut items: Vec<Item> = Vec::new();
    let mut uses: Vec<Vec<u32>> = Vec::new();
    for (b, rec) in &loaded {
        let bank_dir = rec.dir();
        let bank = bank_dir.file_name().map_or_else(
            || bank_dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let mut mine = Vec::new();
        for (key, asked) in rec.take() {
            let target = platform.target(&b.name, &bank, matches!(asked.how, ClipUse::Loop(_)));
            let found = items
                .iter()
                .position(|it| it.key == key && it.bank_dir == bank_dir && it.target == target);
            let i = match found {
                Some(i) => i,
                None => {
                    items.push(Item {
                        key,
                        bank: bank.clone(),
                        bank_dir: bank_dir.clone(),
                        how: asked.how,
                        source: asked.clip,
                        converted: asked.converted,
                        target,
                        users: Vec::new(),
                    });
                    items.len() - 1
                }
            };
            items[i].users.push(b.name.clone());
            mine.push(i as u32);
        }
        uses.push(mine);
    }
    let degraded = budget::fit(platform, &mut items).map_err(ExportError::OverBudget)?;
    drop(plan);
    let path = dir.join(BUNDLE_FILE);
    let write_err = |path: &Path| {
        let path = path.to_owned();
        move |source| ExportError::Write { path, source }
    };
    std::fs::create_dir_all(dir).map_err(write_err(dir))?;
    let usable_bytes = platform.usable_bytes();
    let total = items.len();
    let done = AtomicUsize::new(0);
    // Hashing every input is one long serial job, so it runs beside the encoding
    // rather than before it. When it finds the bundle up to date, the clips not yet
    // started are skipped (on one thread it comes first, so none are encoded).
    let up_to_date = AtomicBool::new(false);
    let ((hash, current), encoded) = in_pool(&pool, || {
        parallel::join(
            || {
                let _span = Span::begin(tracer, Stage::Hash, &platform.name);
                let hash = input_hash(platform, &loaded, &scenes, &items, opts);
                let current = bundle::Bundle::is_up_to_date(&path, hash)
                    .then(|| bundle::Bundle::open(&path).ok())
                    .flatten();
                up_to_date.store(current.is_some(), Ordering::Relaxed);
                (hash, current)
            },
            || {
                progress(&platform.name, 0, total);
                parallel::par_map_costliest_first(&items, Item::encode_cost, |it| {
                    if up_to_date.load(Ordering::Relaxed) {
                        return None;
                    }
                    let span = Span::begin(tracer, Stage::Encode, &it.key);
                    let r = encode_item(it, platform.rate, &opts.encode);
                    drop(span);
                    let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                    progress(&platform.name, n, total);
                    Some(r.map_err(|source| ExportError::Codec {
                        platform: platform.name.clone(),
                        clip: it.key.clone(),
                        bank: it.bank.clone(),
                        source,
                    }))
                })
            },
        )
    });
    if let Some(b) = current {
        let loose_written = if opts.loose {
            loose::from_bundle(&b, &items, dir).map_err(|(p, e)| write_err(&p)(e))?
        } else {
            0
        };
        return Ok(ExportReport {
            platform: platform.name.clone(),
            bundle: path,
            written: false,
            clips: b.clips().len(),
            memory_bytes: b.memory_bytes(),
            usable_bytes,
            degraded,
            loose_written,
        });
    }
    let encoded = encoded
        .into_iter()
        .map(|r| r.expect("every clip is encoded unless the bundle is up to date"))
        .collect::<Result<Vec<_>, _>>()?;
    let memory: u64 = encoded
        .iter()
        .map(|(e, _, _)| {
            (e.data.len() as u64).div_ceil(u64::from(platform.alignment))
                * u64::from(platform.alignment)
        })
        .sum();
    if memory > usable_bytes {
        // The estimate said it fits and the encoders disagree (a codec rounding up
        // to frames and blocks): report as an overflow, with the exact sizes.
        let exact: Vec<u64> = encoded
            .iter()
            .map(|(e, _, _)| e.data.len() as u64)
            .collect();
        return Err(ExportError::OverBudget(Box::new(budget::overflow(
            platform, &items, &exact,
        ))));
    }
    let mut contents = Contents {
        platform: BundlePlatform {
            name: platform.name.clone(),
            rate: platform.rate,
            budget_bytes: platform.budget_bytes,
            reserved_bytes: platform.reserved_bytes,
            alignment: platform.alignment,
            byte_order: platform.byte_order,
        },
        behaviours: loaded
            .iter()
            .zip(&uses)
            .map(|((b, _), u)| BundledBehavior {
                name: b.name.clone(),
                path: b.path.display().to_string(),
                source: b.source.clone(),
                clips: u.clone(),
            })
            .collect(),
        clips: items
            .iter()
            .zip(&encoded)
            .map(|(it, (e, exact_rate, crc))| BundledClip {
                key: it.key.clone(),
                codec: e.codec,
                channels: e.channels,
                rate: e.rate,
                frames: e.frames,
                loop_points: e.loop_points,
                offset: 0,
                length: 0,
                extra: e.extra.to_bytes(),
                crc: *crc,
                source_rate: it.source.sample_rate.round() as u32,
                exact_rate: *exact_rate,
            })
            .collect(),
        scenes,
        input_hash: hash,
    };
    let payloads: Vec<&[u8]> = encoded.iter().map(|(e, _, _)| e.data.as_slice()).collect();
    let assemble = Span::begin(tracer, Stage::Assemble, &platform.name);
    let bytes = bundle::write(&mut contents, &payloads);
    drop(assemble);
    let write = Span::begin(tracer, Stage::Write, &platform.name);
    bundle::write_atomic(&path, &bytes).map_err(write_err(&path))?;
    drop(write);
    let loose_written = if opts.loose {
        let _span = Span::begin(tracer, Stage::Loose, &platform.name);
        let enc: Vec<&Encoded> = encoded.iter().map(|(e, _, _)| e).collect();
        loose::write_all(&items, &enc, dir).map_err(|(p, e)| write_err(&p)(e))?
    } else {
        0
    };
    Ok(ExportReport {
        platform: platform.name.clone(),
        bundle: path,
        written: true,
        clips: items.len(),
        memory_bytes: memory,
        usable_bytes,
        degraded,
        loose_written,
    })
}

/// Load `path` and compile it for the platform's rate, recording its clips.
fn compile_one(
    path: &Path,
    platform: &Platform,
    tracer: Option<&Tracer>,
) -> Result<(Behavior, std::sync::Arc<Recording>), ExportError> {
    let what = path.display().to_string();
    let _span = Span::begin(tracer, Stage::Compile, &what);
    let b = Behavior::load(path).map_err(ExportError::Behaviour)?;
    let bank = if b.file.clips_outside_bank {
        Bank::unconfined(b.bank_dir())
    } else {
        Bank::new(b.bank_dir())
    };
    let rec = Recording::new(bank, tracer.cloned());
    let options = CompileOptions {
        sample_rate: f64::from(platform.rate),
        quality: Quality::Draft,
    };
    // Only to check it and find its clips: the bundle holds the source, which
    // whoever plays it compiles again, so the analysis would be thrown away.
    Program::check_from(&b, &options, rec.clone()).map_err(ExportError::Behaviour)?;
    Ok((b, rec))
}

/// Resample (unless the compile already did), mix down, encode. Returns the
/// encoding, the exact rate of its content and the payload's CRC-32 (which the
/// bundle stores).
fn encode_item(
    it: &Item,
    platform_rate: u32,
    opts: &EncodeOptions,
) -> Result<(Encoded, f64, u32), CodecError> {
    let t = it.target;
    let clip = if t.rate == platform_rate {
        it.converted.as_ref().clone()
    } else {
        resample(&it.source, f64::from(t.rate))
    };
    let mut channels = clip.channels;
    if usize::from(t.channels) < channels.len() {
        let n = channels.len() as f32;
        let mono: Vec<f32> = (0..channels[0].len())
            .map(|i| channels.iter().map(|c| c[i]).sum::<f32>() / n)
            .collect();
        channels = vec![mono];
    }
    let planar: Vec<&[f32]> = channels.iter().map(Vec::as_slice).collect();
    let enc = codec::encode(t.codec, &planar, t.rate, clip.loop_points, opts)?;
    // A codec that moves the loop onto its frame grid stretches it: the content's
    // rate moves with it, so the pitch stays.
    let mut exact = clip.sample_rate;
    if let (Some(a), Some(b)) = (clip.loop_points, enc.loop_points) {
        exact *= b.len() as f64 / a.len() as f64;
    }
    let crc = bundle::crc32(&enc.data);
    Ok((enc, exact, crc))
}

/// The hash of everything an export's bytes depend on.
fn input_hash(
    platform: &Platform,
    loaded: &[(Behavior, std::sync::Arc<Recording>)],
    scenes: &[BundledScene],
    items: &[Item],
    opts: &ExportOptions,
) -> u64 {
    let mut h = ContentHash::new();
    h.add(env!("CARGO_PKG_VERSION").as_bytes())
        .add(&bundle::FORMAT_VERSION.to_le_bytes())
        .add(format!("{platform:?}").as_bytes())
        .add(format!("{:?}", opts.encode).as_bytes());
    for (b, _) in loaded {
        h.add(b.name.as_bytes())
            .add(b.path.display().to_string().as_bytes())
            .add(b.source.as_bytes());
    }
    for sc in scenes {
        h.add(sc.name.as_bytes())
            .add(sc.path.as_bytes())
            .add(sc.source.as_bytes())
            .add(format!("{:?}", sc.behaviours).as_bytes());
    }
    for it in items {
        h.add(it.key.as_bytes())
            .add(it.bank_dir.display().to_string().as_bytes())
            .add(format!("{:?} {:?} {}", it.target, it.users, it.source.sample_rate).as_bytes());
        if let Some(LoopPoints { start, end }) = it.source.loop_points {
            h.add(&(start as u64).to_le_bytes())
                .add(&(end as u64).to_le_bytes());
        }
        for ch in &it.source.channels {
            let bytes: Vec<u8> = ch.iter().flat_map(|s| s.to_bits().to_le_bytes()).collect();
            h.add(&bytes);
        }
    }
    h.finish()
}

/// The codec a loose file of `codec` is written as, and its extension.
pub(crate) fn loose_extension(codec: Codec) -> &'static str {
    match codec {
        Codec::PsAdpcm => "vag",
        Codec::DspAdpcm => "dsp",
        Codec::Pcm16 | Codec::Ima | Codec::XboxAdpcm => "wav",
    }
}

#[cfg(feature = "parallel")]
type Pool = Option<rayon::ThreadPool>;
#[cfg(not(feature = "parallel"))]
type Pool = ();

#[cfg(feature = "parallel")]
fn pool(threads: usize) -> Pool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .ok()
}
#[cfg(not(feature = "parallel"))]
fn pool(_threads: usize) -> Pool {}

/// `f` on the pool's threads (rayon's global pool when it could not be built).
#[cfg(feature = "parallel")]
fn in_pool<R: Send>(pool: &Pool, f: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}
#[cfg(not(feature = "parallel"))]
fn in_pool<R: Send>(_pool: &Pool, f: impl FnOnce() -> R + Send) -> R {
    f()
}
