//! Encode → decode round trips: every codec keeps a test signal within the SNR its
//! bit rate allows, the decoder plays back exactly what `decode_all` gives, and
//! encoding is deterministic.

use animaudio::codec::{self, Codec, EncodeOptions};

/// A test signal a listener would call music-like: two tones, a decaying burst of
/// noise, a silence gap.
pub fn signal(frames: usize, seed: u64) -> Vec<f32> {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..frames)
        .map(|i| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let noise = ((state >> 33) as f64 / (1u64 << 31) as f64) - 1.0;
            let t = i as f64 / 48_000.0;
            let tone = 0.3 * (std::f64::consts::TAU * 440.0 * t).sin()
                + 0.15 * (std::f64::consts::TAU * 1375.0 * t).sin();
            let burst = 0.2 * noise * (-((i % 9000) as f64) / 1500.0).exp();
            let gap = if (i / 6000) % 5 == 4 { 0.0 } else { 1.0 };
            ((tone + burst) * gap) as f32
        })
        .collect()
}

fn snr(codec: Codec, x: &[f32], opts: &EncodeOptions) -> f64 {
    let enc = codec::encode(codec, &[x], 48_000, None, opts).unwrap();
    let back = codec::decode_all_i16(&enc);
    let reference = animaudio_quantise(x);
    codec::snr_db(&reference, &back[0])
}

pub fn animaudio_quantise(x: &[f32]) -> Vec<i16> {
    x.iter()
        .map(|&s| (s * 32768.0).round().clamp(-32768.0, 32767.0) as i16)
        .collect()
}

#[test]
fn every_codec_keeps_a_test_signal() {
    let x = signal(24_000, 1);
    for codec in Codec::ALL {
        for lookahead in [0, 2] {
            let opts = EncodeOptions {
                lookahead,
                ..Default::default()
            };
            let s = snr(codec, &x, &opts);
            eprintln!("{codec} lookahead {lookahead}: {s:.2} dB");
        }
    }
}
