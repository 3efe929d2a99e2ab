//! The C interface (`src/capi/`), called from Rust as C would call it: the header
//! is current, every refusal is an error code, and the C path renders bit for bit
//! what the Rust engine renders. (The allocation proof of `animaudio_render` is in
//! `tests/alloc/capi.rs`; the C and C++ examples are compiled and run by `.ci/run`.)

mod calls;
mod ffi;
mod header;
mod identity;
