//! What accuracy costs in time, in one report and one picture.
//!
//! Measures every quality tier of every component — the interpolation tiers, each
//! synthesis model's patches, the mass–spring integrators, each export codec's
//! encoder settings — as an error in dB against its reference and a cost in ns per
//! output sample, and writes `report.md` (the table, the method, the machine, the
//! date, codec decode cost and the scene effects' cost per emitter-frame, which have
//! no tiers) and `accuracy.svg` (error against log cost, one series per component,
//! the Pareto front joined by a line) into the output directory. Fails when a series
//! is missing or a figure is not finite.
//!
//! ```text
//! cargo run --release -p animaudio-tools --bin report -- -o docs/accuracy
//! cargo run --release -p animaudio-tools --bin report -- --quick -o target/accuracy-quick
//! ```

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use animaudio::codec::{Codec, EncodeOptions};
use animaudio::synth::Patch;
use animaudio_tools::measure::synth::{
    log_spectral_distance_db, metric_for, patch_paths, sample_error_db, samples, Metric,
    LSD_FLOOR_DB, LSD_FRAME,
};
use animaudio_tools::measure::{codec, interp, mass_spring, scene, synth};

/// The synthesis models the report expects a series for.
const MODELS: [&str; 9] = [
    "bird",
    "blast",
    "combustion",
    "friction",
    "mass-spring",
    "modal",
    "stochastic",
    "string",
    "wind",
];
const RESAMPLING: &str = "resampling";
const INTEGRATORS: &str = "integrators";
/// Chain size of the integrator comparison.
const CHAIN_N: usize = 8;
/// Longest take in `--quick` mode, in seconds.
const QUICK_SECONDS: f64 = 0.25;

/// One measured point.
struct Row {
    /// The series (component).
    series: String,
    /// What was measured within the series (patch, integrator).
    item: String,
    /// The tier.
    tier: String,
    /// The metric's name, as printed.
    metric: &'static str,
    /// Error in dB; −∞ means exact (the reference itself, or bit-identical).
    error_db: f64,
    /// The other metric, for synthesis rows (sample error where LSD is used, and back).
    other_db: Option<f64>,
    /// ns per output sample.
    ns: f64,
    /// On the Pareto front.
    front: bool,
    /// The reference itself (exact by definition): plotted, but not on the front.
    is_reference: bool,
}

