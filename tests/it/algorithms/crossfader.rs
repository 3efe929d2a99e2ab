//! The crossfader, measured as a listener would hear it: pitch, power across a
//! crossfade, loop seams, smoothing, determinism and block-size invariance.

use crate::util::*;
use animaudio::param::Automation;
use animaudio::{render_offline, CompileOptions, Instance, Program, Quality, RenderOptions};

const RATE: u32 = 48_000;

fn config(quality: Quality) -> CompileOptions {
    CompileOptions {
        sample_rate: f64::from(RATE),
        quality,
    }
}

/// A behaviour with one parameter `x` (range lo..hi) and the given layers.
fn behaviour(range: (f64, f64), settings: &str, layers: &[(&str, f64)], extra: &str) -> String {
    let mut s = format!(
        "algorithm = \"crossfader\"\nbank = \".\"\n[parameters.x]\nmin = {}\nmax = {}\ndefault = {}\nsmoothing_ms = 0.0\n\
         [parameters.level]\nmin = 0.0\nmax = 1.0\ndefault = 1.0\nsmoothing_ms = 50.0\n\
         [crossfader]\ndrive = \"x\"\n{settings}\n",
        range.0, range.1, range.0
    );
    for (clip, key) in layers {
        s += &format!("[[crossfader.layer]]\nclip = \"{clip}\"\nkey = {key}\n");
    }
    s + extra
}

fn run(program: &Program, seconds: f64, automation: &[&str]) -> Vec<f32> {
    let opts = RenderOptions {
        seconds,
        seed: 1,
        automation: automation
            .iter()
            .map(|a| Automation::parse(a).unwrap())
            .collect(),
        triggers: Vec::new(),
    };
    render_offline(program, &opts, &mut |_, _| {}).unwrap()
}

#[test]
fn pitch_follow_doubles_the_frequency_at_twice_the_key() {
    let dir = TempDir::new("pitch");
    // 1 kHz: 48 whole cycles in a 2304-frame loop.
    write_mono(&dir.path("tone.wav"), &sine_loop(2304, 48, 0.5), RATE);
    for quality in [Quality::Draft, Quality::Game, Quality::Reference] {
        let p = compile(
            &dir,
            "b",
            &behaviour((500.0, 4000.0), "", &[("tone", 1000.0)], ""),
            &config(quality),
        );
        let out = run(&p, 1.0, &["x=2000"]);
        let f = frequency(&channel(&out, 0)[4800..], f64::from(RATE));
        assert!(
            (f / 2000.0 - 1.0).abs() < 1e-3,
            "{quality:?}: {f} Hz, want 2000 Hz ± 0.1 %"
        );
        let f = frequency(
            &channel(&run(&p, 1.0, &["x=1370"]), 1)[4800..],
            f64::from(RATE),
        );
        assert!(
            (f / 1370.0 - 1.0).abs() < 1e-3,
            "{quality:?}: {f} Hz, want 1370 Hz"
        );
    }
}

/// Power (dB, relative to the first window) in 50 ms windows of a sweep.
fn power_profile(x: &[f32]) -> Vec<f64> {
    let l = channel(x, 0);
    let r = channel(x, 1);
    let w = 2400;
    let p: Vec<f64> = l
        .chunks_exact(w)
        .zip(r.chunks_exact(w))
        .map(|(a, b)| 10.0 * ((rms(a).powi(2) + rms(b).powi(2)) / 2.0).log10())
        .collect();
    p.iter().map(|v| v - p[0]).collect()
}

/// Lowest and highest power (dB, relative to the start) while `law` sweeps from
/// layer `a` (key 1000) to layer `b` (key 2000) over 4 s, without pitch-follow.
fn sweep_range(dir: &TempDir, law: &str) -> (f64, f64) {
    sweep_range_with(dir, law, "")
}

/// [`sweep_range`] with more crossfader settings (`extra`, TOML lines).
fn sweep_range_with(dir: &TempDir, law: &str, extra: &str) -> (f64, f64) {
    let settings = format!("law = \"{law}\"\npitch_follow = false\n{extra}");
    let layers = [("a", 1000.0), ("b", 2000.0)];
    let toml = behaviour((1000.0, 2000.0), &settings, &layers, "");
    let name = format!("{law}{}", if extra.is_empty() { "" } else { "-extra" });
    let p = compile(dir, &name, &toml, &config(Quality::Game));
    let prof = power_profile(&run(&p, 4.0, &["x=1000..2000"]));
    prof.iter()
        .fold((0.0, 0.0), |(l, h), &v| (v.min(l), v.max(h)))
}

