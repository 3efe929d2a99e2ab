//! Loop points, shared by clips and codecs (here, below `clip`, because a codec
//! plays loops and `clip` decodes codecs; `clip` re-exports the type).

/// Loop region of a clip, in frames: `start` inclusive, `end` exclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoopPoints {
    /// First frame of the loop.
    pub start: usize,
    /// One past the last frame of the loop; `start < end <= frames`.
    pub end: usize,
}

impl LoopPoints {
    /// Length of the loop in frames.
    pub fn len(&self) -> usize {
        self.end - self.start
    }

    /// A loop is never empty once validated; this exists for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.end <= self.start
    }
}
