//! Listening by measurement: for each WAV file, what a listener would notice.
//!
//! ```sh
//! cargo run --release -p animaudio-tools --bin listen -- samples/footsteps/*.wav
//! cargo run --release -p animaudio-tools --bin listen -- --png /tmp/spec rain.wav
//! ```
//!
//! Columns:
//! - `LUFS`: integrated loudness (ITU-R BS.1770-4 / EBU R128, gated) from the
//!   library's `LoudnessMeter` (the one `inspect` and patch normalisation use; a clip
//!   shorter than 400 ms reads as one block padded with silence), `dBTP`: true peak
//!   (4× oversampled) from the `ebur128` crate;
//! - `clip`: samples at or beyond full scale;
//! - `DC dB`: the mean of each channel relative to the file's RMS (−∞ is none);
//! - `<20Hz`: the share of the energy below 20 Hz, from the power spectrum;
//! - `rep`: the largest normalised autocorrelation of the mono mix at lags of at least
//!   `--lag` seconds (0.5 by default; near 1 means the file repeats itself), `at`: its lag;
//! - `clicks`: second differences more than 12× the local level of second differences
//!   (a step or a discontinuity stands out of the signal around it), above −50 dBFS;
//! - `end dBFS`: the level of the last 5 ms (a one-shot that ends on a step clicks);
//! - `gaps`: stretches of 10 ms or more with every sample below −90 dBFS (a bed that
//!   drops out);
//! - `tick dB`: the loudest 1 ms of the file relative to the median level of the
//!   100 ms around it, over the part after the loudest 50 ms (an echo that is one
//!   isolated impulse stands 30–50 dB out of its tail);
//! - `cent Hz`: the spectral centroid.
//!
//! `--envelope` averages the energy envelopes (10 ms windows) of all the files
//! given, as renders of one burst under many seeds, and prints the averaged
//! envelope every 100 ms and its steepest fall over any 50 ms after the peak.
//!
//! `--png DIR` also writes a spectrogram per file (time left to right, 0 Hz at the
//! bottom on a log-frequency axis from 20 Hz, −100…0 dBFS from black to white; a
//! file under 2 s gets a 512-sample window and a 1 ms hop, so one-shots are wide
//! enough to see).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

struct Audio {
    rate: f64,
    /// Planar channels.
    channels: Vec<Vec<f32>>,
}

fn read(path: &Path) -> Result<Audio, String> {
    let clip = animaudio::clip::load_wav(path).map_err(|e| e.to_string())?;
    Ok(Audio {
        rate: clip.sample_rate,
        channels: clip.channels,
    })
}

fn mono(a: &Audio) -> Vec<f64> {
    let n = a.channels[0].len();
    let k = a.channels.len() as f64;
    (0..n)
        .map(|i| a.channels.iter().map(|c| f64::from(c[i])).sum::<f64>() / k)
        .collect()
}

fn db(x: f64) -> f64 {
    if x > 0.0 {
        20.0 * x.log10()
    } else {
        f64::NEG_INFINITY
    }
}

fn loudness(a: &Audio) -> (f64, f64) {
    let ch = a.channels.len() as u32;
    let planar: Vec<&[f32]> = a.channels.iter().map(Vec::as_slice).collect();
    let lufs = animaudio::LoudnessMeter::integrated(&planar, a.rate).unwrap_or(f64::NAN);
    let mode = ebur128::Mode::TRUE_PEAK;
    let Ok(mut meter) = ebur128::EbuR128::new(ch, a.rate as u32, mode) else {
        return (f64::NAN, f64::NAN);
    };
    let planar: Vec<&[f32]> = a.channels.iter().map(Vec::as_slice).collect();
    if meter.add_frames_planar_f32(&planar).is_err() {
        return (f64::NAN, f64::NAN);
    }
    let tp = (0..ch)
        .filter_map(|c| meter.true_peak(c).ok())
        .fold(0.0f64, f64::max);
    (lufs, db(tp))
}

fn next_pow2(n: usize) -> usize {
    n.max(2).next_power_of_two()
}

