//! Events from the audio side back to the control side, and shared counters.

use std::sync::atomic::{AtomicU64, Ordering};

/// A playing instance, as returned by [`Engine::start`](super::Engine::start). The
/// generation makes a handle to a finished instance stale: commands through it are
/// refused, even once its slot has been reused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct InstanceHandle {
    pub(crate) slot: u32,
    pub(crate) generation: u32,
}

/// What the audio side reports.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Event {
    /// The instance finished (stopped and faded, or its tail played out); its
    /// handle is now stale.
    Finished(InstanceHandle),
    /// Over the voice cap, or inaudible: the instance became virtual (it keeps its
    /// clock and costs almost nothing).
    Virtualised(InstanceHandle),
    /// A virtual instance is real again; it resumes where it was.
    Resumed(InstanceHandle),
    /// A trigger could not be delivered (its instance's trigger queue was full).
    TriggerRefused(InstanceHandle),
}

/// Counters shared by both sides (lock-free atomics, read with
/// [`Engine::stats`](super::Engine::stats)).
#[derive(Debug, Default)]
pub(crate) struct SharedStats {
    pub(crate) blocks: AtomicU64,
    pub(crate) frames: AtomicU64,
    pub(crate) commands: AtomicU64,
    pub(crate) events_dropped: AtomicU64,
    pub(crate) real: AtomicU64,
    pub(crate) virtual_: AtomicU64,
    pub(crate) garbage_waiting: AtomicU64,
}

/// A snapshot of the engine's counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub struct EngineStats {
    /// Blocks the renderer has processed.
    pub blocks: u64,
    /// Frames the renderer has produced (its clock).
    pub frames: u64,
    /// Commands the renderer has applied.
    pub commands_applied: u64,
    /// Commands refused because the command ring was full.
    pub commands_refused: u64,
    /// Events lost because the event ring was full.
    pub events_dropped: u64,
    /// Instances rendered in the last block.
    pub real: u64,
    /// Virtual instances in the last block.
    pub virtual_instances: u64,
    /// Finished instances waiting for room on the return ring.
    pub garbage_waiting: u64,
}

impl SharedStats {
    pub(crate) fn snapshot(&self, refused: u64) -> EngineStats {
        let r = |a: &AtomicU64| a.load(Ordering::Relaxed);
        EngineStats {
            blocks: r(&self.blocks),
            frames: r(&self.frames),
            commands_applied: r(&self.commands),
            commands_refused: refused,
            events_dropped: r(&self.events_dropped),
            real: r(&self.real),
            virtual_instances: r(&self.virtual_),
            garbage_waiting: r(&self.garbage_waiting),
        }
    }
}