#[test]
fn uncorrelated_layers_keep_constant_power_across_the_crossfade() {
    let dir = TempDir::new("xf-noise");
    write_mono(&dir.path("a.wav"), &noise(96_000, 1, 0.5), RATE);
    write_mono(&dir.path("b.wav"), &noise(96_000, 2, 0.5), RATE);
    for law in ["equal-power", "auto"] {
        let (lo, hi) = sweep_range(&dir, law);
        assert!(
            lo > -0.5 && hi < 0.5,
            "{law}: power wanders {lo:.2}..{hi:.2} dB"
        );
    }
    // The equal-gain law on the same material dips: the measurement can tell.
    let (lo, _) = sweep_range(&dir, "equal-gain");
    assert!(
        lo < -2.0,
        "equal-gain should dip ~3 dB on uncorrelated layers: {lo:.2}"
    );
}

#[test]
fn correlated_layers_keep_constant_amplitude_with_equal_gain_and_auto() {
    let dir = TempDir::new("xf-sine");
    let tone = sine_loop(4800, 50, 0.5);
    write_mono(&dir.path("a.wav"), &tone, RATE);
    write_mono(&dir.path("b.wav"), &tone, RATE);
    for law in ["equal-gain", "auto"] {
        let (lo, hi) = sweep_range(&dir, law);
        assert!(
            lo > -0.5 && hi < 0.5,
            "{law}: amplitude wanders {lo:.2}..{hi:.2} dB"
        );
    }
    // `auto` without alignment takes the correlation as the layers start (here 1:
    // the same tone in phase), not none.
    let (lo, hi) = sweep_range_with(&dir, "auto", "align = false");
    assert!(
        lo > -0.5 && hi < 0.5,
        "auto, unaligned: amplitude wanders {lo:.2}..{hi:.2} dB"
    );
    // The equal-power law on identical layers bulges: the measurement can tell.
    let (_, hi) = sweep_range(&dir, "equal-power");
    assert!(
        hi > 2.0,
        "equal-power should bulge ~3 dB on identical layers: {hi:.2}"
    );
}

#[test]
fn misaligned_recordings_are_aligned_so_the_crossfade_does_not_comb_filter() {
    // Two "recordings" of one harmonic source, the second cut a third of a period
    // later. Unaligned, the midpoint of the crossfade cancels partials (comb
    // filtering); aligned at compile time, it keeps the level of either layer.
    let dir = TempDir::new("align");
    // The upper layer is recorded at twice the speed: twice the periods per loop.
    let harmonic = |periods: f64, shift: f64| -> Vec<f32> {
        (0..4800)
            .map(|n| {
                let t = n as f64 / 4800.0 * periods + shift;
                (1..6)
                    .map(|h| (2.0 * std::f64::consts::PI * h as f64 * t).sin() / h as f64)
                    .sum::<f64>() as f32
                    * 0.3
            })
            .collect()
    };
    write_mono(&dir.path("a.wav"), &harmonic(20.0, 0.0), RATE);
    write_mono(&dir.path("b.wav"), &harmonic(40.0, 1.0 / 3.0), RATE);
    let level_at_mid = |align: bool| {
        let settings = format!("law = \"equal-gain\"\nalign = {align}\nrate_limits = [0.25, 4.0]");
        let p = compile(
            &dir,
            &format!("al{align}"),
            &behaviour(
                (1000.0, 2000.0),
                &settings,
                &[("a", 1000.0), ("b", 2000.0)],
                "",
            ),
            &config(Quality::Game),
        );
        let ends = rms(&channel(&run(&p, 1.0, &["x=1000"]), 0)[4800..]);
        let mid = rms(&channel(&run(&p, 1.0, &["x=1500"]), 0)[4800..]);
        db(mid / ends)
    };
    let unaligned = level_at_mid(false);
    let aligned = level_at_mid(true);
    assert!(
        unaligned < -2.0,
        "the fixture must comb-filter when unaligned: {unaligned:.2} dB"
    );
    assert!(
        aligned.abs() < 0.5,
        "aligned midpoint level {aligned:.2} dB, want within ±0.5 dB"
    );
}

