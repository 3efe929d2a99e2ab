//! PS-ADPCM frame flags, which the PlayStation SPU acts on as it plays (psx-spx,
//! "SPU ADPCM"): bit 0 loop end (jump to the repeat address), bit 1 repeat (clear
//! with bit 0: the voice mutes), bit 2 loop start. A one-shot whose last frame lacks
//! its end flag plays on past the clip into whatever memory follows.

use animaudio::codec::{self, Codec, EncodeOptions, LoopPoints};

fn flags(codec_data: &[u8], channels: usize) -> Vec<Vec<u8>> {
    (0..channels)
        .map(|c| {
            codec_data
                .chunks_exact(16)
                .skip(c)
                .step_by(channels)
                .map(|f| f[1])
                .collect()
        })
        .collect()
}

#[test]
fn a_one_shot_ends_muted_and_a_loop_is_marked_for_the_spu() {
    let x: Vec<f32> = (0..1000).map(|i| 0.3 * (i as f32 * 0.05).sin()).collect();
    for channels in [1usize, 2] {
        let input: Vec<&[f32]> = vec![&x; channels];
        let one_shot = codec::encode(
            Codec::PsAdpcm,
            &input,
            48_000,
            None,
            &EncodeOptions::default(),
        )
        .unwrap();
        for (c, f) in flags(&one_shot.data, channels).iter().enumerate() {
            let (last, body) = f.split_last().unwrap();
            assert_eq!(*last, 0x01, "channel {c}: the last frame ends and mutes");
            assert!(body.iter().all(|&b| b == 0), "channel {c}: {f:?}");
        }
        // A loop already on the frame grid: frames 2..=5 (samples 56..168).
        let looped = codec::encode(
            Codec::PsAdpcm,
            &input,
            48_000,
            Some(LoopPoints {
                start: 56,
                end: 168,
            }),
            &EncodeOptions::default(),
        )
        .unwrap();
        for (c, f) in flags(&looped.data, channels).iter().enumerate() {
            assert_eq!(f, &[0, 0, 0x06, 0x02, 0x02, 0x03], "channel {c}");
        }
    }
}
