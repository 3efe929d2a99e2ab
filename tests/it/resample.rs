//! Load-time resampler: measured on what a listener hears (frequency, SNR, aliasing,
//! loop seams), through the public API.

use crate::util::{frequency, rms};

use std::f64::consts::TAU;

use animaudio::clip::{resample, Clip, LoopPoints};

/// A sine of `freq_hz` at `rate_hz`, `frames` long, starting at phase `phase`.
fn sine(freq_hz: f64, rate_hz: f64, frames: usize, phase: f64, amp: f64) -> Vec<f32> {
    (0..frames)
        .map(|i| (amp * (TAU * freq_hz * i as f64 / rate_hz + phase).sin()) as f32)
        .collect()
}

fn clip(rate: f64, channels: Vec<Vec<f32>>, loop_points: Option<LoopPoints>) -> Clip {
    Clip {
        name: "test".to_owned(),
        sample_rate: rate,
        channels,
        loop_points,
    }
}

/// SNR in dB of `got` against `want` over `range`.
fn snr_db(got: &[f32], want: impl Fn(usize) -> f64, range: std::ops::Range<usize>) -> f64 {
    let (mut sig, mut err) = (0.0f64, 0.0f64);
    for i in range {
        let w = want(i);
        let e = f64::from(got[i]) - w;
        sig += w * w;
        err += e * e;
    }
    10.0 * (sig / err).log10()
}

/// Edges excluded from quality measurements: more than the filter reach.
const EDGE: usize = 400;

#[test]
fn same_rate_is_a_clone() {
    let c = clip(48_000.0, vec![sine(440.0, 48_000.0, 1000, 0.0, 0.5)], None);
    assert_eq!(resample(&c, 48_000.0), c);
}

#[test]
fn upsampled_sine_keeps_frequency_and_snr() {
    let (src_rate, dst_rate) = (44_100.0, 48_000.0);
    let frames = 44_100 / 2;
    let c = clip(
        src_rate,
        vec![
            sine(1000.0, src_rate, frames, 0.0, 0.9),
            sine(1000.0, src_rate, frames, 1.0, 0.5),
        ],
        None,
    );
    let out = resample(&c, dst_rate);
    assert_eq!(out.sample_rate, dst_rate);
    assert_eq!(out.frames(), 24_000);
    assert_eq!(out.loop_points, None);
    let range = EDGE..out.frames() - EDGE;
    for (ch, (amp, phase)) in [(0.9, 0.0), (0.5, 1.0)].into_iter().enumerate() {
        let snr = snr_db(
            &out.channels[ch],
            |i| amp * (TAU * 1000.0 * i as f64 / dst_rate + phase).sin(),
            range.clone(),
        );
        println!("44.1k -> 48k, 1 kHz, channel {ch}: SNR {snr:.1} dB");
        assert!(snr > 90.0, "SNR {snr:.1} dB");
        let f = frequency(&out.channels[ch][range.clone()], dst_rate);
        assert!((f - 1000.0).abs() < 0.01, "frequency {f} Hz");
    }
}

#[test]
fn downsampled_sine_in_pass_band_is_clean() {
    // 10 kHz at 96 kHz -> 48 kHz: well inside 0.45 × 48 kHz.
    let c = clip(
        96_000.0,
        vec![sine(10_000.0, 96_000.0, 48_000, 0.3, 0.8)],
        None,
    );
    let out = resample(&c, 48_000.0);
    assert_eq!(out.frames(), 24_000);
    let snr = snr_db(
        &out.channels[0],
        |i| 0.8 * (TAU * 10_000.0 * i as f64 / 48_000.0 + 0.3).sin(),
        EDGE..out.frames() - EDGE,
    );
    println!("96k -> 48k, 10 kHz: SNR {snr:.1} dB");
    assert!(snr > 90.0, "SNR {snr:.1} dB");
}

#[test]
fn pass_band_is_flat_to_045_of_the_lower_rate() {
    // 21.6 kHz = 0.45 × 48 kHz, both directions.
    for (src, dst, f) in [
        (96_000.0, 48_000.0, 21_600.0),
        (44_100.0, 48_000.0, 19_845.0),
    ] {
        let c = clip(src, vec![sine(f, src, 40_000, 0.0, 0.5)], None);
        let out = resample(&c, dst);
        let n = out.frames();
        let gain_db = 20.0 * (rms(&out.channels[0][EDGE..n - EDGE]) / (0.5 / 2f64.sqrt())).log10();
        println!("{src} -> {dst}, {f} Hz: gain {gain_db:+.5} dB");
        assert!(gain_db.abs() < 0.01, "gain {gain_db} dB");
    }
}

#[test]
fn downsampling_removes_content_above_the_new_nyquist() {
    let c = clip(
        96_000.0,
        vec![sine(30_000.0, 96_000.0, 48_000, 0.0, 1.0)],
        None,
    );
    let out = resample(&c, 48_000.0);
    let n = out.frames();
    let level = rms(&out.channels[0][EDGE..n - EDGE]) / rms(&c.channels[0]);
    let atten_db = -20.0 * level.log10();
    println!("96k -> 48k, 30 kHz: attenuated by {atten_db:.1} dB");
    assert!(atten_db > 90.0, "only {atten_db:.1} dB");
    // Just above the new Nyquist, at the stop-band edge itself.
    let c = clip(
        96_000.0,
        vec![sine(24_500.0, 96_000.0, 48_000, 0.0, 1.0)],
        None,
    );
    let out = resample(&c, 48_000.0);
    let level = rms(&out.channels[0][EDGE..n - EDGE]) / rms(&c.channels[0]);
    let atten_db = -20.0 * level.log10();
    println!("96k -> 48k, 24.5 kHz: attenuated by {atten_db:.1} dB");
    assert!(atten_db > 90.0, "only {atten_db:.1} dB");
}

