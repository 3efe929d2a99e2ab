//! Rendering from a bundle never allocates: its programs play through the same
//! audio path as a bank's, and the engine's renderer mixes them without allocating.

use crate::alloc_guard::allocations;

use animaudio::bundle::Bundle;
use animaudio::export::{export, ExportOptions};
use animaudio::platform::Platform;
use animaudio::Quality;

use crate::{fixtures, util};

#[test]
fn rendering_from_a_bundle_never_allocates() {
    let dir = util::TempDir::new("alloc-bundle");
    fixtures::write_clips(&dir);
    let paths: Vec<_> = fixtures::behaviours()
        .into_iter()
        .map(|(n, toml)| {
            let p = dir.path(&format!("{n}.toml"));
            std::fs::write(&p, toml).unwrap();
            p
        })
        .collect();
    for platform in ["pc", "ps2", "mobile"] {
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
        for b in bundle.behaviours() {
            let program = bundle.program(&b.name, Quality::Game).unwrap();
            let x = program.param_id("x").unwrap();
            let mut inst = program.instance(5);
            let triggers: Vec<_> = program.triggers().to_vec();
            let ids: Vec<_> = triggers
                .iter()
                .map(|t| program.trigger_id(t).unwrap())
                .collect();
            let mut block = vec![0.0f32; 2 * 256];
            let n = allocations(|| {
                for i in 0..300 {
                    inst.set_param(x, f64::from(i % 100) / 99.0).unwrap();
                    if i % 40 == 0 {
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
                "{platform}/{}: rendering from the bundle allocated {n} times",
                b.name
            );
        }
    }
}
