//! The output limiter (issue 12, item 7), measured from outside: true peak by an
//! oversampler of the test's own, pass-through bit for bit under the threshold,
//! block-size independence, no click.

use animaudio::{
    render_with, Behavior, CompileOptions, Limiter, LimiterSettings, Program, RenderOptions,
    Trigger,
};

use crate::util::{db, identical, noise};

const RATE: f64 = 48_000.0;

/// Taps each side of the point in the test's reconstruction: far longer than the
/// limiter's 16-tap branches, with a different window (Blackman–Harris), so the two
/// agree only as far as both approximate the ideal band-limited signal.
const METER_HALF: usize = 32;

/// The true peak (linear) of interleaved `x` measured at `factor`× oversampling by
/// windowed-sinc reconstruction in f64, channel by channel. The test's meter, made
/// independently of the limiter's detector.
pub fn true_peak(x: &[f32], channels: usize, factor: usize) -> f64 {
    let frames = x.len() / channels;
    let half = METER_HALF as f64;
    // taps[p][i]: weight of the sample i - METER_HALF + 1 frames from the point's floor.
    let taps: Vec<Vec<f64>> = (0..factor)
        .map(|p| {
            let frac = p as f64 / factor as f64;
            (0..2 * METER_HALF)
                .map(|i| {
                    let t = i as f64 - (METER_HALF as f64 - 1.0) - frac;
                    let sinc = if t == 0.0 {
                        1.0
                    } else {
                        (std::f64::consts::PI * t).sin() / (std::f64::consts::PI * t)
                    };
                    // Blackman–Harris over -half..half.
                    let u = (t + half) / (2.0 * half);
                    let w = if (0.0..=1.0).contains(&u) {
                        let a = 2.0 * std::f64::consts::PI * u;
                        0.35875 - 0.48829 * a.cos() + 0.14128 * (2.0 * a).cos()
                            - 0.01168 * (3.0 * a).cos()
                    } else {
                        0.0
                    };
                    sinc * w
                })
                .collect()
        })
        .collect();
    // Σ|h| of the worst branch: no point near samples all under `m` exceeds `m·bound`,
    // so a block whose neighbourhood cannot beat the peak so far is skipped (exact).
    let bound = taps
        .iter()
        .map(|b| b.iter().map(|h| h.abs()).sum::<f64>())
        .fold(1.0, f64::max);
    const BLOCK: usize = 64;
    let mut peak = 0.0f64;
    for c in 0..channels {
        let s = |n: isize| {
            if n < 0 || n as usize >= frames {
                0.0
            } else {
                f64::from(x[n as usize * channels + c])
            }
        };
        let blocks = frames.div_ceil(BLOCK);
        let block_max: Vec<f64> = (0..blocks)
            .map(|b| {
                (b * BLOCK..((b + 1) * BLOCK).min(frames))
                    .map(|n| s(n as isize).abs())
                    .fold(0.0, f64::max)
            })
            .collect();
        for b in 0..blocks {
            let near = block_max[b.saturating_sub(1)..(b + 2).min(blocks)]
                .iter()
                .fold(0.0f64, |a, &v| a.max(v));
            if near * bound <= peak {
                continue;
            }
            for n in (b * BLOCK) as isize..((b + 1) * BLOCK).min(frames) as isize {
                peak = peak.max(s(n).abs());
                for branch in &taps[1..] {
                    let y: f64 = branch
                        .iter()
                        .enumerate()
                        .map(|(i, h)| h * s(n + i as isize - (METER_HALF as isize - 1)))
                        .sum();
                    peak = peak.max(y.abs());
                }
            }
        }
    }
    peak
}

fn dbtp(x: &[f32], channels: usize, factor: usize) -> f64 {
    db(true_peak(x, channels, factor))
}

