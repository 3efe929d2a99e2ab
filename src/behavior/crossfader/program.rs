//! The compiled crossfader: layers sorted into sets, laws resolved per pair of
//! neighbours (the `auto` law from the measured correlation), routes resolved.

use std::sync::Arc;

use super::bands::BandLaw;
use super::layer::LayerProgram;
use super::settings::{CrossfaderSettings, Law, LayerSettings, RouteSettings, RouteTarget};
use crate::behavior::compile::ClipLoader;
use crate::clip::PlaybackClip;
use crate::diagnostic::{FieldPath, Report};
use crate::dsp::filter::FilterKind;
use crate::interp::Interpolation;
use crate::param::Curve;

/// A route resolved at compile time.
#[derive(Debug, Clone)]
pub(crate) struct RouteProgram {
    pub(crate) param: usize,
    pub(crate) target: RouteTarget,
    pub(crate) curve: Curve,
    /// Which layers it applies to.
    pub(crate) layers: Vec<bool>,
}

/// How a pair of neighbours is crossfaded, resolved from the law.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum PairLaw {
    EqualPower,
    EqualGain,
    Curve(Curve),
    /// Power-normalised for correlation ρ.
    Correlated(f64),
}

impl PairLaw {
    /// Gains of the lower and upper neighbour at position `t` in `0..=1`.
    pub(crate) fn gains(&self, t: f64) -> (f64, f64) {
        match self {
            PairLaw::EqualPower => {
                let a = t * std::f64::consts::FRAC_PI_2;
                (a.cos(), a.sin())
            }
            PairLaw::EqualGain => (1.0 - t, t),
            PairLaw::Curve(c) => (c.eval(1.0 - t), c.eval(t)),
            PairLaw::Correlated(rho) => {
                let (a, b) = (1.0 - t, t);
                let p = a * a + b * b + 2.0 * a * b * rho;
                let g = 1.0 / p.sqrt();
                (a * g, b * g)
            }
        }
    }

    pub(crate) fn describe(&self) -> String {
        match self {
            PairLaw::EqualPower => "equal-power".into(),
            PairLaw::EqualGain => "equal-gain".into(),
            PairLaw::Curve(_) => "curve".into(),
            PairLaw::Correlated(rho) => format!("auto (measured ρ = {rho:.2})"),
        }
    }
}

/// One set of layers on the drive axis, sorted by key.
#[derive(Debug, Clone)]
pub(crate) struct SetProgram {
    pub(crate) name: String,
    pub(crate) key: f64,
    /// Layer indices sorted by key.
    pub(crate) layers: Vec<usize>,
    /// Law of each neighbouring pair (`layers.len() − 1` entries).
    pub(crate) pairs: Vec<PairLaw>,
    /// With the `auto` law, each pair's law per band (`bands.rs`): the pair's mix
    /// is equalised so each band keeps its layers' power.
    pub(crate) bands: Vec<Option<BandLaw>>,
}

/// A compiled crossfader.
#[derive(Debug, Clone)]
pub(crate) struct CrossfaderProgram {
    pub(crate) drive: usize,
    pub(crate) axis: Option<(usize, PairLaw)>,
    pub(crate) sets: Vec<SetProgram>,
    pub(crate) layers: Vec<LayerProgram>,
    pub(crate) routes: Vec<RouteProgram>,
    pub(crate) pitch_follow: bool,
    pub(crate) filter: FilterKind,
    pub(crate) filter_q: f32,
    pub(crate) gain: f32,
    pub(crate) sample_rate: f64,
}

/// One layer's crossfade gain at a drive value (see
/// [`Program::layer_gains`](crate::Program::layer_gains)).
#[derive(Debug, Clone, PartialEq)]
pub struct LayerGain {
    /// The layer's clip.
    pub clip: String,
    /// Its set on the second axis (empty without one).
    pub set: String,
    /// Its key on the drive axis.
    pub key: f64,
    /// Its gain (linear, the layer's `gain_db` included).
    pub gain: f64,
}

