//! Compiling a scene: each behaviour compiled once, parameters and triggers
//! resolved, and each emitter's chain decided — which stages it holds, in chain
//! order. Everything that reads files or allocates happens here or in `start`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::behavior::{Behavior, FieldPath};
use crate::bundle::{Bundle, BundleError, BundleFileError, ClipDecoding};
use crate::diagnostic::Diagnostic;
use crate::program::{CompileOptions, ParamId, Program, TriggerId};

use super::file::{BindSource, EffectKind, EffectsFile};
use super::occlusion::Occlusion;
use super::space::{Listener, Vec3};
use super::{Scene, SceneError};

/// An emitter of a [`CompiledScene`] (see [`CompiledScene::emitter_id`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EmitterId(pub(crate) usize);

/// The set of effects an emitter's chain holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Uses(u8);

impl Uses {
    pub(crate) fn with(self, k: EffectKind) -> Self {
        Self(self.0 | 1 << k as u8)
    }
    pub(crate) fn has(self, k: EffectKind) -> bool {
        self.0 & (1 << k as u8) != 0
    }
}

/// Emitter state driving a parameter, resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bind {
    pub(crate) from: BindSource,
    pub(crate) param: ParamId,
    pub(crate) range: [f64; 2],
    pub(crate) to: [f64; 2],
}

impl Bind {
    pub(crate) fn value(&self, x: f64) -> f64 {
        let t = ((x - self.range[0]) / (self.range[1] - self.range[0])).clamp(0.0, 1.0);
        self.to[0] + t * (self.to[1] - self.to[0])
    }
}

#[derive(Debug, Clone)]
pub(crate) struct CompiledEmitter {
    pub(crate) name: String,
    pub(crate) behaviour: String,
    pub(crate) program: Arc<Program>,
    pub(crate) uses: Uses,
    pub(crate) path: Option<Vec<(f64, Vec3)>>,
    pub(crate) position: Vec3,
    pub(crate) velocity: Vec3,
    pub(crate) priority: u8,
    pub(crate) gain: f64,
    pub(crate) send: f64,
    pub(crate) occlusion: Occlusion,
    pub(crate) seed: u64,
    pub(crate) params: Vec<(ParamId, f64)>,
    pub(crate) binds: Vec<Bind>,
    /// `(seconds, trigger, intensity)` in time order.
    pub(crate) triggers: Vec<(f64, TriggerId, f64)>,
}

/// A compiled scene: immutable; start any number of [`RunningScene`](super::RunningScene)s from it.
#[derive(Debug, Clone)]
pub struct CompiledScene {
    pub(crate) name: String,
    pub(crate) rate: f64,
    pub(crate) listener: Listener,
    pub(crate) effects: EffectsFile,
    pub(crate) master_gain: f64,
    pub(crate) max_voices: usize,
    pub(crate) limiter: crate::dsp::limiter::LimiterSettings,
    pub(crate) emitters: Vec<CompiledEmitter>,
}

fn db(x: f64) -> f64 {
    10f64.powf(x / 20.0)
}

impl Scene {
    /// Compile every emitter's behaviour for `options` (each file once) and decide
    /// what each emitter's chain holds.
    ///
    /// # Errors
    /// [`SceneError::Invalid`]: a behaviour that does not load or compile (its own
    /// diagnostics, and one naming the emitter), or a parameter or trigger the
    /// behaviour does not have.
    pub fn compile(&self, options: &CompileOptions) -> Result<CompiledScene, SceneError> {
        self.compile_with(options, |_, file| {
            Behavior::load(file)
                .and_then(|b| Program::compile(&b, options))
                .map_err(|e| e.diagnostics())
        })
    }

