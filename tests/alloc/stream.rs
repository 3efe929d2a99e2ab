//! Decoding in the audio path never allocates: programs from bundles of every
//! platform, their clips streamed from the payload, rendered through triggers,
//! loops, seeks (the flow bed's random hand-overs, the crossfader's layers restarting
//! as the drive jumps) and voice stealing (a burst of 40 particles over a cap of 8),
//! at the interpolation tiers with the narrowest and the widest windows.

use crate::alloc_guard::allocations;

use animaudio::bundle::{Bundle, ClipDecoding};
use animaudio::export::{export, ExportOptions};
use animaudio::platform::Platform;
use animaudio::Quality;

use crate::{fixtures, util};

#[test]
fn streaming_from_bundles_never_allocates() {
    let dir = util::TempDir::new("alloc-stream");
    let paths = fixtures::write_behaviours(&dir);
    let mut watched = 0;
    for platform in ["pc", "ps2", "xbox", "gamecube", "mobile"] {
        let out = dir.path(platform);
        export(
            &paths,
            &Platform::builtin(platform).unwrap(),
            &out,
            &ExportOptions::default(),
            &|_, _, _| {},
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let bundle = Bundle::open(out.join("animaudio.bundle")).unwrap();
        let rate = f64::from(bundle.platform().rate);
        for b in bundle.behaviours() {
            for quality in [Quality::Draft, Quality::Reference] {
                let program = bundle
                    .program_with(&b.name, quality, rate, ClipDecoding::Streaming)
                    .unwrap();
                let x = program.param_id("x").unwrap();
                let rpm = program.param_id("rpm").ok();
                let ids: Vec<_> = program
                    .triggers()
                    .iter()
                    .map(|t| program.trigger_id(t).unwrap())
                    .collect();
                let mut inst = program.instance(11);
                let mut block = vec![0.0f32; 2 * 256];
                let n = allocations(|| {
                    for i in 0..600u32 {
                        inst.set_param(x, f64::from(i % 100) / 99.0).unwrap();
                        if let Some(rpm) = rpm {
                            // Jumps across the keys restart layers at new phases.
                            let _ =
                                inst.set_param(rpm, [900.0, 6000.0, 2500.0][i as usize / 50 % 3]);
                        }
                        if i % 30 == 0 {
                            for &t in &ids {
                                let _ = inst.trigger(t, 1.0);
                            }
                        }
                        let frames = [1, 7, 64, 256][i as usize % 4];
                        inst.process(&mut block[..2 * frames]);
                    }
                });
                assert_eq!(
                    n, 0,
                    "{platform}/{} {quality:?}: streaming from the bundle allocated {n} times",
                    b.name
                );
                watched += 1;
            }
        }
    }
    assert_eq!(watched, 5 * 4 * 2);
}
