//! Export and bundle costs: exporting every demo behaviour on 1 thread against 2
//! (rayon), opening a bundle (read + validate), compiling its behaviours with the
//! clips streamed (kept encoded, decoded as they play) against decoded up front,
//! rendering from source, from the bundle decoded up front and from the bundle
//! streamed (× real time), and what decoding in the audio path costs per frame.
//!
//! `cargo run --release -p animaudio-tools --bin bench_export -- [--quick] [--platform NAME]`
//!
//! Medians of several repetitions; the machine may be shared, so compile and
//! render times are this thread's CPU time and figures are compared within one run.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use animaudio::bundle::{Bundle, ClipDecoding, BUNDLE_FILE};
use animaudio::clip::{ClipReader, EncodedClip, LoopPoints, PlaybackClip, CONTROL_FRAMES};
use animaudio::codec::{encode, Codec, EncodeOptions};
use animaudio::export::{export, ExportOptions, Stage, Tracer};
use animaudio::interp::Interpolator;
use animaudio::platform::Platform;
use animaudio::{
    render_offline, Behavior, CompileOptions, Program, Quality, RenderOptions, Trigger,
};
use animaudio_tools::measure::thread_cpu;

const HELP: &str =
    "bench_export: export, bundle compile and render costs, streamed against decoded up front

usage: cargo run --release -p animaudio-tools --bin bench_export -- [--quick] [--platform NAME] [--trace [N]]

  --quick          one repetition, 5 s renders (default: 3 repetitions, 20 s renders)
  --platform NAME  the built-in platform to export for (default: ps2)
  --trace [N]      only the export: N alternated 1- and 2-thread exports (default 5), each
                   traced stage by stage and thread by thread (wall and thread CPU), the
                   stages the threads wait in, the longest chain and the ideal speed-up
  --help           this text";

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--help" || a == "-h") {
        println!("{HELP}");
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    let platform_name = args
        .iter()
        .position(|a| a == "--platform")
        .and_then(|i| args.get(i + 1))
        .map_or("ps2", String::as_str);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut behaviours: Vec<PathBuf> = std::fs::read_dir(root.join("behaviors"))
        .expect("behaviors/")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    behaviours.sort();
    let platform = Platform::builtin(platform_name).expect("a built-in platform");
    let reps = if quick { 1 } else { 3 };
    let out = std::env::temp_dir().join(format!("animaudio-bench-export-{}", std::process::id()));
    if let Some(i) = args.iter().position(|a| a == "--trace") {
        let n = args.get(i + 1).and_then(|a| a.parse().ok()).unwrap_or(5);
        trace::run(&behaviours, &platform, &out, n);
        let _ = std::fs::remove_dir_all(&out);
        return;
    }
    let time_export = |threads: usize| {
        let opts = ExportOptions {
            threads,
            ..ExportOptions::default()
        };
        let mut t = Vec::new();
        for _ in 0..reps {
            // A fresh folder: an up-to-date bundle would skip the work.
            let _ = std::fs::remove_dir_all(&out);
            let start = Instant::now();
            let r = export(&behaviours, &platform, &out, &opts, &|_, _, _| {}).expect("export");
            t.push(start.elapsed().as_secs_f64());
            assert!(r.written);
        }
        median(t)
    };
    let one = time_export(1);
    let two = time_export(2);
    let again = {
        let start = Instant::now();
        let r = export(
            &behaviours,
            &platform,
            &out,
            &ExportOptions::default(),
            &|_, _, _| {},
        )
        .unwrap();
        assert!(!r.written);
        start.elapsed().as_secs_f64()
    };
    let path = out.join(BUNDLE_FILE);
    let size = std::fs::metadata(&path).unwrap().len();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "export of {} behaviours for {platform_name} ({cores} cores, machine shared; median of {reps})",
        behaviours.len()
    );
    println!("| threads | seconds | speed-up |");
    println!("|---|---|---|");
    println!("| 1 | {one:.2} | 1.00× |");
    println!("| 2 | {two:.2} | {:.2}× |", one / two);
    println!("re-export of unchanged inputs (nothing written): {again:.2} s");
    {
        // What limits the speed-up, from one traced 1-thread export (thread CPU,
        // so the machine's load does not move it much); `--trace` for the timeline.
        let (wall, spans) = trace::traced(&behaviours, &platform, &out, 1);
        let f = trace::figures(wall, &spans);
        println!(
            "limit (traced 1-thread export, CPU): {:.3} s in all, longest job {:.3} s ({}), longest chain {:.3} s, \
             serial {:.3} s → ideal on 2 threads {:.2}×, with the phases' barriers {:.2}×",
            f.cpu,
            f.longest.0,
            f.longest.1,
            f.chain,
            f.serial,
            f.cpu / (f.cpu / 2.0).max(f.chain),
            f.cpu / f.barrier_bound
        );
    }

    let open_reps = if quick { 3 } else { 11 };
    let open = median(
        (0..open_reps)
            .map(|_| {
                let s = Instant::now();
                std::hint::black_box(Bundle::open(&path).unwrap());
                s.elapsed().as_secs_f64()
            })
            .collect(),
    );
    let bundle = Bundle::open(&path).unwrap();
    println!(
        "bundle {size} bytes: open (read + validate + checksums) {:.2} ms",
        open * 1e3
    );
    let seconds = if quick { 5.0 } else { 20.0 };
    streaming(
        &bundle,
        &behaviours,
        f64::from(platform.rate),
        reps,
        seconds,
    );
    decode_cost(Quality::Game, if quick { 20 } else { 200 }, reps);
    let _ = std::fs::remove_dir_all(&out);
}

