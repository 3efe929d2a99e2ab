//! Generates the placeholder sample bank for the crossfader car-engine demo.
//!
//! Writes 14 mono 16-bit 48 kHz WAV files, `on_<rpm>.wav` and `off_<rpm>.wav`
//! for rpm = 1000, 2000, …, 7000, each exactly 23 040 frames (0.48 s) long.
//! The engine is a 4-cylinder 4-stroke (4 firings per 2 crank revolutions), so
//! every file holds rpm/250 whole engine cycles and is synthesized circularly:
//! every component is exactly periodic over the file, so the file loops
//! seamlessly as a whole. Cylinder 1 fires at frame 0 in every file, so the
//! layers of neighbouring rpm are phase-aligned once pitch-shifted to the same
//! engine speed.
//!
//! Usage: `cargo run --release -p animaudio-tools --bin gen_car_engine [-- --out DIR]`
//! (default `samples/car_engine` under the repository root).
//!
//! The output is deterministic (fixed seeds per file); the generator
//! synthesizes every file twice and asserts that the bytes are identical.

use std::f64::consts::TAU;
use std::io::Cursor;
use std::path::PathBuf;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// Output sample rate in Hz.
const SAMPLE_RATE: u32 = 48_000;
/// Frames per file: 0.48 s, a whole number of engine cycles for every key rpm.
const FRAMES: usize = 23_040;
/// Key rpm values of the bank.
const RPMS: [u32; 7] = [1000, 2000, 3000, 4000, 5000, 6000, 7000];
/// Number of cylinders; one engine cycle (two crank revolutions) fires each once.
const CYLINDERS: usize = 4;
/// Peak level of the loudest file, in dBFS.
const PEAK_DBFS: f64 = -3.0;
/// RMS of the off-throttle set relative to the on-throttle set, in dB.
const OFF_RMS_DB: f64 = -4.0;
/// RMS rise from the lowest to the highest rpm within a set, in dB.
const RPM_RMS_TILT_DB: f64 = 1.5;
/// Bank size limit in bytes.
const MAX_BANK_BYTES: u64 = 2 * 1024 * 1024;

/// Per-cylinder gain (slot order: cylinders 1, 3, 4, 2 in firing order).
const CYL_GAIN: [f64; CYLINDERS] = [1.0, 0.91, 1.07, 0.95];
/// Per-cylinder timing offset, as a fraction of the firing interval.
/// Cylinder 1 is the reference and fires exactly at frame 0.
const CYL_TIMING: [f64; CYLINDERS] = [0.0, 0.014, -0.010, 0.007];
/// Per-cylinder scaling of the exhaust resonance frequencies (runner lengths).
const CYL_TUNE: [f64; CYLINDERS] = [1.0, 1.025, 0.98, 1.01];

/// Engine load of one layer.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Load {
    /// On-throttle, under load.
    On,
    /// Off-throttle, coasting.
    Off,
}

impl Load {
    fn name(self) -> &'static str {
        match self {
            Load::On => "on",
            Load::Off => "off",
        }
    }
}

/// A damped resonance excited by a firing pulse.
#[derive(Clone, Copy, Debug)]
struct Resonance {
    /// Centre frequency in Hz.
    freq: f64,
    /// Relative amplitude.
    gain: f64,
    /// Decay time constant in seconds.
    decay: f64,
}

/// Sound parameters of one load.
#[derive(Clone, Debug)]
struct Voice {
    /// Overall firing pulse gain.
    pulse_gain: f64,
    /// Gain of the low "body" pressure pulse.
    body_gain: f64,
    /// Body pulse time constant as a fraction of the firing interval.
    body_width: f64,
    /// Attack time constant of the resonant part, in seconds (sharpness).
    attack: f64,
    /// Exhaust resonances.
    resonances: Vec<Resonance>,
    /// Cycle-to-cycle amplitude variation (standard deviation, relative).
    amp_jitter: f64,
    /// Cycle-to-cycle timing variation (standard deviation, fraction of the firing interval).
    timing_jitter: f64,
    /// Intake noise (band-passed) level.
    intake_noise: f64,
    /// Mechanical noise (high-passed) level.
    mech_noise: f64,
    /// Depth of the firing-synchronous modulation of the noise (0..1).
    noise_mod: f64,
    /// Fraction of firings followed by an overrun pop (burble).
    pop_rate: f64,
    /// Pop amplitude (absolute, like the noise levels).
    pop_gain: f64,
}

