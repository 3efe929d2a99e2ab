//! Doppler: a 1 kHz emitter driving past the listener at 30 m/s sounds at the
//! OpenAL 1.1 formula's frequency before and after the pass, and bends between
//! the two without a click.

use super::{compile, mono, render_s, write_tone};
use crate::util::{self, TempDir};

const SS: f64 = 343.3;
const RATE: f64 = 48_000.0;

/// The formula, written out here: listener at rest at the origin, source at
/// `(x, 0, z)` moving at `v` along x.
fn expected(x: f64, z: f64, v: f64) -> f64 {
    // SL: source to listener; vss: source velocity projected on it.
    let (slx, slz) = (-x, -z);
    let mag = (slx * slx + slz * slz).sqrt();
    let vss = (slx * v / mag).min(SS);
    1000.0 * SS / (SS - vss)
}

#[test]
fn a_pass_at_30_m_s_measures_the_formula_frequency_before_and_after() {
    let dir = TempDir::new("scene-doppler");
    write_tone(&dir);
    let (v, z, seconds) = (30.0, -3.0, 10.0);
    let x0 = -v * seconds / 2.0;
    let scene = compile(
        &dir,
        "pass",
        &format!(
            "[effects.doppler]\n[effects.pan]\n\
             [[emitter]]\nname = \"car\"\nbehaviour = \"tone.toml\"\neffects = [\"doppler\", \"pan\"]\n\
             path = [[0.0, {x0}, 0.0, {z}], [{seconds}, {}, 0.0, {z}]]\n",
            -x0
        ),
    );
    let out = mono(&render_s(&scene, seconds));
    for (from, to) in [(1.0, 3.0), (7.0, 9.0)] {
        let window = &out[(from * RATE) as usize..(to * RATE) as usize];
        let got = util::frequency(window, RATE);
        // The formula's frequency averaged over the window (it changes a little
        // as the angle to the listener does).
        let steps = 1000;
        let want: f64 = (0..steps)
            .map(|k| {
                let t = from + (to - from) * (k as f64 + 0.5) / steps as f64;
                expected(x0 + v * t, z, v)
            })
            .sum::<f64>()
            / steps as f64;
        let err = (got / want - 1.0).abs();
        println!(
            "{from}..{to} s: measured {got:.3} Hz, formula {want:.3} Hz, error {:.4} %",
            100.0 * err
        );
        assert!(err < 0.001, "{got} Hz vs {want} Hz");
    }
    // Up before, down after: about +9.6 % and −8.0 %.
    assert!(util::frequency(&out[48_000..96_000], RATE) > 1090.0);
    assert!(util::frequency(&out[8 * 48_000..9 * 48_000], RATE) < 925.0);
    // No click through the pass: the largest step between samples stays that of
    // a 1.1 kHz sine at the tone's level (0.5 · 2π · 1096 / 48000 ≈ 0.072; pan
    // and distance add none here).
    let jump = util::max_jump(&out[64..]);
    assert!(jump < 0.08, "largest jump {jump}");
}

