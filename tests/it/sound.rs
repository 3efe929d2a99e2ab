//! What a listener hears in the committed banks and demo behaviours (issue 12): each
//! defect measured there is a test here that would have caught it.
//!
//! - flow beds never repeat and never drop out (rain repeated every 4 s);
//! - no committed clip carries DC or energy below 20 Hz (sand, the explosion);
//! - every committed one-shot ends below −60 dBFS (roll, scrape, creak ended on a step);
//! - a burst's averaged energy dies away instead of stopping on a cliff;
//! - the explosion is as loud as the glass and heard above 20 Hz;
//! - the blast model's echoes are diffuse, not isolated ticks;
//! - the four footstep surfaces sit within ±2 LU, patches normalise to a loudness
//!   target, and `inspect` prints loudness;
//! - draft strings keep their second partial in tune at high notes.

use std::path::{Path, PathBuf};

use animaudio::clip::{load_wav, Clip};
use animaudio::param::Automation;
use animaudio::synth::string::{measure_pitch_hz, Settings as StringSettings};
use animaudio::synth::{Model, ModelKind, Patch, SynthContext, SynthOptions, SynthRng};
use animaudio::{
    render_offline, Behavior, CompileOptions, LoudnessMeter, Program, Quality, RenderOptions,
    Trigger,
};
use rand::SeedableRng;

use crate::util::{animaudio, patches, TempDir};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn db(x: f64) -> f64 {
    10.0 * x.log10()
}

/// In place over (re, im) pairs (`buf.len()` a power of two), with the library's one
/// FFT; the inverse (unscaled) by conjugating before and after.
fn fft(buf: &mut [(f64, f64)], inverse: bool) {
    let sign = if inverse { -1.0 } else { 1.0 };
    let (mut re, mut im): (Vec<f64>, Vec<f64>) = buf.iter().map(|&(r, i)| (r, sign * i)).unzip();
    animaudio::picture::spectrum::fft(&mut re, &mut im);
    for (b, (r, i)) in buf.iter_mut().zip(re.into_iter().zip(im)) {
        *b = (r, sign * i);
    }
}

/// The power spectrum of `x` zero-padded to twice its length (a power of two).
fn power_spectrum(x: &[f64]) -> Vec<(f64, f64)> {
    let n = (2 * x.len()).max(2).next_power_of_two();
    let mut buf: Vec<(f64, f64)> = x.iter().map(|&v| (v, 0.0)).collect();
    buf.resize(n, (0.0, 0.0));
    fft(&mut buf, false);
    buf
}

/// Share of the energy at or below `hz`.
fn share_below(x: &[f64], rate: f64, hz: f64) -> f64 {
    let spec = power_spectrum(x);
    let n = spec.len();
    let (mut low, mut total) = (0.0, 0.0);
    for (k, (re, im)) in spec.iter().enumerate().take(n / 2 + 1) {
        let p = re * re + im * im;
        total += p;
        if k as f64 * rate / n as f64 <= hz {
            low += p;
        }
    }
    if total > 0.0 {
        low / total
    } else {
        0.0
    }
}

/// The largest normalised autocorrelation at lags from `min_lag` seconds to half
/// the length (each lag normalised by its overlap), and that lag in seconds.
fn repetition(x: &[f64], rate: f64, min_lag: f64) -> (f64, f64) {
    let mut spec = power_spectrum(x);
    for c in &mut spec {
        *c = (c.0 * c.0 + c.1 * c.1, 0.0);
    }
    fft(&mut spec, true);
    let r0 = spec[0].0;
    let mut best = (0.0, 0.0);
    let first = (min_lag * rate).ceil() as usize;
    for (lag, r) in spec.iter().enumerate().take(x.len() / 2).skip(first) {
        let overlap = (x.len() - lag) as f64 / x.len() as f64;
        let v = r.0 / r0 / overlap;
        if v > best.0 {
            best = (v, lag as f64 / rate);
        }
    }
    best
}

/// Stretches of at least 10 ms with every sample below −90 dBFS.
fn silent_gaps(x: &[f64], rate: f64) -> usize {
    let quiet = 10f64.powf(-90.0 / 20.0);
    let min = (0.01 * rate) as usize;
    let (mut run, mut count) = (0, 0);
    for v in x {
        if v.abs() < quiet {
            run += 1;
            if run == min {
                count += 1;
            }
        } else {
            run = 0;
        }
    }
    count
}