impl Voice {
    fn for_load(load: Load) -> Voice {
        match load {
            Load::On => Voice {
                pulse_gain: 1.0,
                body_gain: 1.0,
                body_width: 0.10,
                attack: 0.00012,
                resonances: vec![
                    Resonance {
                        freq: 240.0,
                        gain: 0.60,
                        decay: 0.0045,
                    },
                    Resonance {
                        freq: 520.0,
                        gain: 0.35,
                        decay: 0.0030,
                    },
                    Resonance {
                        freq: 1450.0,
                        gain: 0.60,
                        decay: 0.0016,
                    },
                    Resonance {
                        freq: 3100.0,
                        gain: 0.30,
                        decay: 0.0006,
                    },
                ],
                amp_jitter: 0.035,
                timing_jitter: 0.012,
                intake_noise: 0.16,
                mech_noise: 0.06,
                noise_mod: 0.6,
                pop_rate: 0.0,
                pop_gain: 0.0,
            },
            Load::Off => Voice {
                pulse_gain: 0.45,
                body_gain: 1.0,
                body_width: 0.14,
                attack: 0.0006,
                resonances: vec![
                    Resonance {
                        freq: 230.0,
                        gain: 0.45,
                        decay: 0.0050,
                    },
                    Resonance {
                        freq: 500.0,
                        gain: 0.18,
                        decay: 0.0030,
                    },
                    Resonance {
                        freq: 1400.0,
                        gain: 0.05,
                        decay: 0.0012,
                    },
                ],
                amp_jitter: 0.07,
                timing_jitter: 0.02,
                intake_noise: 0.012,
                mech_noise: 0.006,
                noise_mod: 0.3,
                pop_rate: 0.07,
                pop_gain: 0.9,
            },
        }
    }
}

/// Approximately normal random number (sum of uniforms), unit variance.
fn gauss(rng: &mut Pcg64) -> f64 {
    let s: f64 = (0..4).map(|_| rng.random_range(-1.0..1.0)).sum();
    // Each uniform(-1,1) has variance 1/3, so the sum of four has variance 4/3.
    s * (3.0f64 / 4.0).sqrt()
}

/// Adds `f(t)` for t = n - start (in samples) into `buf` circularly, for
/// n in [ceil(start), start + len).
fn add_circular(buf: &mut [f64], start: f64, len: usize, f: impl Fn(f64) -> f64) {
    let n = buf.len() as i64;
    let first = start.ceil() as i64;
    for i in 0..len as i64 {
        let idx = first + i;
        let t = idx as f64 - start;
        buf[idx.rem_euclid(n) as usize] += f(t);
    }
}

/// One firing pulse: a low pressure pulse plus damped exhaust resonances.
/// `t` is in samples since the pulse onset; the value is 0 at t = 0.
fn firing_pulse(t: f64, voice: &Voice, body_tau: f64, tune: f64) -> f64 {
    let sr = f64::from(SAMPLE_RATE);
    let ts = t / sr;
    // Gamma-shaped pressure pulse: (t/tau)·e^(1 - t/tau), peak 1 at t = tau.
    let x = t / body_tau;
    let body = voice.body_gain * x * (1.0 - x).exp();
    let onset = 1.0 - (-ts / voice.attack).exp();
    let ring: f64 = voice
        .resonances
        .iter()
        .map(|r| r.gain * (-ts / r.decay).exp() * (TAU * r.freq * tune * ts).sin())
        .sum();
    body + onset * ring
}

/// An overrun pop: a sharp, bright, noisy crack. `noise` holds one noise
/// value per sample of the pop.
fn pop_pulse(t: f64, noise: &[f64]) -> f64 {
    let ts = t / f64::from(SAMPLE_RATE);
    let onset = 1.0 - (-ts / 0.00008).exp();
    let env = onset * (-ts / 0.0035).exp();
    let tone = 0.8 * (TAU * 380.0 * ts).sin() + 0.3 * (TAU * 1900.0 * ts).sin();
    let i = (t as usize).min(noise.len() - 1);
    env * (tone + 0.5 * noise[i])
}

/// RBJ biquad filter (direct form I).
#[derive(Clone, Copy)]
struct Biquad {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
}