/// Run `x` through a fresh limiter in blocks of `block` frames, then flush, and drop
/// the latency: the output lined up with the input.
fn limit(x: &[f32], channels: usize, settings: &LimiterSettings, block: usize) -> Vec<f32> {
    let mut lim = Limiter::new(RATE, channels, settings);
    let mut out = x.to_vec();
    for chunk in out.chunks_mut(block * channels) {
        lim.process(chunk);
    }
    let mut tail = vec![0.0f32; lim.latency_frames() * channels];
    lim.flush(&mut tail);
    out.extend_from_slice(&tail);
    out.drain(..lim.latency_frames() * channels);
    out
}

/// Stereo from two mono signals.
fn stereo(l: &[f32], r: &[f32]) -> Vec<f32> {
    l.iter().zip(r).flat_map(|(&a, &b)| [a, b]).collect()
}

/// Sines near Nyquist whose samples miss the crests: the inter-sample peak is
/// above every sample (the case a sample-peak limiter lets through).
fn intersample_sine(frames: usize, freq: f64, amp: f32) -> Vec<f32> {
    (0..frames)
        .map(|n| amp * (2.0 * std::f64::consts::PI * freq * n as f64 / RATE + 0.25).sin() as f32)
        .collect()
}

#[test]
fn loud_signals_never_exceed_the_ceiling_in_true_peak() {
    let frames = 24_000;
    let cases: Vec<(&str, Vec<f32>)> = vec![
        ("noise at +9 dBFS, 6 dB/oct above 8 kHz", {
            let n = lowpass(&noise(frames, 3, 2.8), 8000.0);
            stereo(&n, &lowpass(&noise(frames, 4, 2.8), 8000.0))
        }),
        ("12 kHz sine, samples at -1.4 dBFS, crests at +1.6", {
            let s: Vec<f32> = (0..frames)
                .map(|n| {
                    1.2 * (std::f64::consts::FRAC_PI_2 * n as f64 + std::f64::consts::FRAC_PI_4)
                        .sin() as f32
                })
                .collect();
            stereo(&s, &s)
        }),
        ("white noise at +9 dBFS", {
            stereo(&noise(frames, 5, 2.8), &noise(frames, 6, 2.8))
        }),
        ("noise at +9 dBFS, 12 dB/oct above 8 kHz", {
            let n = lowpass(&lowpass(&noise(frames, 3, 2.8), 8000.0), 8000.0);
            stereo(
                &n,
                &lowpass(&lowpass(&noise(frames, 4, 2.8), 8000.0), 8000.0),
            )
        }),
        ("18 kHz sine +6 dB left, silence right", {
            let s = intersample_sine(frames, 18_000.0, 2.0);
            stereo(&s, &vec![0.0; frames])
        }),
        ("full-scale clicks every 10 ms", {
            let c: Vec<f32> = (0..frames)
                .map(|n| if n % 480 < 2 { 1.0 } else { 0.0 })
                .collect();
            stereo(&c, &c)
        }),
        ("square wave at +12 dBFS", {
            let q: Vec<f32> = (0..frames)
                .map(|n| if (n / 37) % 2 == 0 { 4.0 } else { -4.0 })
                .collect();
            stereo(&q, &q)
        }),
    ];
    let cases: Vec<(&str, Vec<f32>)> = cases.into_iter().map(|(n, x)| (n, faded(x, 2))).collect();
    for ceiling in [-1.0f32, -3.0, 0.0] {
        let settings = LimiterSettings {
            ceiling_dbtp: ceiling,
            ..LimiterSettings::default()
        };
        for (name, x) in &cases {
            let before = dbtp(x, 2, 4);
            let y = limit(x, 2, &settings, 64);
            let tp4 = dbtp(&y, 2, 4);
            let tp8 = dbtp(&y, 2, 8);
            println!(
                "{name:48} ceiling {ceiling:+.1}: in {before:+6.2} dBTP, out {tp4:+.3} (4×) {tp8:+.3} (8×) dBTP"
            );
            assert!(
                before > f64::from(ceiling),
                "{name}: the case must need limiting"
            );
            // dBTP is what a 4× meter reads (BS.1770-4 Annex 2): within 0.02 dB of
            // the ceiling (two different interpolators). At 8× a meter also sees the
            // crests between the 4× points, which neither 4× filter can (up to
            // 0.2 dB on noise here): bounded, and reported.
            assert!(
                tp4 <= f64::from(ceiling) + 0.02 && tp8 <= f64::from(ceiling) + 0.25,
                "{name}: {tp4:+.3} dBTP (4×), {tp8:+.3} dBTP (8×) over the {ceiling} dBTP ceiling"
            );
        }
    }
}

