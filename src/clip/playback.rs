//! Playback layout (stub).
