//! The crossfader algorithm: persistent sounds (engines, crowds, wind) from looped
//! layers keyed on a driving parameter, crossfaded and pitch-tracked in real time.
//!
//! * Layers are grouped in *sets* along an optional second axis (e.g. `load`:
//!   `off` / `on`); within a set they are sorted by `key` on the drive axis.
//! * Between two neighbouring keys both layers sound, with complementary gains from
//!   the crossfade `law`; each is pitch-shifted by `value / key` (pitch-follow).
//! * All pitch-following layers are **phase-locked**: every layer's position is
//!   derived from one shared integral of the drive value, so recordings of one engine
//!   stay in step at every speed instead of drifting apart and comb-filtering. At
//!   compile time each neighbour is aligned to the one below it by cross-correlation
//!   (`align`), and the `auto` law measures how correlated the aligned pair is, per
//!   octave band, and keeps each band's summed power constant for its own
//!   correlation (`bands.rs`: one equaliser over the pair's mix, only while it
//!   crossfades).

mod align;
mod band_eq;
mod bands;
mod layer;
mod program;
mod settings;
mod state;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Arc;

use crate::behavior::algorithm::{
    AlgorithmSettings, CompiledAlgorithm, Described, Rng, RunningAlgorithm,
};
use crate::behavior::compile::{param_index, Compiler};
use crate::diagnostic::{FieldPath, Report};
use crate::interp::Interpolator;
use crate::param::ParamSpec;

pub use program::LayerGain;
pub(crate) use program::{compile, CrossfaderProgram};
pub use settings::{
    CrossfaderSettings, Law, LayerSettings, RouteSettings, RouteTarget, SecondAxis,
};
pub(crate) use state::CrossfaderState;

impl AlgorithmSettings for CrossfaderSettings {
    fn validate(&self, params: &BTreeMap<String, ParamSpec>, at: &FieldPath, r: &mut Report<'_>) {
        self.check(params, at, r);
    }

    fn compile(&self, cx: &mut Compiler<'_>) -> Option<Arc<dyn CompiledAlgorithm>> {
        let index = param_index(cx.params);
        let at = FieldPath::key("crossfader");
        let p = compile(self, &at, &mut cx.loader, &index, &mut cx.report)?;
        Some(Arc::new(p))
    }
}

impl CompiledAlgorithm for CrossfaderProgram {
    fn start(self: Arc<Self>, rng: &mut Rng) -> Box<dyn RunningAlgorithm> {
        Box::new(CrossfaderState::new(self, rng))
    }

    fn describe(&self, cx: &Described<'_>, out: &mut String) {
        describe(self, cx, out);
    }

    fn lists_clips(&self) -> bool {
        false
    }

    fn drive(&self) -> Option<usize> {
        Some(self.drive)
    }

    fn layer_gains(&self, v: f64) -> Vec<LayerGain> {
        self.layer_gains(v)
    }

    fn never_finishes(&self) -> bool {
        true
    }
}

impl RunningAlgorithm for CrossfaderState {
    fn reset(&mut self, rng: &mut Rng) {
        self.restart(rng);
    }

    fn render_period(
        &mut self,
        _now: u64,
        params: &[f64],
        interp: &Interpolator,
        _rng: &mut Rng,
        left: &mut [f32],
        right: &mut [f32],
    ) {
        self.render(params, interp, left, right);
    }

    fn skip(&mut self, _now: u64, params: &[f64], frames: u64) {
        self.advance(params, frames);
    }

    fn is_finished(&self) -> bool {
        false
    }

    fn clone_box(&self) -> Box<dyn RunningAlgorithm> {
        Box::new(self.clone())
    }
}

/// Describe a compiled crossfader (a crossfader behaviour, or a flow's bed).
pub(crate) fn describe(c: &CrossfaderProgram, cx: &Described<'_>, s: &mut String) {
    let drive = &cx.params[c.drive].0;
    let _ = writeln!(
        s,
        "algorithm: crossfader driven by {drive}{}",
        if c.pitch_follow { ", pitch-follow" } else { "" }
    );
    if let Some((p, law)) = &c.axis {
        let _ = writeln!(s, "second axis: {} ({})", cx.params[*p].0, law.describe());
    }
    for set in &c.sets {
        if !set.name.is_empty() {
            let _ = writeln!(s, "set {} (key {}):", set.name, set.key);
        }
        for (j, &li) in set.layers.iter().enumerate() {
            let l = &c.layers[li];
            let src = cx.sources.get(&l.clip.name).map_or("", String::as_str);
            let _ = writeln!(
                s,
                "  key {:>8}  {:<14} loop {} frames  offset {:.1}  rate {}..{}  {}",
                l.key,
                l.clip.name,
                l.loop_frames,
                l.offset,
                l.rate_limits[0],
                l.rate_limits[1],
                src
            );
            if let Some(pair) = set.pairs.get(j) {
                let _ = writeln!(s, "      └ crossfade to next: {}", pair.describe());
                if let (Some(Some(law)), program::PairLaw::Correlated(broadband)) =
                    (set.bands.get(j), pair)
                {
                    let rho: Vec<String> = law
                        .stats
                        .rho(*broadband)
                        .iter()
                        .map(|r| format!("{r:.2}"))
                        .collect();
                    let _ = writeln!(
                        s,
                        "        per octave band (<88 Hz, 125 Hz … 8 kHz, >11 kHz): ρ = {}",
                        rho.join(" ")
                    );
                }
            }
        }
    }
    for r in &c.routes {
        let _ = writeln!(
            s,
            "route: {} → {:?} ({} layers)",
            cx.params[r.param].0,
            r.target,
            r.layers.iter().filter(|&&b| b).count()
        );
    }
}
