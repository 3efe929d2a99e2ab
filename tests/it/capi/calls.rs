//! Every refusal of the C interface is an error code with a message, never
//! undefined behaviour: null pointers, bad lengths and alignment, bad settings,
//! stale, zeroed and foreign handles, ids of another program, bad values, a full
//! queue; and events come out in order however small the caller's buffer.

use std::ffi::CStr;

use animaudio::capi::*;

use super::ffi::{last_error, settings, Pair};
use crate::fixtures;
use crate::util;

fn behaviours(dir: &util::TempDir) -> Vec<(&'static str, String)> {
    fixtures::write_clips(dir);
    fixtures::behaviours()
}

#[test]
fn null_pointers_are_refused() {
    let mut p = AnimaudioProgram::default();
    let toml = "algorithm = \"crossfader\"";
    // SAFETY: every pointer is either null (refused) or valid.
    unsafe {
        let s = animaudio_load_behavior_memory(
            std::ptr::null_mut(),
            toml.as_ptr().cast(),
            toml.len(),
            c".".as_ptr(),
            1,
            0,
            &mut p,
        );
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        assert!(last_error().contains("engine"), "{}", last_error());
        let mut engine = std::ptr::null_mut();
        let s = animaudio_engine_create(std::ptr::null(), &mut engine, std::ptr::null_mut());
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        assert!(engine.is_null(), "nothing is written on failure");
        assert_eq!(
            animaudio_render(std::ptr::null_mut(), std::ptr::null_mut(), 4),
            ANIMAUDIO_ERROR_NULL_POINTER
        );
        // Destroying null is allowed.
        animaudio_engine_destroy(std::ptr::null_mut());
        animaudio_renderer_destroy(std::ptr::null_mut());
        assert_eq!(
            animaudio_is_alive(std::ptr::null_mut(), AnimaudioInstance::default()),
            0
        );
    }
    let pair = Pair::new(&settings());
    // SAFETY: a live engine; the null pointers are refused.
    unsafe {
        let s = animaudio_load_behavior_memory(
            pair.engine,
            std::ptr::null(),
            3,
            c".".as_ptr(),
            1,
            0,
            &mut p,
        );
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        let s = animaudio_load_behavior_memory(
            pair.engine,
            toml.as_ptr().cast(),
            toml.len(),
            c".".as_ptr(),
            1,
            0,
            std::ptr::null_mut(),
        );
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        let s = animaudio_render(pair.renderer, std::ptr::null_mut(), 0);
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
        let s = animaudio_poll_events(pair.engine, std::ptr::null_mut(), 4, &mut 0);
        assert_eq!(s, ANIMAUDIO_ERROR_NULL_POINTER);
    }
}

#[test]
fn render_refuses_misaligned_buffers_and_overflowing_lengths() {
    let pair = Pair::new(&settings());
    let mut buf = vec![1.0f32; 2 * 64 + 1];
    // SAFETY: a live renderer; the misaligned pointer and the huge length are
    // refused before anything is written.
    unsafe {
        let misaligned = buf.as_mut_ptr().cast::<u8>().add(1).cast::<f32>();
        assert_eq!(
            animaudio_render(pair.renderer, misaligned, 8),
            ANIMAUDIO_ERROR_MISALIGNED
        );
        assert_eq!(
            animaudio_render(pair.renderer, buf.as_mut_ptr(), usize::MAX / 2 + 1),
            ANIMAUDIO_ERROR_LENGTH
        );
        assert_eq!(
            animaudio_render(pair.renderer, buf.as_mut_ptr(), usize::MAX / 8),
            ANIMAUDIO_ERROR_LENGTH
        );
    }
    assert!(
        buf.iter().all(|&s| s == 1.0),
        "a refused render writes nothing"
    );
    assert_eq!(pair.render(&mut buf[..128]), ANIMAUDIO_OK);
    assert!(
        buf[..128].iter().all(|&s| s == 0.0),
        "silence with nothing playing"
    );
    assert_eq!(buf[128], 1.0, "nothing past 2 * frames floats");
    // SAFETY: a live renderer.
    assert_eq!(
        unsafe { animaudio_renderer_frames_rendered(pair.renderer) },
        64
    );
}

