//! Live reload for `play`: a thread watches the behaviour and its clips and
//! recompiles them when they change; the control loop swaps the new program in with
//! a crossfade (`author::crossfade_to`), or prints the errors and plays on.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use animaudio::author::Watch;
use animaudio::{BehaviorError, CompileOptions, Program};

/// How often the files are looked at.
const POLL: Duration = Duration::from_millis(200);

/// The crossfade from the old version to the new, seconds.
pub(crate) const FADE_S: f64 = 0.1;

/// Begin watching `path` (before its first compile, so no change is missed).
pub(crate) fn watch(path: PathBuf, options: CompileOptions) -> Watch {
    Watch::new(path, options)
}

/// Go on watching, with the clips of `program`, on a thread of its own (reading and
/// compiling never holds up the control loop, let alone the audio thread); each
/// change arrives on the returned channel. The thread ends with the receiver.
pub(crate) fn spawn(
    watch: Watch,
    program: &Program,
) -> mpsc::Receiver<Result<Program, BehaviorError>> {
    let (tx, rx) = mpsc::channel();
    let mut watch = watch.track(program);
    std::thread::spawn(move || loop {
        std::thread::sleep(POLL);
        if let Some(result) = watch.poll() {
            if tx.send(result).is_err() {
                return;
            }
        }
    });
    rx
}
