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

/// 4-bit ADPCM spends about 6 dB per bit on the residual, plus what prediction
/// gains on two tones: anything under 30 dB on this signal is a broken codec, and
/// PCM16 is exact.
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
            if codec == Codec::Pcm16 {
                assert!(s.is_infinite(), "PCM16 is exact");
            } else {
                assert!(s > 30.0, "{codec} lookahead {lookahead}: {s:.2} dB");
            }
        }
    }
}

/// Same input, same bytes; and the streaming decoder in odd-sized calls plays
/// exactly what `decode_all` gives, stereo too.
#[test]
fn encoding_is_deterministic_and_streaming_matches_decode_all() {
    let (l, r) = (signal(5000, 3), signal(5000, 4));
    for codec in Codec::ALL {
        let a = codec::encode(codec, &[&l, &r], 48_000, None, &EncodeOptions::default()).unwrap();
        let b = codec::encode(codec, &[&l, &r], 48_000, None, &EncodeOptions::default()).unwrap();
        assert_eq!(a, b, "{codec}: deterministic");
        let all = codec::decode_all(&a);
        let mut dec = codec::Decoder::new(a.codec, a.channels, a.frames, None, &a.extra).unwrap();
        let mut got = Vec::new();
        let mut buf = vec![0.0f32; 2 * 97];
        for step in [1usize, 7, 64, 97].iter().cycle() {
            let n = dec.decode(&a.data, &mut buf, *step);
            got.extend_from_slice(&buf[..2 * n]);
            if n < *step {
                break;
            }
        }
        assert_eq!(
            got.len(),
            2 * a.frames,
            "{codec}: a one-shot plays its frames, then stops"
        );
        for (f, pair) in got.chunks(2).enumerate() {
            assert_eq!(
                [pair[0], pair[1]],
                [all[0][f], all[1][f]],
                "{codec}: frame {f}"
            );
        }
    }
}