fn mono_clip(c: &Clip) -> Vec<f64> {
    let k = c.channels.len() as f64;
    (0..c.frames())
        .map(|i| c.channels.iter().map(|ch| f64::from(ch[i])).sum::<f64>() / k)
        .collect()
}

fn mono_stereo(x: &[f32]) -> Vec<f64> {
    x.chunks(2)
        .map(|f| 0.5 * (f64::from(f[0]) + f64::from(f[1])))
        .collect()
}

/// Every committed bank WAV with the patch that makes it (a clip belongs to the
/// patch whose output directory holds it and whose name starts its stem).
fn committed_clips() -> Vec<(PathBuf, Clip, Patch)> {
    let patches: Vec<Patch> = patches()
        .iter()
        .map(|p| Patch::load(p).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    let mut out = Vec::new();
    for patch in patches {
        let dir = patch.output_dir().expect("every patch has a bank");
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .expect("bank directory")
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| {
                let stem = p
                    .file_stem()
                    .map_or(String::new(), |s| s.to_string_lossy().into());
                p.extension().is_some_and(|x| x == "wav")
                    && (stem == patch.name || stem.starts_with(&format!("{}_", patch.name)))
            })
            .collect();
        files.sort();
        assert!(
            !files.is_empty(),
            "{}: no committed clips",
            patch.path.display()
        );
        for f in files {
            let clip = load_wav(&f).unwrap_or_else(|e| panic!("{e}"));
            out.push((f, clip, patch.clone()));
        }
    }
    out
}

