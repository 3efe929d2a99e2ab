//! Live reload: watch a behaviour file and the clips its program plays, by
//! modification time, and recompile when one changes ([`Watch`]); swap the new
//! program in without a click ([`crossfade_to`]).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use crate::behavior::{Behavior, BehaviorError};
use crate::clip::Bank;
use crate::engine::{Engine, EngineError, InstanceHandle, ProgramId, StartOptions, StopMode};
use crate::program::{CompileOptions, Program};

/// What a file looked like when last polled: modification time and length
/// (`None`: it could not be read).
type Stamp = Option<(SystemTime, u64)>;

fn stamp(path: &Path) -> Stamp {
    let m = std::fs::metadata(path).ok()?;
    Some((m.modified().ok()?, m.len()))
}

/// Watches a behaviour and its clips; [`poll`](Self::poll) recompiles once they
/// have changed and settled. It polls modification times, so it needs no
/// file-system notification and works on every platform and file system.
#[derive(Debug)]
pub struct Watch {
    path: PathBuf,
    options: CompileOptions,
    files: Vec<PathBuf>,
    stamps: Vec<Stamp>,
    changed: Option<Instant>,
    settle: Duration,
}

impl Watch {
    /// Watch `path` (a behaviour), to be recompiled with `options`. Make it before
    /// compiling the first version, so that a change made meanwhile is not missed,
    /// then [`track`](Self::track) the clips that version plays.
    pub fn new(path: impl Into<PathBuf>, options: CompileOptions) -> Self {
        let path = path.into();
        Self {
            stamps: vec![stamp(&path)],
            files: vec![path.clone()],
            path,
            options,
            changed: None,
            settle: Duration::from_millis(150),
        }
    }

    /// Watch the clips `program` (compiled from the behaviour) plays, too.
    pub fn track(mut self, program: &Program) -> Self {
        for f in self.files_of(program).into_iter().skip(1) {
            if !self.files.contains(&f) {
                self.stamps.push(stamp(&f));
                self.files.push(f);
            }
        }
        self
    }

    /// Wait this long after the last change seen before recompiling (editors write
    /// a file in several steps). Default 150 ms.
    pub fn with_settle(mut self, settle: Duration) -> Self {
        self.settle = settle;
        self
    }

    /// The files watched: the behaviour, then its clips.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    fn files_of(&self, program: &Program) -> Vec<PathBuf> {
        let mut files = vec![self.path.clone()];
        if let Ok(b) = Behavior::load(&self.path) {
            let bank = Bank::new(b.bank_dir());
            files.extend(program.clips().map(|c| bank.path_of(c)));
        }
        files
    }

    /// Look at the files: `None` while nothing has changed (or a change is still
    /// settling); once one has, the behaviour recompiled — a new program, or the
    /// problems that keep it from compiling (reported once per change). Reads and
    /// compiles on the calling thread: call it off the audio thread.
    pub fn poll(&mut self) -> Option<Result<Program, BehaviorError>> {
        let now: Vec<Stamp> = self.files.iter().map(|f| stamp(f)).collect();
        if now != self.stamps {
            self.stamps = now;
            self.changed = Some(Instant::now());
        }
        let since = self.changed?;
        if since.elapsed() < self.settle {
            return None;
        }
        self.changed = None;
        let result = Behavior::load(&self.path).and_then(|b| Program::compile(&b, &self.options));
        if let Ok(p) = &result {
            // The new version may play other clips: watch those from now on.
            self.files = self.files_of(p);
            self.stamps = self.files.iter().map(|f| stamp(f)).collect();
        }
        Some(result)
    }
}

/// Swap `old` for an instance of `program` without a click: load it, start it
/// fading in over `fade_s` with `start`'s options, and fade `old` out over the
/// same time (the engine's gain ramps), so the two overlap as one crossfade.
///
/// # Errors
/// [`EngineError`] from loading or starting (the old instance keeps playing), or
/// from stopping the old one.
pub fn crossfade_to(
    engine: &mut Engine,
    old: InstanceHandle,
    program: Program,
    mut start: StartOptions,
    fade_s: f64,
) -> Result<(ProgramId, InstanceHandle), EngineError> {
    let id = engine.load(program, 0)?;
    start.fade_in_s = fade_s;
    let new = engine.start(id, start)?;
    engine.stop(old, StopMode::Fade(fade_s))?;
    Ok((id, new))
}