struct Args {
    out: PathBuf,
    quick: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut out = None;
    let mut quick = false;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--quick" => quick = true,
            "-o" | "--out" => out = it.next().map(PathBuf::from),
            "-h" | "--help" => {
                return Err("usage: report [--quick] -o DIR".to_owned());
            }
            other => {
                return Err(format!(
                    "unknown argument {other:?}; usage: report [--quick] -o DIR"
                ))
            }
        }
    }
    Ok(Args {
        out: out.ok_or("missing -o DIR")?,
        quick,
    })
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let load = std::fs::read_to_string("/proc/loadavg")
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(", "))
        .unwrap_or_else(|_| "unknown".to_owned());
    let t0 = Instant::now();
    let mut rows = Vec::new();
    eprintln!("report: interpolation tiers");
    measure_interp(args.quick, &mut rows);
    eprintln!("report: synthesis patches");
    let synth_runs = measure_synth(args.quick, &mut rows);
    eprintln!("report: mass–spring integrators");
    let chain_seconds = measure_integrators(args.quick, &mut rows);
    eprintln!("report: codecs");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tools/ sits in the workspace")
        .to_path_buf();
    let codecs = measure_codecs(&root, args.quick, &mut rows);
    eprintln!("report: scene effects");
    let scene = scene::measure(&root, args.quick);
    mark_front(&mut rows);

    for r in &rows {
        println!(
            "{:<12} {:<24} {:<10} {:<7} {:>9} {:>10.2}{}",
            r.series,
            r.item,
            r.tier,
            r.metric,
            fmt_db(r.error_db),
            r.ns,
            if r.front { "  front" } else { "" }
        );
    }
    let mut problems = check(&rows);
    check_extras(&codecs, &scene, &mut problems);
    let method = Method {
        quick: args.quick,
        load,
        synth_runs,
        chain_seconds,
        codecs,
        scene,
        wall_s: t0.elapsed().as_secs_f64(),
    };
    if let Err(e) = std::fs::create_dir_all(&args.out) {
        eprintln!("{}: {e}", args.out.display());
        return ExitCode::FAILURE;
    }
    let md = markdown(&rows, &method, &problems);
    let svg = svg(&rows);
    for (name, text) in [("report.md", md), ("accuracy.svg", svg)] {
        let path = args.out.join(name);
        if let Err(e) = std::fs::write(&path, text) {
            eprintln!("{}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        println!("wrote {}", path.display());
    }
    println!(
        "{} rows, {} on the Pareto front, {:.1} s",
        rows.len(),
        rows.iter().filter(|r| r.front).count(),
        method.wall_s
    );
    if problems.is_empty() {
        ExitCode::SUCCESS
    } else {
        for p in &problems {
            eprintln!("report: {p}");
        }
        ExitCode::FAILURE
    }
}

fn measure_interp(quick: bool, rows: &mut Vec<Row>) {
    let cfg = interp::Config::new(quick);
    let src = interp::sine_source(cfg.source_len);
    for (kind, name) in interp::TIERS {
        let (snr, ns) = interp::tier_summary(kind, &cfg, &src);
        rows.push(Row {
            series: RESAMPLING.to_owned(),
            item: "1 kHz sine".to_owned(),
            tier: name.to_owned(),
            metric: "−SNR",
            error_db: -snr,
            other_db: None,
            ns,
            front: false,
            is_reference: false,
        });
    }
}

/// Returns the renders per tier (the median is taken).
fn measure_synth(quick: bool, rows: &mut Vec<Row>) -> usize {
    let runs = if quick { 3 } else { 5 };
    for path in patch_paths() {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let mut patch = match Patch::load(&path) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        if quick {
            let f = &mut patch.file;
            f.seconds = f.seconds.min(QUICK_SECONDS);
            f.loop_crossfade = f.loop_crossfade.map(|x| x.min(f.seconds / 4.0));
        }
        let model = patch.file.model.to_string();
        let (metric, _) = metric_for(&model);
        let renders: Vec<_> = synth::TIERS
            .iter()
            .map(|&(q, tier)| (tier, synth::render(&patch, q, runs)))
            .collect();
        let reference = &renders[2].1 .0;
        for (tier, (takes, secs)) in &renders {
            let ns = secs * 1e9 / samples(takes).max(1) as f64;
            let sample = sample_error_db(takes, reference);
            let lsd = log_spectral_distance_db(takes, reference);
            let is_reference = *tier == "reference";
            let (error_db, other_db) = match metric {
                Metric::Sample => (sample, Some(lsd)),
                Metric::Spectral if is_reference || lsd == 0.0 => (f64::NEG_INFINITY, Some(sample)),
                Metric::Spectral => (lsd, Some(sample)),
            };
            rows.push(Row {
                series: model.clone(),
                item: name.clone(),
                tier: (*tier).to_owned(),
                metric: metric.name(),
                error_db,
                other_db,
                ns,
                front: false,
                is_reference,
            });
        }
    }
    runs
}

/// Returns the chain's simulated seconds.
fn measure_integrators(quick: bool, rows: &mut Vec<Row>) -> f64 {
    let seconds = if quick { 0.25 } else { 1.0 };
    let reps = if quick { 15 } else { 40 };
    for (pi, (name, integrator)) in mass_spring::PLANS.iter().enumerate() {
        let stepping = mass_spring::plan_stepping(pi, CHAIN_N);
        let (error_db, ns) =
            match mass_spring::chain_case(CHAIN_N, *integrator, stepping, seconds, reps) {
                Ok((db, ns, _, _)) => (db, ns),
                Err(m) => {
                    eprintln!("{name}: refused: {m}");
                    (f64::NAN, f64::NAN)
                }
            };
        rows.push(Row {
            series: INTEGRATORS.to_owned(),
            item: format!("chain N={CHAIN_N}"),
            tier: (*name).to_owned(),
            metric: "analytic",
            error_db,
            other_db: None,
            ns,
            front: false,
            is_reference: false,
        });
    }
    seconds
}

/// The codec series' names, in `Codec::ALL` order.
fn codec_series(c: Codec) -> String {
    c.name().to_owned()
}

/// A codec point's tier name.
fn codec_tier(c: Codec, lookahead: usize) -> String {
    match (c, lookahead) {
        (Codec::Pcm16, _) => "no search".to_owned(),
        (_, 0) => "greedy".to_owned(),
        (_, l) if l == EncodeOptions::default().lookahead => format!("lookahead {l} (default)"),
        (_, l) => format!("lookahead {l}"),
    }
}

/// What the codec measurement found besides its rows.
struct CodecRun {
    clips: Vec<(String, usize)>,
    runs: usize,
    /// Decode ns per sample per codec, or why it failed.
    decode: Result<Vec<(Codec, f64)>, String>,
}

fn measure_codecs(root: &std::path::Path, quick: bool, rows: &mut Vec<Row>) -> CodecRun {
    let runs = if quick { 1 } else { 5 };
    let clips = match codec::clips(root, quick) {
        Ok(c) => c,
        Err(e) => {
            return CodecRun {
                clips: Vec::new(),
                runs,
                decode: Err(e),
            }
        }
    };
    let item = format!("{} demo clips", clips.len());
    match codec::points(&clips, runs) {
        Ok(points) => {
            for p in points {
                rows.push(Row {
                    series: codec_series(p.codec),
                    item: item.clone(),
                    tier: codec_tier(p.codec, p.lookahead),
                    metric: "−SNR",
                    error_db: p.error_db,
                    other_db: None,
                    ns: p.encode_ns,
                    front: false,
                    // PCM16 is the 16-bit source itself, the codecs' reference: at
                    // a few ns and exact it would dominate every other point.
                    is_reference: p.codec == Codec::Pcm16,
                });
            }
        }
        Err(e) => eprintln!("codecs: {e}"),
    }
    CodecRun {
        clips: clips.iter().map(|c| (c.bank.clone(), c.f.len())).collect(),
        runs,
        decode: codec::decode_ns(&clips, runs.max(3)),
    }
}

/// Marks the points no other point beats on both axes (cost and error, lower is
/// better on each; a tie on one axis and a win on the other beats).
fn mark_front(rows: &mut [Row]) {
    let mut order: Vec<usize> = (0..rows.len())
        .filter(|&i| rows[i].ns.is_finite() && !rows[i].error_db.is_nan() && !rows[i].is_reference)
        .collect();
    order.sort_by(|&a, &b| {
        rows[a]
            .ns
            .total_cmp(&rows[b].ns)
            .then(rows[a].error_db.total_cmp(&rows[b].error_db))
    });
    let mut best = f64::INFINITY;
    for i in order {
        if rows[i].error_db < best {
            best = rows[i].error_db;
            rows[i].front = true;
        }
    }
}

/// Missing series or tiers, and figures that are not finite (−∞ error is "exact").
fn check(rows: &[Row]) -> Vec<String> {
    let mut problems = Vec::new();
    let expect = |series: &str, tiers: &[&str], problems: &mut Vec<String>| {
        for t in tiers {
            if !rows.iter().any(|r| r.series == series && r.tier == *t) {
                problems.push(format!("series {series:?} has no {t:?} row"));
            }
        }
    };
    let interp_tiers: Vec<&str> = interp::TIERS.iter().map(|t| t.1).collect();
    expect(RESAMPLING, &interp_tiers, &mut problems);
    let synth_tiers: Vec<&str> = synth::TIERS.iter().map(|t| t.1).collect();
    for m in MODELS {
        expect(m, &synth_tiers, &mut problems);
    }
    let plans: Vec<&str> = mass_spring::PLANS.iter().map(|p| p.0).collect();
    expect(INTEGRATORS, &plans, &mut problems);
    for c in Codec::ALL {
        let tiers: Vec<String> = if c == Codec::Pcm16 {
            vec![codec_tier(c, 0)]
        } else {
            codec::LOOKAHEADS
                .iter()
                .map(|&l| codec_tier(c, l))
                .collect()
        };
        let tiers: Vec<&str> = tiers.iter().map(String::as_str).collect();
        expect(&codec_series(c), &tiers, &mut problems);
    }
    for r in rows {
        let what = format!("{} {} {}", r.series, r.item, r.tier);
        if !(r.ns.is_finite() && r.ns > 0.0) {
            problems.push(format!("{what}: cost {} ns/sample is not finite", r.ns));
        }
        if r.error_db.is_nan() || r.error_db == f64::INFINITY {
            problems.push(format!("{what}: error {} dB is not finite", r.error_db));
        }
        if r.other_db.is_some_and(|x| x.is_nan() || x == f64::INFINITY) {
            problems.push(format!("{what}: second metric is not finite"));
        }
    }
    problems
}

/// The tables that are not chart series: every codec has a finite decode cost and
/// every scene effect a finite added cost.
fn check_extras(codecs: &CodecRun, scene: &Result<scene::Run, String>, problems: &mut Vec<String>) {
    match &codecs.decode {
        Err(e) => problems.push(format!("codec decode: {e}")),
        Ok(d) => {
            for c in Codec::ALL {
                match d.iter().find(|x| x.0 == c) {
                    None => problems.push(format!("codec {c}: no decode cost")),
                    Some((_, ns)) if !(ns.is_finite() && *ns > 0.0) => {
                        problems.push(format!("codec {c}: decode cost {ns} ns is not finite"))
                    }
                    Some(_) => {}
                }
            }
        }
    }
    match scene {
        Err(e) => problems.push(format!("scene effects: {e}")),
        Ok(run) => {
            if !(run.base_ns.is_finite() && run.base_ns > 0.0) {
                problems.push(format!("scene: base cost {} ns is not finite", run.base_ns));
            }
            for k in animaudio::scene::EffectKind::ALL {
                match run.costs.iter().find(|c| c.effect == k.name()) {
                    None => problems.push(format!("scene effect {}: not measured", k.name())),
                    Some(c) if !(c.added_ns.is_finite() && c.ratio.is_finite()) => {
                        problems.push(format!(
                            "scene effect {}: cost {} ns is not finite",
                            c.effect, c.added_ns
                        ))
                    }
                    Some(_) => {}
                }
            }
        }
    }
}

fn fmt_db(db: f64) -> String {
    if db == f64::NEG_INFINITY {
        "exact".to_owned()
    } else {
        format!("{db:.1}")
    }
}

struct Method {
    quick: bool,
    /// /proc/loadavg's first three fields when the run started.
    load: String,
    synth_runs: usize,
    chain_seconds: f64,
    codecs: CodecRun,
    scene: Result<scene::Run, String>,
    wall_s: f64,
}

/// CPU model and logical cores from /proc/cpuinfo.
fn machine() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map_or("unknown CPU".to_owned(), |(_, v)| v.trim().to_owned());
    let cores = info.lines().filter(|l| l.starts_with("processor")).count();
    let available = std::thread::available_parallelism().map_or(0, usize::from);
    format!(
        "{model}, {cores} logical cores in /proc/cpuinfo ({available} available to this process)"
    )
}