#[test]
fn under_the_threshold_the_signal_passes_bit_identical() {
    // A 1 kHz sine at -1.5 dBFS with noise on the right: true peak under -1 dBTP.
    let frames = 96_000;
    let s = intersample_sine(frames, 1000.0, 0.84);
    let x = stereo(&s, &noise(frames, 9, 0.3));
    assert!(dbtp(&x, 2, 8) < -1.0);
    for block in [1, 7, 64, 512] {
        let y = limit(&x, 2, &LimiterSettings::default(), block);
        assert!(identical(&x, &y), "block {block}: not bit-identical");
    }
    // And after a loud passage has been limited and released, it is again.
    let mut loud = x.clone();
    for v in &mut loud[..2 * 4800] {
        *v *= 4.0;
    }
    let y = limit(&loud, 2, &LimiterSettings::default(), 64);
    let quiet_from = 2 * (4800 + 72_000); // 1.5 s of release later
    assert!(!identical(&loud[..2 * 4800], &y[..2 * 4800]));
    assert!(
        identical(&loud[quiet_from..], &y[quiet_from..]),
        "not back to pass-through 1.5 s after the loud part"
    );
}

#[test]
fn output_does_not_depend_on_block_sizes() {
    let frames = 20_000;
    let x = stereo(
        &noise(frames, 5, 3.0),
        &intersample_sine(frames, 9000.0, 1.5),
    );
    let reference = limit(&x, 2, &LimiterSettings::default(), 1);
    for block in [7, 64, 512, 4096] {
        assert!(
            identical(
                &reference,
                &limit(&x, 2, &LimiterSettings::default(), block)
            ),
            "block {block}"
        );
    }
}

#[test]
fn the_gain_ramps_over_the_lookahead_without_a_click() {
    // A steady 200 Hz tone at -6 dBFS, then a +12 dB step: the gain must fall
    // smoothly before the step and rise smoothly after it. Measured as the
    // gain envelope (output / input where the input is not near zero).
    let frames = 24_000;
    let tone = intersample_sine(frames, 200.0, 0.5);
    let mut x = tone.clone();
    for v in &mut x[12_000..13_000] {
        *v *= 4.0;
    }
    let y = limit(&x, 1, &LimiterSettings::default(), 64);
    let lookahead = (0.002 * RATE) as usize;
    let mut gains = Vec::new();
    for n in 0..frames {
        if x[n].abs() > 0.2 {
            gains.push((n, f64::from(y[n]) / f64::from(x[n])));
        }
    }
    let mut worst = 0.0f64;
    for w in gains.windows(2) {
        let ((a, ga), (b, gb)) = (w[0], w[1]);
        if b - a == 1 {
            worst = worst.max((gb - ga).abs());
        }
    }
    // The deepest reduction is about 12 - 1 dB; spread over the lookahead a step
    // per frame of (1 - 0.28) / 96 = 0.0075; twice that is still no click.
    let depth = 1.0 - db_to_lin(-1.0) / 2.0;
    println!(
        "largest gain step per frame {worst:.4} (linear ramp would be {:.4})",
        depth / lookahead as f64
    );
    assert!(worst < 2.0 * depth / lookahead as f64, "gain step {worst}");
    // It starts falling before the loud part: the lookahead.
    assert!(
        gains
            .iter()
            .any(|&(n, g)| (12_000 - lookahead..12_000).contains(&n) && g < 0.99),
        "the gain did not fall ahead of the step"
    );
}