/// A stereo loop, 1 kHz left and 1.5 kHz right (100 and 150 cycles in 4800
/// frames), as `stereo.toml` in `dir`: a signal whose channels cannot be mixed up
/// unheard.
fn write_stereo(dir: &TempDir) {
    let (l, r) = (
        util::sine_loop(4800, 100, 0.4),
        util::sine_loop(4800, 150, 0.4),
    );
    let spec = hound::WavSpec {
        channels: 2,
        sample_rate: 48_000,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut w = hound::WavWriter::create(dir.path("stereo.wav"), spec).unwrap();
    for (a, b) in l.iter().zip(&r) {
        w.write_sample(*a).unwrap();
        w.write_sample(*b).unwrap();
    }
    w.finalize().unwrap();
    std::fs::write(
        dir.path("stereo.toml"),
        "algorithm = \"crossfader\"\nbank = \".\"\n\
         [parameters.rpm]\nmin = 500.0\nmax = 8000.0\ndefault = 1000.0\n\
         [crossfader]\ndrive = \"rpm\"\nalign = false\n\
         [[crossfader.layer]]\nclip = \"stereo\"\nkey = 1000.0\n",
    )
    .unwrap();
}

/// The listener's own motion, with the emitter at rest, and Doppler as the
/// chain's last effect (no pan after it, so the stereo path): each channel at the
/// formula's frequency, `f·(SS − vls)/SS` with `vls` the listener's velocity along
/// source → listener, and each channel still its own (1 kHz left, 1.5 kHz right).
#[test]
fn a_moving_listener_hears_the_formula_frequency_in_both_channels() {
    let dir = TempDir::new("scene-doppler-listener");
    write_stereo(&dir);
    // The source at x = −50: source → listener is +x, so vls is the listener's x
    // velocity; −20 m/s is towards the source (up ≈ 5.8 %), +20 away.
    for v in [-20.0, 20.0] {
        let scene = compile(
            &dir,
            "listener",
            &format!(
                "[listener]\nvelocity = [{v}, 0.0, 0.0]\n[effects.doppler]\n\
                 [[emitter]]\nname = \"tone\"\nbehaviour = \"stereo.toml\"\neffects = [\"doppler\"]\n\
                 position = [-50.0, 0.0, 0.0]\n"
            ),
        );
        let out = render_s(&scene, 1.0);
        for (ch, hz) in [(0, 1000.0), (1, 1500.0)] {
            let want = hz * (SS - v) / SS;
            // After the ratio's 10 ms smoothing has settled.
            let got = util::frequency(&util::channel(&out, ch)[4_800..], RATE);
            assert!(
                (got / want - 1.0).abs() < 1e-4,
                "{v} m/s, channel {ch}: {got:.3} Hz, formula {want:.3} Hz"
            );
        }
    }
}

/// OpenAL clamps each projected velocity to `SS/DF`: with a Doppler factor of 2, a
/// source approaching at 200 m/s counts as 171.65 m/s, the formula's denominator
/// reaches 0 and the pitch is the highest ratio. Unclamped, the denominator would
/// be negative and the pitch the lowest.
#[test]
fn velocities_are_clamped_to_the_speed_of_sound_over_the_factor() {
    use animaudio::scene::doppler::{DopplerSettings, MAX_RATIO};
    use animaudio::scene::Vec3;
    let d = DopplerSettings {
        speed_of_sound: SS,
        factor: 2.0,
    };
    let src = Vec3::new(-100.0, 0.0, 0.0);
    let toward = |v: f64| d.ratio(src, Vec3::new(v, 0.0, 0.0), Vec3::ZERO, Vec3::ZERO);
    // Under the clamp, the formula: SS / (SS − 2·50).
    assert!((toward(50.0) - SS / (SS - 100.0)).abs() < 1e-12);
    assert_eq!(toward(200.0), MAX_RATIO);
}

/// The pitch shifter adds no distortion a listener could hear: at a steady ratio
/// (the listener receding at 20 m/s from a source at rest) the output is the
/// shifted sine and nothing else. Catmull-Rom's error for a 1 kHz sine at 48 kHz
/// is about −100 dB (at t = ½ its gain is (9·cos(ω/2) − cos(3ω/2))/8 ≈ 1 − 8·10⁻⁶),
/// so a residual above −60 dB means the interpolator is wrong.
#[test]
fn at_a_steady_ratio_the_output_is_the_shifted_sine_alone() {
    let dir = TempDir::new("scene-doppler-pure");
    write_tone(&dir);
    let v = 20.0;
    let scene = compile(
        &dir,
        "pure",
        &format!(
            "[listener]\nvelocity = [{v}, 0.0, 0.0]\n[effects.doppler]\n\
             [[emitter]]\nname = \"tone\"\nbehaviour = \"tone.toml\"\neffects = [\"doppler\"]\n\
             position = [-50.0, 0.0, 0.0]\n"
        ),
    );
    let out = util::channel(&render_s(&scene, 0.5), 0);
    // Past the ratio's smoothing (10 ms time constant: 0.2 s is 20 of them).
    let x = &out[9_600..];
    let w = std::f64::consts::TAU * 1000.0 * (SS - v) / SS / RATE;
    // Least squares for a·sin + b·cos at the formula's frequency.
    let (mut ss, mut sc, mut cc, mut xs, mut xc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (n, &y) in x.iter().enumerate() {
        let (s, c) = (w * n as f64).sin_cos();
        let y = f64::from(y);
        ss += s * s;
        sc += s * c;
        cc += c * c;
        xs += y * s;
        xc += y * c;
    }
    let det = ss * cc - sc * sc;
    let (a, b) = ((xs * cc - xc * sc) / det, (xc * ss - xs * sc) / det);
    let residual: f64 = x
        .iter()
        .enumerate()
        .map(|(n, &y)| {
            let (s, c) = (w * n as f64).sin_cos();
            (f64::from(y) - a * s - b * c).powi(2)
        })
        .sum::<f64>()
        / x.len() as f64;
    let signal = 0.5 * (a * a + b * b);
    let db = 10.0 * (residual / signal).log10();
    println!("residual {db:.1} dB under the shifted sine");
    assert!(db < -60.0, "residual {db:.1} dB");
}
