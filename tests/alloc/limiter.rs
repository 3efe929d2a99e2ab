//! The output limiter never allocates: `process` and `flush` over loud and quiet
//! input, in odd block sizes, on and off.

use animaudio::{Limiter, LimiterSettings};

use crate::alloc_guard::allocations;
use crate::util;

#[test]
fn the_limiter_never_allocates() {
    for enabled in [true, false] {
        let settings = LimiterSettings {
            enabled,
            ..LimiterSettings::default()
        };
        let mut lim = Limiter::new(48_000.0, 2, &settings);
        // Loud noise (limited), then quiet (released), in blocks of every size.
        let loud = util::noise(2 * 12_000, 1, 3.0);
        let quiet = util::noise(2 * 12_000, 2, 0.1);
        let mut buf = vec![0.0f32; loud.len()];
        let mut tail = vec![0.0f32; 2 * 4096];
        let mut changed = false;
        let n = allocations(|| {
            for input in [&loud, &quiet, &loud] {
                buf.copy_from_slice(input);
                let mut at = 0;
                for block in [1usize, 7, 64, 511, 4096].into_iter().cycle() {
                    if at >= buf.len() {
                        break;
                    }
                    let end = (at + 2 * block).min(buf.len());
                    lim.process(&mut buf[at..end]);
                    at = end;
                }
                changed |= buf != *input;
            }
            lim.flush(&mut tail);
            lim.reset();
        });
        assert_eq!(n, 0, "enabled {enabled}: the limiter allocated {n} times");
        assert_eq!(
            changed, enabled,
            "the limiter did not act (or acted when off)"
        );
    }
}