/// `x` with 5 ms raised-cosine fades at both ends: an abrupt start or end rings
/// between samples by itself (the cut's overshoot, not the limiter's), and meters
/// of different lengths read that ringing differently.
fn faded(mut x: Vec<f32>, channels: usize) -> Vec<f32> {
    let n = (0.005 * RATE) as usize;
    let frames = x.len() / channels;
    for i in 0..n {
        let g = (0.5 - 0.5 * (std::f64::consts::PI * i as f64 / n as f64).cos()) as f32;
        for c in 0..channels {
            x[i * channels + c] *= g;
            x[(frames - 1 - i) * channels + c] *= g;
        }
    }
    x
}

/// A one-pole low-pass: the high-frequency roll-off of real recordings.
fn lowpass(x: &[f32], hz: f64) -> Vec<f32> {
    let a = 1.0 - (-2.0 * std::f64::consts::PI * hz / RATE).exp();
    let mut y = 0.0f64;
    x.iter()
        .map(|&v| {
            y += a * (f64::from(v) - y);
            (2.0 * y) as f32
        })
        .collect()
}

fn db_to_lin(d: f64) -> f64 {
    10f64.powf(d / 20.0)
}

#[test]
fn disabled_it_passes_unchanged_and_counts_clipped_samples() {
    let x: Vec<f32> = vec![0.5, 1.5, -1.2, 1.0, -1.0, 0.0, 2.0, 0.1];
    let settings = LimiterSettings {
        enabled: false,
        ..LimiterSettings::default()
    };
    let mut lim = Limiter::new(RATE, 2, &settings);
    assert_eq!(lim.latency_frames(), 0);
    let mut y = x.clone();
    lim.process(&mut y[..4]);
    lim.process(&mut y[4..]);
    assert!(identical(&x, &y));
    assert_eq!(lim.clipped_samples(), 3);
}

#[test]
fn settings_out_of_range_are_refused_by_field() {
    let bad = [
        (
            LimiterSettings {
                ceiling_dbtp: 1.0,
                ..Default::default()
            },
            "ceiling_dbtp",
        ),
        (
            LimiterSettings {
                ceiling_dbtp: f32::NAN,
                ..Default::default()
            },
            "ceiling_dbtp",
        ),
        (
            LimiterSettings {
                lookahead_ms: 0.0,
                ..Default::default()
            },
            "lookahead_ms",
        ),
        (
            LimiterSettings {
                release_ms: f32::INFINITY,
                ..Default::default()
            },
            "release_ms",
        ),
    ];
    for (s, field) in bad {
        let e = s.validate().unwrap_err();
        assert_eq!(e.field, field);
        assert!(e.to_string().starts_with(&format!("{field}: ")), "{e}");
    }
    assert!(LimiterSettings::default().validate().is_ok());
    let parsed: LimiterSettings = toml::from_str("ceiling_dbtp = -2.0").unwrap();
    assert_eq!(parsed.ceiling_dbtp, -2.0);
    assert!(parsed.enabled);
    assert!(toml::from_str::<LimiterSettings>("ceiling = -2.0").is_err());
}

// --- Renders: the limiter as the last stage of `render` (issue 12, item 7). ---

fn off() -> LimiterSettings {
    LimiterSettings {
        enabled: false,
        ..LimiterSettings::default()
    }
}

fn render_program(
    program: &animaudio::Program,
    seconds: f64,
    seed: u64,
    triggers: &[f64],
    limiter: &LimiterSettings,
) -> (Vec<f32>, u64) {
    let opts = RenderOptions {
        seconds,
        seed,
        automation: Vec::new(),
        triggers: triggers
            .iter()
            .map(|&s| Trigger {
                name: None,
                seconds: s,
                intensity: 1.0,
            })
            .collect(),
    };
    let mut out = Vec::new();
    let summary = render_with(program, &opts, limiter, &mut out, &mut |_, _| {}).unwrap();
    (out, summary.clipped_samples)
}

