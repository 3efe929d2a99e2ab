//! Export and bundle costs: exporting every demo behaviour on 1 thread against 2
//! (rayon), opening a bundle (read + validate, and compiling its behaviours), and
//! rendering from a bundle against rendering from source (× real time).
//!
//! `cargo run --release -p animaudio-tools --bin bench_export [-- --quick] [-- --platform ps2]`
//!
//! Medians of several repetitions; the machine may be shared, so compare figures
//! measured within one run (the speed-up is a ratio of two medians of this run).

use std::path::{Path, PathBuf};
use std::time::Instant;

use animaudio::bundle::{Bundle, BUNDLE_FILE};
use animaudio::export::{export, ExportOptions};
use animaudio::platform::Platform;
use animaudio::{
    render_offline, Behavior, CompileOptions, Program, Quality, RenderOptions, Trigger,
};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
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
    let compile_all = median(
        (0..reps)
            .map(|_| {
                let s = Instant::now();
                for b in bundle.behaviours() {
                    std::hint::black_box(bundle.program(&b.name, Quality::Game).unwrap());
                }
                s.elapsed().as_secs_f64()
            })
            .collect(),
    );
    println!(
        "bundle {} bytes: open (read + validate + checksums) {:.2} ms; compiling its {} behaviours (clips decoded) {:.0} ms",
        size,
        open * 1e3,
        bundle.behaviours().len(),
        compile_all * 1e3
    );

    let seconds = if quick { 5.0 } else { 20.0 };
    let rate = f64::from(platform.rate);
    println!("\nrender of {seconds} s at {rate} Hz, × real time (median of {reps})");
    println!("| behaviour | from source | from bundle | ratio |");
    println!("|---|---|---|---|");
    for (p, b) in behaviours.iter().zip(bundle.behaviours()) {
        let source = Program::compile(
            &Behavior::load(p).unwrap(),
            &CompileOptions {
                sample_rate: rate,
                quality: Quality::Game,
            },
        )
        .unwrap();
        let bundled = bundle.program(&b.name, Quality::Game).unwrap();
        let triggers: Vec<Trigger> = if source.triggers().is_empty() {
            Vec::new()
        } else {
            (0..seconds as usize)
                .map(|s| Trigger {
                    name: None,
                    seconds: s as f64 + 0.25,
                    intensity: 1.0,
                })
                .collect()
        };
        let opts = RenderOptions {
            seconds,
            seed: 1,
            automation: Vec::new(),
            triggers,
        };
        let speed = |prog: &Program| {
            median(
                (0..reps)
                    .map(|_| {
                        let s = Instant::now();
                        std::hint::black_box(render_offline(prog, &opts, &mut |_, _| {}).unwrap());
                        seconds / s.elapsed().as_secs_f64()
                    })
                    .collect(),
            )
        };
        let (a, c) = (speed(&source), speed(&bundled));
        println!("| {} | {a:.0}× | {c:.0}× | {:.2} |", b.name, c / a);
    }
    let _ = std::fs::remove_dir_all(&out);
}
