//! The integration tests: one binary with a module per area, so the crate is linked
//! once (STYLE.md 16). Run one area with `cargo test --test it -- synth::modal::`.
//!
//! Two areas are binaries of their own because they need their own process:
//! `tests/alloc/` (the allocation proofs of the audio path, in a process where no
//! other test has touched the library first) and `tests/playback/` (sets
//! process-wide environment variables for ALSA; `--features playback`).
//!
//! This binary installs the counting allocator of `tests/alloc_guard` too: the synth
//! models' tests check that `process` never allocates. It counts per thread, so tests
//! running in parallel do not disturb each other's counts.

#[path = "../alloc_guard/mod.rs"]
mod alloc_guard;
mod fixtures;
mod util;

mod algorithms;
mod banks;
mod capi;
mod cli;
mod codec;
mod diagnostics;
mod engine;
mod export;
mod fuzz;
mod hostile;
mod layers;
mod limiter;
mod params;
mod resample;
mod scene;
mod sound;
mod synth;
mod wav;
