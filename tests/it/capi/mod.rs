//! The C interface (`src/capi/`), called from Rust as C would call it: the header
//! is current, every refusal is an error code, and the C path renders bit for bit
//! what the Rust engine renders, from a behaviour file or from a bundle (opened
//! from a file or from memory; a damaged one is refused by code and message). (The allocation proof of `animaudio_render` is in
//! `tests/alloc/capi.rs`; the C and C++ examples are compiled and run by `.ci/run`.)

mod bundle;
mod calls;
mod ffi;
mod header;
mod identity;
