//! The real-time engine's costs: the Renderer's time per 256-frame block at 48 kHz
//! with 1, 64, 256 and 1024 active instances (a mix of all four algorithms), the
//! rate of parameter updates through the command ring with the audio side running,
//! and what 1000 virtual instances cost next to 10 real ones.
//!
//! `cargo run --release -p animaudio-tools --bin bench_engine [-- --quick] [--virtual | --instances N]`
//!
//! Times are one core's, on a shared machine: compare figures within one run.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use animaudio::engine::{
    Engine, EngineError, EngineSettings, InstanceHandle, ProgramId, StartOptions,
};
use animaudio::{Behavior, CompileOptions, ParamId, Program, Quality, TriggerId};

const RATE: f64 = 48_000.0;
const BLOCK: usize = 256;

fn write_mono(path: &Path, data: &[f32]) {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 48_000,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut w = hound::WavWriter::create(path, spec).expect("create wav");
    for &s in data {
        w.write_sample(s).expect("write");
    }
    w.finalize().expect("finalize");
}

fn noise(frames: usize, seed: u64, amp: f32) -> Vec<f32> {
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..frames)
        .map(|n| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let decay = (-(n as f32) / (frames as f32 / 4.0)).exp();
            amp * decay * ((x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) as f32
        })
        .collect()
}

/// The particle behaviours of the mix, over generated clips.
fn particle_programs(dir: &Path, config: &CompileOptions) -> Vec<Program> {
    for i in 0..4 {
        write_mono(
            &dir.join(format!("p{i}.wav")),
            &noise(6000 + 3000 * i, i as u64, 0.3),
        );
    }
    write_mono(&dir.join("bed.wav"), &noise(48_000, 9, 0.05));
    let pool = "clips = [\"p0\", \"p1\", \"p2\", \"p3\"]\ngain_db = [-12.0, 0.0]\n\
                pitch_semitones = [-4.0, 4.0]\npan = [-1.0, 1.0]\n";
    let params = "[parameters.x]\nmin = 0.0\nmax = 1.0\ndefault = 0.5\n";
    let sources = [
        format!(
            "algorithm = \"flow\"\nbank = \".\"\n{params}[flow]\nmax_particles = 8\n\
             rate = {{ parameter = \"x\", curve = {{ to = [2.0, 20.0] }} }}\n[flow.pool]\n{pool}"
        ),
        format!(
            "algorithm = \"cycle\"\nbank = \".\"\n{params}[cycle]\nmax_particles = 4\n\
             rate = {{ parameter = \"x\", curve = {{ to = [1.0, 4.0] }} }}\n\
             [[cycle.set]]\n[[cycle.set.side]]\n{pool}"
        ),
        format!(
            "algorithm = \"burst\"\nbank = \".\"\n{params}[burst]\nmax_particles = 16\n\
             count = {{ to = [4.0, 16.0] }}\n[burst.pool]\n{pool}"
        ),
    ];
    sources
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let path = dir.join(format!("b{i}.toml"));
            std::fs::write(&path, s).expect("write behaviour");
            Program::compile(&Behavior::load(&path).expect("fixture"), config).expect("compile")
        })
        .collect()
}

struct Mix {
    programs: Vec<(Program, ParamId, Option<TriggerId>)>,
}

impl Mix {
    fn new(root: &Path, dir: &Path) -> Self {
        let config = CompileOptions {
            sample_rate: RATE,
            quality: Quality::Game,
        };
        let car = Behavior::load(root.join("behaviors/car_engine.toml")).expect("car_engine");
        let mut programs = vec![Program::compile(&car, &config).expect("car_engine")];
        programs.extend(particle_programs(dir, &config));
        let programs = programs
            .into_iter()
            .map(|p| {
                let x = p
                    .param_id("x")
                    .or_else(|_| p.param_id("rpm"))
                    .expect("a parameter");
                let t = p
                    .triggers()
                    .first()
                    .map(|t| p.trigger_id(t).expect("trigger"));
                (p, x, t)
            })
            .collect();
        Self { programs }
    }

