//! Small helpers to call the C interface from Rust as C would.
#![allow(dead_code)]

use std::ffi::CStr;

use animaudio::capi::*;

/// An engine and its renderer, created through the C interface.
pub struct Pair {
    pub engine: *mut AnimaudioEngine,
    pub renderer: *mut AnimaudioRenderer,
}

impl Pair {
    pub fn new(settings: &AnimaudioSettings) -> Self {
        let (mut engine, mut renderer) = (std::ptr::null_mut(), std::ptr::null_mut());
        // SAFETY: valid settings and out-pointers.
        let s = unsafe { animaudio_engine_create(settings, &mut engine, &mut renderer) };
        assert_eq!(s, ANIMAUDIO_OK, "{}", last_error());
        Self { engine, renderer }
    }

    /// Load behaviour text whose bank is relative to `dir`.
    pub fn load_memory(&self, toml: &str, dir: &str) -> Result<AnimaudioProgram, AnimaudioStatus> {
        let mut p = AnimaudioProgram::default();
        // SAFETY: a live engine; (pointer, length) strings; a writable handle.
        let s = unsafe {
            animaudio_load_behavior_memory(
                self.engine,
                toml.as_ptr().cast(),
                toml.len(),
                dir.as_ptr().cast(),
                dir.len(),
                0,
                &mut p,
            )
        };
        if s == ANIMAUDIO_OK {
            Ok(p)
        } else {
            Err(s)
        }
    }

    /// Open a bundle file.
    pub fn open_bundle_file(&self, path: &str) -> Result<AnimaudioBundle, AnimaudioStatus> {
        let mut b = AnimaudioBundle::default();
        // SAFETY: a live engine; a (pointer, length) path; a writable handle.
        let s = unsafe {
            animaudio_open_bundle_file(self.engine, path.as_ptr().cast(), path.len(), &mut b)
        };
        if s == ANIMAUDIO_OK {
            Ok(b)
        } else {
            assert_eq!(
                b,
                AnimaudioBundle::default(),
                "nothing is written on failure"
            );
            Err(s)
        }
    }

    /// Open bundle bytes, named `name` in messages.
    pub fn open_bundle_memory(
        &self,
        bytes: &[u8],
        name: &str,
    ) -> Result<AnimaudioBundle, AnimaudioStatus> {
        let mut b = AnimaudioBundle::default();
        // SAFETY: a live engine; (pointer, length) bytes and name; a writable handle.
        let s = unsafe {
            animaudio_open_bundle_memory(
                self.engine,
                bytes.as_ptr(),
                bytes.len(),
                name.as_ptr().cast(),
                name.len(),
                &mut b,
            )
        };
        if s == ANIMAUDIO_OK {
            Ok(b)
        } else {
            assert_eq!(
                b,
                AnimaudioBundle::default(),
                "nothing is written on failure"
            );
            Err(s)
        }
    }

    /// The names of a bundle's behaviours, through count and name.
    pub fn bundle_names(&self, b: AnimaudioBundle) -> Result<Vec<String>, AnimaudioStatus> {
        let mut n = 0usize;
        // SAFETY: a live engine, a writable count.
        let s = unsafe { animaudio_bundle_behavior_count(self.engine, b, &mut n) };
        if s != ANIMAUDIO_OK {
            return Err(s);
        }
        let mut names = Vec::new();
        for i in 0..n {
            let (mut p, mut len) = (std::ptr::null(), 0usize);
            // SAFETY: a live engine, writable out-parameters.
            let s = unsafe { animaudio_bundle_behavior_name(self.engine, b, i, &mut p, &mut len) };
            if s != ANIMAUDIO_OK {
                return Err(s);
            }
            // SAFETY: a NUL-terminated string owned by the engine, alive while it is.
            let c = unsafe { CStr::from_ptr(p) };
            assert_eq!(c.to_bytes().len(), len, "the length excludes the NUL");
            names.push(c.to_str().unwrap().to_owned());
        }
        Ok(names)
    }

    /// Load one of a bundle's behaviours as a program.
    pub fn load_bundle_behavior(
        &self,
        b: AnimaudioBundle,
        name: &str,
    ) -> Result<AnimaudioProgram, AnimaudioStatus> {
        let mut p = AnimaudioProgram::default();
        // SAFETY: a live engine; a (pointer, length) name; a writable handle.
        let s = unsafe {
            animaudio_load_bundle_behavior(
                self.engine,
                b,
                name.as_ptr().cast(),
                name.len(),
                0,
                &mut p,
            )
        };
        Self::loaded(s, p)
    }

