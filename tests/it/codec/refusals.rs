//! `codec::encode` refuses what no codec can hold with an error naming the problem,
//! for every codec, before it touches a sample: a caller exporting a clip that has no
//! channel (or three) is told so, instead of a panic or a file its decoder misreads.

use animaudio::codec::{self, Codec, EncodeOptions, LoopPoints};

fn refusal(codec: Codec, channels: &[&[f32]], rate: u32, lp: Option<LoopPoints>) -> String {
    match codec::encode(codec, channels, rate, lp, &EncodeOptions::default()) {
        Ok(e) => panic!(
            "{codec}: {} channel(s) at {rate} Hz encoded ({} bytes)",
            channels.len(),
            e.data.len()
        ),
        Err(e) => e.to_string(),
    }
}

#[test]
fn encode_names_what_it_cannot_hold() {
    let a = vec![0.25f32; 256];
    let b = vec![-0.25f32; 256];
    let short = vec![0.0f32; 255];
    for codec in Codec::ALL {
        // No channel at all, and one more than any platform has (the stereo limit).
        assert_eq!(
            refusal(codec, &[], 48_000, None),
            "0 channels: codecs take 1 or 2"
        );
        assert_eq!(
            refusal(codec, &[&a, &b, &a], 48_000, None),
            "3 channels: codecs take 1 or 2"
        );
        assert_eq!(
            refusal(codec, &[&a, &short], 48_000, None),
            "bad input: channels have different lengths"
        );
        assert_eq!(refusal(codec, &[&[]], 48_000, None), "bad input: no frames");
        for rate in [0, 384_001] {
            assert_eq!(
                refusal(codec, &[&a], rate, None),
                format!("sample rate {rate} Hz is not supported (1..=384000)")
            );
        }
        for (start, end) in [(10, 10), (20, 10), (0, 257)] {
            assert_eq!(
                refusal(codec, &[&a], 48_000, Some(LoopPoints { start, end })),
                format!("bad loop: loop {start}..{end} must satisfy start < end <= 256 frames")
            );
        }
        // The edges that are allowed: stereo, the top rate, a loop over the whole clip.
        codec::encode(
            codec,
            &[&a, &b],
            384_000,
            Some(LoopPoints { start: 0, end: 256 }),
            &EncodeOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{codec}: {e}"));
    }
}
