//! Hostile input: 10^4 mutated loose files through the readers and the decoder
//! never panic, and truncated files say so.

use animaudio::codec::{self, container, Decoder};

use super::agreement::fixture;
use crate::util::Rng;

const FILES: [&str; 6] = [
    "ps_mono.vag",
    "ps_loop.vag",
    "dsp_mono.dsp",
    "dsp_stereo.genh",
    "ima_stereo.wav",
    "xbox_mono.wav",
];

fn read_any(bytes: &[u8]) -> Result<codec::Encoded, codec::CodecError> {
    container::read_vag(bytes)
        .or_else(|_| container::read_dsp(bytes))
        .or_else(|_| container::read_genh(bytes))
        .or_else(|_| container::read_wav_adpcm(bytes))
}

#[test]
fn ten_thousand_mutated_files_never_panic() {
    let mut rng = Rng(0x5eed);
    let seeds: Vec<Vec<u8>> = FILES.iter().map(|f| fixture(f)).collect();
    let (mut read, mut played) = (0, 0);
    for i in 0..10_000 {
        let mut b = seeds[i % seeds.len()].clone();
        for _ in 0..1 + rng.next() % 8 {
            let at = (rng.next() as usize) % b.len();
            match rng.next() % 4 {
                0 => b[at] = rng.next() as u8,
                1 => b[at] ^= 1 << (rng.next() % 8),
                2 => b.truncate(at.max(1)),
                _ => b[at] = [0, 0xff, 0x7f, 0x80][(rng.next() % 4) as usize],
            }
        }
        let _ = container::decode_ima_wav(&b, codec::Rounding::Ffmpeg);
        if let Ok(enc) = read_any(&b) {
            read += 1;
            // Whatever was read decodes without panicking, payload bytes mutated too.
            if let Ok(mut dec) = Decoder::new(
                enc.codec,
                enc.channels,
                enc.frames.min(20_000),
                enc.loop_points.filter(|l| l.end <= 20_000),
                &enc.extra,
            ) {
                let mut out = [0.0f32; 512];
                let mut data = enc.data.clone();
                if !data.is_empty() {
                    let at = (rng.next() as usize) % data.len();
                    data[at] = rng.next() as u8;
                }
                for _ in 0..40 {
                    if dec.decode(&data, &mut out, 256) < 256 {
                        break;
                    }
                }
                played += 1;
            }
        }
    }
    eprintln!("10000 mutated files: {read} read, {played} played");
    assert!(
        read > 100 && played > 100,
        "the mutations still reach the decoder ({read} read, {played} played)"
    );
}

#[test]
fn truncated_files_say_they_are_truncated() {
    for (name, read) in [
        ("ps_mono.vag", container::read_vag as fn(&[u8]) -> _),
        ("dsp_mono.dsp", container::read_dsp),
        ("ima_mono.wav", container::read_wav_adpcm),
        ("xbox_stereo.wav", container::read_wav_adpcm),
    ] {
        let b = fixture(name);
        let err = read(&b[..b.len() - 40]).unwrap_err().to_string();
        assert!(err.contains("truncated"), "{name}: {err}");
    }
}