#[test]
fn auto_with_align_takes_the_correlation_where_the_layers_are_aligned() {
    // The misaligned pair above under `auto` + `align`: once aligned the layers are
    // one waveform (ρ = 1), so the law is equal-gain, 0.5 each at the midpoint, and
    // the midpoint keeps the ends' level. At zero lag they anti-correlate (ρ ≈ −0.4,
    // clamped to 0): a law taking that correlation would give 0.71 each, and band
    // gains from it would lift the midpoint by several dB.
    let dir = TempDir::new("align-auto");
    let harmonic = |periods: f64, shift: f64| -> Vec<f32> {
        (0..4800)
            .map(|n| {
                let t = n as f64 / 4800.0 * periods + shift;
                (1..6)
                    .map(|h| (2.0 * std::f64::consts::PI * h as f64 * t).sin() / h as f64)
                    .sum::<f64>() as f32
                    * 0.3
            })
            .collect()
    };
    write_mono(&dir.path("a.wav"), &harmonic(20.0, 0.0), RATE);
    write_mono(&dir.path("b.wav"), &harmonic(40.0, 1.0 / 3.0), RATE);
    let p = compile(
        &dir,
        "auto",
        &behaviour(
            (1000.0, 2000.0),
            "law = \"auto\"\nalign = true\nrate_limits = [0.25, 4.0]",
            &[("a", 1000.0), ("b", 2000.0)],
            "",
        ),
        &config(Quality::Game),
    );
    let gains: Vec<f64> = p.layer_gains(1500.0).iter().map(|g| g.gain).collect();
    // One gain per layer: an empty list would pass the check below vacuously.
    assert_eq!(gains.len(), 2, "one gain per layer: {gains:?}");
    assert!(
        gains.iter().all(|g| (g - 0.5).abs() < 0.02),
        "midpoint gains {gains:?}, want 0.5 each (aligned ρ = 1)"
    );
    let ends = rms(&channel(&run(&p, 1.0, &["x=1000"]), 0)[4800..]);
    let mid = rms(&channel(&run(&p, 1.0, &["x=1500"]), 0)[4800..]);
    let level = db(mid / ends);
    assert!(
        level.abs() < 0.5,
        "auto + align midpoint level {level:+.2} dB, want within ±0.5 dB"
    );
}

#[test]
fn loop_seams_jump_no_more_than_the_loop_itself() {
    // The car engine bank: every layer played at its key (rate 1) and off it, over
    // several loop periods, never jumps more at a seam than inside the loop.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for rpm in [1000, 4000, 7000] {
        for load in ["on", "off"] {
            let name = format!("engine_{load}_{rpm}");
            let clip =
                animaudio::clip::load_wav(&root.join(format!("samples/car_engine/{name}.wav")))
                    .unwrap();
            let inside = max_jump(&clip.channels[0]);
            let dir = TempDir::new("seam");
            std::fs::copy(
                root.join(format!("samples/car_engine/{name}.wav")),
                dir.path("l.wav"),
            )
            .unwrap();
            let p = compile(
                &dir,
                "b",
                &behaviour((500.0, 8000.0), "", &[("l", f64::from(rpm))], ""),
                &config(Quality::Game),
            );
            // At the key the pan law scales a mono layer by 1/√2 per channel.
            let out = channel(&run(&p, 2.0, &[&format!("x={rpm}")]), 0);
            let jump = max_jump(&out) * std::f32::consts::SQRT_2;
            assert!(
                jump <= inside * 1.0001,
                "{name}: jump {jump} > largest inside the loop {inside}"
            );
        }
    }
    // A pure tone loop played at a fractional rate: no output step exceeds the
    // steepest step of the shifted sine itself.
    let dir = TempDir::new("seam-sine");
    write_mono(&dir.path("t.wav"), &sine_loop(4800, 50, 0.5), RATE);
    let p = compile(
        &dir,
        "b",
        &behaviour((500.0, 8000.0), "", &[("t", 1000.0)], ""),
        &config(Quality::Reference),
    );
    let out = channel(&run(&p, 2.0, &["x=1371"]), 0);
    let f = 500.0 * 1.371;
    let bound = 0.5
        * std::f32::consts::FRAC_1_SQRT_2
        * 2.0
        * (std::f32::consts::PI * f / RATE as f32).sin();
    assert!(
        max_jump(&out[1000..]) <= bound * 1.001,
        "{} > {bound}",
        max_jump(&out[1000..])
    );
}