/// Item 3: no committed clip carries DC (the mean at least 60 dB below the RMS)
/// or more than 5 % of its energy below 20 Hz, unless its patch turns the low cut
/// off and says why on that line. The stochastic model's sand had DC at −7 dB
/// and half its energy there; wood, metal and debris (modal) −23 to −37 dB.
#[test]
fn committed_clips_have_no_dc_or_infrasound() {
    let mut problems = Vec::new();
    let mut worst = (f64::NEG_INFINITY, 0.0f64);
    for (path, clip, patch) in committed_clips() {
        if patch.file.low_cut_hz == 0.0 {
            let source = std::fs::read_to_string(&patch.path).unwrap();
            let said = source
                .lines()
                .any(|l| l.trim_start().starts_with("low_cut_hz") && l.contains('#'));
            assert!(
                said,
                "{}: low_cut_hz = 0 without a comment saying why",
                patch.path.display()
            );
            continue;
        }
        let rms = (clip
            .channels
            .iter()
            .flatten()
            .map(|&s| f64::from(s) * f64::from(s))
            .sum::<f64>()
            / (clip.frames() * clip.channels.len()) as f64)
            .sqrt();
        for c in &clip.channels {
            let mean = c.iter().map(|&s| f64::from(s)).sum::<f64>() / c.len() as f64;
            let rel = 20.0 * (mean.abs() / rms).log10();
            worst.0 = worst.0.max(rel);
            if rel > -60.0 {
                problems.push(format!("{}: DC {rel:.1} dB re RMS", path.display()));
            }
        }
        let low = share_below(&mono_clip(&clip), clip.sample_rate, 20.0);
        worst.1 = worst.1.max(low);
        if low >= 0.05 {
            problems.push(format!(
                "{}: {:.1} % below 20 Hz",
                path.display(),
                100.0 * low
            ));
        }
    }
    println!(
        "worst DC {:.1} dB re RMS, worst share below 20 Hz {:.2} %",
        worst.0,
        100.0 * worst.1
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// Item 6: every committed one-shot (a clip without loop points) ends quietly —
/// its last 5 ms below −60 dBFS. `roll` ended at +0.23, `scrape` at −0.028.
#[test]
fn committed_one_shots_end_below_minus_60_dbfs() {
    let mut problems = Vec::new();
    let mut worst = f64::NEG_INFINITY;
    let mut one_shots = 0;
    for (path, clip, patch) in committed_clips() {
        // Loops (WAVs keep no loop points): beds made seamless by their patch, and
        // the engine's RPM-keyed loop set.
        if patch.file.loop_crossfade.is_some() || patch.file.model == ModelKind::Combustion {
            continue;
        }
        one_shots += 1;
        let tail = ((0.005 * clip.sample_rate) as usize).min(clip.frames());
        let end = clip
            .channels
            .iter()
            .flat_map(|c| c[c.len() - tail..].iter())
            .fold(0.0f64, |m, &s| m.max(f64::from(s).abs()));
        let level = 20.0 * end.log10();
        worst = worst.max(level);
        if level >= -60.0 {
            problems.push(format!("{}: last 5 ms at {level:.1} dBFS", path.display()));
        }
    }
    println!("{one_shots} one-shots, loudest end {worst:.1} dBFS");
    assert!(one_shots > 100, "only {one_shots} one-shots found");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

fn compile_demo(name: &str, rate: f64) -> Program {
    let b = Behavior::load(root().join("behaviors").join(name)).unwrap_or_else(|e| panic!("{e}"));
    Program::compile(
        &b,
        &CompileOptions {
            sample_rate: rate,
            quality: Quality::Game,
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn render(
    program: &Program,
    seconds: f64,
    seed: u64,
    params: &[&str],
    triggers: &[f64],
) -> Vec<f32> {
    let opts = RenderOptions {
        seconds,
        seed,
        automation: params
            .iter()
            .map(|p| Automation::parse(p).unwrap())
            .collect(),
        triggers: triggers
            .iter()
            .map(|&t| Trigger {
                name: None,
                seconds: t,
                intensity: 1.0,
            })
            .collect(),
    };
    render_offline(program, &opts, &mut |_, _| {}).unwrap()
}

/// Item 1: a flow runs forever without repeating, its bed included. Over 60 s at
/// several parameter values no lag of 0.5 s or more correlates above 0.5 (the rain
/// bed's 4 s loop correlated 0.96 at intensity 0.3), and no stretch of 10 ms drops
/// below −90 dBFS (light rain fell to digital silence 211 times in 30 s).
#[test]
fn flow_beds_never_repeat_or_drop_out() {
    let rate = 16_000.0;
    let cases: [(&str, &[&str]); 6] = [
        ("rain.toml", &["intensity=0"]),
        ("rain.toml", &["intensity=0.3"]),
        ("rain.toml", &["intensity=1"]),
        ("forest.toml", &["activity=0", "wind=0.3"]),
        ("forest.toml", &["activity=0", "wind=1"]),
        ("forest.toml", &["activity=1", "wind=0.5"]),
    ];
    let results: Vec<(String, f64, f64, usize)> = std::thread::scope(|s| {
        let jobs: Vec<_> = cases
            .iter()
            .map(|(file, params)| {
                s.spawn(move || {
                    let p = compile_demo(file, rate);
                    let x = mono_stereo(&render(&p, 60.0, 1, params, &[]));
                    let (rep, at) = repetition(&x, rate, 0.5);
                    (
                        format!("{file} {}", params.join(" ")),
                        rep,
                        at,
                        silent_gaps(&x, rate),
                    )
                })
            })
            .collect();
        jobs.into_iter()
            .map(|j| j.join().expect("no panic"))
            .collect()
    });
    for (name, rep, at, gaps) in &results {
        println!("{name:<36} repetition {rep:.3} at {at:.2} s, {gaps} silent gaps");
    }
    for (name, rep, at, gaps) in results {
        assert!(
            rep <= 0.5,
            "{name}: correlates {rep:.3} with itself {at:.2} s later"
        );
        assert_eq!(gaps, 0, "{name}: {gaps} stretches of digital silence");
    }
}

/// The energy envelope (10 ms windows) of `x`, summed into `acc`.
fn add_envelope(acc: &mut Vec<f64>, x: &[f64], rate: f64) {
    let w = (0.01 * rate) as usize;
    let e: Vec<f64> = x.chunks(w).map(|c| c.iter().map(|v| v * v).sum()).collect();
    if acc.len() < e.len() {
        acc.resize(e.len(), 0.0);
    }
    acc.iter_mut().zip(&e).for_each(|(a, v)| *a += v);
}

/// How far an energy envelope (10 ms windows, smoothed; dB re its peak) bulges above the
/// straight line from its peak to where it first falls 40 dB below it, in dB. An
/// exponential decay is that straight line; sums of decays sag below it; a burst
/// that holds its level and then stops bulges above it by as much as it held.
fn bulge_db(env: &[f64]) -> (f64, f64, f64) {
    // Smoothed over ±50 ms, so that a moment between two late particles is not
    // taken for the end.
    let env: Vec<f64> = (0..env.len())
        .map(|i| {
            let w = &env[i.saturating_sub(5)..(i + 6).min(env.len())];
            w.iter().sum::<f64>() / w.len() as f64
        })
        .collect();
    let peak = env.iter().copied().fold(0.0, f64::max);
    let at = env.iter().position(|&v| v == peak).unwrap();
    let d: Vec<f64> = env.iter().map(|&v| db(v / peak)).collect();
    let end = (at..d.len()).find(|&i| d[i] < -40.0).unwrap_or(d.len() - 1);
    let slope = d[end] / (end - at) as f64;
    let (mut worst, mut when) = (0.0f64, 0.0);
    for (i, v) in d.iter().enumerate().take(end).skip(at) {
        let above = v - slope * (i - at) as f64;
        if above > worst {
            (worst, when) = (above, i as f64 * 0.01);
        }
    }
    (worst, when, (end - at) as f64 * 0.01)
}

/// A demo burst with its body and tail taken out: its pool's particles alone.
fn pool_only(dir: &TempDir, file: &str, rate: f64) -> Program {
    let text = std::fs::read_to_string(root().join("behaviors").join(file)).unwrap();
    let cut = text.find("\n[burst.body]").expect("the demo has a body");
    let samples = root().join("samples");
    let text = text[..cut].replace(
        "bank = \"../samples",
        &format!("bank = \"{}", samples.display()),
    );
    let path = dir.path(file);
    std::fs::write(&path, text).unwrap();
    let b = Behavior::load(&path).unwrap_or_else(|e| panic!("{e}"));
    Program::compile(
        &b,
        &CompileOptions {
            sample_rate: rate,
            quality: Quality::Game,
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Item 4: the energy of a burst's particles, averaged over 20 seeds (one trigger
/// at intensity 1), dies away as a decay does: it never bulges more than 12 dB
/// above the straight line from its peak to −40 dB. The density envelope was cut
/// at the duration while still 13 dB up: the debris held (−17 dB at 1.8 s), then
/// fell to −80 dB by 2.0 s, about a 20 dB bulge; glass (−8 dB at 1.0 s, −75 dB at
/// 1.6 s) about 18 dB. The voice cap flattens the first, densest part a little
/// (glass bulges some 10 dB still). Item 2 on the whole
/// demos: the explosion is heard — under 5 % of its energy below 20 Hz (67 % was)
/// and its median loudness within 3 LU of the glass's (it was 7 LU quieter).
#[test]
fn bursts_die_away_and_the_explosion_is_heard() {
    let rate = 24_000.0;
    let seeds = 20u64;
    let dir = TempDir::new("bursts");
    let bulge = |file: &str| {
        let p = pool_only(&dir, file, rate);
        let mut env = Vec::new();
        for seed in 0..seeds {
            add_envelope(
                &mut env,
                &mono_stereo(&render(&p, 4.0, seed, &[], &[0.1])),
                rate,
            );
        }
        bulge_db(&env)
    };
    let whole = |file: &str| {
        let p = compile_demo(file, rate);
        let mut lufs = Vec::new();
        let mut low = 0.0;
        for seed in 0..seeds {
            let out = render(&p, 4.0, seed, &[], &[0.1]);
            let l: Vec<f32> = out.iter().step_by(2).copied().collect();
            let r: Vec<f32> = out.iter().skip(1).step_by(2).copied().collect();
            lufs.push(LoudnessMeter::integrated(&[&l, &r], rate).unwrap());
            low += share_below(&mono_stereo(&out), rate, 20.0) / seeds as f64;
        }
        lufs.sort_by(f64::total_cmp);
        (lufs[lufs.len() / 2], low)
    };
    for file in ["explosion.toml", "glass_shatter.toml"] {
        let (b, at, span) = bulge(file);
        println!("{file}: particles' energy bulges {b:.1} dB above a straight decay (at {at:.2} s; −40 dB after {span:.2} s)");
        assert!(
            b <= 12.0,
            "{file}: the particles' energy holds and then stops: a {b:.1} dB bulge at {at:.2} s"
        );
    }
    let (boom, boom_low) = whole("explosion.toml");
    let (glass, _) = whole("glass_shatter.toml");
    println!(
        "explosion: median {boom:.1} LUFS, {:.1} % below 20 Hz; glass: median {glass:.1} LUFS",
        100.0 * boom_low
    );
    assert!(
        boom_low < 0.05,
        "explosion: {:.1} % below 20 Hz",
        100.0 * boom_low
    );
    assert!(
        (boom - glass).abs() <= 3.0,
        "explosion {boom:.1} LUFS vs glass {glass:.1} LUFS"
    );
}

/// The loudest 1 ms window after the loudest 50 ms of `x`, relative to the median
/// of the 1 ms windows within ±50 ms of it, in dB.
fn tick_db(x: &[f64], rate: f64) -> f64 {
    let w = (0.001 * rate) as usize;
    let ms: Vec<f64> = x
        .chunks(w)
        .map(|c| c.iter().map(|v| v * v).sum::<f64>() / c.len() as f64)
        .collect();
    let peak = (0..ms.len())
        .max_by(|&a, &b| ms[a].total_cmp(&ms[b]))
        .unwrap();
    let mut best = f64::NEG_INFINITY;
    for i in (peak + 50).min(ms.len())..ms.len() {
        if ms[i] < 1e-6 {
            continue;
        }
        let mut around = ms[i.saturating_sub(50)..(i + 51).min(ms.len())].to_vec();
        around.sort_by(f64::total_cmp);
        let median = around[around.len() / 2];
        if median > 0.0 {
            best = best.max(db(ms[i] / median));
        }
    }
    best
}

/// Item 5: the blast model's echoes are diffuse reflections, not isolated ticks:
/// in every committed gun shot, gun tail and boom no 1 ms stands more than 20 dB
/// above the 100 ms around it (single-tick echoes stood 33–50 dB out: gun
/// `tail_02` at 1.2 s, the shots' slap-backs 34–51 dB).
#[test]
fn blast_echoes_are_diffuse() {
    let mut seen = 0;
    for (path, clip, patch) in committed_clips() {
        if !["shot", "tail", "boom"].contains(&patch.name.as_str()) {
            continue;
        }
        seen += 1;
        let t = tick_db(&mono_clip(&clip), clip.sample_rate);
        println!(
            "{}: loudest 1 ms {t:.1} dB over its surroundings",
            path.display()
        );
        assert!(
            t <= 20.0,
            "{}: an echo stands {t:.1} dB out of its tail",
            path.display()
        );
    }
    assert_eq!(seen, 14, "eight gun shots, three gun tails and three booms");
}

/// Item 9: the demo banks of one kind — the four footstep surfaces — sit within
/// ±2 LU of their common mean (wood read −16, sand −27 LUFS).
#[test]
fn footstep_surfaces_sit_within_2_lu() {
    let mut all = Vec::new();
    for (path, clip, _) in committed_clips() {
        if path
            .parent()
            .and_then(Path::file_name)
            .is_some_and(|d| d == "footsteps")
        {
            let planar: Vec<&[f32]> = clip.channels.iter().map(Vec::as_slice).collect();
            let l = LoudnessMeter::integrated(&planar, clip.sample_rate).unwrap();
            all.push((path, l));
        }
    }
    assert_eq!(all.len(), 32, "four surfaces of eight steps");
    let mean = all.iter().map(|a| a.1).sum::<f64>() / all.len() as f64;
    let (lo, hi) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), a| {
            (lo.min(a.1), hi.max(a.1))
        });
    println!("footsteps: mean {mean:.1} LUFS, {lo:.1} .. {hi:.1}");
    for (path, l) in &all {
        assert!(
            (l - mean).abs() <= 2.0,
            "{}: {l:.1} LUFS, mean {mean:.1}",
            path.display()
        );
    }
}

/// Item 9: a patch normalises to a loudness target, the peak then being a ceiling.
#[test]
fn patches_normalise_to_a_loudness_target() {
    let dir = TempDir::new("loudness");
    let write = |extra: &str| {
        let path = dir.path("steps.toml");
        std::fs::write(
            &path,
            format!(
                "model = \"stochastic\"\nvariations = 3\nseed = 4\nseconds = 0.6\n{extra}\n\
                 [stochastic]\npreset = \"gravel\"\n"
            ),
        )
        .unwrap();
        Patch::load(&path).unwrap_or_else(|e| panic!("{e}"))
    };
    let measure = |p: &Patch| -> Vec<(f64, f64)> {
        p.render(&SynthOptions::default())
            .unwrap()
            .iter()
            .map(|r| {
                let planar: Vec<&[f32]> = r.clip.channels.iter().map(Vec::as_slice).collect();
                let l = LoudnessMeter::integrated(&planar, r.clip.sample_rate).unwrap();
                (l, 20.0 * f64::from(r.clip.peak()).log10())
            })
            .collect()
    };
    for (l, _) in measure(&write("loudness_lufs = -30.0")) {
        assert!((l + 30.0).abs() < 0.1, "{l:.2} LUFS, want −30");
    }
    // A −40 dBFS ceiling binds before −30 LUFS is reached.
    for (l, peak) in measure(&write("loudness_lufs = -30.0\npeak_db = -40.0")) {
        assert!(
            peak <= -39.99 && l < -30.5,
            "{l:.2} LUFS at a {peak:.2} dBFS peak"
        );
    }
    let err = Patch::parse(
        "model = \"stochastic\"\nloudness_lufs = 3.0\n[stochastic]\n",
        Path::new("x.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("x.toml:2") && err.contains("loudness_lufs"),
        "{err}"
    );
}

/// Item 9: `inspect` prints integrated loudness for a WAV, a patch's renders and a
/// behaviour's render.
#[test]
fn inspect_prints_loudness() {
    for file in [
        "samples/footsteps/wood_01.wav",
        "samples/synth/step_sand.toml",
        "behaviors/glass_shatter.toml",
    ] {
        let out = animaudio(&["inspect", file]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{file}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        // A patch prints its target too; the measured line names its clips.
        let measured =
            |l: &str| !file.ends_with(".toml") || !file.contains("synth") || l.contains("clip(s)");
        let line = text
            .lines()
            .find(|l| l.contains("loudness") && l.contains("LUFS") && measured(l))
            .unwrap_or_else(|| panic!("{file}: no loudness in\n{text}"));
        let value: f64 = line
            .split_whitespace()
            .find_map(|w| w.parse().ok())
            .unwrap_or_else(|| panic!("{file}: no number in {line:?}"));
        println!("{file}: {line}");
        assert!((-40.0..-5.0).contains(&value), "{file}: {line}");
    }
}

/// Item 10: the draft tier keeps a high note's second partial where the
/// reference tier puts it (at 3.52 kHz it was 214–234 cents off).
#[test]
fn draft_strings_keep_high_partials_in_tune() {
    let rate = 48_000.0;
    let partial = |f0: f64, q: Quality, k: f64| {
        let s = StringSettings {
            freq_hz: f0,
            decay_s: 20.0,
            brightness: 0.9,
            ..StringSettings::default()
        };
        let ctx = SynthContext {
            sample_rate: rate,
            quality: q,
            seconds: 1.6,
        };
        let mut rng = SynthRng::seed_from_u64(7);
        let x = s
            .render(&ctx, &mut rng)
            .unwrap()
            .remove(0)
            .clip
            .channels
            .remove(0);
        measure_pitch_hz(&x, rate, k * f0)
    };
    for f0 in [1760.0, 2637.0, 3520.0] {
        let reference = partial(f0, Quality::Reference, 2.0);
        let draft = partial(f0, Quality::Draft, 2.0);
        let cents = 1200.0 * (draft / reference).log2();
        println!("{f0} Hz: draft second partial {cents:+.1} cents from the reference's");
        assert!(
            cents.abs() <= 20.0,
            "{f0} Hz: draft partial 2 is {cents:+.1} cents off"
        );
    }
}
