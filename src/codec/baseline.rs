//! Baselines the search encoders are measured against (benchmarks and tests
//! only): the per-frame heuristic of the common open-source PS-ADPCM encoder, and
//! the IMA trellis at any of its window widths.

use super::ps_adpcm::{self, FILTERS, FRAME_BYTES, FRAME_SAMPLES};
use super::{Codec, CodecExtra, Encoded, Rounding};

/// The IMA trellis's window widths (step indices kept per sample; 96 is all).
pub const IMA_WINDOWS: [usize; 5] = super::ima::WINDOWS;

/// Mono IMA ADPCM (hardware rounding) by the trellis kept to `window` step
/// indices (one of [`IMA_WINDOWS`]), reaching `below` indices under the best one.
pub fn ima_windowed(x: &[i16], rate: u32, window: usize, below: usize) -> Encoded {
    super::ima::encode_window(x, rate, window, below)
}

type Best = (u64, usize, i32, [u8; FRAME_SAMPLES], (i32, i32));

/// Mono PS-ADPCM the way the common open-source PS1/PS2 encoder chooses a frame:
/// for each filter, the smallest shift whose 4-bit range holds the frame's
/// open-loop prediction residual (predicted from the source samples), then that
/// shift and its neighbours ±1 coded closed-loop; the least error of those 15
/// wins. A one-shot with the hardware's rounding, closed by the silent end frame.
pub fn ps_adpcm_heuristic(x: &[i16], rate: u32) -> Encoded {
    let n_frames = x.len().div_ceil(FRAME_SAMPLES);
    let mut data = vec![0u8; (n_frames + 1) * FRAME_BYTES];
    let mut hist = (0i32, 0i32);
    for f in 0..n_frames {
        let mut t = [0i32; FRAME_SAMPLES];
        for (j, v) in t.iter_mut().enumerate() {
            *v = x.get(f * FRAME_SAMPLES + j).map_or(0, |&s| i32::from(s));
        }
        // The source's own previous samples, for the open-loop residual.
        let src = |i: isize| -> i32 {
            let k = (f * FRAME_SAMPLES) as isize + i;
            if k < 0 { 0 } else { x.get(k as usize).map_or(0, |&s| i32::from(s)) }
        };
        // (error, filter, shift, nibbles, history after) of the best so far.
        let mut best: Option<Best> = None;
        for (filter, k) in FILTERS.iter().enumerate() {
            let peak = (0..FRAME_SAMPLES as isize)
                .map(|j| (src(j) - (src(j - 1) * k[0] + src(j - 2) * k[1] + 32) / 64).abs())
                .max()
                .unwrap_or(0);
            // Nibbles reach ±7·2^(12 − shift): the finest step (largest shift) whose
            // range still holds the residual.
            let mut shift = 12;
            while shift > 0 && (7 << (12 - shift)) < peak {
                shift -= 1;
            }
            for s in [shift - 1, shift, shift + 1] {
                if !(0..=12).contains(&s) {
                    continue;
                }
                let mut nib = [0u8; FRAME_SAMPLES];
                if let Some((e, after)) =
                    ps_adpcm::try_frame(&t, hist, filter, s, Rounding::Hardware, u64::MAX, Some(&mut nib))
                {
                    if best.is_none_or(|b| e < b.0) {
                        best = Some((e, filter, s, nib, after));
                    }
                }
            }
        }
        let (_, filter, shift, nib, after) = best.expect("filter 0 always fits");
        hist = after;
        let fr = &mut data[f * FRAME_BYTES..(f + 1) * FRAME_BYTES];
        fr[0] = (filter as u8) << 4 | shift as u8;
        for j in 0..FRAME_SAMPLES / 2 {
            fr[2 + j] = nib[2 * j] | nib[2 * j + 1] << 4;
        }
    }
    data[n_frames * FRAME_BYTES + 1] = ps_adpcm::FLAG_LOOP_END;
    Encoded {
        codec: Codec::PsAdpcm,
        channels: 1,
        rate,
        frames: x.len(),
        loop_points: None,
        data,
        extra: CodecExtra::default(),
    }
}
