//! The audio path never allocates: a counting global allocator watches
//! `Instance::process`, `set_param` and `reset` through sweeps, steps and silence.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use animaudio::{Behavior, EngineConfig, Program, Quality};

struct Counting;

thread_local! {
    static WATCHING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    // `try_with` so that allocations during thread teardown are ignored.
    let _ = WATCHING.try_with(|w| {
        if w.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note();
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Run `f` and return how many allocator calls it made on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    WATCHING.with(|w| w.set(true));
    f();
    WATCHING.with(|w| w.set(false));
    COUNT.with(Cell::get)
}

#[test]
fn rendering_a_crossfader_never_allocates() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let behavior = Behavior::load(root.join("behaviors/car_engine.toml")).unwrap();
    for quality in [Quality::Draft, Quality::Game, Quality::Reference] {
        let program = Program::compile(
            &behavior,
            &EngineConfig {
                sample_rate: 48_000.0,
                quality,
            },
        )
        .unwrap();
        let rpm = program.param_id("rpm").unwrap();
        let load = program.param_id("load").unwrap();
        let mut inst = program.instance(1);
        let mut block = vec![0.0f32; 2 * 300];
        let n = allocations(|| {
            for i in 0..400 {
                inst.set_param(rpm, 800.0 + 17.0 * f64::from(i)).unwrap();
                inst.set_param(load, f64::from(i % 50) / 49.0).unwrap();
                let frames = [1, 7, 64, 300][i as usize % 4];
                inst.process(&mut block[..2 * frames]);
            }
            inst.set_param(rpm, 7000.0).unwrap();
            inst.set_param(load, 0.0).unwrap();
            inst.process(&mut block);
            assert!(
                inst.set_param(rpm, f64::NAN).is_err(),
                "NaN is refused, without allocating"
            );
            inst.reset();
            inst.process(&mut block);
        });
        assert_eq!(n, 0, "{quality:?}: the audio path allocated {n} times");
    }
}
