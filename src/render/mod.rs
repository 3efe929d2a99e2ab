//! Rendering: instances of compiled programs produce stereo audio in caller-provided
//! buffers; the offline renderer drives them with automation.

mod instance;
mod offline;
pub(crate) mod voice;

pub use instance::{Instance, TriggerError, TRIGGER_QUEUE};
pub use offline::{render_offline, RenderError, RenderOptions, Trigger};
pub use voice::{step_for, Voice};

/// Frames per control period. Parameters are smoothed, curves evaluated and gains
/// ramped once per period, on a grid fixed in absolute time — which is what makes
/// output independent of the block sizes a caller asks for.
pub const CONTROL_FRAMES: usize = 64;
