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
use animaudio::export::{export, ExportOptions};
use animaudio::interp::Interpolator;
use animaudio::platform::Platform;
use animaudio::{
    render_offline, Behavior, CompileOptions, Program, Quality, RenderOptions, Trigger,
};
use animaudio_tools::measure::thread_cpu;

const HELP: &str =
    "bench_export: export, bundle compile and render costs, streamed against decoded up front

usage: cargo run --release -p animaudio-tools --bin bench_export -- [--quick] [--platform NAME]

  --quick          one repetition, 5 s renders (default: 3 repetitions, 20 s renders)
  --platform NAME  the built-in platform to export for (default: ps2)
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
