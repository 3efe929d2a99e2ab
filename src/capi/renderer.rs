//! The audio-thread entry points: rendering never allocates, locks or blocks.

use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::engine::Renderer;

use super::*;

/// The audio side of an engine (opaque): owned by the audio thread.
pub struct AnimaudioRenderer {
    renderer: Renderer,
    /// A render panicked: it renders silence from then on.
    poisoned: bool,
}

impl AnimaudioRenderer {
    pub(super) fn boxed(renderer: Renderer) -> *mut AnimaudioRenderer {
        Box::into_raw(Box::new(AnimaudioRenderer {
            renderer,
            poisoned: false,
        }))
    }
}

/// Render `frames` frames of interleaved stereo (`2 * frames` floats: left,
/// right, left, ...) into `out`, overwriting it. Any block size; the output does
/// not depend on it. Audio thread; real-time safe: it never allocates, locks,
/// blocks or does I/O, and it does not set `animaudio_last_error`.
///
/// Returns `ANIMAUDIO_ERROR_NULL_POINTER` for a null renderer or buffer,
/// `ANIMAUDIO_ERROR_MISALIGNED` for a buffer not aligned for `float`,
/// `ANIMAUDIO_ERROR_LENGTH` if `2 * frames` floats overflow the address space (the
/// buffer is then untouched), and `ANIMAUDIO_ERROR_PANIC` or
/// `ANIMAUDIO_ERROR_POISONED` with the buffer silenced.
///
/// # Safety
/// `renderer` is null or from `animaudio_engine_create`, not destroyed and used by
/// no other thread during the call; `out` points to `2 * frames` writable floats.
#[no_mangle]
pub unsafe extern "C" fn animaudio_render(
    renderer: *mut AnimaudioRenderer,
    out: *mut f32,
    frames: usize,
) -> AnimaudioStatus {
    if renderer.is_null() || out.is_null() {
        return ANIMAUDIO_ERROR_NULL_POINTER;
    }
    if !out.is_aligned() {
        return ANIMAUDIO_ERROR_MISALIGNED;
    }
    let Some(len) = frames
        .checked_mul(2)
        .filter(|&n| n <= isize::MAX as usize / std::mem::size_of::<f32>())
    else {
        return ANIMAUDIO_ERROR_LENGTH;
    };
    // SAFETY: non-null, aligned, and (the caller's promise) `len` writable floats,
    // a size that does not overflow `isize`; nothing else uses them during the call.
    let out = unsafe { std::slice::from_raw_parts_mut(out, len) };
    // SAFETY: non-null and (the caller's promise) a live renderer used by this
    // thread alone.
    let r = unsafe { &mut *renderer };
    if r.poisoned {
        out.fill(0.0);
        return ANIMAUDIO_ERROR_POISONED;
    }
    // No panic is expected here (the path is tested); if one happens, it must not
    // unwind into C. Catching it costs nothing until then.
    match catch_unwind(AssertUnwindSafe(|| r.renderer.process(out))) {
        Ok(()) => ANIMAUDIO_OK,
        Err(_) => {
            r.poisoned = true;
            out.fill(0.0);
            ANIMAUDIO_ERROR_PANIC
        }
    }
}

/// Frames this renderer has produced so far (0 for null). Audio thread (or any
/// thread while it is not rendering); real-time safe.
///
/// # Safety
/// `renderer` is null or a live renderer not being used by another thread.
#[no_mangle]
pub unsafe extern "C" fn animaudio_renderer_frames_rendered(
    renderer: *const AnimaudioRenderer,
) -> u64 {
    // SAFETY: null or a live renderer (the caller's promise).
    unsafe { renderer.as_ref() }.map_or(0, |r| r.renderer.frames_rendered())
}

/// Destroy a renderer (null is ignored), freeing the instances still playing.
/// Call it once the audio stream no longer renders, outside the audio callback
/// (it frees memory). Any thread.
///
/// # Safety
/// `renderer` is null or from `animaudio_engine_create`, not yet destroyed and not
/// in use; it is not used again.
#[no_mangle]
pub unsafe extern "C" fn animaudio_renderer_destroy(renderer: *mut AnimaudioRenderer) {
    if renderer.is_null() {
        return;
    }
    // SAFETY: created by `Box::into_raw` in `AnimaudioRenderer::boxed` and, by the
    // caller's promise, not destroyed before nor used after.
    let boxed = unsafe { Box::from_raw(renderer) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(boxed)));
}
