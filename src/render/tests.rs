//! Block-wise rendering (`Instance::render_block_period` + `end_block`, what the
//! engine's `Renderer` uses) against period-wise rendering (`Instance::process`):
//! the same bits, with particles starting, ending, being stolen and fading, and
//! parameters moving.

use crate::behavior::particles::HELD_VOICE_PERIODS;
use crate::clip::CONTROL_FRAMES;
use crate::{Behavior, CompileOptions, Program, Quality};

/// Periods per block, as the engine's renderer takes them at most.
const PERIODS: usize = 8;

/// [`unfiltered`] rain with at most 8 drops at once: a downpour steals all the time.
fn unfiltered_capped(text: &str) -> String {
    unfiltered(text).replace("max_particles = 48", "max_particles = 8")
}

/// A demo behaviour, its text through `edit` first.
fn program(name: &str, edit: Edit, quality: Quality) -> Program {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let path = root.join("behaviors").join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).expect("a demo behaviour");
    let behavior = Behavior::parse(&edit(&text), &path).expect("parses");
    Program::compile(
        &behavior,
        &CompileOptions {
            sample_rate: 48_000.0,
            quality,
        },
    )
    .expect("compiles")
}

/// A change made to a demo's text before it is compiled.
type Edit = fn(&str) -> String;

/// Rain's drops without their low-pass: a dense flow (up to 300 drops a second
/// over a bed, 48 at most at once, the quietest stolen) whose particles can be held.
fn unfiltered(text: &str) -> String {
    let lines = text.lines().filter(|l| !l.starts_with("lowpass_hz"));
    lines.collect::<Vec<_>>().join("\n")
}

/// `blocks` blocks of `PERIODS` periods from a new instance, every parameter swept
/// (a new target every few blocks, some jumping between them), every trigger fired
/// off the period grid now and then; block-wise if `blockwise`, else through
/// `process` in pieces of 37 frames (off the grid, so periods are split).
fn render(program: &Program, blocks: usize, blockwise: bool) -> Vec<f32> {
    let mut inst = program.instance(5);
    let frames = PERIODS * CONTROL_FRAMES;
    let mut out = Vec::with_capacity(2 * frames * blocks);
    let mut block = vec![0.0f32; 2 * frames];
    let triggers = program.triggers().to_vec();
    for b in 0..blocks {
        for (i, (_, spec)) in program.params().iter().enumerate() {
            if (b + 3 * i) % 5 == 0 {
                let x = ((b * 37 + i * 11) % 101) as f64 / 100.0;
                let v = spec.min + (spec.max - spec.min) * x;
                inst.set_param(crate::ParamId(i), v).unwrap();
            }
        }
        for (k, t) in triggers.iter().enumerate() {
            if (b + 7 * k) % 23 == 0 {
                let id = program.trigger_id(t).unwrap();
                let at = inst.frames_rendered() + 100 + 61 * k as u64;
                // Now and then 0: a hold trigger's release.
                let intensity = if (b / 23 + k) % 3 == 2 {
                    0.0
                } else {
                    0.4 + 0.1 * (b % 6) as f64
                };
                inst.trigger_at(id, at, intensity).unwrap();
            }
        }
        if blockwise {
            let (l, r) = block.split_at_mut(frames);
            l.fill(0.0);
            r.fill(0.0);
            for p in 0..PERIODS {
                inst.render_block_period(l, r, p);
            }
            inst.end_block(l, r);
            for (a, b) in l.iter().zip(r.iter()) {
                out.extend([*a, *b]);
            }
        } else {
            for piece in block.chunks_mut(2 * 37) {
                inst.process(piece);
            }
            out.extend_from_slice(&block);
        }
    }
    out
}

/// Every particle demo at every tier (and rain without its low-pass): block-wise is
/// period-wise, bit for bit; and where particles are unfiltered the block-wise path
/// did hold steady voices over several periods (else this would compare the
/// period-wise path with itself).
#[test]
fn blockwise_rendering_is_periodwise_bit_for_bit() {
    let same = |t: &str| t.to_string();
    let demos: [(&str, Edit, bool); 7] = [
        ("rain", same, false),
        ("rain", unfiltered, true),
        ("forest", same, false),
        ("footsteps", same, true),
        ("machine_gun", same, true),
        ("glass_shatter", same, true),
        ("explosion", same, false),
    ];
    for (name, edit, holds) in demos {
        for quality in [Quality::Draft, Quality::Game, Quality::Reference] {
            let program = program(name, edit, quality);
            let want = render(&program, 120, false);
            HELD_VOICE_PERIODS.with(|c| c.set(0));
            let got = render(&program, 120, true);
            let held = HELD_VOICE_PERIODS.with(|c| c.get());
            let rms = (want.iter().map(|x| x * x).sum::<f32>() / want.len() as f32).sqrt();
            assert!(rms > 1e-4, "{name} {quality:?}: silent ({rms})");
            if holds {
                assert!(held > 200, "{name} {quality:?}: {held} voice-periods held");
            }
            let first = want
                .iter()
                .zip(&got)
                .position(|(a, b)| a.to_bits() != b.to_bits());
            assert_eq!(first, None, "{name} {quality:?}: first differing sample");
        }
    }
}

