//! The export codecs' measurements for the accuracy report: noise against encode
//! cost per encoder setting, and decode cost, on a fixed set of demo clips.
//!
//! The clips are the first [`CLIP_FRAMES`] frames of the first WAV (by name) of
//! every demo bank under `samples/` (not `samples/synth/`, which holds patches),
//! channel 0 — a fixed, named set, so two runs measure the same audio.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use animaudio::clip::load_wav;
use animaudio::codec::{self, Codec, Decoder, EncodeOptions};

use super::thread_cpu;

/// Frames taken from each clip (0.5 s at 48 kHz).
pub const CLIP_FRAMES: usize = 24_000;
/// Frames taken from each clip in `--quick` mode.
pub const QUICK_FRAMES: usize = 4_800;
/// The encoder settings measured: lookahead 0 is the greedy search, 1
/// `EncodeOptions::default()` (what `animaudio export` encodes with), 2
/// `EncodeOptions::thorough()`, 8 a wide search for the curve's far end.
pub const LOOKAHEADS: [usize; 4] = [0, 1, 2, 8];
/// Frames per `Decoder::decode` call when timing decode.
pub const DECODE_BLOCK: usize = 256;

/// One demo clip: its bank, and the samples as f32 (exactly the WAV's 16-bit values
/// / 32768, so `encode`'s quantisation is lossless on them).
pub struct Clip {
    pub bank: String,
    pub f: Vec<f32>,
    /// The same samples as i16: the reference the SNR is measured against.
    pub x: Vec<i16>,
}

/// The clip set described in the module docs.
pub fn clips(root: &Path, quick: bool) -> Result<Vec<Clip>, String> {
    let frames = if quick { QUICK_FRAMES } else { CLIP_FRAMES };
    let samples = root.join("samples");
    let mut banks: Vec<PathBuf> = std::fs::read_dir(&samples)
        .map_err(|e| format!("{}: {e}", samples.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir() && p.file_name().is_some_and(|n| n != "synth"))
        .collect();
    banks.sort();
    let mut out = Vec::new();
    for bank in banks {
        let mut wavs: Vec<PathBuf> = std::fs::read_dir(&bank)
            .map_err(|e| format!("{}: {e}", bank.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "wav"))
            .collect();
        wavs.sort();
        let Some(first) = wavs.first() else { continue };
        let clip = load_wav(first).map_err(|e| format!("{}: {e}", first.display()))?;
        let ch = &clip.channels[0];
        let f = ch[..ch.len().min(frames)].to_vec();
        let x = f
            .iter()
            .map(|&s| (s * 32768.0).round().clamp(-32768.0, 32767.0) as i16)
            .collect();
        out.push(Clip {
            bank: bank.file_name().unwrap().to_string_lossy().into_owned(),
            f,
            x,
        });
    }
    Ok(out)
}

/// One encoder setting of one codec over the clip set.
pub struct Point {
    pub codec: Codec,
    pub lookahead: usize,
    /// Noise-to-signal, dB: total error energy over total signal energy of the
    /// decoded clips against their i16 source (−SNR, pooled); −∞ when lossless.
    pub error_db: f64,
    /// Encode thread-CPU ns per sample, median of the runs.
    pub encode_ns: f64,
}

fn encode(codec: Codec, c: &Clip, lookahead: usize) -> Result<codec::Encoded, String> {
    let opts = EncodeOptions {
        lookahead,
        ..EncodeOptions::default()
    };
    codec::encode(codec, &[&c.f], 48_000, None, &opts)
        .map_err(|e| format!("{} {codec} lookahead {lookahead}: {e}", c.bank))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Every codec at every setting in [`LOOKAHEADS`] (PCM16 once: it has no search).
/// `runs` timed encodes per point; the median is kept.
pub fn points(clips: &[Clip], runs: usize) -> Result<Vec<Point>, String> {
    let samples: usize = clips.iter().map(|c| c.f.len()).sum();
    let mut out = Vec::new();
    for codec in Codec::ALL {
        let settings: &[usize] = if codec == Codec::Pcm16 {
            &[0]
        } else {
            &LOOKAHEADS
        };
        for &l in settings {
            let (mut sig, mut err) = (0.0f64, 0.0f64);
            for c in clips {
                let y = codec::decode_all_i16(&encode(codec, c, l)?);
                for (&a, &b) in c.x.iter().zip(&y[0]) {
                    let d = f64::from(a) - f64::from(b);
                    sig += f64::from(a) * f64::from(a);
                    err += d * d;
                }
            }
            let mut times = Vec::new();
            for _ in 0..runs {
                let t = thread_cpu();
                for c in clips {
                    black_box(encode(codec, c, l)?);
                }
                times.push((thread_cpu() - t) * 1e9 / samples as f64);
            }
            out.push(Point {
                codec,
                lookahead: l,
                error_db: if err == 0.0 {
                    f64::NEG_INFINITY
                } else {
                    10.0 * (err / sig).log10()
                },
                encode_ns: median(times),
            });
        }
    }
    Ok(out)
}

/// Decode thread-CPU ns per sample of each codec (through `Decoder`,
/// [`DECODE_BLOCK`]-frame calls, the greedy encodes), median of `runs`.
pub fn decode_ns(clips: &[Clip], runs: usize) -> Result<Vec<(Codec, f64)>, String> {
    let samples: usize = clips.iter().map(|c| c.f.len()).sum();
    let mut out = Vec::new();
    let mut buf = vec![0.0f32; DECODE_BLOCK];
    for codec in Codec::ALL {
        let encs = clips
            .iter()
            .map(|c| encode(codec, c, 0))
            .collect::<Result<Vec<_>, _>>()?;
        let mut times = Vec::new();
        for _ in 0..runs {
            let t = thread_cpu();
            for e in &encs {
                let mut d = Decoder::new(e.codec, e.channels, e.frames, e.loop_points, &e.extra)
                    .map_err(|err| format!("{codec} decoder: {err}"))?;
                while d.decode(&e.data, &mut buf, DECODE_BLOCK) == DECODE_BLOCK {}
                black_box(&buf);
            }
            times.push((thread_cpu() - t) * 1e9 / samples as f64);
        }
        out.push((codec, median(times)));
    }
    Ok(out)
}