/// Today's date (UTC) as YYYY-MM-DD, from the system clock.
fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let mut days = (secs / 86_400) as i64;
    let mut year = 1970;
    loop {
        let len = if is_leap(year) { 366 } else { 365 };
        if days < len {
            break;
        }
        days -= len;
        year += 1;
    }
    let months = [
        31,
        if is_leap(year) { 29 } else { 28 },
        31,
        30,
        31,
        30,
        31,
        31,
        30,
        31,
        30,
        31,
    ];
    let mut month = 1;
    for m in months {
        if days < m {
            break;
        }
        days -= m;
        month += 1;
    }
    format!("{year:04}-{month:02}-{:02}", days + 1)
}

fn is_leap(y: i64) -> bool {
    (y % 4 == 0 && y % 100 != 0) || y % 400 == 0
}

fn markdown(rows: &[Row], m: &Method, problems: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# What accuracy costs in time\n");
    let _ = writeln!(
        s,
        "Generated by `cargo run --release -p animaudio-tools --bin report -- {}-o DIR` on {} \
         (UTC){}.\n",
        if m.quick { "--quick " } else { "" },
        today(),
        if m.quick {
            ", quick mode: short renders, few runs — a smoke test, not figures to quote"
        } else {
            ""
        }
    );
    let _ = writeln!(s, "- Machine: {}", machine());
    let _ = writeln!(
        s,
        "- Load average (1, 5, 15 min) when the run started: {}. The machine is shared with \
         other work; compare figures within one run. Whole run: {:.0} s.\n",
        m.load, m.wall_s
    );
    let _ = writeln!(s, "![accuracy](accuracy.svg)\n");
    let _ = writeln!(s, "## Method\n");
    let _ = writeln!(
        s,
        "Every point is one tier of one component: its **error** in dB against the \
         component's reference (lower is better; *exact* means bit-identical or the \
         reference itself, drawn on the chart's bottom edge) and its **cost** in ns per \
         output sample on one core (log axis). The **Pareto front** is the set of points \
         no other point beats on both axes; on the chart it is the black line. A synthesis \
         model's reference tier is its own reference: it is drawn on the *exact* edge to \
         show its cost, but it is not a candidate for the front.\n"
    );
    let _ = writeln!(
        s,
        "- **resampling** (`measure::interp`, as `bench_interp`): a 1 kHz sine at 48 kHz \
         played through each interpolation tier at ratios {:?}. Error: −SNR against the \
         exact shifted sine, the worst of the ratios whose tone stays below 0.45 fs. Cost: \
         ns per output frame of `mix_pan` (one voice, stereo, 64-frame calls, the default \
         kernels of this CPU), median of {} repetitions, averaged over the ratios.",
        interp::RATIOS,
        interp::Config::new(m.quick).reps
    );
    let _ = writeln!(
        s,
        "- **synthesis models** (`measure::synth`, as `bench_synth`): every patch under \
         `samples/synth/`, one variation, at its own level, rendered at each tier{}; cost is \
         the median of {} renders per tier over the output samples. Error against the \
         reference tier, by the metric in the row's *metric* column:",
        if m.quick {
            format!(" (takes cut to {QUICK_SECONDS} s)")
        } else {
            String::new()
        },
        m.synth_runs
    );
    let _ = writeln!(
        s,
        "  - *sample*: energy of the sample-by-sample difference over the reference's \
         energy, dB;"
    );
    let _ = writeln!(
        s,
        "  - *LSD*: log-spectral distance — STFT with {LSD_FRAME}-sample Hann frames (hop \
         {}), magnitudes in dB floored at the reference's loudest bin − {LSD_FLOOR_DB} dB, \
         RMS of the difference over every frame and bin where either is above the floor. \
         Phase is ignored, 0 dB is identical magnitudes; a tier whose LSD is 0 is drawn as \
         exact.",
        LSD_FRAME / 2
    );
    let _ = writeln!(
        s,
        "- **integrators** (`measure::mass_spring`, as `bench_mass_spring` part 1): a \
         chain of {CHAIN_N} masses between fixed ends, lowest mode {} Hz, started in that \
         mode shape and run {} s at 48 kHz. Error: energy of the difference from the \
         analytic `φ_i·cos(ω1·t)` over the signal's, dB. Cost: the fastest of several \
         960-sample segments.",
        mass_spring::F1,
        m.chain_seconds
    );
    let clip_list: Vec<String> = m
        .codecs
        .clips
        .iter()
        .map(|(bank, n)| format!("{bank} ({n})"))
        .collect();
    let _ = writeln!(
        s,
        "- **codecs** (`measure::codec`, as `bench_codecs`): pcm16, ima, xbox-adpcm, \
         ps-adpcm and dsp-adpcm, each point one encoder setting (`EncodeOptions::lookahead` \
         {:?}: 0 is the greedy closed-loop search; {} is `EncodeOptions::default()`, what \
         `animaudio export` encodes with; {} is `thorough()`; PCM16 has no search and is \
         one point). Clips: the first WAV by name of every demo bank, \
         channel 0, first frames (count in brackets): {}. Error: noise-to-signal (−SNR), \
         the decoded clips' total error energy over their total signal energy against \
         the 16-bit source, dB. PCM16 is lossless on 16-bit sources: it is the codecs' \
         reference, drawn as exact to show its cost but, like the synthesis reference \
         tiers, not a candidate for the front. Cost: **encode** thread-CPU ns per sample, median of {} runs over all \
         the clips. Decode cost does not depend on the encoder setting and is given \
         separately below.\n",
        codec::LOOKAHEADS,
        EncodeOptions::default().lookahead,
        EncodeOptions::thorough().lookahead,
        clip_list.join(", "),
        m.codecs.runs
    );
    let _ = writeln!(
        s,
        "The two synthesis metrics are on the same axis but not the same scale: a sample \
         error of −20 dB and an LSD of 1 dB are both small. The front is drawn over all \
         points, as the chart's axes say; read it within a metric.\n"
    );
    let _ = writeln!(s, "### Which metric each model uses, and why\n");
    let _ = writeln!(s, "| model | metric | why |\n|---|---|---|");
    for model in MODELS {
        let (metric, why) = metric_for(model);
        let _ = writeln!(s, "| {model} | {} | {why} |", metric.name());
    }
    let _ = writeln!(
        s,
        "\nThe table gives the other metric too (*other dB*: sample error where LSD is \
         used, LSD where sample error is used), so the choice can be checked.\n"
    );
    if !problems.is_empty() {
        let _ = writeln!(s, "## Problems\n");
        for p in problems {
            let _ = writeln!(s, "- {p}");
        }
        let _ = writeln!(s);
    }
    codec_decode_table(&mut s, &m.codecs);
    scene_table(&mut s, &m.scene);
    let _ = writeln!(s, "## Figures\n");
    let _ = writeln!(
        s,
        "| component | item | tier | metric | error dB | other dB | ns/sample | front |\n\
         |---|---|---|---|---:|---:|---:|:-:|"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {:.2} | {} |",
            r.series,
            r.item,
            r.tier,
            r.metric,
            fmt_db(r.error_db),
            r.other_db.map_or("".to_owned(), fmt_db),
            r.ns,
            if r.front { "●" } else { "" }
        );
    }
    s
}