    /// Load a bundle's behaviour choosing how its clips are kept.
    pub fn load_bundle_behavior_with(
        &self,
        b: AnimaudioBundle,
        name: &str,
        decoding: AnimaudioDecoding,
    ) -> Result<AnimaudioProgram, AnimaudioStatus> {
        let mut p = AnimaudioProgram::default();
        // SAFETY: a live engine; a (pointer, length) name; a writable handle.
        let s = unsafe {
            animaudio_load_bundle_behavior_with(
                self.engine,
                b,
                name.as_ptr().cast(),
                name.len(),
                0,
                decoding,
                &mut p,
            )
        };
        Self::loaded(s, p)
    }

    fn loaded(
        s: AnimaudioStatus,
        p: AnimaudioProgram,
    ) -> Result<AnimaudioProgram, AnimaudioStatus> {
        if s == ANIMAUDIO_OK {
            Ok(p)
        } else {
            assert_eq!(
                p,
                AnimaudioProgram::default(),
                "nothing is written on failure"
            );
            Err(s)
        }
    }

    /// Close a bundle.
    pub fn close_bundle(&self, b: AnimaudioBundle) -> Result<(), AnimaudioStatus> {
        // SAFETY: a live engine.
        match unsafe { animaudio_bundle_close(self.engine, b) } {
            ANIMAUDIO_OK => Ok(()),
            s => Err(s),
        }
    }

    pub fn param(
        &self,
        p: AnimaudioProgram,
        name: &str,
    ) -> Result<AnimaudioParam, AnimaudioStatus> {
        let mut id = AnimaudioParam::default();
        // SAFETY: a live engine, a (pointer, length) name, a writable id.
        let s = unsafe {
            animaudio_param_id(self.engine, p, name.as_ptr().cast(), name.len(), &mut id)
        };
        if s == ANIMAUDIO_OK {
            Ok(id)
        } else {
            Err(s)
        }
    }

    pub fn trigger(
        &self,
        p: AnimaudioProgram,
        name: &str,
    ) -> Result<AnimaudioTrigger, AnimaudioStatus> {
        let mut id = AnimaudioTrigger::default();
        // SAFETY: a live engine, a (pointer, length) name, a writable id.
        let s = unsafe {
            animaudio_trigger_id(self.engine, p, name.as_ptr().cast(), name.len(), &mut id)
        };
        if s == ANIMAUDIO_OK {
            Ok(id)
        } else {
            Err(s)
        }
    }

    pub fn start(
        &self,
        p: AnimaudioProgram,
        o: &AnimaudioStartOptions,
    ) -> Result<AnimaudioInstance, AnimaudioStatus> {
        let mut h = AnimaudioInstance::default();
        // SAFETY: a live engine, valid options, a writable handle.
        let s = unsafe { animaudio_start(self.engine, p, o, &mut h) };
        if s == ANIMAUDIO_OK {
            Ok(h)
        } else {
            Err(s)
        }
    }

    pub fn render(&self, out: &mut [f32]) -> AnimaudioStatus {
        // SAFETY: a live renderer and `out.len() / 2` stereo frames of buffer.
        unsafe { animaudio_render(self.renderer, out.as_mut_ptr(), out.len() / 2) }
    }

    pub fn events(&self) -> Vec<AnimaudioEvent> {
        let mut all = Vec::new();
        loop {
            let mut buf = [AnimaudioEvent::default(); 2];
            let mut n = 0;
            // SAFETY: a live engine, two writable events, a writable count.
            let s =
                unsafe { animaudio_poll_events(self.engine, buf.as_mut_ptr(), buf.len(), &mut n) };
            assert_eq!(s, ANIMAUDIO_OK);
            all.extend_from_slice(&buf[..n]);
            if n < buf.len() {
                return all;
            }
        }
    }
}

impl Drop for Pair {
    fn drop(&mut self) {
        // SAFETY: created by `animaudio_engine_create`, destroyed once here.
        unsafe {
            animaudio_engine_destroy(self.engine);
            animaudio_renderer_destroy(self.renderer);
        }
    }
}

/// This thread's last error message.
pub fn last_error() -> String {
    // SAFETY: `animaudio_last_error` returns a NUL-terminated string valid until
    // the next call on this thread; it is copied at once.
    unsafe { CStr::from_ptr(animaudio_last_error()) }
        .to_string_lossy()
        .into_owned()
}

/// Settings for the tests: 48 kHz, a few instances.
pub fn settings() -> AnimaudioSettings {
    AnimaudioSettings {
        max_instances: 16,
        max_voices: 16,
        ..animaudio_settings_default()
    }
}