impl CrossfaderProgram {
    /// Every layer's drive-axis gain at `v`, in layer order: the neighbours' pair
    /// law, as the running state computes it, each set on its own.
    pub(crate) fn layer_gains(&self, v: f64) -> Vec<LayerGain> {
        let mut gains = vec![0.0; self.layers.len()];
        for set in &self.sets {
            let (lo, hi, t) = neighbours(set.layers.iter().map(|&i| self.layers[i].key), v);
            if set.layers.is_empty() {
                continue;
            }
            if lo == hi {
                gains[set.layers[lo]] = 1.0;
            } else {
                let (a, b) = set.pairs[lo].gains(t);
                gains[set.layers[lo]] = a;
                gains[set.layers[hi]] = b;
            }
        }
        self.layers
            .iter()
            .zip(gains)
            .map(|(l, g)| LayerGain {
                clip: l.clip.name.clone(),
                set: self
                    .sets
                    .get(l.set)
                    .map_or_else(String::new, |s| s.name.clone()),
                key: l.key,
                gain: g * f64::from(l.gain),
            })
            .collect()
    }
}

pub(crate) fn db_to_gain(db: f64) -> f64 {
    10f64.powf(db / 20.0)
}

/// Inputs the program builder needs from the compile step.
pub(crate) struct ResolvedLayer {
    pub(crate) clip: Arc<PlaybackClip>,
}

impl CrossfaderProgram {
    /// Build from validated settings and the clips each layer resolved to
    /// (`clips[i]` for `settings.layer[i]`), at `sample_rate`. Without `analyse`,
    /// the layers are neither aligned nor measured (every pair's `auto` law
    /// uncorrelated, no bands): a program only an export's check builds, which
    /// drops it.
    pub(crate) fn build(
        s: &CrossfaderSettings,
        param_index: &dyn Fn(&str) -> usize,
        clips: Vec<ResolvedLayer>,
        sample_rate: f64,
        interpolation: Interpolation,
        analyse: bool,
    ) -> Self {
        let set_names: Vec<(String, f64)> = match &s.second_axis {
            Some(a) => {
                let mut v: Vec<(String, f64)> =
                    a.sets.iter().map(|(n, &k)| (n.clone(), k)).collect();
                v.sort_by(|x, y| x.1.total_cmp(&y.1));
                v
            }
            None => vec![(String::new(), 0.0)],
        };
        let route_pitch: Vec<bool> = (0..s.layer.len())
            .map(|i| {
                s.route
                    .iter()
                    .any(|r| r.target == RouteTarget::Pitch && route_applies(r, &s.layer[i]))
            })
            .collect();
        let layers: Vec<LayerProgram> = s
            .layer
            .iter()
            .zip(clips)
            .enumerate()
            .map(|(i, (l, c))| {
                let loop_frames = c.clip.loop_frames().unwrap_or(c.clip.intro.frames()) as f64;
                LayerProgram {
                    rate_scale: c.clip.sample_rate / sample_rate,
                    clip: c.clip,
                    key: l.key,
                    set: l
                        .set
                        .as_ref()
                        .and_then(|n| set_names.iter().position(|(sn, _)| sn == n))
                        .unwrap_or(0),
                    gain: db_to_gain(l.gain_db) as f32,
                    pan: l.pan as f32,
                    rate_limits: l.rate_limits.unwrap_or(s.rate_limits),
                    loop_frames,
                    offset: 0.0,
                    filtered: s
                        .route
                        .iter()
                        .any(|r| r.target == RouteTarget::Cutoff && route_applies(r, l)),
                    free_running: route_pitch[i],
                }
            })
            .collect();
        let mut program = Self {
            drive: param_index(&s.drive),
            axis: s.second_axis.as_ref().map(|a| {
                let law = match a.law {
                    Law::EqualGain => PairLaw::EqualGain,
                    Law::Curve => PairLaw::Curve(
                        s.law_curve
                            .clone()
                            .unwrap_or_else(|| Curve::linear([0.0, 1.0], [0.0, 1.0])),
                    ),
                    _ => PairLaw::EqualPower,
                };
                (param_index(&a.parameter), law)
            }),
            sets: Vec::new(),
            routes: s
                .route
                .iter()
                .map(|r| RouteProgram {
                    param: param_index(&r.parameter),
                    target: r.target,
                    curve: r.curve.clone(),
                    layers: s.layer.iter().map(|l| route_applies(r, l)).collect(),
                })
                .collect(),
            layers,
            pitch_follow: s.pitch_follow,
            filter: s.filter,
            filter_q: s.filter_q as f32,
            gain: db_to_gain(s.gain_db) as f32,
            sample_rate,
        };
        for (si, (name, key)) in set_names.into_iter().enumerate() {
            let mut idx: Vec<usize> = (0..program.layers.len())
                .filter(|&i| program.layers[i].set == si)
                .collect();
            idx.sort_by(|&a, &b| program.layers[a].key.total_cmp(&program.layers[b].key));
            // The searches in key order: aligning a pair moves its upper layer,
            // which the next pair's search starts from.
            let mut found = Vec::with_capacity(idx.len().saturating_sub(1));
            for w in idx.windows(2) {
                let (lo, hi) = (w[0], w[1]);
                let f = (analyse && (s.align || s.law == Law::Auto)).then(|| {
                    super::align::search(&program.layers[lo], &program.layers[hi], s.pitch_follow)
                });
                if let (true, Some(f)) = (s.align, &f) {
                    program.layers[hi].offset = f.offset;
                }
                found.push(f);
            }
            // Then each pair's law: with the offsets settled, the pairs' spectra and
            // band laws are independent (on every core, with `parallel`).
            let layers = &program.layers;
            let pair = |(w, f): (&[usize], &Option<super::align::Alignment>)| {
                let law = match s.law {
                    Law::EqualPower => PairLaw::EqualPower,
                    Law::EqualGain => PairLaw::EqualGain,
                    Law::Curve => PairLaw::Curve(s.law_curve.clone().expect("validated")),
                    Law::Auto => PairLaw::Correlated(
                        f.as_ref()
                            .map_or(0.0, |a| if s.align { a.best } else { a.at_zero })
                            .clamp(0.0, 1.0),
                    ),
                };
                let band = match (&law, f) {
                    (PairLaw::Correlated(rho), Some(a)) => {
                        let (lo, hi) = (&layers[w[0]], &layers[w[1]]);
                        let spectra =
                            super::align::spectra(lo, hi, a, s.align, sample_rate, interpolation);
                        Some(BandLaw::solve(&spectra, *rho, sample_rate))
                    }
                    _ => None,
                };
                (law, band)
            };
            let (pairs, bands): (Vec<_>, Vec<_>) =
                crate::parallel::par_map(idx.windows(2).zip(&found).collect(), pair)
                    .into_iter()
                    .unzip();
            program.sets.push(SetProgram {
                name,
                key,
                layers: idx,
                pairs,
                bands,
            });
        }
        program
    }
}

