//! Rendering: instances of compiled programs produce stereo audio in caller-provided
//! buffers; a scenario drives them with automation and triggers, and the offline
//! renderer streams the result into a sink.

mod instance;
mod offline;
mod scenario;
mod sink;
#[cfg(test)]
mod tests;

pub(crate) use instance::peak_of;
pub use instance::{Instance, TriggerError, PARAM_QUEUE, TRIGGER_QUEUE};
pub(crate) use offline::limited;
pub use offline::{
    render, render_offline, render_with, RenderError, RenderOptions, RenderSummary, Trigger,
};
pub use scenario::{Action, Cue, Scenario};
pub use sink::{Sink, SinkError};
