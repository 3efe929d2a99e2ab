//! What every algorithm implements, in three steps that match the data flow:
//! its settings (the behaviour file's `[crossfader]`, `[burst]` … table) are
//! validated and compiled ([`AlgorithmSettings`]) into an immutable program shared
//! by every instance ([`CompiledAlgorithm`]), which starts one running state per
//! instance ([`RunningAlgorithm`]).
//!
//! [`Instance`](crate::Instance) owns the running state and calls it once per
//! control period of [`CONTROL_FRAMES`](crate::CONTROL_FRAMES) frames, on a grid
//! fixed in absolute time: first [`begin_period`](RunningAlgorithm::begin_period),
//! then [`trigger`](RunningAlgorithm::trigger) for each trigger due in the period
//! (in time order), then [`render_period`](RunningAlgorithm::render_period).

use std::collections::BTreeMap;
use std::fmt::Debug;
use std::sync::Arc;

use super::compile::Compiler;
use super::particles::Scheduler;
use crate::clip::CONTROL_FRAMES;
use crate::diagnostic::{FieldPath, Report};
use crate::interp::Interpolator;
use crate::param::ParamSpec;

/// The generator every instance draws from (seeded per instance).
pub(crate) type Rng = rand_pcg::Pcg64Mcg;

/// An algorithm's settings table, as a behaviour file gives it.
pub(crate) trait AlgorithmSettings: Debug {
    /// Report every problem with the settings (`at` is the table's path).
    fn validate(&self, params: &BTreeMap<String, ParamSpec>, at: &FieldPath, r: &mut Report<'_>);

    /// Load the clips and build the program; `None` once a problem has been
    /// reported in `cx`. Runs on the control side: it may allocate and read files.
    fn compile(&self, cx: &mut Compiler<'_>) -> Option<Arc<dyn CompiledAlgorithm>>;
}

/// What [`CompiledAlgorithm::describe`] may refer to.
pub(crate) struct Described<'a> {
    /// The behaviour's parameters, in id order.
    pub(crate) params: &'a [(String, ParamSpec)],
    /// Clip name → where it came from.
    pub(crate) sources: &'a BTreeMap<String, String>,
}

/// An algorithm compiled for one behaviour: immutable and shared by its instances.
pub(crate) trait CompiledAlgorithm: Debug + Send + Sync {
    /// A new running state (allocates: control side only). Draws from `rng` exactly
    /// as [`RunningAlgorithm::reset`] does, so a reset instance repeats itself.
    fn start(self: Arc<Self>, rng: &mut Rng) -> Box<dyn RunningAlgorithm>;

    /// A human-readable description for `inspect`.
    fn describe(&self, cx: &Described<'_>, out: &mut String);

    /// Whether `inspect` should list the behaviour's clips after the description
    /// (a crossfader names its clips per layer instead).
    fn lists_clips(&self) -> bool {
        true
    }

    /// The parameter (an index into the program's) that layers are keyed on, for
    /// algorithms with crossfaded layers.
    fn drive(&self) -> Option<usize> {
        None
    }

    /// The drive-axis crossfade gain of every layer at drive value `v` (each set
    /// on its own, before routes): what `inspect --png` draws. Control side only.
    fn layer_gains(&self, _v: f64) -> Vec<super::crossfader::LayerGain> {
        Vec::new()
    }

    /// The trigger (an index into the program's triggers) that is held rather
    /// than fired: pressed with an intensity above 0, released with 0.
    fn hold_trigger(&self) -> Option<usize> {
        None
    }

    /// Whether an instance plays until stopped (a crossfader, a flow) rather than
    /// finishing on its own.
    fn never_finishes(&self) -> bool;
}

/// One instance's running state. Every method is real-time safe: no allocation,
/// locking, blocking or I/O.
pub(crate) trait RunningAlgorithm: Debug + Send {
    /// Back to the state [`CompiledAlgorithm::start`] made, drawing from `rng`
    /// (freshly reseeded by the instance) in the same order.
    fn reset(&mut self, rng: &mut Rng);

    /// Called at the start of every rendered period, before its triggers, with the
    /// period's smoothed parameter values.
    fn begin_period(&mut self, _params: &[f64]) {}

    /// Trigger `id` fires at absolute frame `at` (within the period starting at
    /// `now`), with `intensity` in `0..=1`.
    #[allow(clippy::too_many_arguments)]
    fn trigger(
        &mut self,
        _id: usize,
        _at: u64,
        _now: u64,
        _intensity: f64,
        _params: &[f64],
        _rng: &mut Rng,
    ) {
    }

    /// Render the period `[now, now + left.len())` into planar stereo (the buffers
    /// are zeroed by the caller; add into them).
    #[allow(clippy::too_many_arguments)]
    fn render_period(
        &mut self,
        now: u64,
        params: &[f64],
        interp: &Interpolator,
        rng: &mut Rng,
        left: &mut [f32],
        right: &mut [f32],
    );

