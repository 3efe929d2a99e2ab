//! Rendering: instances of compiled programs produce stereo audio in caller-provided
//! buffers; the offline renderer drives them with automation.

mod instance;
mod offline;

pub use instance::{Instance, TriggerError, TRIGGER_QUEUE};
pub use offline::{render_offline, RenderError, RenderOptions, Trigger};