    /// [`compile`](Self::compile) with each emitter's program made by `load`
    /// (called with the emitter's index and its behaviour's path, once per
    /// distinct path): from files, or from a bundle.
    fn compile_with(
        &self,
        options: &CompileOptions,
        mut load: impl FnMut(usize, &Path) -> Result<Program, Vec<Diagnostic>>,
    ) -> Result<CompiledScene, SceneError> {
        let mut report = self.report();
        let mut programs: BTreeMap<PathBuf, Arc<Program>> = BTreeMap::new();
        let dir = self.path.parent().map(PathBuf::from).unwrap_or_default();
        let mut emitters = Vec::with_capacity(self.file.emitters.len());
        let mut foreign = Vec::new();
        for (i, e) in self.file.emitters.iter().enumerate() {
            let at = FieldPath::key("emitter").i(i);
            let file = dir.join(&e.behaviour);
            let program = match programs.get(&file) {
                Some(p) => Arc::clone(p),
                None => match load(i, &file) {
                    Ok(p) => {
                        let p = Arc::new(p);
                        programs.insert(file.clone(), Arc::clone(&p));
                        p
                    }
                    Err(err) => {
                        report.error(
                            &at.k("behaviour"),
                            format!("behaviour {} does not load (below)", file.display()),
                        );
                        foreign.extend(err);
                        continue;
                    }
                },
            };
            let mut uses = Uses::default();
            for &k in &e.effects {
                uses = uses.with(k);
            }
            let param = |name: &str| program.param_id(name).ok();
            let known = || {
                program
                    .params()
                    .iter()
                    .map(|(n, _)| n.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let mut params = Vec::new();
            for (name, &v) in &e.params {
                match param(name) {
                    Some(id) => params.push((id, v)),
                    None => report.error(
                        &at.k("params").k(name),
                        format!(
                            "{} has no parameter {name:?} (it has: {})",
                            program.name(),
                            known()
                        ),
                    ),
                }
            }
            let mut binds = Vec::new();
            for (j, b) in e.bind.iter().enumerate() {
                match param(&b.param) {
                    Some(id) => binds.push(Bind {
                        from: b.from,
                        param: id,
                        range: b.range,
                        to: b.to,
                    }),
                    None => report.error(
                        &at.k("bind").i(j).k("param"),
                        format!(
                            "{} has no parameter {:?} (it has: {})",
                            program.name(),
                            b.param,
                            known()
                        ),
                    ),
                }
            }
            let mut triggers = Vec::new();
            for (j, t) in e.trigger.iter().enumerate() {
                let id = match &t.name {
                    Some(n) => program.trigger_id(n).ok(),
                    None => program
                        .triggers()
                        .first()
                        .and_then(|n| program.trigger_id(n).ok()),
                };
                match id {
                    Some(id) => triggers.push((t.at_s, id, t.intensity)),
                    None => report.error(
                        &at.k("trigger").i(j),
                        format!(
                            "{} has no trigger {} (it has: {})",
                            program.name(),
                            t.name
                                .as_deref()
                                .map_or("at all".to_owned(), |n| format!("{n:?}")),
                            program.triggers().join(", ")
                        ),
                    ),
                }
            }
            triggers.sort_by(|a, b| a.0.total_cmp(&b.0));
            emitters.push(CompiledEmitter {
                name: e.name.clone(),
                behaviour: e.behaviour.display().to_string(),
                program,
                uses,
                path: e.path.as_ref().map(|p| {
                    p.iter()
                        .map(|k| (k[0], Vec3::new(k[1], k[2], k[3])))
                        .collect()
                }),
                position: e.position.map_or(Vec3::ZERO, Vec3::from_array),
                velocity: e.velocity.map_or(Vec3::ZERO, Vec3::from_array),
                priority: e.priority,
                gain: db(e.gain_db),
                send: db(e.reverb_send_db),
                occlusion: e.occlusion,
                seed: e.seed.unwrap_or(0x5EED_0000 + i as u64),
                params,
                binds,
                triggers,
            });
        }
        let mut diagnostics = report.diagnostics;
        diagnostics.extend(foreign);
        if !diagnostics.is_empty() {
            return Err(SceneError::Invalid(diagnostics));
        }
        let l = &self.file.listener;
        Ok(CompiledScene {
            name: self.name.clone(),
            rate: options.sample_rate,
            listener: Listener {
                position: Vec3::from_array(l.position),
                forward: Vec3::from_array(l.forward),
                up: Vec3::from_array(l.up),
                velocity: Vec3::from_array(l.velocity),
            },
            effects: self.file.effects,
            master_gain: db(self.file.master.gain_db),
            max_voices: self.file.master.max_voices,
            limiter: self.file.master.limiter,
            emitters,
        })
    }
}

impl CompiledScene {
    /// Compile scene `name` of a bundle (`export SCENE`) against the bundle's own
    /// programs, their clips kept encoded and decoded as they play: the scene as
    /// its file says, each emitter playing the behaviour exported for it.
    ///
    /// # Errors
    /// [`SceneError::Bundle`] when the bundle has no such scene (the message lists
    /// those it has) or its scene table does not match the scene;
    /// [`SceneError::Invalid`] as [`Scene::compile`] (diagnostics name the files it
    /// was exported from).
    pub fn from_bundle(
        bundle: &Bundle,
        name: &str,
        options: &CompileOptions,
    ) -> Result<CompiledScene, SceneError> {
        let bundled = bundle.scene(name)?;
        let scene = Scene::parse(&bundled.source, Path::new(&bundled.path))?;
        if scene.file.emitters.len() != bundled.behaviours.len() {
            return Err(SceneError::Bundle(BundleFileError {
                path: bundle.path().to_owned(),
                error: BundleError::Corrupt(format!(
                    "scene {name:?} has {} emitters, its table in the bundle {}",
                    scene.file.emitters.len(),
                    bundled.behaviours.len()
                )),
            }));
        }
        scene.compile_with(options, |i, _| {
            // Indices were checked against the behaviour table at open.
            let b = &bundle.behaviours()[bundled.behaviours[i] as usize];
            bundle
                .program_with(
                    &b.name,
                    options.quality,
                    options.sample_rate,
                    ClipDecoding::Streaming,
                )
                .map_err(|e| match e.error {
                    BundleError::Behaviour(b) => b.diagnostics(),
                    other => vec![Diagnostic {
                        file: e.path,
                        message: other.to_string(),
                        ..Diagnostic::default()
                    }],
                })
        })
    }
}

/// Estimated cost of each stage per emitter, nanoseconds per frame, in
/// [`EffectKind::ALL`] order (from `bench_scene` on the loaded 2-core
/// development machine, release build, thread CPU time; see README). Pan is
/// about free because a panned emitter is mono from the Doppler stage on.
pub const COST_NS_PER_FRAME: [f64; 6] = [13.8, 1.7, 9.9, 9.1, 0.6, 1.0];

impl CompiledScene {
    /// The scene's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The sample rate it was compiled for.
    pub fn sample_rate(&self) -> f64 {
        self.rate
    }

    /// The listener at the start.
    pub fn listener(&self) -> Listener {
        self.listener
    }

    /// Emitters, in file order.
    pub fn emitter_names(&self) -> impl Iterator<Item = &str> {
        self.emitters.iter().map(|e| e.name.as_str())
    }

    /// An emitter by name.
    pub fn emitter_id(&self, name: &str) -> Option<EmitterId> {
        self.emitters
            .iter()
            .position(|e| e.name == name)
            .map(EmitterId)
    }

    /// An emitter's program (for its parameter and trigger ids).
    pub fn program(&self, id: EmitterId) -> &Program {
        &self.emitters[id.0].program
    }

    /// Replace an emitter's motion by a path of `(seconds, position)` keys
    /// (increasing times; at least one).
    ///
    /// # Errors
    /// [`SceneError::Option`] for an empty path, times out of order, or
    /// non-finite values.
    pub fn set_path(&mut self, id: EmitterId, keys: Vec<(f64, Vec3)>) -> Result<(), SceneError> {
        let ok = !keys.is_empty()
            && keys.len() <= super::MAX_PATH_KEYS
            && keys
                .iter()
                .all(|(t, p)| t.is_finite() && *t >= 0.0 && p.is_finite())
            && keys.windows(2).all(|w| w[1].0 > w[0].0);
        if !ok {
            return Err(SceneError::Option(format!(
                "emitter {}: a path needs 1..={} keys, finite, in increasing time",
                self.emitters[id.0].name,
                super::MAX_PATH_KEYS
            )));
        }
        self.emitters[id.0].path = Some(keys);
        Ok(())
    }

    /// Whether some emitter's chain holds `kind` (only then is it built).
    pub fn uses(&self, kind: EffectKind) -> bool {
        self.emitters.iter().any(|e| e.uses.has(kind))
    }

    /// Estimated cost of the effect stages, in microseconds per second of audio
    /// with every emitter audible (virtual ones cost next to nothing).
    pub fn estimated_effect_us_per_s(&self) -> f64 {
        let per_frame: f64 = self
            .emitters
            .iter()
            .map(|e| {
                EffectKind::ALL
                    .iter()
                    .zip(COST_NS_PER_FRAME)
                    .filter(|(k, _)| e.uses.has(**k))
                    .map(|(_, c)| c)
                    .sum::<f64>()
            })
            .sum();
        let reverb = if self.uses(EffectKind::Reverb) {
            REVERB_NS_PER_FRAME
        } else {
            0.0
        };
        (per_frame + reverb) * self.rate * 1e-3
    }

    /// What will be built, in words: effects built and not built, each emitter's
    /// chain, and the estimated cost.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "scene {}: {} emitters at {} Hz, at most {} voices",
            self.name,
            self.emitters.len(),
            self.rate,
            self.max_voices
        );
        let (built, unused): (Vec<_>, Vec<_>) = EffectKind::ALL
            .iter()
            .filter(|k| self.effects.declares(**k))
            .partition(|k| self.uses(**k));
        let names = |v: &[&EffectKind]| {
            if v.is_empty() {
                "none".to_owned()
            } else {
                v.iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
            }
        };
        let _ = writeln!(s, "  effects built            {}", names(&built));
        let _ = writeln!(s, "  declared, not built      {}", names(&unused));
        if let (Some(d), true) = (self.effects.distance, self.uses(EffectKind::Distance)) {
            let _ = writeln!(
                s,
                "  distance                 {:?}, reference {} m, max {} m, rolloff {}",
                d.model, d.reference_m, d.max_m, d.rolloff
            );
        }
        if let (Some(r), true) = (self.effects.reverb, self.uses(EffectKind::Reverb)) {
            let [lo, mid, hi] = r.rt60_bands();
            let _ = writeln!(
                s,
                "  reverb                   8-line FDN, RT60 {lo:.2} / {mid:.2} / {hi:.2} s (low/mid/high), pre-delay {} ms",
                r.predelay_ms
            );
        }
        for e in &self.emitters {
            let chain: Vec<&str> = EffectKind::ALL
                .iter()
                .filter(|k| e.uses.has(**k))
                .map(|k| k.name())
                .collect();
            let motion = match &e.path {
                Some(p) => format!(
                    "path of {} keys, {}..{} s",
                    p.len(),
                    p[0].0,
                    p[p.len() - 1].0
                ),
                None if e.velocity != Vec3::ZERO => "moving at constant velocity".to_owned(),
                None => "fixed".to_owned(),
            };
            let _ = writeln!(
                s,
                "  emitter {:<16} {} ({}), {}; chain: {}",
                e.name,
                e.behaviour,
                e.program.name(),
                motion,
                if chain.is_empty() {
                    "none (direct)".to_owned()
                } else {
                    chain.join(" → ")
                }
            );
        }
        let l = &self.limiter;
        let _ = writeln!(
            s,
            "  master                   → output limiter {}",
            if l.enabled {
                format!(
                    "at {} dBTP, lookahead {} ms, release {} ms",
                    l.ceiling_dbtp, l.lookahead_ms, l.release_ms
                )
            } else {
                "off (clipped samples counted)".to_owned()
            }
        );
        let _ = writeln!(
            s,
            "  estimated effect cost    {:.0} µs per second of audio with every emitter audible \
             (behaviours not included: `inspect` each)",
            self.estimated_effect_us_per_s()
        );
        s
    }
}

/// Estimated cost of the reverb itself (the 8-line FDN, once per scene),
/// nanoseconds per frame (`bench_scene`: 16 sends cost 1.9 ns per frame each,
/// the FDN's share included).
pub const REVERB_NS_PER_FRAME: f64 = 15.0;