    /// [`render_period`](Self::render_period) for period `p` of a block of whole
    /// periods, `left[p·64 .. (p+1)·64]` (the block starts `p` periods before
    /// `now`; zeroed by the caller): what is added there may wait until
    /// [`end_block`](Self::end_block), which follows the block's last period, so a
    /// particle playing steadily through the block is mixed in one kernel call.
    /// The result is the same, bit for bit, as `render_period` period by period.
    #[allow(clippy::too_many_arguments)]
    fn render_block_period(
        &mut self,
        now: u64,
        params: &[f64],
        interp: &Interpolator,
        rng: &mut Rng,
        left: &mut [f32],
        right: &mut [f32],
        p: usize,
    ) {
        let lo = p * CONTROL_FRAMES;
        let hi = lo + CONTROL_FRAMES;
        self.render_period(
            now,
            params,
            interp,
            rng,
            &mut left[lo..hi],
            &mut right[lo..hi],
        );
    }

    /// The end of a block rendered by [`render_block_period`](Self::render_block_period):
    /// whatever waited is added into the block.
    fn end_block(&mut self, _interp: &Interpolator, _left: &mut [f32], _right: &mut [f32]) {}

    /// Let `frames` (whole periods) pass unheard from `now` on, cheaply: a virtual
    /// instance. Clocks move on so that it resumes in place; particles in flight
    /// move through their clips; nothing new is scheduled.
    fn skip(&mut self, now: u64, params: &[f64], frames: u64);

    /// Nothing is left to play (a burst whose particles have all ended).
    fn is_finished(&self) -> bool;

    /// The particle scheduler, for the particle algorithms.
    fn scheduler(&self) -> Option<&Scheduler> {
        None
    }

    /// Where the state's per-period data lives on the heap beyond the state
    /// itself, as (address, bytes) (unused entries have 0 bytes): the engine asks
    /// the CPU to fetch it an instance ahead (a hint: what is computed does not
    /// depend on it).
    fn hot_data(&self) -> [(*const u8, usize); 3] {
        [(std::ptr::null(), 0); 3]
    }

    /// A copy of this state (instances are `Clone`).
    fn clone_box(&self) -> Box<dyn RunningAlgorithm>;
}

impl Clone for Box<dyn RunningAlgorithm> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// The algorithm registry: one line per algorithm, `table => Kind(Settings)`,
/// where `table` is the name a behaviour file uses (`algorithm = "table"` and its
/// `[table]`). It generates [`AlgorithmKind`](super::AlgorithmKind), the file's
/// struct with one optional table per algorithm, and the lookup of the tables;
/// everything else dispatches through the traits above.
macro_rules! algorithms {
    ($( $(#[doc = $doc:literal])* $table:ident => $Kind:ident($Settings:ty) ),* $(,)?) => {
        /// The algorithms a behaviour can use.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
        #[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
        #[serde(rename_all = "kebab-case")]
        pub enum AlgorithmKind {
            $( $(#[doc = $doc])* $Kind, )*
        }

        impl AlgorithmKind {
            /// Every algorithm, in registry order.
            pub const ALL: &'static [AlgorithmKind] = &[$(AlgorithmKind::$Kind),*];

            /// Its name in a behaviour file (`algorithm = "…"`, and its table).
            pub fn name(self) -> &'static str {
                match self {
                    $( AlgorithmKind::$Kind => stringify!($table), )*
                }
            }
        }

        /// A behaviour file as written, after parsing and validation.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
        #[serde(deny_unknown_fields)]
        pub struct BehaviorFile {
            /// Display name; defaults to the file stem.
            #[serde(default)]
            pub name: Option<String>,
            /// Which algorithm renders this behaviour.
            pub algorithm: AlgorithmKind,
            /// Directory of the bank the clips come from, relative to this file.
            pub bank: String,
            /// Let clip names leave the bank (`../other/x`, absolute paths). Default
            /// false: a clip name is a path inside the bank.
            #[serde(default, skip_serializing_if = "std::ops::Not::not")]
            pub clips_outside_bank: bool,
            /// Named parameters the game drives (sorted by name; a parameter's index
            /// in this order is its [`ParamId`](crate::ParamId)).
            #[serde(default)]
            pub parameters: BTreeMap<String, ParamSpec>,
            $(
                #[doc = concat!("Settings of the ", stringify!($table),
                    " algorithm (required when `algorithm = \"", stringify!($table), "\"`).")]
                #[serde(default)]
                pub $table: Option<$Settings>,
            )*
        }

        impl BehaviorFile {
            /// Each algorithm's table, if the file gives it.
            fn tables(&self) -> Vec<(AlgorithmKind, Option<&dyn AlgorithmSettings>)> {
                vec![$(
                    (
                        AlgorithmKind::$Kind,
                        self.$table.as_ref().map(|s| s as &dyn AlgorithmSettings),
                    ),
                )*]
            }
        }
    };
}
pub(crate) use algorithms;
