//! Finding a behaviour's clips: it is compiled for the platform's rate with a clip
//! source that loads from its bank and records every clip it asks for, and how.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use super::trace::{Span, Stage, Tracer};
use crate::behavior::compile::{load_from_bank, ClipLoadError, ClipStore, ClipUse};
use crate::clip::{resample, Bank, Clip};

/// One clip a behaviour asked for, as its bank holds it (loop applied or dropped).
#[derive(Debug, Clone)]
pub(crate) struct Asked {
    pub(crate) how: ClipUse,
    pub(crate) clip: Clip,
    /// `clip` resampled to the platform's rate (the compile needs it; the export
    /// reuses it for every clip that ships at that rate).
    pub(crate) converted: Arc<Clip>,
}

/// A bank that remembers what was loaded from it.
pub(crate) struct Recording {
    pub(crate) bank: Bank,
    pub(crate) asked: Mutex<BTreeMap<String, Asked>>,
    tracer: Option<Tracer>,
}

impl Recording {
    pub(crate) fn new(bank: Bank, tracer: Option<Tracer>) -> Arc<Self> {
        Arc::new(Self {
            bank,
            asked: Mutex::new(BTreeMap::new()),
            tracer,
        })
    }

    /// The bank's directory.
    pub(crate) fn dir(&self) -> PathBuf {
        self.bank.dir().to_owned()
    }

    /// Everything asked for, by bundle key.
    pub(crate) fn take(&self) -> BTreeMap<String, Asked> {
        std::mem::take(&mut *self.asked.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

impl ClipStore for Recording {
    fn load(&self, name: &str, how: ClipUse, rate: f64) -> Result<(Clip, bool), ClipLoadError> {
        let _span = Span::begin(self.tracer.as_ref(), Stage::Resample, name);
        let clip = load_from_bank(&self.bank, name, how)?;
        let converted = Arc::new(resample(&clip, rate));
        self.asked
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .entry(how.key(name))
            .or_insert_with(|| Asked {
                how,
                clip,
                converted: converted.clone(),
            });
        Ok((Arc::unwrap_or_clone(converted), true))
    }

    fn describe(&self, name: &str, clip: &Clip) -> String {
        self.bank.describe(name, clip)
    }
}