#[test]
fn settings_out_of_range_are_refused() {
    for bad in [
        AnimaudioSettings {
            sample_rate: f64::NAN,
            ..settings()
        },
        AnimaudioSettings {
            sample_rate: 1000.0,
            ..settings()
        },
        AnimaudioSettings {
            max_instances: 0,
            ..settings()
        },
        AnimaudioSettings {
            command_capacity: u32::MAX,
            ..settings()
        },
        AnimaudioSettings {
            quality: 7,
            ..settings()
        },
    ] {
        let (mut e, mut r) = (std::ptr::null_mut(), std::ptr::null_mut());
        // SAFETY: valid pointers.
        let s = unsafe { animaudio_engine_create(&bad, &mut e, &mut r) };
        assert_eq!(s, ANIMAUDIO_ERROR_INVALID_ARGUMENT, "{bad:?}");
        assert!(!last_error().is_empty());
    }
}

#[test]
fn loading_errors_name_the_problem() {
    let dir = util::TempDir::new("capi-load");
    let pair = Pair::new(&settings());
    let base = dir.0.to_str().unwrap();
    let missing = dir.path("nope.toml");
    let missing = missing.to_str().unwrap();
    let mut p = AnimaudioProgram::default();
    // SAFETY: a live engine, a (pointer, length) path, a writable handle.
    let s = unsafe {
        animaudio_load_behavior_file(
            pair.engine,
            missing.as_ptr().cast(),
            missing.len(),
            0,
            &mut p,
        )
    };
    assert_eq!(s, ANIMAUDIO_ERROR_IO);
    assert!(last_error().contains("nope.toml"), "{}", last_error());

    let bad = "algorithm = \"crossfader\"\nbank = \".\"\n[crossfader]\ndrive = \"rpm\"\n";
    assert_eq!(
        pair.load_memory(bad, base),
        Err(ANIMAUDIO_ERROR_INVALID_BEHAVIOR)
    );
    let message = last_error();
    assert!(message.contains("<memory>"), "{message}");

    // Not UTF-8.
    let bytes = b"algorithm = \"\xff\"";
    // SAFETY: as above.
    let s = unsafe {
        animaudio_load_behavior_memory(
            pair.engine,
            bytes.as_ptr().cast(),
            bytes.len(),
            base.as_ptr().cast(),
            base.len(),
            0,
            &mut p,
        )
    };
    assert_eq!(s, ANIMAUDIO_ERROR_INVALID_ARGUMENT);
    assert!(last_error().contains("UTF-8"), "{}", last_error());

    // A clip that is not in the bank.
    let (_, toml) = behaviours(&dir).remove(0);
    let toml = toml.replace("\"low\"", "\"missing\"");
    assert_eq!(
        pair.load_memory(&toml, base),
        Err(ANIMAUDIO_ERROR_INVALID_BEHAVIOR)
    );
    assert!(last_error().contains("missing"), "{}", last_error());
}