/// Runs of at least 10 ms with every sample below −90 dBFS.
fn gaps(x: &[f64], rate: f64) -> usize {
    let quiet = 10f64.powf(-90.0 / 20.0);
    let min = (0.01 * rate) as usize;
    let mut run = 0;
    let mut count = 0;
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

/// The loudest 1 ms window after the loudest 50 ms, relative to the median level
/// of the 1 ms windows within ±50 ms of it, in dB (`-` when nothing is audible).
fn tick(x: &[f64], rate: f64) -> f64 {
    let w = ((0.001 * rate) as usize).max(1);
    let ms: Vec<f64> = x
        .chunks(w)
        .map(|c| c.iter().map(|v| v * v).sum::<f64>() / c.len() as f64)
        .collect();
    let Some(peak) = (0..ms.len()).max_by(|&a, &b| ms[a].total_cmp(&ms[b])) else {
        return f64::NAN;
    };
    let floor = 10f64.powf(-60.0 / 10.0);
    let mut best = f64::NAN;
    for i in (peak + 50).min(ms.len())..ms.len() {
        if ms[i] < floor {
            continue;
        }
        let mut around: Vec<f64> = ms[i.saturating_sub(50)..(i + 51).min(ms.len())].to_vec();
        around.sort_by(f64::total_cmp);
        let median = around[around.len() / 2];
        if median > 0.0 {
            let r = 10.0 * (ms[i] / median).log10();
            if best.is_nan() || r > best {
                best = r;
            }
        }
    }
    best
}

/// Averaged energy envelope of several files (10 ms windows), in dB re its peak.
fn envelope(files: &[PathBuf]) -> Result<(), String> {
    let mut sum: Vec<f64> = Vec::new();
    let mut rate = 0.0;
    for f in files {
        let a = read(f)?;
        rate = a.rate;
        let x = mono(&a);
        let w = (0.01 * a.rate) as usize;
        let e: Vec<f64> = x.chunks(w).map(|c| c.iter().map(|v| v * v).sum()).collect();
        if sum.len() < e.len() {
            sum.resize(e.len(), 0.0);
        }
        sum.iter_mut().zip(&e).for_each(|(s, v)| *s += v);
    }
    let peak = sum.iter().copied().fold(0.0, f64::max);
    let peak_at = sum.iter().position(|&v| v == peak).unwrap_or(0);
    let db: Vec<f64> = sum.iter().map(|&v| 10.0 * (v / peak).log10()).collect();
    println!(
        "averaged over {} files at {rate} Hz: dB re peak every 100 ms",
        files.len()
    );
    for (i, chunk) in db.chunks(10).enumerate() {
        println!("  {:>5.1} s  {:>7.1} dB", i as f64 * 0.1, chunk[0]);
    }
    // Steepest fall over 50 ms after the peak, while still within 60 dB of it.
    let (mut worst, mut at) = (0.0, 0.0);
    for i in peak_at..db.len().saturating_sub(5) {
        if db[i] < -60.0 {
            break;
        }
        let fall = (db[i] - db[i + 5]) / 0.05;
        if fall > worst {
            (worst, at) = (fall, i as f64 * 0.01);
        }
    }
    println!("steepest fall over 50 ms: {worst:.0} dB/s at {at:.2} s");
    Ok(())
}

/// Spectral centroid in Hz.
fn centroid(x: &[f64], rate: f64) -> f64 {
    let n = next_pow2(x.len());
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    buf.resize(n, Complex::new(0.0, 0.0));
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let (mut num, mut den) = (0.0, 0.0);
    for (k, c) in buf.iter().enumerate().take(n / 2 + 1) {
        let p = c.norm_sqr();
        num += p * k as f64 * rate / n as f64;
        den += p;
    }
    if den > 0.0 {
        num / den
    } else {
        f64::NAN
    }
}

/// Share of the energy below `hz`, and the autocorrelation peak at lags ≥ `min_lag`.
fn spectrum_stats(x: &[f64], rate: f64, hz: f64, min_lag: f64) -> (f64, f64, f64) {
    let n = next_pow2(2 * x.len());
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    buf.resize(n, Complex::new(0.0, 0.0));
    let mut planner = FftPlanner::new();
    planner.plan_fft_forward(n).process(&mut buf);
    let mut low = 0.0;
    let mut total = 0.0;
    for (k, c) in buf.iter().enumerate().take(n / 2 + 1) {
        let p = c.norm_sqr();
        total += p;
        if (k as f64) * rate / n as f64 <= hz {
            low += p;
        }
    }
    // Autocorrelation: inverse transform of the power spectrum (zero-padded to 2N,
    // so it is linear, not circular), normalised by the overlap at each lag.
    let mut pow: Vec<Complex<f64>> = buf
        .iter()
        .map(|c| Complex::new(c.norm_sqr(), 0.0))
        .collect();
    planner.plan_fft_inverse(n).process(&mut pow);
    let r0 = pow[0].re;
    let first = (min_lag * rate).ceil() as usize;
    let mut best = (0.0, 0.0);
    if r0 > 0.0 {
        // Up to half the file, so that each lag compares at least half of it.
        for (lag, r) in pow.iter().enumerate().take(x.len() / 2).skip(first) {
            let overlap = (x.len() - lag) as f64 / x.len() as f64;
            let v = r.re / r0 / overlap;
            if v > best.0 {
                best = (v, lag as f64 / rate);
            }
        }
    }
    let share = if total > 0.0 { low / total } else { 0.0 };
    (share, best.0, best.1)
}

fn clicks(x: &[f64], rate: f64) -> usize {
    let d2: Vec<f64> = x.windows(3).map(|w| w[2] - 2.0 * w[1] + w[0]).collect();
    let half = ((0.01 * rate) as usize).max(8);
    let floor = 10f64.powf(-50.0 / 20.0);
    // Running mean square of the second difference over ±10 ms (prefix sums).
    let mut prefix = vec![0.0; d2.len() + 1];
    for (i, v) in d2.iter().enumerate() {
        prefix[i + 1] = prefix[i] + v * v;
    }
    let mut count = 0;
    let mut last = usize::MAX;
    for (i, v) in d2.iter().enumerate() {
        let a = i.saturating_sub(half);
        let b = (i + half).min(d2.len());
        let ms = (prefix[b] - prefix[a] - v * v) / (b - a - 1).max(1) as f64;
        if v.abs() > floor && v.abs() > 12.0 * ms.sqrt() && (last == usize::MAX || i > last + half)
        {
            count += 1;
            last = i;
        }
    }
    count
}

fn spectrogram(a: &Audio, path: &Path) -> Result<(), String> {
    let x = mono(a);
    // A one-shot of a fraction of a second would be a handful of columns at the
    // long file's hop; a short window and a 1 ms hop show its echoes one by one.
    let (win, hop) = if x.len() < (2.0 * a.rate) as usize {
        (512usize, ((0.001 * a.rate) as usize).max(1))
    } else {
        (2048usize, 512usize)
    };
    let frames = if x.len() > win {
        (x.len() - win) / hop + 1
    } else {
        1
    };
    let width = frames.min(1600);
    let height = 400usize;
    let mut planner = FftPlanner::new();
    let fft = planner.plan_fft_forward(win);
    let hann: Vec<f64> = (0..win)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / win as f64).cos())
        .collect();
    let norm = hann.iter().sum::<f64>() / 2.0;
    let (f_lo, f_hi) = (20.0f64, a.rate / 2.0);
    let mut img = vec![0u8; width * height * 3];
    let mut buf = vec![Complex::new(0.0, 0.0); win];
    for col in 0..width {
        // Several frames per column when the file is long: keep the loudest.
        let f0 = col * frames / width;
        let f1 = ((col + 1) * frames / width).max(f0 + 1);
        let mut mag = vec![0.0f64; win / 2 + 1];
        for f in f0..f1 {
            let start = f * hop;
            for (i, b) in buf.iter_mut().enumerate() {
                let v = x.get(start + i).copied().unwrap_or(0.0);
                *b = Complex::new(v * hann[i], 0.0);
            }
            fft.process(&mut buf);
            for (k, m) in mag.iter_mut().enumerate() {
                *m = m.max(buf[k].norm() / norm);
            }
        }
        for row in 0..height {
            let t = 1.0 - row as f64 / (height - 1) as f64;
            let f = f_lo * (f_hi / f_lo).powf(t);
            let k = ((f / a.rate * win as f64).round() as usize).min(win / 2);
            let level = ((db(mag[k]) + 100.0) / 100.0).clamp(0.0, 1.0);
            // Black → blue → yellow → white.
            let (r, g, b) = (
                (level * 1.6).min(1.0),
                ((level - 0.35) * 1.6).clamp(0.0, 1.0),
                if level < 0.5 {
                    level * 1.6
                } else {
                    ((level - 0.75) * 4.0).clamp(0.0, 1.0)
                },
            );
            let p = 3 * (row * width + col);
            img[p] = (r * 255.0) as u8;
            img[p + 1] = (g * 255.0) as u8;
            img[p + 2] = (b * 255.0) as u8;
        }
    }
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(|e| e.to_string())?;
    w.write_image_data(&img).map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    let mut png_dir: Option<PathBuf> = None;
    let mut average = false;
    let mut min_lag = 0.5;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--png" => png_dir = args.next().map(PathBuf::from),
            "--envelope" => average = true,
            "--lag" => min_lag = args.next().and_then(|v| v.parse().ok()).unwrap_or(0.5),
            "-h" | "--help" => {
                eprintln!("usage: listen [--png DIR] [--lag SECONDS] [--envelope] FILE.wav...");
                return ExitCode::SUCCESS;
            }
            _ => files.push(PathBuf::from(a)),
        }
    }
    if files.is_empty() {
        eprintln!("usage: listen [--png DIR] [--lag SECONDS] FILE.wav...");
        return ExitCode::from(2);
    }
    if average {
        return match envelope(&files) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("{e}");
                ExitCode::FAILURE
            }
        };
    }
    if let Some(d) = &png_dir {
        if let Err(e) = std::fs::create_dir_all(d) {
            eprintln!("{}: {e}", d.display());
            return ExitCode::FAILURE;
        }
    }
    println!(
        "{:<40} {:>6} {:>7} {:>6} {:>5} {:>7} {:>6} {:>5} {:>6} {:>6} {:>8} {:>5} {:>7} {:>7}",
        "file",
        "sec",
        "LUFS",
        "dBTP",
        "clip",
        "DC dB",
        "<20Hz",
        "rep",
        "at",
        "clicks",
        "end dBFS",
        "gaps",
        "tick dB",
        "cent Hz"
    );
    let mut failed = false;
    for f in &files {
        let a = match read(f) {
            Ok(a) => a,
            Err(e) => {
                eprintln!("{e}");
                failed = true;
                continue;
            }
        };
        let x = mono(&a);
        let n = x.len().max(1) as f64;
        let rms = (a
            .channels
            .iter()
            .flat_map(|c| c.iter().map(|&v| f64::from(v) * f64::from(v)))
            .sum::<f64>()
            / (n * a.channels.len() as f64))
            .sqrt();
        let dc = a
            .channels
            .iter()
            .map(|c| (c.iter().map(|&v| f64::from(v)).sum::<f64>() / n).abs())
            .fold(0.0, f64::max);
        let clipped = a
            .channels
            .iter()
            .flat_map(|c| c.iter())
            .filter(|v| v.abs() >= 0.99997)
            .count();
        let (lufs, tp) = loudness(&a);
        let (low, rep, at) = spectrum_stats(&x, a.rate, 20.0, min_lag);
        let tail = ((0.005 * a.rate) as usize).min(x.len()).max(1);
        let end = x[x.len() - tail..]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let name = f.display().to_string();
        let short = if name.len() > 40 {
            format!("…{}", &name[name.len() - 39..])
        } else {
            name
        };
        let rep_s = if x.len() as f64 / a.rate >= 2.0 * min_lag {
            format!("{rep:>5.2} {at:>6.2}")
        } else {
            format!("{:>5} {:>6}", "-", "-")
        };
        println!(
            "{short:<40} {:>6.2} {lufs:>7.1} {tp:>6.1} {clipped:>5} {:>7.1} {:>5.1}% {rep_s} {:>6} {:>8.1} {:>5} {:>7.1} {:>7.0}",
            n / a.rate,
            db(dc) - db(rms),
            100.0 * low,
            clicks(&x, a.rate),
            db(end),
            gaps(&x, a.rate),
            tick(&x, a.rate),
            centroid(&x, a.rate)
        );
        if let Some(d) = &png_dir {
            let stem = f.file_stem().map_or("clip".into(), |s| s.to_string_lossy());
            let out = d.join(format!("{stem}.png"));
            if let Err(e) = spectrogram(&a, &out) {
                eprintln!("{e}");
                failed = true;
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