/// Decoding in the audio path against decoding at compile time: compile time,
/// memory, and render speed from source, from the bundle decoded up front and
/// from the bundle streamed; the streamed render's extra time per output frame is
/// what decoding costs there. Thread CPU time (the machine is shared), medians.
fn streaming(bundle: &Bundle, behaviours: &[PathBuf], rate: f64, reps: usize, seconds: f64) {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load = load
        .split_whitespace()
        .take(3)
        .collect::<Vec<_>>()
        .join(" ");
    let compile = |decoding: ClipDecoding| {
        let mut t = Vec::new();
        let mut progs = Vec::new();
        for _ in 0..reps {
            let s = thread_cpu();
            progs = bundle
                .behaviours()
                .iter()
                .map(|b| {
                    bundle
                        .program_with(&b.name, Quality::Game, rate, decoding)
                        .unwrap()
                })
                .collect::<Vec<_>>();
            t.push(thread_cpu() - s);
        }
        (median(t), progs)
    };
    let (t_old, old) = compile(ClipDecoding::UpFrontResampled);
    let (t_up, up) = compile(ClipDecoding::UpFront);
    let (t_st, st) = compile(ClipDecoding::Streaming);
    let payload: u64 = bundle.clips().iter().map(|c| c.length).sum();
    let bytes = |p: &[Program]| p.iter().map(Program::clip_memory_bytes).sum::<u64>();
    println!(
        "\ncompiling the bundle's {} behaviours at {rate} Hz, game quality (thread CPU s, median of {reps}; load {load})",
        st.len()
    );
    println!("| clips held | compile s | clip memory, bytes |");
    println!("|---|---|---|");
    println!(
        "| decoded + resampled to {rate} Hz at compile (before streaming) | {t_old:.3} | {} |",
        bytes(&old)
    );
    println!(
        "| decoded at compile, played at the rate ratio (`UpFront`) | {t_up:.3} | {} |",
        bytes(&up)
    );
    println!(
        "| streamed, decoded as they play (`Streaming`, the default) | {t_st:.3} | {} |",
        bytes(&st)
    );
    println!("bundle payload {payload} bytes (every clip once)");
    println!(
        "\nrender of {seconds} s at {rate} Hz, game quality, × real time (thread CPU, median of {reps}); \
         decode = (streamed − up-front time) per output frame"
    );
    println!("| behaviour | from source | bundle, resampled at compile (before) | bundle, decoded up front | bundle, streamed | decode ns/frame |");
    println!("|---|---|---|---|---|---|");
    for (((p, r), a), b) in behaviours.iter().zip(&old).zip(&up).zip(&st) {
        let source = Program::compile(
            &Behavior::load(p).unwrap(),
            &CompileOptions {
                sample_rate: rate,
                quality: Quality::Game,
            },
        )
        .unwrap();
        let triggers: Vec<Trigger> = (0..seconds as usize)
            .filter(|_| !source.triggers().is_empty())
            .map(|s| Trigger {
                name: None,
                seconds: s as f64 + 0.25,
                intensity: 1.0,
            })
            .collect();
        let opts = RenderOptions {
            seconds,
            seed: 1,
            automation: Vec::new(),
            triggers,
        };
        let time = |prog: &Program| {
            median(
                (0..reps)
                    .map(|_| {
                        let s = thread_cpu();
                        std::hint::black_box(render_offline(prog, &opts, &mut |_, _| {}).unwrap());
                        thread_cpu() - s
                    })
                    .collect(),
            )
        };
        let (t_src, t_old, t_up, t_st) = (time(&source), time(r), time(a), time(b));
        println!(
            "| {} | {:.0}× | {:.0}× | {:.0}× | {:.0}× | {:.1} |",
            b.name(),
            seconds / t_src,
            seconds / t_old,
            seconds / t_up,
            seconds / t_st,
            (t_st - t_up) * 1e9 / (seconds * rate)
        );
    }
}

