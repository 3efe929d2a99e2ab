//! Baselines the search encoders are measured against (benchmarks and tests
//! only): the per-frame heuristic of the common open-source PS-ADPCM encoder, the
//! IMA trellis at any of its window widths or pruned to the paths in reach, and
//! the bounds: searches far wider (and slower) than any tier's, which show how
//! much any encoder of the format could still gain.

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
    ps_one_shot(data, x.len(), rate)
}

/// Mono IMA ADPCM (hardware rounding) by a beam keeping `k` predictors per step
/// index: `k = 1` is the exact trellis over indices (the default encoder's), and
/// larger `k` tends to the best any encoder of the format can do (slow; the
/// benchmark's bound).
pub fn ima_beam(x: &[i16], rate: u32, k: usize) -> Encoded {
    super::ima::encode_beam(x, rate, k)
}

/// Mono IMA ADPCM (hardware rounding) by the live-range trellis: paths within
/// `reach` squared steps of the best searched, the rest dropped (`f32::INFINITY`
/// is the exact trellis over indices).
/// The `up` indices above the best are searched whatever their error.
pub fn ima_live(x: &[i16], rate: u32, reach: f32, up: usize) -> Encoded {
    super::ima::encode_adaptive(x, rate, reach, up)
}

/// A path of [`ps_adpcm_beam`]: error so far, decoder history, the frame's header,
/// and how it was reached (parent in the last sample's list, nibble).
#[derive(Clone, Copy)]
struct PsPath {
    err: u64,
    s1: i32,
    s2: i32,
    header: u8,
    parent: u32,
    nibble: u8,
}

/// Mono PS-ADPCM (hardware rounding) by a beam over whole decoder paths, sample
/// by sample: at each frame's first sample every kept path branches into every
/// header (5 filters × 13 shifts); within the frame each header keeps its own
/// `beam` least-error paths, each sample every path trying the four levels
/// around its target (the two either side); at the frame's end the `beam` best
/// paths over all headers go on (one per history: equal ones have the same
/// future). It searches headers, nibbles and the history passed to the next
/// frame together, so as `beam` grows it tends to the best any encoder of the
/// format can do (slow; the benchmark's bound). A one-shot closed by the silent
/// end frame.
pub fn ps_adpcm_beam(x: &[i16], rate: u32, beam: usize) -> Encoded {
    let beam = beam.max(1);
    let n_frames = x.len().div_ceil(FRAME_SAMPLES);
    let n = n_frames * FRAME_SAMPLES;
    let mut paths = vec![PsPath {
        err: 0,
        s1: 0,
        s2: 0,
        header: 0,
        parent: 0,
        nibble: 0,
    }];
    let mut cand: Vec<PsPath> = Vec::new();
    // Per sample, the survivors' (parent, nibble, header).
    let mut back: Vec<Vec<(u32, u8, u8)>> = Vec::with_capacity(n);
    for k in 0..n {
        let t = x.get(k).map_or(0, |&s| i32::from(s));
        cand.clear();
        let first = k % FRAME_SAMPLES == 0;
        for (pi, p) in paths.iter().enumerate() {
            let headers = if first {
                0..(FILTERS.len() * 16) as u8
            } else {
                p.header..p.header + 1
            };
            for h in headers {
                let (filter, shift) = (usize::from(h >> 4), i32::from(h & 15));
                if filter >= FILTERS.len() || shift > 12 {
                    continue;
                }
                let pred = ps_adpcm::predict(p.s1, p.s2, FILTERS[filter], Rounding::Hardware);
                let q = 12 - shift;
                // The level just below the target, within the nibble's range.
                let lo = ((t - pred) >> q).clamp(-8, 7);
                let (a, b) = ((lo - 1).max(-8), (lo + 2).min(7));
                for level in a..=b {
                    let (out, hist) =
                        ps_adpcm::reconstruct(level, shift, pred, Rounding::Hardware);
                    let e = i64::from(t - i32::from(out));
                    cand.push(PsPath {
                        err: p.err + (e * e) as u64,
                        s1: hist,
                        s2: p.s1,
                        header: h,
                        parent: pi as u32,
                        nibble: (level & 15) as u8,
                    });
                }
            }
        }
        // Equal states: the least error (then the first) survives.
        cand.sort_unstable_by_key(|c| (c.header, c.s1, c.s2, c.err, c.parent, c.nibble));
        cand.dedup_by_key(|c| (c.header, c.s1, c.s2));
        if k % FRAME_SAMPLES == FRAME_SAMPLES - 1 {
            // The frame's end: the header no longer matters, only the history.
            cand.sort_unstable_by_key(|c| (c.s1, c.s2, c.err, c.header, c.parent, c.nibble));
            cand.dedup_by_key(|c| (c.s1, c.s2));
            cand.sort_unstable_by_key(|c| (c.err, c.header, c.parent, c.nibble));
            cand.truncate(beam);
        } else {
            // The `beam` best of each header.
            cand.sort_unstable_by_key(|c| (c.header, c.err, c.parent, c.nibble));
            let mut kept = 0;
            let mut run = (u8::MAX, 0usize);
            for i in 0..cand.len() {
                let c = cand[i];
                run = if c.header == run.0 { (run.0, run.1 + 1) } else { (c.header, 1) };
                if run.1 <= beam {
                    cand[kept] = c;
                    kept += 1;
                }
            }
            cand.truncate(kept);
        }
        back.push(cand.iter().map(|c| (c.parent, c.nibble, c.header)).collect());
        std::mem::swap(&mut paths, &mut cand);
    }
    let mut data = vec![0u8; (n_frames + 1) * FRAME_BYTES];
    let mut slot = 0usize;
    for k in (0..n).rev() {
        let (parent, nib, h) = back[k][slot];
        let (f, j) = (k / FRAME_SAMPLES, k % FRAME_SAMPLES);
        let fr = &mut data[f * FRAME_BYTES..(f + 1) * FRAME_BYTES];
        fr[0] = h;
        fr[2 + j / 2] |= nib << (4 * (j % 2));
        slot = parent as usize;
    }
    ps_one_shot(data, x.len(), rate)
}

/// A mono PS-ADPCM one-shot from its frames (`data` holds them and one more,
/// the silent end frame, which gets the SPU's end flag).
fn ps_one_shot(mut data: Vec<u8>, frames: usize, rate: u32) -> Encoded {
    let end = data.len() - FRAME_BYTES;
    data[end + 1] = ps_adpcm::FLAG_LOOP_END;
    Encoded {
        codec: Codec::PsAdpcm,
        channels: 1,
        rate,
        frames,
        loop_points: None,
        data,
        extra: CodecExtra::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The path beam searches headers, nibbles and histories together: on a
    /// noisy tone it decodes to less error than the per-frame heuristic.
    #[test]
    fn the_path_beam_beats_the_heuristic() {
        let mut seed = 7u32;
        let x: Vec<i16> = (0..28 * 16)
            .map(|i| {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                let noise = ((seed >> 16) as i32 - 32768) / 40;
                (((i as f64 * 0.07).sin() * 6000.0) as i32 + noise) as i16
            })
            .collect();
        let err = |e: &Encoded| {
            let y = super::super::decode_all_i16(e).remove(0);
            x.iter().zip(&y).map(|(&a, &b)| (i64::from(a) - i64::from(b)).pow(2)).sum::<i64>()
        };
        let (h, b) = (err(&ps_adpcm_heuristic(&x, 48_000)), err(&ps_adpcm_beam(&x, 48_000, 16)));
        eprintln!("heuristic {h}, beam 16 {b}");
        assert!(b < h, "beam {b} vs heuristic {h}");
    }
}
