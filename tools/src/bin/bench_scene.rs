//! What a scene costs: each effect per emitter, virtual emitters, and effects that
//! are declared but unused.
//!
//! `cargo run --release -p animaudio-tools --bin bench_scene [-- --quick]`
//!
//! Emitters play the demo car engine (a crossfader). Figures are medians of several
//! runs on one core; the machine is shared, so compare the ratios, which are
//! measured within one run.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use animaudio::scene::{CompiledScene, Scene};
use animaudio::CompileOptions;

const RATE: f64 = 48_000.0;

/// This thread's CPU time, seconds.
fn cpu_s() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for the call to write.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

struct Bench {
    dir: PathBuf,
    behaviour: PathBuf,
    reps: usize,
    seconds: f64,
}

impl Bench {
    fn compile(&self, name: &str, text: &str) -> CompiledScene {
        let path = self.dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).expect("write scene");
        Scene::load(&path)
            .and_then(|s| s.compile(&CompileOptions::default()))
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// CPU seconds (this thread's) to render the scene for `self.seconds`, in
    /// 512-frame blocks: thread CPU time, not wall time, so that other processes on
    /// the shared machine do not count.
    fn once(&self, scene: &CompiledScene) -> f64 {
        let frames = (self.seconds * RATE) as usize;
        let mut block = vec![0.0f32; 2 * 512];
        let mut running = scene.start();
        let start = cpu_s();
        for _ in 0..frames / 512 {
            running.process(&mut block);
            black_box(&block);
        }
        cpu_s() - start
    }

    /// Median CPU seconds of `b` and of `b / a`, runs of `a` and `b` interleaved so
    /// that both see the same machine.
    fn pair(&self, a: &CompiledScene, b: &CompiledScene) -> (f64, f64, f64) {
        let (mut ta, mut tb, mut r) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..self.reps {
            let x = self.once(a);
            let y = self.once(b);
            ta.push(x);
            tb.push(y);
            r.push(y / x);
        }
        (median(ta), median(tb), median(r))
    }

    /// `n` emitters with `chain`, the first `audible` of them within earshot.
    fn scene_text(&self, declare: &str, n: usize, audible: usize, chain: &str) -> String {
        let mut s = format!("{declare}[master]\nmax_voices = 1024\n");
        for i in 0..n {
            let x = if i < audible {
                3.0 + (i % 5) as f64
            } else {
                1000.0 + i as f64
            };
            s += &format!(
                "[[emitter]]\nname = \"e{i}\"\nbehaviour = {:?}\neffects = [{chain}]\n\
                 path = [[0.0, {x}, 0.0, -2.0], [30.0, {}, 0.0, -2.0]]\nparams = {{ rpm = {} }}\n",
                self.behaviour.display(),
                x - 60.0,
                1500 + 200 * (i % 10)
            );
        }
        s
    }
}

const ALL: &str = "[effects.distance]\nmax_m = 500.0\n[effects.air]\n[effects.occlusion]\n\
                   [effects.doppler]\n[effects.pan]\n[effects.reverb]\n";

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = std::env::temp_dir().join(format!("animaudio-bench-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let b = Bench {
        dir: dir.clone(),
        behaviour: root
            .join("behaviors/car_engine.toml")
            .canonicalize()
            .expect("demo behaviour"),
        reps: if quick { 3 } else { 7 },
        seconds: if quick { 1.0 } else { 3.0 },
    };
    println!(
        "animaudio scene cost — 48 kHz stereo, 512-frame blocks, car-engine emitters; median of {} interleaved runs of {} s, thread CPU time (shared machine)\n",
        b.reps, b.seconds
    );

    // 1. Each effect per emitter: 16 audible emitters, the effect alone against none.
    let n = 16;
    let frames = n as f64 * b.seconds * RATE;
    let none = b.compile("none", &b.scene_text(ALL, n, n, ""));
    println!(
        "{:<34} {:>14} {:>12}",
        "chain (16 audible emitters)", "ns/frame/emit", "× none"
    );
    let chains = [
        ("doppler", "\"doppler\""),
        ("distance", "\"distance\""),
        ("air", "\"air\""),
        ("occlusion", "\"occlusion\""),
        ("pan", "\"pan\""),
        ("reverb", "\"reverb\""),
        (
            "all six",
            "\"doppler\", \"distance\", \"air\", \"occlusion\", \"pan\", \"reverb\"",
        ),
    ];
    let mut base_ns = Vec::new();
    for (name, chain) in chains {
        // Occlusion with a closed filter, or it is bypassed.
        let text = b.scene_text(ALL, n, n, chain).replace(
            "params = {",
            "occlusion = { cutoff_hz = 2000.0 }\nparams = {",
        );
        let (t0, t, ratio) = b.pair(&none, &b.compile(name, &text));
        base_ns.push(t0 / frames * 1e9);
        println!(
            "{:<34} {:>14.1} {:>12.3}",
            format!("+ {name}"),
            (t - t0) / frames * 1e9,
            ratio
        );
    }
    println!(
        "{:<34} {:>14.1} {:>12}",
        "none (behaviour and mix only)",
        median(base_ns),
        "1.000"
    );

    // 2. Virtual emitters cost next to nothing.
    let chain = "\"distance\", \"pan\"";
    let small = b.compile("small", &b.scene_text(ALL, 20, 20, chain));
    let crowd = b.compile("crowd", &b.scene_text(ALL, 1000, 20, chain));
    let (ts, tc, ratio) = b.pair(&small, &crowd);
    println!("\n{:<38} {:>14} {:>10}", "scene", "CPU ms per s", "ratio");
    println!(
        "{:<38} {:>14.2} {:>10}",
        "20 emitters, 20 audible",
        ts / b.seconds * 1e3,
        "1.000"
    );
    println!(
        "{:<38} {:>14.2} {:>10.3}   (target ≤ 1.3)",
        "1000 emitters, 20 audible",
        tc / b.seconds * 1e3,
        ratio
    );

    // 3. Effects declared but unused are not built.
    let bare = b.compile("bare", &b.scene_text("", n, n, ""));
    let declared = b.compile("declared", &b.scene_text(ALL, n, n, ""));
    let (tb, td, ratio) = b.pair(&bare, &declared);
    println!(
        "{:<38} {:>14.2} {:>10}",
        "16 emitters, no effects declared",
        tb / b.seconds * 1e3,
        "1.000"
    );
    println!(
        "{:<38} {:>14.2} {:>10.3}   (target ≤ 1.02)",
        "16 emitters, all six declared, unused",
        td / b.seconds * 1e3,
        ratio
    );
    let _ = std::fs::remove_dir_all(&dir);
}