#[test]
fn stale_zeroed_and_foreign_handles_are_refused() {
    let dir = util::TempDir::new("capi-handles");
    let all = behaviours(&dir);
    let base = dir.0.to_str().unwrap();
    let pair = Pair::new(&settings());
    let other = Pair::new(&settings());
    let car = pair.load_memory(&all[0].1, base).unwrap();
    let burst = pair.load_memory(&all[1].1, base).unwrap();
    let foreign = other.load_memory(&all[0].1, base).unwrap();
    let defaults = animaudio_start_options_default();

    // A zeroed program handle, and one of another engine.
    assert_eq!(
        pair.start(AnimaudioProgram::default(), &defaults),
        Err(ANIMAUDIO_ERROR_STALE_HANDLE)
    );
    assert_eq!(
        pair.start(foreign, &defaults),
        Err(ANIMAUDIO_ERROR_STALE_HANDLE)
    );
    assert_eq!(
        pair.param(AnimaudioProgram::default(), "x"),
        Err(ANIMAUDIO_ERROR_STALE_HANDLE)
    );

    let h = pair.start(car, &defaults).unwrap();
    let x = pair.param(car, "x").unwrap();
    // Another engine's instance, in the same slot with the same reuse count.
    let theirs = other.start(foreign, &defaults).unwrap();
    assert_eq!(theirs.slot, h.slot);
    // SAFETY: a live engine; handles by value.
    unsafe {
        assert_eq!(
            animaudio_stop(pair.engine, theirs, ANIMAUDIO_STOP_IMMEDIATE, 0.0),
            ANIMAUDIO_ERROR_STALE_HANDLE
        );
        assert_eq!(animaudio_is_alive(pair.engine, theirs), 0);
        assert_eq!(animaudio_is_alive(other.engine, theirs), 1);
    }
    let burst_x = pair.param(burst, "x").unwrap();
    let hit = pair.trigger(burst, "hit").unwrap();
    assert_eq!(pair.param(car, "nope"), Err(ANIMAUDIO_ERROR_UNKNOWN_NAME));
    assert!(
        last_error().contains("rpm"),
        "lists the names: {}",
        last_error()
    );
    assert_eq!(pair.trigger(car, "hit"), Err(ANIMAUDIO_ERROR_UNKNOWN_NAME));

    // SAFETY: a live engine; handles by value.
    unsafe {
        assert_eq!(
            animaudio_set_param(pair.engine, h, x, 0.5, 0.0),
            ANIMAUDIO_OK
        );
        assert_eq!(
            animaudio_set_param(pair.engine, h, burst_x, 0.5, 0.0),
            ANIMAUDIO_ERROR_WRONG_PROGRAM
        );
        assert_eq!(
            animaudio_trigger(pair.engine, h, hit, 1.0),
            ANIMAUDIO_ERROR_WRONG_PROGRAM
        );
        let beyond = AnimaudioParam { index: 99, ..x };
        assert_eq!(
            animaudio_set_param(pair.engine, h, beyond, 0.5, 0.0),
            ANIMAUDIO_ERROR_STALE_HANDLE
        );
        assert_eq!(
            animaudio_set_param(pair.engine, h, x, f64::NAN, 0.0),
            ANIMAUDIO_ERROR_INVALID_VALUE
        );
        assert_eq!(
            animaudio_set_gain(pair.engine, h, -1.0, 0.0),
            ANIMAUDIO_ERROR_INVALID_VALUE
        );
        assert_eq!(
            animaudio_stop(pair.engine, h, 9, 0.0),
            ANIMAUDIO_ERROR_INVALID_ARGUMENT
        );
        let zeroed = AnimaudioInstance::default();
        assert_eq!(
            animaudio_set_param(pair.engine, zeroed, x, 0.5, 0.0),
            ANIMAUDIO_ERROR_STALE_HANDLE
        );
        assert_eq!(animaudio_is_alive(pair.engine, h), 1);
        assert_eq!(
            animaudio_stop(pair.engine, h, ANIMAUDIO_STOP_IMMEDIATE, 0.0),
            ANIMAUDIO_OK
        );
    }
    let mut block = vec![0.0f32; 2 * 1024];
    assert_eq!(pair.render(&mut block), ANIMAUDIO_OK);
    let events = pair.events();
    assert!(
        events.contains(&AnimaudioEvent {
            kind: ANIMAUDIO_EVENT_FINISHED,
            instance: h
        }),
        "{events:?}"
    );
    // The slot is reused under a new generation; the old handle stays stale.
    let again = pair.start(car, &defaults).unwrap();
    assert_eq!(again.slot, h.slot);
    assert_ne!(again.generation, h.generation);
    // SAFETY: as above.
    unsafe {
        assert_eq!(animaudio_is_alive(pair.engine, h), 0);
        assert_eq!(
            animaudio_set_param(pair.engine, h, x, 0.5, 0.0),
            ANIMAUDIO_ERROR_STALE_HANDLE
        );
        assert_eq!(
            animaudio_stop(pair.engine, h, ANIMAUDIO_STOP_FADE, 0.1),
            ANIMAUDIO_ERROR_STALE_HANDLE
        );
        assert_eq!(
            animaudio_set_param(pair.engine, again, x, 0.5, 0.0),
            ANIMAUDIO_OK
        );
    }
}