fn route_applies(r: &RouteSettings, l: &LayerSettings) -> bool {
    r.set.as_ref().is_none_or(|s| l.set.as_ref() == Some(s))
        && (r.layers.is_empty() || r.layers.contains(&l.clip))
}

/// Find the neighbours of `v` among sorted keys: `(lower index, upper index, t)`.
pub(super) fn neighbours(keys: impl Iterator<Item = f64> + Clone, v: f64) -> (usize, usize, f64) {
    let n = keys.clone().count();
    let mut prev: Option<(usize, f64)> = None;
    for (i, k) in keys.enumerate() {
        if v < k {
            return match prev {
                None => (i, i, 0.0),
                Some((j, kj)) => (j, i, ((v - kj) / (k - kj)).clamp(0.0, 1.0)),
            };
        }
        prev = Some((i, k));
    }
    (n.saturating_sub(1), n.saturating_sub(1), 0.0)
}

/// Compile crossfader settings — a crossfader behaviour, or a flow's bed — loading
/// its layers through `loader`. `None` when a clip failed (reported under `at`).
pub(crate) fn compile(
    s: &CrossfaderSettings,
    at: &FieldPath,
    loader: &mut ClipLoader,
    index: &dyn Fn(&str) -> usize,
    report: &mut Report<'_>,
) -> Option<CrossfaderProgram> {
    let xf_frames = (s.loop_crossfade_ms * 1e-3 * loader.sample_rate).round() as usize;
    let before = report.diagnostics.len();
    let mut layers = Vec::with_capacity(s.layer.len());
    for (i, l) in s.layer.iter().enumerate() {
        let la = at.k("layer").i(i);
        if let Some(clip) = loader.load_loop(&l.clip, l.loop_frames, xf_frames, &la, report) {
            layers.push(ResolvedLayer { clip });
        }
    }
    if report.diagnostics.len() > before {
        return None;
    }
    Some(CrossfaderProgram::build(
        s,
        index,
        layers,
        loader.sample_rate,
        loader.interpolation,
        loader.analyse,
    ))
}