    /// An engine with `n` instances playing (kinds in turn: crossfader, flow, cycle, burst).
    fn engine(
        &self,
        n: usize,
        voices: usize,
    ) -> (Engine, animaudio::Renderer, Vec<(InstanceHandle, usize)>) {
        let (mut engine, renderer) = Engine::new(EngineSettings {
            max_instances: n.max(1),
            max_voices: voices,
            command_capacity: 1 << 16,
            ..EngineSettings::default()
        });
        let ids: Vec<ProgramId> = self
            .programs
            .iter()
            .map(|(p, ..)| engine.load(p.clone(), 0).expect("load"))
            .collect();
        let handles = (0..n)
            .map(|i| {
                let k = i % ids.len();
                let (p, x, _) = &self.programs[k];
                let spec = &p.params()[0].1;
                let v = spec.min + (spec.max - spec.min) * ((i * 37) % 101) as f64 / 100.0;
                let h = engine
                    .start(
                        ids[k],
                        StartOptions {
                            seed: Some(i as u64),
                            gain: 0.05,
                            params: vec![(*x, v)],
                            ..StartOptions::default()
                        },
                    )
                    .expect("start");
                (h, k)
            })
            .collect();
        (engine, renderer, handles)
    }
}

/// This thread's CPU time in seconds (excludes time the scheduler gave to other
/// processes: the machine is shared).
fn thread_cpu() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// Per-block times in seconds, in block order: (thread CPU time, wall time). With
/// `commands`, the game ramps a parameter and fires bursts between blocks.
fn block_times(
    mix: &Mix,
    engine: &mut Engine,
    renderer: &mut animaudio::Renderer,
    handles: &[(InstanceHandle, usize)],
    blocks: usize,
    commands: bool,
) -> (Vec<f64>, Vec<f64>) {
    let mut out = vec![0.0f32; 2 * BLOCK];
    let mut times = Vec::with_capacity(blocks);
    let mut walls = Vec::with_capacity(blocks);
    for b in 0..blocks + 20 {
        for (i, &(h, k)) in handles.iter().enumerate().filter(|_| commands) {
            let (p, x, t) = &mix.programs[k];
            if (i + b) % 64 == 0 {
                let spec = &p.params()[0].1;
                let v = spec.min + (spec.max - spec.min) * (((i + b) * 13) % 101) as f64 / 100.0;
                let _ = engine.set_param(h, *x, v, 0.1);
            }
            if let Some(t) = t {
                if (i * 7 + b) % 150 == 0 {
                    let _ = engine.trigger(h, *t, 1.0);
                }
            }
        }
        let cpu = thread_cpu();
        let start = Instant::now();
        renderer.process(&mut out);
        let wall = start.elapsed().as_secs_f64();
        let dt = thread_cpu() - cpu;
        std::hint::black_box(&out);
        if b >= 20 {
            times.push(dt);
            walls.push(wall);
        }
        engine.update().for_each(drop);
    }
    (times, walls)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    // Only the virtualisation figures (for profiling them on their own).
    let only_virtual = std::env::args().any(|a| a == "--virtual");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = std::env::temp_dir().join(format!("animaudio-bench-engine-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let mix = Mix::new(&root, &dir);
    let period = BLOCK as f64 / RATE;
    let blocks = if quick { 600 } else { 4000 };
    let reps = if quick { 3 } else { 5 };

    println!("animaudio engine — Renderer::process, {BLOCK}-frame blocks at 48 kHz (period {:.3} ms), one core", period * 1e3);
    println!("mix: car_engine crossfader (game quality), flow, cycle (rate-driven), burst (retriggered); every instance real");
    println!("{blocks} timed blocks each, run {reps} times: per-block minimum over the runs (same seeds and");
    println!("commands each run); parameters ramped and bursts triggered between blocks\n");
    println!("CPU time of the audio thread per block (what it costs), then wall time (with the");
    println!(
        "shared machine's preemptions: not a cost of the renderer, but what a device would see)\n"
    );
    println!(
        "{:>9} {:>11} {:>10} {:>10} {:>9} | {:>10} {:>10} | {:>8}",
        "instances",
        "median µs",
        "median %",
        "99.9th %",
        "max %",
        "wall med %",
        "wall 99.9%",
        "target"
    );
    let pct = |s: f64| 100.0 * s / period;
    // `--instances N`: that one size alone, and no virtualisation figures (for
    // profiling one case).
    let one: Option<usize> = std::env::args()
        .skip_while(|a| a != "--instances")
        .nth(1)
        .map(|n| n.parse().expect("--instances takes a count"));
    let sizes: Vec<usize> = match one {
        _ if only_virtual => vec![],
        Some(n) => vec![n],
        None => vec![1, 64, 256, 1024],
    };
    for &n in &sizes {
        // The same blocks (same seeds, same commands) several times: the per-block
        // minimum keeps the workload's own peaks and drops the machine's noise.
        let mut t: Vec<f64> = Vec::new();
        let mut w: Vec<f64> = Vec::new();
        for _ in 0..reps {
            let (mut engine, mut renderer, handles) = mix.engine(n, n);
            let (ti, wi) = block_times(&mix, &mut engine, &mut renderer, &handles, blocks, true);
            if t.is_empty() {
                (t, w) = (ti, wi);
            } else {
                t.iter_mut().zip(ti).for_each(|(a, b)| *a = a.min(b));
                w.iter_mut().zip(wi).for_each(|(a, b)| *a = a.min(b));
            }
        }
        t.sort_by(f64::total_cmp);
        w.sort_by(f64::total_cmp);
        println!(
            "{:>9} {:>11.1} {:>9.2}% {:>9.2}% {:>8.2}% | {:>9.2}% {:>9.2}% | {:>8}",
            n,
            percentile(&t, 0.5) * 1e6,
            pct(percentile(&t, 0.5)),
            pct(percentile(&t, 0.999)),
            pct(t[t.len() - 1]),
            pct(percentile(&w, 0.5)),
            pct(percentile(&w, 0.999)),
            // Issue 14: 1,024 mixed instances in at most a fifth of the block (median).
            if n == 1024 { "med <= 20%" } else { "-" },
        );
    }

    // Virtual instances: 1000 over a cap of 0, against 10 real ones. Virtual
    // instances are skipped forward at each choice (every 8 blocks, or sooner), so
    // the mean is the fair figure; the median and the 99.9th are shown beside it.
    if one.is_some() {
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    println!("\nvoice virtualisation (CPU time per block: mean, median, 99.9th percentile)");
    let stats = |n: usize, cap: usize, commands: bool| {
        let (mut e, mut r, h) = mix.engine(n, cap);
        let mut t = block_times(&mix, &mut e, &mut r, &h, blocks, commands).0;
        t.sort_by(f64::total_cmp);
        let mean = t.iter().sum::<f64>() / t.len() as f64;
        (mean, percentile(&t, 0.5), percentile(&t, 0.999))
    };
    for commands in [false, true] {
        let what = if commands {
            "with parameter and trigger traffic"
        } else {
            "no commands"
        };
        let real = stats(10, 10, commands);
        let virt = stats(1000, 0, commands);
        for (label, (mean, med, p999)) in [("1000 virtual", virt), ("  10 real   ", real)] {
            println!(
                "  {label} ({what}): mean {:>6.1} µs ({:.2} %), median {:>6.1} µs, 99.9th {:>6.1} µs",
                mean * 1e6,
                pct(mean),
                med * 1e6,
                p999 * 1e6
            );
        }
        println!(
            "  → 1000 virtual cost {:.2}× 10 real (mean; target < 1)",
            virt.0 / real.0
        );
    }

    if only_virtual {
        return;
    }
    // Parameter updates through the ring with the audio thread running in real time.
    let seconds = if quick { 1.0 } else { 3.0 };
    let (mut engine, mut renderer, handles) = mix.engine(16, 16);
    let stop = Arc::new(AtomicBool::new(false));
    let audio = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            let mut out = vec![0.0f32; 2 * BLOCK];
            let start = Instant::now();
            let mut n = 0u32;
            while !stop.load(Ordering::Relaxed) {
                renderer.process(&mut out);
                n += 1;
                // Paced like a device: one block per period.
                let due = start + Duration::from_secs_f64(period * f64::from(n));
                if let Some(wait) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(wait);
                }
            }
            renderer
        })
    };
    let (h, k) = handles[0];
    let (p, x, _) = &mix.programs[k];
    let spec = p.params()[0].1.clone();
    let applied_before = engine.stats().commands_applied;
    let (mut sent, mut full) = (0u64, 0u64);
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < seconds {
        for _ in 0..1024 {
            let v = spec.min + (spec.max - spec.min) * (sent % 1000) as f64 / 1000.0;
            match engine.set_param(h, *x, v, 0.0) {
                Ok(()) => sent += 1,
                Err(EngineError::QueueFull(_)) => {
                    full += 1;
                    std::hint::spin_loop();
                }
                Err(e) => panic!("{e}"),
            }
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    std::thread::sleep(Duration::from_millis(50));
    stop.store(true, Ordering::Relaxed);
    let _renderer = audio.join().expect("audio thread");
    let applied = engine.stats().commands_applied - applied_before;
    println!("\nparameter updates through the command ring (capacity 65536), audio thread paced in real time, 16 instances");
    println!("  sent {sent} in {elapsed:.2} s: {:.2} M updates/s (target ≥ 1 M/s); ring full {full} times (retried)", sent as f64 / elapsed / 1e6);
    println!(
        "  applied by the renderer: {applied} (lost: {})",
        sent - applied.min(sent)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
