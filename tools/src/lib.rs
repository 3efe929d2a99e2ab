//! Shared helpers for the animaudio tools.
pub mod fuzz_case;
pub mod measure;
