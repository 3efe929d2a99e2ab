//! Shared helpers for the animaudio tools.