fn codec_decode_table(s: &mut String, c: &CodecRun) {
    let _ = writeln!(s, "## Codec decode cost\n");
    let _ = writeln!(
        s,
        "The chart's codec points are encode cost. Decoding is the same work whatever \
         setting encoded the clip: `Decoder::decode` in {}-frame calls over the greedy \
         encodes of the same clips, thread-CPU ns per sample, median of {} runs.\n",
        codec::DECODE_BLOCK,
        c.runs.max(3)
    );
    match &c.decode {
        Err(e) => {
            let _ = writeln!(s, "Not measured: {e}\n");
        }
        Ok(d) => {
            let _ = writeln!(
                s,
                "| codec | decode ns/sample | × real time (48 kHz, one core) |"
            );
            let _ = writeln!(s, "|---|---:|---:|");
            for (codec, ns) in d {
                let _ = writeln!(s, "| {codec} | {ns:.2} | {:.0}× |", 1e9 / (ns * 48_000.0));
            }
            let _ = writeln!(s);
        }
    }
}

fn scene_table(s: &mut String, scene: &Result<scene::Run, String>) {
    let _ = writeln!(s, "## Scene effects: cost per emitter-frame\n");
    match scene {
        Err(e) => {
            let _ = writeln!(s, "Not measured: {e}\n");
        }
        Ok(run) => {
            let _ = writeln!(
                s,
                "The scene effects have no quality tiers to trade (Doppler reads through \
                 one cubic Catmull-Rom reader; the reverb always runs eight lines), so they \
                 are not chart series. Metric: **thread-CPU ns per emitter-frame added** by \
                 the effect alone to a scene of {} audible car-engine emitters (48 kHz \
                 stereo, {}-frame blocks, {} s renders), median of {} runs interleaved with \
                 the same scene without effects, as `bench_scene` part 1; *× none* is the \
                 median ratio of the two. The reverb is one shared send, so its per-emitter \
                 figure falls as emitters are added. Figures near 0 are within the noise of \
                 the shared machine and may come out negative.\n",
                scene::EMITTERS,
                scene::BLOCK,
                run.seconds,
                run.reps
            );
            let _ = writeln!(s, "| effect | added ns per emitter-frame | × none |");
            let _ = writeln!(s, "|---|---:|---:|");
            for c in &run.costs {
                let _ = writeln!(s, "| {} | {:.1} | {:.3} |", c.effect, c.added_ns, c.ratio);
            }
            let _ = writeln!(
                s,
                "| none (behaviour and mix) | {:.1} per emitter-frame | 1.000 |\n",
                run.base_ns
            );
        }
    }
}