/// Largest |x[i+1] − x[i]| inside the loop, and the seam jump |x[start] − x[end−1]|.
fn jumps(x: &[f32], lp: LoopPoints) -> (f32, f32) {
    let inside = x[lp.start..lp.end]
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f32::max);
    (inside, (x[lp.start] - x[lp.end - 1]).abs())
}

#[test]
fn looped_sine_stays_seamless_with_a_whole_number_of_frames() {
    let (src_rate, dst_rate) = (44_100.0, 48_000.0);
    // 441 Hz: 100 frames a period; an intro of 5.37 periods, a loop of 10 periods,
    // then a tail that looped playback never reaches.
    let (start, len) = (537, 1000);
    let freq = 441.0;
    let c = clip(
        src_rate,
        vec![
            sine(freq, src_rate, start + len + 300, 0.2, 0.7),
            sine(freq, src_rate, start + len + 300, 2.0, 0.7),
        ],
        Some(LoopPoints {
            start,
            end: start + len,
        }),
    );
    let out = resample(&c, dst_rate);
    // round(1000 · 48000 / 44100) = round(1088.44) = 1088.
    let new_len = 1088;
    let lp = out.loop_points.expect("loop kept");
    assert_eq!(lp.len(), new_len);
    let rho = new_len as f64 / len as f64;
    let new_start = (start as f64 * rho).round() as usize;
    assert_eq!(lp.start, new_start);
    assert_eq!(out.frames(), lp.end, "frames after the loop are dropped");
    let rate = out.sample_rate;
    assert!(
        (rate - src_rate * 1088.0 / 1000.0).abs() < 1e-9 * rate,
        "rate {rate}"
    );
    println!("effective rate after looping: {rate} Hz (target {dst_rate})");

    for (ch, phase) in [0.2, 2.0].into_iter().enumerate() {
        let x = &out.channels[ch];
        let (inside, seam) = jumps(x, lp);
        println!("channel {ch}: seam jump {seam:.6}, largest inside {inside:.6}");
        // f32 rounding only: a periodic sine repeats its interior steps at the seam.
        assert!(seam <= inside + 1e-6, "seam {seam} > inside {inside}");
        // The whole loop, seam included, is the sine at the reported rate; and so is
        // the intro once past the silent lead-in, through the intro→loop junction.
        // Source time of output frame j: start + (j − start') / ρ.
        let want = |j: usize| {
            let t = (start as f64 + (j as f64 - new_start as f64) / rho) / src_rate;
            0.7 * (TAU * freq * t + phase).sin()
        };
        let loop_snr = snr_db(x, want, lp.start..lp.end);
        let intro_snr = snr_db(x, want, 200..lp.start + 50);
        println!("channel {ch}: loop SNR {loop_snr:.1} dB, intro SNR {intro_snr:.1} dB");
        assert!(loop_snr > 90.0 && intro_snr > 90.0);
        // Playing the loop twice in a row is the same sine, across the seam.
        let twice: Vec<f32> = x[lp.start..lp.end].repeat(2);
        let f = frequency(&twice, rate);
        assert!((f - freq).abs() < 0.01, "looped frequency {f} Hz");
    }
}

#[test]
fn loop_at_zero_and_tiny_loops_work() {
    // Loop from frame 0 (no intro), and a 1-frame loop, both downwards and upwards.
    let c = clip(
        48_000.0,
        vec![sine(480.0, 48_000.0, 1000, 0.0, 0.5)],
        Some(LoopPoints {
            start: 0,
            end: 1000,
        }),
    );
    let out = resample(&c, 44_100.0);
    assert_eq!(out.loop_points, Some(LoopPoints { start: 0, end: 919 }));
    assert_eq!(out.frames(), 919);
    let (inside, seam) = jumps(&out.channels[0], out.loop_points.unwrap());
    assert!(seam <= inside + 1e-6);

    let c = clip(
        22_050.0,
        vec![vec![0.25; 10]],
        Some(LoopPoints { start: 9, end: 10 }),
    );
    let out = resample(&c, 48_000.0);
    let lp = out.loop_points.unwrap();
    assert_eq!(lp.len(), 2);
    assert_eq!(lp.start, 18); // round(9 · 2 / 1)
    assert_eq!(out.sample_rate, 44_100.0);
    // A constant loop stays that constant.
    for &s in &out.channels[0][lp.start..lp.end] {
        assert!((s - 0.25).abs() < 1e-5, "{s}");
    }
}

/// Speed check, not an assertion (the machine is shared):
/// `cargo test --release --test resample -- --ignored --nocapture`.
#[test]
#[ignore]
fn speed_10_s_stereo() {
    for (src, dst) in [
        (44_100.0, 48_000.0),
        (96_000.0, 48_000.0),
        (48_000.0, 44_100.0),
    ] {
        let frames = (src * 10.0) as usize;
        let c = clip(
            src,
            vec![
                sine(1000.0, src, frames, 0.0, 0.5),
                sine(1500.0, src, frames, 0.0, 0.5),
            ],
            None,
        );
        let t = std::time::Instant::now();
        let out = resample(&c, dst);
        let el = t.elapsed();
        println!(
            "10 s stereo {src} -> {dst} Hz: {:.3} s ({} frames out)",
            el.as_secs_f64(),
            out.frames()
        );
    }
}
