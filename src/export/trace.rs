//! Where an export spends its time: each stage tells a [`Tracer`] when it begins
//! and ends on which thread, so that a benchmark (`bench_export --trace`) can draw
//! the timeline, find the stages the threads wait for and the longest chain. The
//! export's output does not depend on it; with no tracer nothing is called.

use std::fmt;
use std::sync::Arc;

/// A stage of an export.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[non_exhaustive]
pub enum Stage {
    /// A behaviour loaded (parsed, validated) and compiled for the platform's rate;
    /// its clips' loading and resampling are inside it as [`Stage::Resample`].
    Compile,
    /// A clip loaded from its bank and resampled to the platform's rate (inside a
    /// compile).
    Resample,
    /// The clip list and memory budget (serial).
    Plan,
    /// The hash of every input, which says whether the bundle is up to date
    /// (serial).
    Hash,
    /// One clip resampled to its own rate where that differs, mixed down and
    /// encoded.
    Encode,
    /// The bundle's bytes: layout, checksums, serialisation (serial).
    Assemble,
    /// The bundle written to disk and synced (serial).
    Write,
    /// The loose files.
    Loose,
}

/// What a [`Tracer`] calls: `(stage, what, begins)`.
pub type TraceFn = dyn Fn(Stage, &str, bool) + Send + Sync;

/// Receives `(stage, what, begins)`: `begins` is true as the stage begins on the
/// calling thread, false as it ends there; `what` names the behaviour or clip (or
/// the platform for the serial stages).
#[derive(Clone)]
pub struct Tracer(pub Arc<TraceFn>);

impl fmt::Debug for Tracer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Tracer")
    }
}

/// Ends its stage when dropped, so an early return (`?`) still closes it.
pub(crate) struct Span<'a> {
    tracer: Option<&'a Tracer>,
    stage: Stage,
    what: &'a str,
}

impl<'a> Span<'a> {
    pub(crate) fn begin(tracer: Option<&'a Tracer>, stage: Stage, what: &'a str) -> Self {
        if let Some(t) = tracer {
            (t.0)(stage, what, true);
        }
        Self {
            tracer,
            stage,
            what,
        }
    }
}

impl Drop for Span<'_> {
    fn drop(&mut self) {
        if let Some(t) = self.tracer {
            (t.0)(self.stage, self.what, false);
        }
    }
}