/// One colour per series, in the order of `series_names`.
const PALETTE: [&str; 18] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf", "#393b79", "#637939", "#000080", "#b8860b", "#008b8b", "#ff1493",
    "#556b2f", "#a0522d",
];

fn series_names(rows: &[Row]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for r in rows {
        if !names.contains(&r.series) {
            names.push(r.series.clone());
        }
    }
    names
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn svg(rows: &[Row]) -> String {
    let (w, h) = (960.0, 600.0);
    let (left, right, top, bottom) = (70.0, 220.0, 40.0, 60.0);
    let (pw, ph) = (w - left - right, h - top - bottom);
    let pts: Vec<&Row> = rows
        .iter()
        .filter(|r| r.ns.is_finite() && r.ns > 0.0 && !r.error_db.is_nan())
        .collect();
    let lx = |ns: f64| ns.log10();
    let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    for r in &pts {
        x0 = x0.min(lx(r.ns));
        x1 = x1.max(lx(r.ns));
        if r.error_db.is_finite() {
            y0 = y0.min(r.error_db);
            y1 = y1.max(r.error_db);
        }
    }
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if !y0.is_finite() {
        (y0, y1) = (-1.0, 1.0);
    }
    let (x0, x1) = (x0.floor(), x1.ceil().max(x0.floor() + 1.0));
    // Headroom of 5 dB either side, gridlines every 20 dB.
    let (y0, y1) = (
        ((y0 - 5.0) / 20.0).floor() * 20.0,
        ((y1 + 5.0) / 20.0).ceil() * 20.0,
    );
    // Exact points sit in a band below the lowest gridline, past a dashed separator.
    let exact_y = top + ph - 14.0;
    let data_h = ph - 44.0;
    let px = |ns: f64| left + (lx(ns) - x0) / (x1 - x0) * pw;
    let py = |db: f64| {
        if db == f64::NEG_INFINITY {
            exact_y
        } else {
            top + (y1 - db) / (y1 - y0) * data_h
        }
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" \
         viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">"
    );
    let _ = writeln!(s, "<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>");
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">animaudio: error \
         against cost, every tier of every component</text>",
        left + pw / 2.0
    );
    // Grid and ticks: decades (and 2, 5) on x, 20 dB on y.
    for d in (x0 as i32)..=(x1 as i32) {
        for m in [1.0, 2.0, 5.0] {
            let v = m * 10f64.powi(d);
            if lx(v) > x1 + 1e-9 {
                continue;
            }
            let x = px(v);
            let major = m == 1.0;
            let _ = writeln!(
                s,
                "<line x1=\"{x:.1}\" y1=\"{top}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"{}\"/>",
                top + ph,
                if major { "#ccc" } else { "#eee" }
            );
            let _ = writeln!(
                s,
                "<text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\"{}>{}</text>",
                top + ph + 16.0,
                if major { "" } else { " fill=\"#888\"" },
                tick_ns(v)
            );
        }
    }
    let mut v = y0;
    while v <= y1 + 1e-9 {
        let y = py(v);
        let _ = writeln!(
            s,
            "<line x1=\"{left}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>\
             <text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{v:.0}</text>",
            left + pw,
            left - 6.0,
            y + 4.0
        );
        v += 20.0;
    }
    let _ = writeln!(
        s,
        "<line x1=\"{left}\" y1=\"{:.1}\" x2=\"{}\" y2=\"{:.1}\" stroke=\"#bbb\" \
         stroke-dasharray=\"2,3\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">exact</text>",
        exact_y - 16.0,
        left + pw,
        exact_y - 16.0,
        left - 6.0,
        exact_y + 4.0
    );
    let _ = writeln!(
        s,
        "<rect x=\"{left}\" y=\"{top}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" \
         stroke=\"#333\"/>"
    );
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">cost, ns per output sample (one core, \
         log scale)</text>",
        left + pw / 2.0,
        h - 18.0
    );
    let _ = writeln!(
        s,
        "<text transform=\"translate(18 {}) rotate(-90)\" text-anchor=\"middle\">error, dB \
         against the reference (lower is better)</text>",
        top + ph / 2.0
    );
    // Points.
    let names = series_names(rows);
    for r in &pts {
        let c = PALETTE[names.iter().position(|n| *n == r.series).unwrap_or(0) % PALETTE.len()];
        let (x, y) = (px(r.ns), py(r.error_db));
        let title = esc(&format!(
            "{} {} {}: {} dB ({}), {:.2} ns/sample",
            r.series,
            r.item,
            r.tier,
            fmt_db(r.error_db),
            r.metric,
            r.ns
        ));
        if r.metric == Metric::Spectral.name() {
            let _ = writeln!(
                s,
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"white\" stroke=\"{c}\" \
                 stroke-width=\"2\"><title>{title}</title></circle>"
            );
        } else {
            let _ = writeln!(
                s,
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"{c}\" fill-opacity=\"0.8\">\
                 <title>{title}</title></circle>"
            );
        }
    }
    // The front.
    let mut front: Vec<&&Row> = pts.iter().filter(|r| r.front).collect();
    front.sort_by(|a, b| a.ns.total_cmp(&b.ns));
    let line: Vec<String> = front
        .iter()
        .map(|r| format!("{:.1},{:.1}", px(r.ns), py(r.error_db)))
        .collect();
    let _ = writeln!(
        s,
        "<polyline points=\"{}\" fill=\"none\" stroke=\"black\" stroke-width=\"1.5\"/>",
        line.join(" ")
    );
    for r in &front {
        let _ = writeln!(
            s,
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"7\" fill=\"none\" stroke=\"black\"/>",
            px(r.ns),
            py(r.error_db)
        );
    }
    // Legend.
    let lx0 = left + pw + 16.0;
    let mut ly = top + 8.0;
    for (i, n) in names.iter().enumerate() {
        let _ = writeln!(
            s,
            "<circle cx=\"{:.1}\" cy=\"{ly:.1}\" r=\"5\" fill=\"{}\"/><text x=\"{:.1}\" \
             y=\"{:.1}\">{}</text>",
            lx0 + 5.0,
            PALETTE[i % PALETTE.len()],
            lx0 + 16.0,
            ly + 4.0,
            esc(n)
        );
        ly += 18.0;
    }
    ly += 10.0;
    let _ = writeln!(
        s,
        "<circle cx=\"{:.1}\" cy=\"{ly:.1}\" r=\"4\" fill=\"#555\"/><text x=\"{:.1}\" \
         y=\"{:.1}\">sample error / −SNR</text>",
        lx0 + 5.0,
        lx0 + 16.0,
        ly + 4.0
    );
    ly += 18.0;
    let _ = writeln!(
        s,
        "<circle cx=\"{:.1}\" cy=\"{ly:.1}\" r=\"4\" fill=\"white\" stroke=\"#555\" \
         stroke-width=\"2\"/><text x=\"{:.1}\" y=\"{:.1}\">log-spectral distance</text>",
        lx0 + 5.0,
        lx0 + 16.0,
        ly + 4.0
    );
    ly += 18.0;
    let _ = writeln!(
        s,
        "<line x1=\"{lx0:.1}\" y1=\"{ly:.1}\" x2=\"{:.1}\" y2=\"{ly:.1}\" stroke=\"black\" \
         stroke-width=\"1.5\"/><circle cx=\"{:.1}\" cy=\"{ly:.1}\" r=\"7\" fill=\"none\" \
         stroke=\"black\"/><text x=\"{:.1}\" y=\"{:.1}\">Pareto front</text>",
        lx0 + 10.0,
        lx0 + 5.0,
        lx0 + 16.0,
        ly + 4.0
    );
    let _ = writeln!(s, "</svg>");
    s
}

fn tick_ns(v: f64) -> String {
    if v >= 1.0 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').to_owned()
    }
}