/// One voice per codec: a 10 s looped clip played through the interpolation tier
/// of `quality` at three rates, streamed against the same payload decoded up front,
/// in 64-frame periods as an instance renders them. Thread CPU, median of `reps`.
fn decode_cost(quality: Quality, seconds_each: usize, reps: usize) {
    let rate = 48_000;
    let frames = 10 * rate as usize;
    let x: Vec<f32> = (0..frames)
        .map(|i| {
            let t = i as f32 / rate as f32;
            0.4 * (t * 2.0 * std::f32::consts::PI * 220.0).sin()
                + 0.2 * (t * 2.0 * std::f32::consts::PI * 1375.0).sin()
        })
        .collect();
    let y: Vec<f32> = x.iter().map(|v| -0.7 * v).collect();
    let interp = Interpolator::new(quality.interpolation());
    println!(
        "\ndecoding in the audio path: one looped voice, {:?} interpolation, {seconds_each} s of output per figure \
         (thread CPU, median of {reps}), ns per output frame",
        interp.kind()
    );
    println!("| codec | channels | rate | decoded up front | streamed | decode |");
    println!("|---|---|---|---|---|---|");
    for codec in Codec::ALL {
        for chans in [1usize, 2] {
            let planar: Vec<&[f32]> = [&x[..], &y[..]][..chans].to_vec();
            let lp = Some(LoopPoints {
                start: 28 * 100,
                end: 28 * (frames / 28),
            });
            let e = encode(codec, &planar, rate, lp, &EncodeOptions::default()).unwrap();
            let enc = EncodedClip::from_encoded(&e).unwrap();
            let pcm = PlaybackClip::new(&enc.to_clip("bench", f64::from(rate)), 0);
            let streamed = PlaybackClip::encoded("bench", f64::from(rate), enc);
            for speed in [0.5, 1.0, 1.7] {
                let step = animaudio::clip::step_for(speed);
                let time = |clip: &Arc<PlaybackClip>| {
                    let periods = seconds_each * rate as usize / CONTROL_FRAMES;
                    median(
                        (0..reps)
                            .map(|_| {
                                let mut r = ClipReader::new(clip.clone());
                                r.set_gain([0.5, 0.5]);
                                let (mut l, mut o) =
                                    ([0.0f32; CONTROL_FRAMES], [0.0f32; CONTROL_FRAMES]);
                                let s = thread_cpu();
                                for _ in 0..periods {
                                    r.render(&interp, step, [0.5, 0.5], &mut l, &mut o);
                                }
                                std::hint::black_box((&l, &o));
                                (thread_cpu() - s) * 1e9 / (periods * CONTROL_FRAMES) as f64
                            })
                            .collect(),
                    )
                };
                let (a, b) = (time(&pcm), time(&streamed));
                println!(
                    "| {codec} | {chans} | {speed} | {a:.1} | {b:.1} | {:.1} |",
                    b - a
                );
            }
        }
    }
}

/// `--trace`: the export's timeline, stage by stage and thread by thread.
mod trace {
    use super::*;
    use std::collections::BTreeMap;
    use std::sync::Mutex;

    /// One stage on one thread: wall seconds from the export's start, thread CPU
    /// seconds it took, and the wall time the thread spent in stages nested in it.
    #[derive(Debug, Clone)]
    pub struct Span {
        pub stage: Stage,
        pub what: String,
        pub thread: usize,
        pub start: f64,
        pub end: f64,
        pub cpu: f64,
        pub depth: usize,
    }

    struct Open {
        stage: Stage,
        what: String,
        start: f64,
        cpu: f64,
    }

    #[derive(Default)]
    struct Log {
        threads: std::collections::HashMap<std::thread::ThreadId, usize>,
        open: BTreeMap<usize, Vec<Open>>,
        done: Vec<Span>,
    }

