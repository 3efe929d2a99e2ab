//! Export: behaviours and their clips → one bundle per platform.
//!
//! For each platform, [`export`] compiles every behaviour for the platform's rate
//! (which validates it and finds the clips it uses, and how: one-shot or looped at
//! which points), resamples each clip to the rate it ships at (the profile's, or an
//! override's), mixes it to mono where the profile says so, encodes it with the
//! profile's codec for one-shots or loops — clips in parallel (rayon, feature
//! `parallel`) — checks the memory budget (degrading as the profile allows, or
//! failing with the largest clips and what would fit), and writes the bundle
//! atomically. The inputs are hashed first: when the bundle on disk was exported
//! from the same inputs, nothing is encoded or written. With `loose`, every clip is
//! also written in its platform's own file format (`codec::container`), each file
//! only when its bytes change.
//!
//! A scene file among the inputs brings its emitters' behaviours (each file once,
//! however many emitters or scenes play it, and once if it is also given itself)
//! and is packed too, with the behaviour each emitter plays, so that
//! `scene::CompiledScene::from_bundle` plays it from the bundle.

mod budget;
mod loose;
mod record;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use budget::BudgetError;

use crate::behavior::compile::ClipUse;
use crate::behavior::{Behavior, BehaviorError};
use crate::bundle::{
    self, BundlePlatform, BundledBehavior, BundledClip, BundledScene, ContentHash, Contents,
    BUNDLE_FILE,
};
use crate::clip::{resample, Bank, Clip, LoopPoints};
use crate::codec::{self, Codec, CodecError, EncodeOptions, Encoded};
use crate::platform::{ClipTarget, Platform};
use crate::program::{CompileOptions, Program};
use crate::scene::{Scene, SceneError};
use crate::Quality;
use record::Recording;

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
    let loaded = par_map(&pool, &behaviours, |p| compile_one(p, platform))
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
    let hash = input_hash(platform, &loaded, &scenes, &items, opts);
    let path = dir.join(BUNDLE_FILE);
    let write_err = |path: &Path| {
        let path = path.to_owned();
        move |source| ExportError::Write { path, source }
    };
    std::fs::create_dir_all(dir).map_err(write_err(dir))?;
    let usable_bytes = platform.usable_bytes();
    if bundle::Bundle::is_up_to_date(&path, hash) {
        if let Ok(b) = bundle::Bundle::open(&path) {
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
    }
    let total = items.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    progress(&platform.name, 0, total);
    let encoded = par_map(&pool, &items, |it| {
        let r = encode_item(it, platform.rate, &opts.encode);
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(&platform.name, n, total);
        r.map_err(|source| ExportError::Codec {
            platform: platform.name.clone(),
            clip: it.key.clone(),
            bank: it.bank.clone(),
            source,
        })
    })
    .into_iter()
    .collect::<Result<Vec<_>, _>>()?;
    let memory: u64 = encoded
        .iter()
        .map(|(e, _)| {
            (e.data.len() as u64).div_ceil(u64::from(platform.alignment))
                * u64::from(platform.alignment)
        })
        .sum();
    if memory > usable_bytes {
        // The estimate said it fits and the encoders disagree (a codec rounding up
        // to frames and blocks): report as an overflow, with the exact sizes.
        let exact: Vec<u64> = encoded.iter().map(|(e, _)| e.data.len() as u64).collect();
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
            .map(|(it, (e, exact_rate))| BundledClip {
                key: it.key.clone(),
                codec: e.codec,
                channels: e.channels,
                rate: e.rate,
                frames: e.frames,
                loop_points: e.loop_points,
                offset: 0,
                length: 0,
                extra: e.extra.to_bytes(),
                crc: 0,
                source_rate: it.source.sample_rate.round() as u32,
                exact_rate: *exact_rate,
            })
            .collect(),
        scenes,
        input_hash: hash,
    };
    let payloads: Vec<&[u8]> = encoded.iter().map(|(e, _)| e.data.as_slice()).collect();
    let bytes = bundle::write(&mut contents, &payloads);
    bundle::write_atomic(&path, &bytes).map_err(write_err(&path))?;
    let loose_written = if opts.loose {
        let enc: Vec<&Encoded> = encoded.iter().map(|(e, _)| e).collect();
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
) -> Result<(Behavior, std::sync::Arc<Recording>), ExportError> {
    let b = Behavior::load(path).map_err(ExportError::Behaviour)?;
    let bank = if b.file.clips_outside_bank {
        Bank::unconfined(b.bank_dir())
    } else {
        Bank::new(b.bank_dir())
    };
    let rec = Recording::new(bank);
    let options = CompileOptions {
        sample_rate: f64::from(platform.rate),
        quality: Quality::Draft,
    };
    Program::compile_from(&b, &options, rec.clone()).map_err(ExportError::Behaviour)?;
    Ok((b, rec))
}

/// Resample (unless the compile already did), mix down, encode. Returns the
/// encoding and the exact rate of its content.
fn encode_item(
    it: &Item,
    platform_rate: u32,
    opts: &EncodeOptions,
) -> Result<(Encoded, f64), CodecError> {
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
    Ok((enc, exact))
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

/// `f` over `items`, in order; on the pool's threads with `parallel`.
#[cfg(feature = "parallel")]
fn par_map<T: Sync, R: Send>(pool: &Pool, items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    use rayon::prelude::*;
    match pool {
        Some(p) => p.install(|| items.par_iter().map(&f).collect()),
        None => items.par_iter().map(&f).collect(),
    }
}
#[cfg(not(feature = "parallel"))]
fn par_map<T: Sync, R: Send>(_pool: &Pool, items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    items.iter().map(f).collect()
}
