//! Commands from the control side to the audio side.

use crate::program::{ParamId, TriggerId};
use crate::render::Instance;
use crate::scene::{RunningScene, SceneCommand};

use super::event::InstanceHandle;
use super::voices::Playing;

/// How an instance stops.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum StopMode {
    /// At once, with a declick ramp of [`DECLICK_S`](super::DECLICK_S).
    Immediate,
    /// Over a linear fade of this many seconds.
    Fade(f64),
    /// Let it finish by itself: a held cycle is released and its stop clip plays, a
    /// burst plays out its particles. Behaviours that never finish (crossfaders,
    /// flows) fade over `max_s`; anything still playing after `max_s` seconds is
    /// faded out over the declick time.
    Tail {
        /// Longest tail, in seconds.
        max_s: f64,
    },
}

/// One message to the renderer. `at` is a renderer frame (0 or a past frame: as
/// soon as possible); commands are applied in the order sent, each in the control
/// period containing its frame.
pub(crate) struct Command {
    pub(crate) at: u64,
    pub(crate) kind: CommandKind,
}

pub(crate) enum CommandKind {
    /// Start playing a prepared instance (allocated on the control side).
    Start(Box<Playing>),
    Stop(InstanceHandle, StopMode),
    SetParam {
        handle: InstanceHandle,
        param: ParamId,
        value: f64,
        /// Linear ramp length in frames (0: the parameter's own smoothing only).
        ramp_frames: u64,
    },
    Trigger {
        handle: InstanceHandle,
        trigger: TriggerId,
        intensity: f64,
    },
    SetGain {
        handle: InstanceHandle,
        gain: f32,
        ramp_frames: u64,
    },
    SetMaster {
        gain: f32,
        ramp_frames: u64,
    },
    // ── scenes ──
    /// Play this scene (built on the control side), replacing the current one.
    PlayScene(Box<RunningScene>),
    /// A change to the playing scene.
    Scene(SceneCommand),
}

impl CommandKind {
    /// Starts wait for a control-period boundary, so that every instance renders on
    /// the renderer's own grid (which keeps the engine bit-identical to offline renders).
    pub(crate) fn is_start(&self) -> bool {
        matches!(self, CommandKind::Start(_))
    }
}

/// Memory the audio side is done with, handed back to be dropped off the audio thread.
pub(crate) enum Garbage {
    /// A finished instance: its slot can be reused.
    Finished(Box<Playing>),
    /// A scene replaced by another.
    Scene(Box<RunningScene>),
}

impl Garbage {
    /// The instance whose slot is free again (none for a scene).
    pub(crate) fn handle(&self) -> Option<InstanceHandle> {
        match self {
            Garbage::Finished(p) => Some(p.handle),
            Garbage::Scene(_) => None,
        }
    }
}

/// Only to make sure the instance type crosses threads.
#[allow(dead_code)]
fn assert_send() {
    fn send<T: Send>() {}
    send::<Instance>();
    send::<Command>();
    send::<Garbage>();
    send::<RunningScene>();
}