/// Renders that peak over the ceiling come out under it (true peak, the test's
/// meters), and say how much they clipped with the limiter off.
fn check_stack(name: &str, program: &animaudio::Program, seconds: f64, triggers: &[f64]) {
    let mut worst_off = f64::MIN;
    for seed in 1..=4 {
        let (raw, clipped) = render_program(program, seconds, seed, triggers, &off());
        let (limited, none) = render_program(
            program,
            seconds,
            seed,
            triggers,
            &LimiterSettings::default(),
        );
        let (raw4, tp4, tp8) = (dbtp(&raw, 2, 4), dbtp(&limited, 2, 4), dbtp(&limited, 2, 8));
        let sample_peak = db(f64::from(crate::util::peak(&raw)));
        println!(
            "{name} seed {seed}: off {sample_peak:+.2} dBFS sample peak, {raw4:+.2} dBTP, \
             {clipped} samples clipped; on {tp4:+.3} dBTP (4×), {tp8:+.3} dBTP (8×), {none} clipped"
        );
        worst_off = worst_off.max(raw4);
        assert_eq!(raw.len(), limited.len());
        assert_eq!(none, 0);
        assert!(
            tp4 <= -1.0 + 0.02 && tp8 <= -1.0 + 0.25,
            "{name} seed {seed}: {tp4:+.3} dBTP (4×), {tp8:+.3} (8×) over the -1 dBTP ceiling"
        );
    }
    assert!(
        worst_off > 0.0,
        "{name}: the stack must be loud enough to need the limiter"
    );
}

#[test]
fn four_glass_shatters_50_ms_apart_stay_under_the_ceiling() {
    let b = Behavior::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/behaviors/glass_shatter.toml"
    ))
    .unwrap();
    let program = Program::compile(&b, &CompileOptions::default()).unwrap();
    check_stack("4 glass_shatter", &program, 2.0, &[0.1, 0.15, 0.2, 0.25]);
}

#[test]
fn a_burst_of_twelve_full_scale_crashes_stays_under_the_ceiling() {
    // The committed glass breaks and debris, each normalised to a 0 dBFS peak: a
    // burst of twelve within 40 ms.
    let dir = crate::util::TempDir::new("limiter-crashes");
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/samples");
    let mut names = Vec::new();
    for (i, path) in [
        "glass/break_01",
        "glass/break_02",
        "glass/break_03",
        "debris/debris_01",
        "debris/debris_05",
        "debris/debris_09",
    ]
    .iter()
    .enumerate()
    {
        let mut r = hound::WavReader::open(format!("{root}/{path}.wav")).unwrap();
        let spec = r.spec();
        let x: Vec<f32> = match spec.sample_format {
            hound::SampleFormat::Float => r.samples::<f32>().map(Result::unwrap).collect(),
            hound::SampleFormat::Int => {
                let full = (1u64 << (spec.bits_per_sample - 1)) as f32;
                r.samples::<i32>()
                    .map(|s| s.unwrap() as f32 / full)
                    .collect()
            }
        };
        let mono: Vec<f32> = x.chunks(spec.channels as usize).map(|f| f[0]).collect();
        let p = crate::util::peak(&mono);
        let mono: Vec<f32> = mono.iter().map(|v| v / p).collect();
        let name = format!("crash_{i}");
        crate::util::write_mono(&dir.path(&format!("{name}.wav")), &mono, spec.sample_rate);
        names.push(format!("\"{name}\""));
    }
    let toml = format!(
        "algorithm = \"burst\"\nbank = \".\"\n[burst]\ncount = {{ to = [12.0, 12.0] }}\n\
         duration_ms = {{ to = [40.0, 40.0] }}\nmax_particles = 16\n\
         [burst.pool]\nclips = [{}]\npan = [-0.3, 0.3]\n",
        names.join(", ")
    );
    let program = crate::util::compile(&dir, "crashes", &toml, &CompileOptions::default());
    check_stack("12 crashes", &program, 2.0, &[0.1]);
}