/// Particles end, are stolen and fade while others are held (a steal or a start
/// ends a hold mid-block), in a dense flow and in bursts over their cap, and the
/// block-wise render still matches.
#[test]
fn blockwise_rendering_survives_stealing_and_endings() {
    let same = |t: &str| t.to_string();
    for (name, edit, param) in [
        ("rain", unfiltered_capped as Edit, "intensity"),
        ("glass_shatter", same, ""),
    ] {
        let program = program(name, edit, Quality::Game);
        let run = |blockwise: bool| {
            let mut inst = program.instance(9);
            let frames = PERIODS * CONTROL_FRAMES;
            let (mut l, mut r) = (vec![0.0f32; frames], vec![0.0f32; frames]);
            let mut block = vec![0.0f32; 2 * frames];
            let mut out = Vec::new();
            for b in 0..400u64 {
                if let Ok(id) = program.param_id(param) {
                    // A downpour and a drizzle in turn, past the smoothing.
                    if b % 60 == 0 {
                        inst.jump_param(id, if b % 120 == 0 { 1.0 } else { 0.1 })
                            .unwrap();
                    }
                    inst.set_param(id, if b % 120 < 60 { 1.0 } else { 0.1 })
                        .unwrap();
                }
                if let Some(t) = program.triggers().first() {
                    if b % 9 == 0 {
                        let id = program.trigger_id(t).unwrap();
                        let at = inst.frames_rendered() + 3 * b % 500;
                        inst.trigger_at(id, at, 1.0).unwrap();
                    }
                }
                if blockwise {
                    l.fill(0.0);
                    r.fill(0.0);
                    for p in 0..PERIODS {
                        inst.render_block_period(&mut l, &mut r, p);
                    }
                    inst.end_block(&mut l, &mut r);
                    out.extend(l.iter().zip(&r).flat_map(|(a, b)| [*a, *b]));
                } else {
                    inst.process(&mut block);
                    out.extend_from_slice(&block);
                }
            }
            (out, inst.particle_counts())
        };
        let (want, counts) = run(false);
        HELD_VOICE_PERIODS.with(|c| c.set(0));
        let (got, got_counts) = run(true);
        let held = HELD_VOICE_PERIODS.with(|c| c.get());
        let (started, stolen, _) = counts;
        assert!(
            started > 300 && stolen > 20,
            "{name}: started {started}, stolen {stolen}"
        );
        assert!(held > 1000, "{name}: {held} voice-periods held");
        assert_eq!(got_counts, counts, "{name}");
        let first = want
            .iter()
            .zip(&got)
            .position(|(a, b)| a.to_bits() != b.to_bits());
        assert_eq!(first, None, "{name}: first differing sample");
    }
}

/// Particles at rate 1 that end exactly on a period boundary: the period a voice
/// ends in reorders the voices after it (its place goes to the last one), so a
/// hold must stop before that period, not after it. At rate 1 a particle started
/// `o` frames into a period ends on a boundary when its length plus `o` is a
/// multiple of 64: one in 64 of a burst's particles, here some hundreds.
#[test]
fn blockwise_rendering_stops_a_hold_before_a_voice_ends() {
    let dir = std::env::temp_dir().join(format!("animaudio-blockwise-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (i, len) in [1000usize, 1733, 2400, 3111].into_iter().enumerate() {
        let x: Vec<f32> = (0..len)
            .map(|n| 0.3 * ((n * (i + 3)) as f32 * 0.05).sin())
            .collect();
        let bytes =
            crate::clip::encode_wav(&x, 1, 48_000, crate::clip::SampleFormat::Float32).unwrap();
        std::fs::write(dir.join(format!("c{i}.wav")), bytes).unwrap();
    }
    let path = dir.join("b.toml");
    let text = "algorithm = \"burst\"\nbank = \".\"\n[burst]\nmax_particles = 32\n\
                count = { to = [24.0, 24.0] }\n[burst.pool]\nclips = [\"c0\", \"c1\", \"c2\", \"c3\"]\n\
                gain_db = [-12.0, 0.0]\npan = [-1.0, 1.0]\n";
    let behavior = Behavior::parse(text, &path).unwrap();
    let program = Program::compile(
        &behavior,
        &CompileOptions {
            sample_rate: 48_000.0,
            quality: Quality::Game,
        },
    )
    .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let trigger = program.trigger_id(&program.triggers()[0]).unwrap();
    let run = |blockwise: bool| {
        let mut inst = program.instance(3);
        let frames = PERIODS * CONTROL_FRAMES;
        let (mut l, mut r) = (vec![0.0f32; frames], vec![0.0f32; frames]);
        let mut block = vec![0.0f32; 2 * frames];
        let mut out = Vec::new();
        for b in 0..600u64 {
            if b % 6 == 0 {
                inst.trigger_at(trigger, inst.frames_rendered() + b % 64, 1.0)
                    .unwrap();
            }
            if blockwise {
                l.fill(0.0);
                r.fill(0.0);
                for p in 0..PERIODS {
                    inst.render_block_period(&mut l, &mut r, p);
                }
                inst.end_block(&mut l, &mut r);
                out.extend(l.iter().zip(&r).flat_map(|(a, b)| [*a, *b]));
            } else {
                inst.process(&mut block);
                out.extend_from_slice(&block);
            }
        }
        out
    };
    let want = run(false);
    HELD_VOICE_PERIODS.with(|c| c.set(0));
    let got = run(true);
    assert!(HELD_VOICE_PERIODS.with(|c| c.get()) > 1000);
    let first = want
        .iter()
        .zip(&got)
        .position(|(a, b)| a.to_bits() != b.to_bits());
    assert_eq!(first, None, "first differing sample");
}