#[test]
fn a_full_queue_and_small_event_buffers() {
    let dir = util::TempDir::new("capi-queue");
    let all = behaviours(&dir);
    let base = dir.0.to_str().unwrap();
    let pair = Pair::new(&AnimaudioSettings {
        command_capacity: 4,
        ..settings()
    });
    let car = pair.load_memory(&all[0].1, base).unwrap();
    let x = pair.param(car, "x").unwrap();
    let mut handles = Vec::new();
    for _ in 0..3 {
        handles.push(pair.start(car, &animaudio_start_options_default()).unwrap());
    }
    let h = handles[0];
    // SAFETY: a live engine.
    let s = unsafe {
        animaudio_set_param(pair.engine, h, x, 0.1, 0.0);
        animaudio_set_param(pair.engine, h, x, 0.2, 0.0)
    };
    assert_eq!(s, ANIMAUDIO_ERROR_QUEUE_FULL);
    assert!(last_error().contains("full"), "{}", last_error());
    let mut block = vec![0.0f32; 2 * 256];
    assert_eq!(pair.render(&mut block), ANIMAUDIO_OK);
    for &h in &handles {
        // SAFETY: a live engine.
        assert_eq!(
            unsafe { animaudio_stop(pair.engine, h, ANIMAUDIO_STOP_IMMEDIATE, 0.0) },
            ANIMAUDIO_OK
        );
    }
    assert_eq!(pair.render(&mut block), ANIMAUDIO_OK);
    // Three events, fetched two at a time, in order.
    let events = pair.events();
    let finished: Vec<_> = events
        .iter()
        .filter(|e| e.kind == ANIMAUDIO_EVENT_FINISHED)
        .map(|e| e.instance)
        .collect();
    assert_eq!(finished, handles);
    let mut stats = AnimaudioStats::default();
    // SAFETY: a live engine, a writable struct.
    assert_eq!(
        unsafe { animaudio_stats(pair.engine, &mut stats) },
        ANIMAUDIO_OK
    );
    assert_eq!(stats.commands_refused, 1);
    assert_eq!(stats.frames, 512);
}

#[test]
fn status_names_and_version() {
    // SAFETY: static NUL-terminated strings.
    let name = |s| {
        unsafe { CStr::from_ptr(animaudio_status_name(s)) }
            .to_str()
            .unwrap()
    };
    assert_eq!(name(ANIMAUDIO_OK), "ANIMAUDIO_OK");
    assert_eq!(
        name(ANIMAUDIO_ERROR_QUEUE_FULL),
        "ANIMAUDIO_ERROR_QUEUE_FULL"
    );
    assert_eq!(name(ANIMAUDIO_ERROR_POISONED), "ANIMAUDIO_ERROR_POISONED");
    assert_eq!(name(-3), "unknown status");
    // SAFETY: as above.
    let version = unsafe { CStr::from_ptr(animaudio_version()) };
    assert_eq!(version.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
    assert_eq!(animaudio_abi_version(), ANIMAUDIO_ABI_VERSION);
}

#[test]
fn every_status_in_the_header_is_named_by_its_own_name() {
    // A C caller logs `animaudio_status_name(s)`; each code the header defines must
    // come back as its own `#define` name, not "unknown status".
    let header = include_str!("../../../examples/c/animaudio.h");
    let mut seen = 0;
    for line in header.lines() {
        let mut words = line.split_whitespace();
        if let (Some("#define"), Some(name), Some(value)) =
            (words.next(), words.next(), words.next())
        {
            if name == "ANIMAUDIO_OK" || name.starts_with("ANIMAUDIO_ERROR_") {
                let code: AnimaudioStatus = value.parse().unwrap();
                // SAFETY: a static NUL-terminated string.
                let got = unsafe { CStr::from_ptr(animaudio_status_name(code)) };
                assert_eq!(got.to_str().unwrap(), name, "status {code}");
                seen += 1;
            }
        }
    }
    assert_eq!(seen, 18, "the header's status codes");
}