#[test]
fn a_render_under_the_threshold_is_the_instance_output_bit_for_bit() {
    // The limiter's delay is compensated offline: a quiet render is exactly what
    // the instance renders, not shifted.
    let b = Behavior::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/behaviors/glass_shatter.toml"
    ))
    .unwrap();
    let program = Program::compile(&b, &CompileOptions::default()).unwrap();
    let (raw, _) = render_program(&program, 1.5, 3, &[0.1], &off());
    assert!(
        dbtp(&raw, 2, 8) < -1.5,
        "one trigger must stay under the threshold"
    );
    let (limited, _) = render_program(&program, 1.5, 3, &[0.1], &LimiterSettings::default());
    assert!(identical(&raw, &limited));
}

// --- The command line: `render --ceiling DBTP`, `--no-limiter`. ---

#[test]
fn render_keeps_the_ceiling_and_off_reports_clipped_samples() {
    let dir = crate::util::TempDir::new("limiter-cli");
    let out = dir.path("glass.wav");
    let out_s = out.to_str().unwrap();
    let base = [
        "render",
        "behaviors/glass_shatter.toml",
        "--seconds",
        "1.5",
        "--seed",
        "2",
        "--trigger",
        "0.1",
        "--trigger",
        "0.15",
        "--trigger",
        "0.2",
        "--trigger",
        "0.25",
        "--format",
        "float32",
        "-o",
        out_s,
    ];
    let read = || -> Vec<f32> {
        hound::WavReader::open(&out)
            .unwrap()
            .samples::<f32>()
            .map(Result::unwrap)
            .collect()
    };
    // Off: the stack clips, and render says how much.
    let r = crate::util::animaudio(&[&base[..], &["--no-limiter"]].concat());
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    let clipped: u64 = stdout
        .split_whitespace()
        .find_map(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no count in {stdout:?}"));
    let raw = read();
    let over = raw.iter().filter(|x| x.abs() > 1.0).count() as u64;
    assert!(stdout.contains("samples clipped"), "{stdout}");
    assert_eq!(clipped, over, "the reported count is the file's");
    assert!(clipped > 0);
    // A ceiling of -3 dBTP.
    let r = crate::util::animaudio(&[&base[..], &["--ceiling", "-3"]].concat());
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(r.stdout.is_empty(), "nothing to report with the limiter on");
    let tp = dbtp(&read(), 2, 4);
    assert!(tp <= -3.0 + 0.02, "{tp:+.3} dBTP over a -3 dBTP ceiling");
    // Refused: out of range, and both flags at once.
    let r = crate::util::animaudio(&[&base[..], &["--ceiling", "2"]].concat());
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("--ceiling 2") && err.contains("-60"), "{err}");
    let r = crate::util::animaudio(&[&base[..], &["--ceiling", "-2", "--no-limiter"]].concat());
    assert!(!r.status.success());
}

#[test]
fn reset_gives_back_a_new_limiter() {
    // A limiter reused for another stream (a new level, a restarted renderer) must
    // not carry the last one's loud tail, held gain or clip count into it.
    let frames = 9_600;
    let loud = stereo(
        &noise(frames, 3, 4.0),
        &intersample_sine(frames, 9000.0, 2.0),
    );
    let next = stereo(
        &intersample_sine(frames, 1000.0, 0.5),
        &noise(frames, 4, 0.2),
    );
    let settings = LimiterSettings::default();
    let mut used = Limiter::new(RATE, 2, &settings);
    assert!(used.enabled());
    let mut y = loud.clone();
    used.process(&mut y);
    used.reset();
    let mut a = next.clone();
    used.process(&mut a);
    let mut b = next.clone();
    Limiter::new(RATE, 2, &settings).process(&mut b);
    assert!(
        identical(&a, &b),
        "after reset, not the output of a new limiter"
    );
    // Off, it only counts: reset sets the count back to zero.
    let mut counting = Limiter::new(RATE, 2, &off());
    assert!(!counting.enabled());
    let mut y = loud.clone();
    counting.process(&mut y);
    assert!(counting.clipped_samples() > 0);
    counting.reset();
    assert_eq!(counting.clipped_samples(), 0);
}