impl Biquad {
    fn bandpass(freq: f64, q: f64) -> Biquad {
        let w = TAU * freq / f64::from(SAMPLE_RATE);
        let alpha = w.sin() / (2.0 * q);
        let a0 = 1.0 + alpha;
        Biquad {
            b0: alpha / a0,
            b1: 0.0,
            b2: -alpha / a0,
            a1: -2.0 * w.cos() / a0,
            a2: (1.0 - alpha) / a0,
        }
    }

    fn highpass(freq: f64, q: f64) -> Biquad {
        let w = TAU * freq / f64::from(SAMPLE_RATE);
        let alpha = w.sin() / (2.0 * q);
        let cw = w.cos();
        let a0 = 1.0 + alpha;
        Biquad {
            b0: (1.0 + cw) / 2.0 / a0,
            b1: -(1.0 + cw) / a0,
            b2: (1.0 + cw) / 2.0 / a0,
            a1: -2.0 * cw / a0,
            a2: (1.0 - alpha) / a0,
        }
    }

    /// Filters `x` as one period of a periodic signal: runs over the loop
    /// twice and keeps the second pass, so the start-up transient has decayed
    /// and the output is periodic (to far below 16-bit resolution).
    fn filter_circular(&self, x: &[f64]) -> Vec<f64> {
        let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
        let mut out = vec![0.0; x.len()];
        for pass in 0..2 {
            for (i, &xi) in x.iter().enumerate() {
                let y = self.b0 * xi + self.b1 * x1 + self.b2 * x2 - self.a1 * y1 - self.a2 * y2;
                x2 = x1;
                x1 = xi;
                y2 = y1;
                y1 = y;
                if pass == 1 {
                    out[i] = y;
                }
            }
        }
        out
    }
}

/// Fixed seed for one file.
fn seed_for(rpm: u32, load: Load) -> u64 {
    let l = match load {
        Load::On => 1,
        Load::Off => 2,
    };
    0xCA5_E461_0000_0000 ^ (u64::from(rpm) << 8) ^ l
}

