//! `animaudio_render`, the C interface's audio-thread entry point, never
//! allocates: every algorithm is loaded from memory, started, swept, triggered,
//! virtualised by the voice cap, re-gained and stopped through the C functions,
//! and each render (and each refused render) runs under the counting allocator.

use animaudio::capi::*;

use crate::alloc_guard::allocations;
use crate::capi_ffi::{last_error, Pair};
use crate::fixtures;
use crate::util;

#[test]
fn the_c_render_entry_point_never_allocates() {
    let dir = util::TempDir::new("capi-noalloc");
    fixtures::write_clips(&dir);
    let base = dir.0.to_str().unwrap();
    let pair = Pair::new(&AnimaudioSettings {
        max_instances: 32,
        max_voices: 3,
        event_capacity: 2,
        ..animaudio_settings_default()
    });
    let mut loaded = Vec::new();
    for (_, toml) in fixtures::behaviours() {
        let p = pair
            .load_memory(&toml, base)
            .unwrap_or_else(|_| panic!("{}", last_error()));
        let x = pair.param(p, "x").unwrap();
        let triggers: Vec<_> = ["hit", "fire", "step"]
            .iter()
            .filter_map(|t| pair.trigger(p, t).ok())
            .collect();
        loaded.push((p, x, triggers));
    }
    let mut block = vec![0.0f32; 2 * 512];
    let (mut total, mut finished, mut virtualised) = (0, 0, 0);
    let mut handles = Vec::new();
    for round in 0..200u64 {
        if round % 25 == 0 {
            for (k, (p, ..)) in loaded.iter().enumerate() {
                let opts = AnimaudioStartOptions {
                    seed: round + k as u64,
                    use_seed: 1,
                    ..animaudio_start_options_default()
                };
                if let Ok(h) = pair.start(*p, &opts) {
                    handles.push((h, k));
                }
            }
        }
        for (n, &(h, k)) in handles.iter().enumerate() {
            let (_, x, triggers) = &loaded[k];
            let v = ((round + n as u64) % 37) as f64 / 36.0;
            let mut now = 0;
            // SAFETY: a live engine; handles by value; a writable frame count.
            unsafe {
                animaudio_set_param(pair.engine, h, *x, v, 0.02 * (round % 2) as f64);
                animaudio_frames_rendered(pair.engine, &mut now);
                for (i, &t) in triggers.iter().enumerate() {
                    animaudio_trigger_at(pair.engine, h, t, now + 100 + 13 * i as u64, 0.7);
                }
                if round % 7 == 0 {
                    animaudio_set_gain(pair.engine, h, [1.0, 0.0, 0.5][n % 3], 0.01);
                }
            }
        }
        if round % 25 == 20 {
            for (n, (h, _)) in handles.drain(..).enumerate() {
                let mode = [
                    ANIMAUDIO_STOP_IMMEDIATE,
                    ANIMAUDIO_STOP_FADE,
                    ANIMAUDIO_STOP_TAIL,
                ][n % 3];
                // SAFETY: a live engine.
                unsafe { animaudio_stop(pair.engine, h, mode, 0.05) };
            }
        }
        let frames = [240, 1, 7, 64, 256, 512][round as usize % 6];
        let out = block.as_mut_ptr();
        total += allocations(|| {
            // SAFETY: a live renderer and `frames` stereo frames of buffer; the
            // refused calls (null, misaligned, overflowing) write nothing.
            unsafe {
                assert_eq!(animaudio_render(pair.renderer, out, frames), ANIMAUDIO_OK);
                animaudio_render(pair.renderer, std::ptr::null_mut(), frames);
                animaudio_render(pair.renderer, out.cast::<u8>().add(2).cast(), frames);
                animaudio_render(pair.renderer, out, usize::MAX);
            }
        });
        for e in pair.events() {
            match e.kind {
                ANIMAUDIO_EVENT_FINISHED => finished += 1,
                ANIMAUDIO_EVENT_VIRTUALISED => virtualised += 1,
                _ => {}
            }
        }
    }
    assert_eq!(total, 0, "animaudio_render allocated {total} times");
    assert!(
        finished > 10 && virtualised > 0,
        "finished {finished}, virtualised {virtualised}"
    );
}