    /// Export once on `threads`, traced: its wall seconds and its spans.
    pub fn traced(
        behaviours: &[PathBuf],
        platform: &Platform,
        out: &Path,
        threads: usize,
    ) -> (f64, Vec<Span>) {
        let log = Arc::new(Mutex::new(Log::default()));
        let t0 = Instant::now();
        let l = log.clone();
        let tracer = Tracer(Arc::new(move |stage: Stage, what: &str, begins: bool| {
            let (wall, cpu) = (t0.elapsed().as_secs_f64(), thread_cpu());
            let mut g = l.lock().unwrap();
            let next = g.threads.len();
            let thread = *g.threads.entry(std::thread::current().id()).or_insert(next);
            let stack = g.open.entry(thread).or_default();
            if begins {
                stack.push(Open {
                    stage,
                    what: what.to_owned(),
                    start: wall,
                    cpu,
                });
            } else {
                let o = stack.pop().expect("a stage ends after it begins");
                assert_eq!(o.stage, stage, "stages nest");
                let depth = stack.len();
                g.done.push(Span {
                    stage,
                    what: o.what,
                    thread,
                    start: o.start,
                    end: wall,
                    cpu: cpu - o.cpu,
                    depth,
                });
            }
        }));
        let opts = ExportOptions {
            threads,
            trace: Some(tracer),
            ..ExportOptions::default()
        };
        let _ = std::fs::remove_dir_all(out);
        let start = Instant::now();
        let r = export(behaviours, platform, out, &opts, &|_, _, _| {}).expect("export");
        let wall = start.elapsed().as_secs_f64();
        assert!(r.written);
        let spans = std::mem::take(&mut log.lock().unwrap().done);
        (wall, spans)
    }

    /// The figures of one traced export.
    pub struct Figures {
        pub wall: f64,
        /// CPU of the top-level spans.
        pub cpu: f64,
        /// Per stage: (count, CPU sum, longest CPU, wall from first begin to last end).
        pub stages: BTreeMap<Stage, (usize, f64, f64, f64)>,
        /// Per thread: (wall busy in top-level spans, CPU).
        pub threads: Vec<(f64, f64)>,
        /// The longest single top-level span's CPU and what it was.
        pub longest: (f64, String),
        /// The longest chain: serial stages plus the longest job of each parallel
        /// phase (CPU).
        pub chain: f64,
        /// The bound on 2 threads with the phases' barriers: per parallel phase
        /// max(sum / 2, longest job), plus the serial stages (CPU).
        pub barrier_bound: f64,
        /// CPU of the serial stages (plan, assemble, write).
        pub serial: f64,
    }

    pub fn figures(wall: f64, spans: &[Span]) -> Figures {
        let top: Vec<&Span> = spans.iter().filter(|s| s.depth == 0).collect();
        let mut stages: BTreeMap<Stage, (usize, f64, f64, f64)> = BTreeMap::new();
        let mut window: BTreeMap<Stage, (f64, f64)> = BTreeMap::new();
        for s in spans {
            let e = stages.entry(s.stage).or_default();
            e.0 += 1;
            e.1 += s.cpu;
            e.2 = e.2.max(s.cpu);
            let w = window
                .entry(s.stage)
                .or_insert((f64::INFINITY, f64::NEG_INFINITY));
            w.0 = w.0.min(s.start);
            w.1 = w.1.max(s.end);
        }
        for (st, (a, b)) in window {
            stages.get_mut(&st).unwrap().3 = b - a;
        }
        let n = top.iter().map(|s| s.thread + 1).max().unwrap_or(1);
        let mut threads = vec![(0.0, 0.0); n];
        for s in &top {
            threads[s.thread].0 += s.end - s.start;
            threads[s.thread].1 += s.cpu;
        }
        let longest = top
            .iter()
            .max_by(|a, b| a.cpu.total_cmp(&b.cpu))
            .map_or((0.0, String::new()), |s| {
                (s.cpu, format!("{:?} {}", s.stage, short(&s.what)))
            });
        // The phases the export waits between: the compiles (their clips' resampling
        // inside them), the hash beside the encodes, then the serial rest.
        let phase = |st: Stage| match st {
            Stage::Compile | Stage::Resample => 0,
            Stage::Hash | Stage::Encode => 1,
            _ => 2,
        };
        let (mut sums, mut maxes) = ([0.0f64; 3], [0.0f64; 3]);
        for s in &top {
            let p = phase(s.stage);
            sums[p] += s.cpu;
            maxes[p] = maxes[p].max(s.cpu);
        }
        let chain = maxes[0] + maxes[1] + sums[2];
        let barrier_bound = (sums[0] / 2.0).max(maxes[0]) + (sums[1] / 2.0).max(maxes[1]) + sums[2];
        Figures {
            wall,
            cpu: top.iter().map(|s| s.cpu).sum(),
            stages,
            threads,
            longest,
            chain,
            barrier_bound,
            serial: sums[2],
        }
    }