/// Synthesizes one layer (unnormalized, zero mean).
fn synthesize(rpm: u32, load: Load) -> Vec<f64> {
    let voice = Voice::for_load(load);
    let mut rng = Pcg64::seed_from_u64(seed_for(rpm, load));
    let sr = f64::from(SAMPLE_RATE);
    let cycles = (rpm / 250) as usize;
    assert_eq!(
        cycles as u64 * 5_760_000,
        FRAMES as u64 * u64::from(rpm),
        "file must hold whole engine cycles"
    );
    let firings = cycles * CYLINDERS;
    let interval = FRAMES as f64 / firings as f64; // samples per firing
    let body_tau = (voice.body_width * interval).max(0.0006 * sr);
    let slowest = voice.resonances.iter().map(|r| r.decay).fold(0.0, f64::max);
    let pulse_len = ((14.0 * slowest * sr).max(20.0 * body_tau)).ceil() as usize;
    assert!(pulse_len < FRAMES);

    let mut buf = vec![0.0; FRAMES];

    // Firing pulses.
    let mut pops = Vec::new();
    for k in 0..firings {
        let cyl = k % CYLINDERS;
        let (amp_j, time_j) = if k == 0 {
            // Cylinder 1 of the first cycle is the phase reference at frame 0.
            (1.0 + voice.amp_jitter * gauss(&mut rng), 0.0)
        } else {
            (
                1.0 + voice.amp_jitter * gauss(&mut rng),
                voice.timing_jitter * gauss(&mut rng),
            )
        };
        let start = (k as f64 + CYL_TIMING[cyl] + time_j) * interval;
        let gain = voice.pulse_gain * CYL_GAIN[cyl] * amp_j;
        let tune = CYL_TUNE[cyl];
        add_circular(&mut buf, start, pulse_len, |t| {
            gain * firing_pulse(t, &voice, body_tau, tune)
        });
        if voice.pop_rate > 0.0 && rng.random_bool(voice.pop_rate) {
            pops.push(start);
        }
    }

    // Overrun pops (burble): a random delay after their firing.
    if voice.pop_rate > 0.0 && pops.is_empty() {
        // Keep at least one pop per file so every off layer burbles.
        pops.push(rng.random_range(1..firings) as f64 * interval);
    }
    let pop_len = (0.03 * sr) as usize;
    for &fire in &pops {
        let delay = rng.random_range(0.25..0.6) * interval;
        let gain = voice.pop_gain * rng.random_range(0.6..1.0);
        let noise: Vec<f64> = (0..pop_len).map(|_| rng.random_range(-1.0..1.0)).collect();
        add_circular(&mut buf, fire + delay, pop_len, |t| {
            gain * pop_pulse(t, &noise)
        });
    }

    // Filtered noise, modulated in sync with the firings (exactly periodic).
    let white: Vec<f64> = (0..FRAMES).map(|_| rng.random_range(-1.0..1.0)).collect();
    let intake = Biquad::bandpass(1100.0, 0.9).filter_circular(&white);
    let white2: Vec<f64> = (0..FRAMES).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mech = Biquad::highpass(3500.0, 0.7).filter_circular(&white2);
    for (n, s) in buf.iter_mut().enumerate() {
        let phase = TAU * (n * firings) as f64 / FRAMES as f64;
        let m = 1.0 - voice.noise_mod * 0.5 * (1.0 - phase.cos());
        *s += m * (voice.intake_noise * intake[n] + voice.mech_noise * mech[n]);
    }

    // Remove DC (the mean is periodic-safe).
    let mean = buf.iter().sum::<f64>() / FRAMES as f64;
    for s in &mut buf {
        *s -= mean;
    }
    buf
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

fn peak(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

fn db(x: f64) -> f64 {
    20.0 * x.max(1e-12).log10()
}

/// Magnitude of DFT bin `k` of `x` (normalized so a full-scale sine is 1).
fn dft_mag(x: &[f64], k: usize) -> f64 {
    let n = x.len();
    let (mut re, mut im) = (0.0, 0.0);
    for (i, &v) in x.iter().enumerate() {
        let ph = TAU * ((k * i) % n) as f64 / n as f64;
        re += v * ph.cos();
        im -= v * ph.sin();
    }
    2.0 * (re * re + im * im).sqrt() / n as f64
}

/// Spectrum summary of one layer, over harmonics of the cycle frequency.
struct Spectrum {
    /// Strongest cycle-order harmonic up to 4 × the firing frequency (Hz).
    low_peak_hz: f64,
    /// Strongest cycle-order harmonic up to 8 kHz (Hz).
    peak_hz: f64,
    /// Level of the strongest non-firing (half/cycle-order) harmonic below
    /// 4 × firing frequency, relative to the firing fundamental (dB).
    half_order_db: f64,
    /// Level above 1 kHz relative to the full-band RMS (dB): brightness.
    bright_db: f64,
}

fn spectrum(x: &[f64], rpm: u32) -> Spectrum {
    let cycles = (rpm / 250) as usize;
    let bin_hz = f64::from(SAMPLE_RATE) / FRAMES as f64;
    let max_order = (8000.0 / (bin_hz * cycles as f64)) as usize;
    let mags: Vec<(usize, f64)> = (1..=max_order)
        .map(|m| (m, dft_mag(x, m * cycles)))
        .collect();
    let best = |it: &mut dyn Iterator<Item = &(usize, f64)>| {
        it.fold((0, 0.0), |b, &(m, v)| if v > b.1 { (m, v) } else { b })
    };
    let (low_m, _) = best(&mut mags.iter().take(4 * CYLINDERS));
    let (all_m, _) = best(&mut mags.iter());
    let fund = mags[CYLINDERS - 1].1;
    let (_, half) = best(
        &mut mags
            .iter()
            .take(4 * CYLINDERS)
            .filter(|(m, _)| m % CYLINDERS != 0),
    );
    let order_hz = |m: usize| (m * cycles) as f64 * bin_hz;
    Spectrum {
        low_peak_hz: order_hz(low_m),
        peak_hz: order_hz(all_m),
        half_order_db: db(half) - db(fund),
        bright_db: db(rms(&Biquad::highpass(1000.0, 0.7).filter_circular(x))) - db(rms(x)),
    }
}

/// Encodes samples as a mono 16-bit WAV file in memory.
fn encode_wav(samples: &[i16]) -> Vec<u8> {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: SAMPLE_RATE,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut cursor = Cursor::new(Vec::new());
    {
        let mut w = hound::WavWriter::new(&mut cursor, spec).expect("wav header");
        for &s in samples {
            w.write_sample(s).expect("wav sample");
        }
        w.finalize().expect("wav finalize");
    }
    cursor.into_inner()
}

/// Asserts that the loop point is no larger a jump than any inside the file.
fn assert_seamless(name: &str, s: &[i16]) {
    let max_inner = s
        .windows(2)
        .map(|w| (i32::from(w[1]) - i32::from(w[0])).abs())
        .max()
        .unwrap_or(0);
    let wrap = (i32::from(s[0]) - i32::from(s[s.len() - 1])).abs();
    assert!(
        wrap <= max_inner,
        "{name}: loop jump {wrap} exceeds largest inner jump {max_inner}"
    );
}

/// One finished file of the bank.
struct Layer {
    name: String,
    rpm: u32,
    load: Load,
    /// The quantized samples, as f64 in [-1, 1).
    samples: Vec<f64>,
    /// The encoded WAV file.
    bytes: Vec<u8>,
}

/// Builds the whole bank.
fn build_bank() -> Vec<Layer> {
    let mut layers = Vec::new();
    for load in [Load::On, Load::Off] {
        for &rpm in &RPMS {
            let mut x = synthesize(rpm, load);
            let tilt = RPM_RMS_TILT_DB * f64::from(rpm - RPMS[0]) / f64::from(RPMS[6] - RPMS[0]);
            let target_db = tilt + if load == Load::Off { OFF_RMS_DB } else { 0.0 };
            let g = 10f64.powf(target_db / 20.0) / rms(&x);
            for s in &mut x {
                *s *= g;
            }
            layers.push((rpm, load, x));
        }
    }
    // One common gain so the loudest peak sits at PEAK_DBFS.
    let max_peak = layers.iter().map(|(_, _, x)| peak(x)).fold(0.0, f64::max);
    let g = 10f64.powf(PEAK_DBFS / 20.0) / max_peak;
    layers
        .into_iter()
        .map(|(rpm, load, mut x)| {
            for s in &mut x {
                *s *= g;
            }
            let q: Vec<i16> = x
                .iter()
                .map(|&v| (v * 32767.0).round().clamp(-32768.0, 32767.0) as i16)
                .collect();
            let name = format!("{}_{}.wav", load.name(), rpm);
            assert_eq!(q.len(), FRAMES);
            assert_seamless(&name, &q);
            let x: Vec<f64> = q.iter().map(|&v| f64::from(v) / 32768.0).collect();
            let bytes = encode_wav(&q);
            Layer {
                name,
                rpm,
                load,
                samples: x,
                bytes,
            }
        })
        .collect()
}

fn main() {
    let mut out = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tools crate lives inside the repository")
        .join("samples/car_engine");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(args.next().expect("--out needs a directory")),
            "-h" | "--help" => {
                println!("usage: gen_car_engine [--out DIR]");
                return;
            }
            other => panic!("unknown argument {other:?} (usage: gen_car_engine [--out DIR])"),
        }
    }

    let bank = build_bank();
    // Determinism check: a second synthesis must give byte-identical files.
    let again = build_bank();
    for (a, b) in bank.iter().zip(&again) {
        assert!(
            a.bytes == b.bytes,
            "{}: synthesis is not deterministic",
            a.name
        );
    }

    std::fs::create_dir_all(&out).expect("create output directory");
    println!(
        "{:<14} {:>5} {:>4} {:>6} {:>6} {:>9} {:>8} {:>8} {:>9} {:>9} {:>7} {:>6}",
        "file",
        "rpm",
        "load",
        "cycles",
        "frames",
        "peak dBFS",
        "RMS dBFS",
        "fire Hz",
        "lowpk Hz",
        "peak Hz",
        "half dB",
        ">1k dB"
    );
    let mut total = 0u64;
    for Layer {
        name,
        rpm,
        load,
        samples: x,
        bytes,
    } in &bank
    {
        std::fs::write(out.join(name), bytes).expect("write wav");
        total += bytes.len() as u64;
        let sp = spectrum(x, *rpm);
        println!(
            "{:<14} {:>5} {:>4} {:>6} {:>6} {:>9.2} {:>8.2} {:>8.2} {:>9.2} {:>9.1} {:>7.1} {:>6.1}",
            name,
            rpm,
            load.name(),
            rpm / 250,
            x.len(),
            db(peak(x)),
            db(rms(x)),
            f64::from(*rpm) / 30.0,
            sp.low_peak_hz,
            sp.peak_hz,
            sp.half_order_db,
            sp.bright_db
        );
    }
    println!(
        "total bank size: {total} bytes in {} files -> {}",
        bank.len(),
        out.display()
    );
    assert!(total < MAX_BANK_BYTES, "bank exceeds 2 MB");
}