#[test]
fn a_full_range_parameter_step_moves_no_faster_than_its_smoothing_allows() {
    let dir = TempDir::new("smooth");
    write_mono(&dir.path("dc.wav"), &vec![0.5; 4800], RATE);
    // level drives gain from −40 dB to 0 dB; smoothing 50 ms.
    let route = "[[crossfader.route]]\nparameter = \"level\"\ntarget = \"gain\"\ncurve = { from = [0.0, 1.0], to = [-40.0, 0.0] }\n";
    let p = compile(
        &dir,
        "b",
        &behaviour(
            (500.0, 2000.0),
            "pitch_follow = false",
            &[("dc", 1000.0)],
            route,
        ),
        &config(Quality::Game),
    );
    let level = p.param_id("level").unwrap();
    let mut inst: Instance = p.instance(3);
    inst.jump_param(level, 0.0).unwrap();
    let mut out = vec![0.0f32; 2 * 48_000];
    inst.process(&mut out[..2 * 4800]);
    inst.set_param(level, 1.0).unwrap();
    inst.process(&mut out[2 * 4800..]);
    let l = channel(&out, 0);
    // Documented bound: the smoothed value moves at most |step|·(1 − e^(−T/τ)) per
    // control period T, spread linearly over its frames; the gain curve's steepest
    // slope is ln(10)/20 · 40 dB per unit at the top.
    let t = 64.0 / 48_000.0;
    let per_frame = (1.0 - f64::exp(-t / 0.05)) / 64.0;
    let slope = std::f64::consts::LN_10 / 20.0 * 40.0;
    let bound = 0.5 * std::f64::consts::FRAC_1_SQRT_2 * slope * per_frame;
    let jump = f64::from(max_jump(&l));
    assert!(
        jump <= bound * 1.02,
        "jump {jump:.3e} exceeds bound {bound:.3e}"
    );
    assert!(
        (f64::from(l[l.len() - 1]) - 0.5 * std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-4,
        "reaches the target"
    );
}

fn engine() -> Program {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let b = animaudio::Behavior::load(root.join("behaviors/car_engine.toml")).unwrap();
    Program::compile(&b, &config(Quality::Game)).unwrap()
}

#[test]
fn the_same_seed_renders_identically_and_another_seed_differs() {
    let p = engine();
    let opts = |seed| RenderOptions {
        seconds: 1.0,
        seed,
        automation: vec![
            Automation::parse("rpm=900..6500").unwrap(),
            Automation::parse("load=0:1,0.5:0").unwrap(),
        ],
        triggers: Vec::new(),
    };
    let a = render_offline(&p, &opts(5), &mut |_, _| {}).unwrap();
    let b = render_offline(&p, &opts(5), &mut |_, _| {}).unwrap();
    let c = render_offline(&p, &opts(6), &mut |_, _| {}).unwrap();
    assert!(identical(&a, &b));
    assert!(a != c, "a different seed starts the engine clock elsewhere");
    assert!(rms(&a) > 0.01, "it makes sound");
}

#[test]
fn output_does_not_depend_on_block_size_and_reset_repeats_it() {
    let p = engine();
    let rpm = p.param_id("rpm").unwrap();
    let load = p.param_id("load").unwrap();
    // 0.5 s in blocks of `block` frames; at frame 6400 the game steps rpm and load.
    let render = |inst: &mut Instance, block: usize| -> Vec<f32> {
        inst.jump_param(rpm, 1500.0).unwrap();
        inst.jump_param(load, 1.0).unwrap();
        let mut out = vec![0.0f32; 2 * 24_000];
        let (head, tail) = out.split_at_mut(2 * 6_400);
        head.chunks_mut(2 * block).for_each(|c| inst.process(c));
        inst.set_param(rpm, 6000.0).unwrap();
        inst.set_param(load, 0.0).unwrap();
        tail.chunks_mut(2 * block).for_each(|c| inst.process(c));
        out
    };
    let mut reference = p.instance(9);
    let want = render(&mut reference, 64);
    assert!(rms(&want) > 0.01);
    for block in [1, 7, 64, 512] {
        let got = render(&mut p.instance(9), block);
        assert!(identical(&got, &want), "block size {block} differs");
    }
    reference.reset();
    assert_eq!(
        render(&mut reference, 100),
        want,
        "reset reproduces the first render"
    );
}

#[test]
fn a_curve_law_on_the_second_axis_without_a_law_curve_is_refused() {
    // `law = "curve"` crossfades by the crossfader's `law_curve`: on the second
    // axis without one there is nothing to crossfade the sets by, and the author
    // is told where, at load time (not a silent equal-power, not a panic).
    let dir = TempDir::new("xfade-axis-curve");
    for name in ["a", "b", "c", "d"] {
        write_mono(
            &dir.path(&format!("{name}.wav")),
            &sine_loop(4800, 10, 0.3),
            RATE,
        );
    }
    let path = dir.path("axis.toml");
    std::fs::write(
        &path,
        "algorithm = \"crossfader\"\nbank = \".\"\n\
         [parameters.x]\nmin = 0.0\nmax = 1.0\ndefault = 0.0\n\
         [parameters.load]\nmin = 0.0\nmax = 1.0\ndefault = 0.0\n\
         [crossfader]\ndrive = \"x\"\n\
         [crossfader.second_axis]\nparameter = \"load\"\nsets = { off = 0.0, on = 1.0 }\nlaw = \"curve\"\n\
         [[crossfader.layer]]\nclip = \"a\"\nkey = 0.0\nset = \"off\"\n\
         [[crossfader.layer]]\nclip = \"b\"\nkey = 1.0\nset = \"off\"\n\
         [[crossfader.layer]]\nclip = \"c\"\nkey = 0.0\nset = \"on\"\n\
         [[crossfader.layer]]\nclip = \"d\"\nkey = 1.0\nset = \"on\"\n",
    )
    .unwrap();
    let errs = refusals(&path, &config(Quality::Draft));
    assert!(
        errs.iter().any(|e| e.contains("axis.toml:")
            && e.contains(
                "crossfader.second_axis.law: law = \"curve\" needs the crossfader's law_curve"
            )),
        "{errs:#?}"
    );
}

/// Gain routes add their boosts on a layer; past +24 dB together (the bound a
/// layer's `gain_db` has) they are refused at load, naming the route that crossed
/// it. Before, a route to +7000 dB compiled, and its layer's gain overflowed to
/// infinity: out of the crossfade (weight 0) that made NaN, and the render failed
/// with "a non-finite sample reached the WAV writer: a bug".
#[test]
fn gain_routes_boosting_past_24_db_together_are_refused() {
    let dir = TempDir::new("xfade-route-boost");
    for name in ["a", "b"] {
        write_mono(
            &dir.path(&format!("{name}.wav")),
            &sine_loop(4800, 10, 0.3),
            RATE,
        );
    }
    let behaviour = |tops: &[f64]| {
        let routes: String = tops
            .iter()
            .map(|t| {
                format!(
                    "[[crossfader.route]]\nparameter = \"x\"\ntarget = \"gain\"\ncurve = {{ to = [-6.0, {t:?}] }}\n"
                )
            })
            .collect();
        let path = dir.path("boost.toml");
        std::fs::write(
            &path,
            format!(
                "algorithm = \"crossfader\"\nbank = \".\"\n\
                 [parameters.x]\nmin = 1.0\nmax = 2.0\ndefault = 1.0\n\
                 [crossfader]\ndrive = \"x\"\n\
                 [[crossfader.layer]]\nclip = \"a\"\nkey = 1.0\n\
                 [[crossfader.layer]]\nclip = \"b\"\nkey = 2.0\n{routes}"
            ),
        )
        .unwrap();
        refusals(&path, &config(Quality::Game))
    };
    assert_eq!(
        behaviour(&[12.0, 12.0]),
        Vec::<String>::new(),
        "+24 dB together is allowed"
    );
    let errs = behaviour(&[12.0, 13.0]);
    assert!(
        errs.len() == 1
            && errs[0].contains("boost.toml:")
            && errs[0].contains(
                "crossfader.route[1].curve: the gain routes boost by up to 25 dB together"
            ),
        "{errs:#?}"
    );
    let errs = behaviour(&[7000.0]);
    assert!(
        errs.iter()
            .any(|e| e.contains("crossfader.route[0].curve") && e.contains("at most +24 dB")),
        "{errs:#?}"
    );
}
