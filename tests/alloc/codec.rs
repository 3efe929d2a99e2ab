//! The codec `Decoder` is real-time safe: decoding, looping and seeking never
//! allocate, for every codec.

use crate::alloc_guard::allocations;

use animaudio::clip::LoopPoints;
use animaudio::codec::{self, Codec, Decoder, EncodeOptions};

#[test]
fn decoding_never_allocates() {
    let x: Vec<f32> = (0..6000).map(|i| (i as f32 * 0.031).sin() * 0.5).collect();
    for codec in Codec::ALL {
        for lp in [
            None,
            Some(LoopPoints {
                start: 1000,
                end: 5000,
            }),
        ] {
            let enc =
                codec::encode(codec, &[&x, &x], 48_000, lp, &EncodeOptions::default()).unwrap();
            let mut dec = Decoder::new(
                enc.codec,
                enc.channels,
                enc.frames,
                enc.loop_points,
                &enc.extra,
            )
            .unwrap();
            let mut out = vec![0.0f32; 2 * 300];
            let n = allocations(|| {
                for i in 0..200 {
                    let frames = [1, 7, 64, 300][i % 4];
                    dec.decode(&enc.data, &mut out, frames);
                    if i == 150 {
                        dec.seek_start();
                    }
                }
                // A short (hostile) payload ends early, without allocating either.
                dec.decode(&enc.data[..enc.data.len() / 3], &mut out, 300);
            });
            assert_eq!(
                n, 0,
                "{codec} (loop {lp:?}): the decoder allocated {n} times"
            );
        }
    }
}