    fn short(what: &str) -> String {
        Path::new(what)
            .file_stem()
            .map_or_else(|| what.to_owned(), |s| s.to_string_lossy().into_owned())
    }

    pub fn run(behaviours: &[PathBuf], platform: &Platform, out: &Path, n: usize) {
        let mut one = Vec::new();
        let mut two = Vec::new();
        // Alternated, so that the machine's swings fall on both.
        for _ in 0..n {
            let (w, s) = traced(behaviours, platform, out, 1);
            one.push(figures(w, &s));
            let (w, s) = traced(behaviours, platform, out, 2);
            two.push(figures(w, &s));
        }
        let med = |v: &[Figures], f: &dyn Fn(&Figures) -> f64| median(v.iter().map(f).collect());
        let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
        println!(
            "traced export of {} behaviours for {} ({n} alternated pairs, medians; load {})",
            behaviours.len(),
            platform.name,
            load.split_whitespace()
                .take(3)
                .collect::<Vec<_>>()
                .join(" ")
        );
        let ratios: Vec<f64> = one.iter().zip(&two).map(|(a, b)| a.wall / b.wall).collect();
        println!(
            "wall: 1 thread {:.3} s, 2 threads {:.3} s; speed-up per pair {} → median {:.2}×",
            med(&one, &|f| f.wall),
            med(&two, &|f| f.wall),
            ratios
                .iter()
                .map(|r| format!("{r:.2}"))
                .collect::<Vec<_>>()
                .join(" "),
            median(ratios.clone())
        );
        println!(
            "CPU: 1 thread {:.3} s, 2 threads {:.3} s (sum over threads)",
            med(&one, &|f| f.cpu),
            med(&two, &|f| f.cpu)
        );
        println!("\n| stage | jobs | CPU s, 1 thread | longest job | wall window, 1 thread | wall window, 2 threads |");
        println!("|---|---|---|---|---|---|");
        let stages: Vec<Stage> = one[0].stages.keys().copied().collect();
        for st in stages {
            let g = |v: &[Figures], i: usize| {
                med(v, &|f| {
                    f.stages.get(&st).map_or(0.0, |e| match i {
                        1 => e.1,
                        2 => e.2,
                        _ => e.3,
                    })
                })
            };
            println!(
                "| {st:?} | {} | {:.3} | {:.3} | {:.3} | {:.3} |",
                one[0].stages[&st].0,
                g(&one, 1),
                g(&one, 2),
                g(&one, 3),
                g(&two, 3)
            );
        }
        let t = &two[two.len() / 2];
        println!(
            "\n2-thread export, thread by thread (one run: {:.3} s wall)",
            t.wall
        );
        println!("| thread | busy wall s | CPU s | idle wall s |");
        println!("|---|---|---|---|");
        for (i, (busy, cpu)) in t.threads.iter().enumerate() {
            println!("| {i} | {busy:.3} | {cpu:.3} | {:.3} |", t.wall - busy);
        }
        let sum = med(&one, &|f| f.cpu);
        let chain = med(&one, &|f| f.chain);
        let bound = med(&one, &|f| f.barrier_bound);
        println!(
            "\nlongest job {:.3} s ({}); longest chain (each parallel phase's longest job + the serial stages) {chain:.3} s",
            one[one.len() / 2].longest.0,
            one[one.len() / 2].longest.1
        );
        println!(
            "ideal speed-up on 2 threads: sum of CPU / max(sum / 2, longest chain) = {:.2}×; \
             with the phases' barriers (compiles | hash beside encodes | serial: each max(sum / 2, its longest job), serial whole) {:.2}×",
            sum / (sum / 2.0).max(chain),
            sum / bound
        );
        println!("\n2-thread timeline of that run (top-level stages, wall ms)");
        let (w, spans) = traced(behaviours, platform, out, 2);
        let _ = w;
        let mut top: Vec<&Span> = spans.iter().filter(|s| s.depth == 0).collect();
        top.sort_by(|a, b| a.start.total_cmp(&b.start));
        for s in top
            .iter()
            .filter(|s| s.stage != Stage::Encode || s.end - s.start > 0.01)
        {
            println!(
                "  thread {} {:>7.1} – {:>7.1}  {:?} {} (CPU {:.1} ms)",
                s.thread,
                s.start * 1e3,
                s.end * 1e3,
                s.stage,
                short(&s.what),
                s.cpu * 1e3
            );
        }
    }
}
