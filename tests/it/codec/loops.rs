//! Loops: PS-ADPCM moves a loop onto its 28-sample grid and stays seamless; every
//! codec's `Decoder` wraps at the loop end with no click.

use animaudio::clip::LoopPoints;
use animaudio::codec::{self, Codec, Decoder, EncodeOptions};

/// A seamless loop off the grid: 13 periods of a tone over 1300 frames, the loop
/// from 310 to 1610 (so both ends are off PS-ADPCM's 28-frame grid).
fn looped() -> (Vec<f32>, LoopPoints) {
    let x = (0..2000)
        .map(|i| (0.5 * (std::f64::consts::TAU * 13.0 * i as f64 / 1300.0).sin()) as f32)
        .collect();
    (
        x,
        LoopPoints {
            start: 310,
            end: 1610,
        },
    )
}

#[test]
fn the_loop_seam_has_no_click_in_any_codec() {
    let (x, lp) = looped();
    for codec in Codec::ALL {
        let enc = codec::encode(codec, &[&x], 48_000, Some(lp), &EncodeOptions::default()).unwrap();
        let lp2 = enc.loop_points.unwrap();
        if codec == Codec::PsAdpcm {
            assert_eq!((lp2.start % 28, lp2.end % 28), (0, 0), "on the frame grid");
            assert!(
                lp2.len().abs_diff(lp.len()) <= 14,
                "moved by at most half a frame"
            );
        }
        // Play three passes through the loop.
        let mut dec = Decoder::new(
            enc.codec,
            enc.channels,
            enc.frames,
            enc.loop_points,
            &enc.extra,
        )
        .unwrap();
        let n = lp2.end + 2 * lp2.len();
        let mut out = vec![0.0f32; n];
        assert_eq!(dec.decode(&enc.data, &mut out, n), n, "a loop never ends");
        let steps: Vec<f32> = out.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        let seam = steps[lp2.end - 1]; // last frame of the loop → its first frame
        let own = steps[lp2.start..lp2.end - 1]
            .iter()
            .fold(0.0f32, |a, &b| a.max(b));
        assert!(
            seam <= own,
            "{codec}: the seam jumps {seam}, the loop's own steps at most {own}"
        );
        // The second pass repeats the first (DSP, IMA, Xbox restore the loop-start
        // state; PS-ADPCM runs on from the loop end's history, as the SPU does).
        let pass = |k: usize| &out[lp2.start + k * lp2.len()..lp2.end + k * lp2.len()];
        let diff = pass(0)
            .iter()
            .zip(pass(1))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        let bound = if codec == Codec::PsAdpcm { own } else { 0.0 };
        assert!(diff <= bound, "{codec}: passes differ by {diff}");
    }
}
