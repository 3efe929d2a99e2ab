//! The audio path never allocates: a counting global allocator watches
//! `Instance::process`, `set_param` and `reset` through sweeps, steps and silence.

use crate::alloc_guard::allocations;

use animaudio::{Behavior, CompileOptions, Program, Quality};

#[test]
fn rendering_a_crossfader_never_allocates() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let behavior = Behavior::load(root.join("behaviors/car_engine.toml")).unwrap();
    for quality in [Quality::Draft, Quality::Game, Quality::Reference] {
        let program = Program::compile(
            &behavior,
            &CompileOptions {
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
                // Sample-accurate changes queue without allocating.
                let at = inst.frames_rendered() + 37 + (i % 90) as u64;
                inst.set_param_at(rpm, at, 900.0 + 13.0 * f64::from(i))
                    .unwrap();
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

use crate::util;

/// Compile a particle behaviour over a small fixture bank.
fn particle_program(dir: &util::TempDir, name: &str, toml: &str, quality: Quality) -> Program {
    for i in 0..4 {
        util::write_mono(
            &dir.path(&format!("p{i}.wav")),
            &util::noise(3000 + 1000 * i, i as u64, 0.3),
            48_000,
        );
    }
    util::write_mono(&dir.path("bed.wav"), &util::noise(9600, 9, 0.1), 48_000);
    util::compile(
        dir,
        name,
        toml,
        &CompileOptions {
            sample_rate: 48_000.0,
            quality,
        },
    )
}

const POOL: &str = "clips = [\"p0\", { clip = \"p1\", weight = 2.0 }, \"p2\", \"p3\"]\n\
                    gain_db = [-12.0, 0.0]\npitch_semitones = [-4.0, 4.0]\npan = [-1.0, 1.0]\n\
                    start_jitter_ms = [0.0, 20.0]\nlowpass_hz = [2000.0, 12000.0]\n";

#[test]
fn rendering_particle_algorithms_never_allocates() {
    let dir = util::TempDir::new("noalloc");
    let params = "[parameters.x]\nmin = 0.0\nmax = 1.0\ndefault = 0.5\n\
                  [parameters.surface]\nmin = 0.0\nmax = 1.0\ndefault = 0.0\nvalues = [\"a\", \"b\"]\n";
    let burst = format!(
        "algorithm = \"burst\"\nbank = \".\"\n{params}[burst]\nmax_particles = 8\n\
         count = {{ to = [5.0, 60.0] }}\nloudness_db = {{ to = [-12.0, 0.0] }}\n\
         [burst.pool]\n{POOL}[[burst.pool.scale]]\ntarget = \"pan\"\nparameter = \"x\"\ncurve = {{}}\n\
         [burst.body]\nclips = [\"p3\"]\n[burst.tail]\nclips = [\"p2\"]\ndelay_ms = 50.0\n"
    );
    let flow = format!(
        "algorithm = \"flow\"\nbank = \".\"\n{params}[flow]\nmax_particles = 8\n\
         rate = {{ parameter = \"x\", curve = {{ to = [50.0, 400.0] }} }}\n\
         cluster_probability = 0.3\n[flow.pool]\n{POOL}choice = \"shuffle\"\n\
         [flow.bed]\ndrive = \"x\"\npitch_follow = false\n[[flow.bed.layer]]\nclip = \"bed\"\nkey = 0.0\n\
         [[flow.bed.route]]\nparameter = \"x\"\ntarget = \"cutoff\"\ncurve = {{ to = [500.0, 8000.0] }}\n"
    );
    let cycle = format!(
        "algorithm = \"cycle\"\nbank = \".\"\n{params}[cycle]\nmax_particles = 4\nhold = \"fire\"\n\
         rate = {{ parameter = \"x\", curve = {{ to = [5.0, 30.0] }} }}\nswitch = \"surface\"\naccent_every = 3\n\
         [[cycle.set]]\nvalue = \"a\"\n[[cycle.set.side]]\n{POOL}choice = \"avoid-last\"\navoid_last = 2\n\
         [[cycle.set.side]]\nclips = [\"p0\", \"p1\"]\n\
         [[cycle.set]]\nvalue = \"b\"\n[[cycle.set.side]]\nclips = [\"p2\", \"p3\"]\n\
         [cycle.start]\nclips = [\"p0\"]\n[cycle.stop]\nclips = [\"p3\"]\n"
    );
    for quality in [Quality::Draft, Quality::Game, Quality::Reference] {
        for (name, toml) in [("burst", &burst), ("flow", &flow), ("cycle", &cycle)] {
            let program = particle_program(&dir, name, toml, quality);
            let x = program.param_id("x").unwrap();
            let surface = program.param_id("surface").unwrap();
            let triggers: Vec<_> = program
                .triggers()
                .iter()
                .map(|t| program.trigger_id(t).unwrap())
                .collect();
            let mut inst = program.instance(1);
            let mut block = vec![0.0f32; 2 * 300];
            let mut started = 0;
            let n = allocations(|| {
                for i in 0..600u64 {
                    inst.set_param(x, (i % 37) as f64 / 36.0).unwrap();
                    inst.set_param(surface, ((i / 50) % 2) as f64).unwrap();
                    if i % 40 == 0 {
                        for (k, &t) in triggers.iter().enumerate() {
                            let at = inst.frames_rendered() + 17 * k as u64;
                            inst.trigger_at(t, at, ((i / 40) % 2) as f64).unwrap();
                        }
                    }
                    let frames = [1, 7, 64, 300][i as usize % 4];
                    inst.process(&mut block[..2 * frames]);
                }
                if let Some(&t) = triggers.first() {
                    assert!(inst.trigger(t, f64::NAN).is_err());
                }
                started = inst.particle_counts().0;
                inst.reset();
                inst.process(&mut block);
            });
            assert_eq!(
                n, 0,
                "{name} {quality:?}: the audio path allocated {n} times"
            );
            assert!(
                started > 20,
                "{name}: only {started} particles were exercised"
            );
        }
    }
}

/// A flow's bed hands over between two plays of its loops every 1.2–2.8 s (the
/// incoming one restarted at a random point): 12 s of rain, several handovers and
/// an intensity sweep across both bed layers, allocate nothing.
#[test]
fn flow_bed_handovers_never_allocate() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let behavior = Behavior::load(root.join("behaviors/rain.toml")).unwrap();
    let program = Program::compile(
        &behavior,
        &CompileOptions {
            sample_rate: 16_000.0,
            quality: Quality::Game,
        },
    )
    .unwrap();
    let intensity = program.param_id("intensity").unwrap();
    let mut inst = program.instance(3);
    let mut block = vec![0.0f32; 2 * 512];
    let n = allocations(|| {
        for i in 0..400u64 {
            inst.set_param(intensity, (i % 100) as f64 / 99.0).unwrap();
            inst.process(&mut block);
        }
        inst.reset();
        inst.process(&mut block);
    });
    assert_eq!(n, 0, "the bed's handovers allocated {n} times");
}
