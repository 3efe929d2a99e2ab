//! Proofs that the audio path never allocates, under the counting global allocator
//! of `tests/alloc_guard`: `Instance` (crossfader and particle algorithms) and the
//! engine's `Renderer`, and the C interface's `animaudio_render`.
//!
//! A binary of its own, not a module of `tests/it`: a "never allocates" proof is
//! only as good as the first call it watches, so these run in a process where no
//! other test has already warmed the library's lazily built, process-wide state
//! (the sinc table, say). Allocation-proof tests that need nothing else in the
//! process belong here.

#[path = "../alloc_guard/mod.rs"]
mod alloc_guard;
#[path = "../it/capi/ffi.rs"]
mod capi_ffi;
#[path = "../it/fixtures.rs"]
mod fixtures;
#[path = "../it/util.rs"]
mod util;

mod bundle;
mod capi;
mod codec;
mod engine;
mod instance;
mod limiter;
mod scene;
mod stream;
