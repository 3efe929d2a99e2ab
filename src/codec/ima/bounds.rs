//! What any IMA encoder of this family could still reach, for `bench_codecs
//! --bounds` and `--live`: a beam keeping several predictors per step index, and a
//! trellis over only the step indices still in reach. Slow or lossy by design;
//! no tier exports with them (the measured tables are in the stop notes and the
//! benchmark's output).

use super::trellis::{avx2, dense_search_at, trace_back, Trellis, BACK, N};
use super::{expand, lay_out, Layout, IMA, STEPS};
use crate::codec::{Codec, Encoded, Rounding};

/// Mono IMA with the trellis at a given window and reach below the best index
/// (the benchmark's quality-against-speed table).
pub(crate) fn encode_window(x: &[i16], rate: u32, window: usize, below: usize) -> Encoded {
    let avx2 = avx2();
    lay_out(IMA, Codec::Ima, &[x], rate, None, |x| {
        dense_search_at(IMA, x, Rounding::Hardware, avx2, window, below)
    })
}

/// Mono IMA (hardware rounding) by a beam keeping `k` predictors per step index
/// (the benchmark's bound on what any encoder of this format reaches; slow).
pub(crate) fn encode_beam(x: &[i16], rate: u32, k: usize) -> Encoded {
    lay_out(IMA, Codec::Ima, &[x], rate, None, |x| {
        beam_search(IMA, x, Rounding::Hardware, k)
    })
}

/// A state of [`beam_search`]: error so far, predictor, and how it was reached
/// (parent slot, nibble).
#[derive(Clone, Copy)]
struct BeamState {
    err: u64,
    pred: i32,
    parent: u32,
    nibble: u8,
}

/// The search over decoder states (predictor, step index) with up to `k`
/// predictors per index: each state extends by all sixteen nibbles, paths
/// reaching the same predictor and index merge (their futures are the same), and
/// each index keeps its `k` least-error predictors. `k = 1` is the trellis over
/// indices; as `k` grows it tends to the exact search over every state, so the
/// curve over `k` shows how much any encoder could still gain. Blocks are
/// independent (a header sets the predictor and any index), each decided at its
/// end.
fn beam_search(layout: Layout, x: &[i16], rounding: Rounding, k: usize) -> (Vec<u8>, Vec<u8>) {
    let k = k.max(1);
    let spb = layout.samples_per_block;
    let slots = 89 * k;
    let none = BeamState {
        err: u64::MAX,
        pred: 0,
        parent: 0,
        nibble: 0,
    };
    let mut nibbles = vec![0u8; x.len()];
    let mut headers = vec![0u8; x.len().div_ceil(spb)];
    let (mut cur, mut nxt) = (vec![none; slots], vec![none; slots]);
    let (mut cur_n, mut nxt_n) = (vec![0usize; 89], vec![0usize; 89]);
    let mut back = vec![(0u32, 0u8); spb * slots];
    for (b, block) in x.chunks(spb).enumerate() {
        cur_n.fill(1);
        for i in 0..89 {
            cur[i * k] = BeamState {
                err: 0,
                pred: i32::from(block[0]),
                parent: (i * k) as u32,
                nibble: 0,
            };
        }
        for (s, &t) in block.iter().enumerate().skip(1) {
            let t = i32::from(t);
            nxt_n.fill(0);
            for i in 0..89 {
                for j in 0..cur_n[i] {
                    let c = cur[i * k + j];
                    for nib in 0..16u8 {
                        let (p, ni) = expand(c.pred, i as i32, nib, rounding);
                        let e = i64::from(t - p);
                        let err = c.err + (e * e) as u64;
                        let ni = ni as usize;
                        let bucket = &mut nxt[ni * k..ni * k + k];
                        let mut cnt = nxt_n[ni];
                        if cnt == k && err >= bucket[k - 1].err {
                            continue;
                        }
                        if let Some(at) = bucket[..cnt].iter().position(|q| q.pred == p) {
                            if bucket[at].err <= err {
                                continue;
                            }
                            bucket.copy_within(at + 1..cnt, at);
                            cnt -= 1;
                        }
                        let at = bucket[..cnt].partition_point(|q| q.err <= err);
                        let end = cnt.min(k - 1);
                        bucket.copy_within(at..end, at + 1);
                        bucket[at] = BeamState {
                            err,
                            pred: p,
                            parent: (i * k + j) as u32,
                            nibble: nib,
                        };
                        nxt_n[ni] = (cnt + 1).min(k);
                    }
                }
            }
            let row = &mut back[s * slots..(s + 1) * slots];
            for i in 0..89 {
                for j in 0..nxt_n[i] {
                    let q = nxt[i * k + j];
                    row[i * k + j] = (q.parent, q.nibble);
                }
            }
            std::mem::swap(&mut cur, &mut nxt);
            std::mem::swap(&mut cur_n, &mut nxt_n);
        }
        let (mut slot, mut best) = (0, u64::MAX);
        for i in 0..89 {
            if cur_n[i] > 0 && cur[i * k].err < best {
                (slot, best) = (i * k, cur[i * k].err);
            }
        }
        for s in (1..block.len()).rev() {
            let (parent, nib) = back[s * slots + slot];
            nibbles[b * spb + s] = nib;
            slot = parent as usize;
        }
        headers[b] = (slot / k) as u8;
    }
    (nibbles, headers)
}

/// The trellis over the step indices still in reach: each sample, the indices
/// whose path is within `reach` squared steps (of the best index) of the best
/// path are live, and the step runs over the narrowest window (16, 24, 32, 48
/// or every index) holding every live index and where its moves land (one
/// below, eight above). Paths further behind are dropped. Steady stretches keep
/// few indices live and run narrow; at a transient, or where the level falls and
/// smaller steps catch up, many indices stay in reach and the step runs over
/// all of them, where a window that follows the best index loses the path that
/// wins later. The `up` indices above the best stay live whatever their error:
/// at a transient the best path overloads, and a path kept at a larger step,
/// however far behind, may win. `reach = ∞` is the exact trellis over indices.
/// Measured by `bench_codecs` (its live-range table): pruning by error loses
/// SNR over the banks at every reach tried, so no tier uses it.
fn adaptive(
    layout: Layout,
    x: &[i16],
    rounding: Rounding,
    avx2: bool,
    reach: f32,
    up: usize,
) -> (Vec<u8>, Vec<u8>) {
    let spb = layout.samples_per_block;
    let n = x.len();
    let mut nibbles = vec![0u8; n];
    let mut headers = vec![0u8; n.div_ceil(spb)];
    let mut tr = Trellis::new(rounding, 0);
    let mut back = vec![[0u8; BACK]; spb];
    // Squared steps, so the live limit is one multiply.
    let mut limit_at = [0f32; 89];
    for (l, &s) in limit_at.iter_mut().zip(&STEPS) {
        *l = reach * (s as f32) * (s as f32);
    }
    for (b, block) in x.chunks(spb).enumerate() {
        tr.start(block[0]);
        let mut best = 0usize;
        for (k, &t) in block.iter().enumerate().skip(1) {
            let (t, row) = (i32::from(t), &mut back[k]);
            // The live range [a, z] (branch-free: it vectorises). The best is
            // live (error 0), so the range is never empty.
            let limit = limit_at[best];
            let (mut a, mut z) = (N, 0);
            for (i, &e) in tr.err.iter().enumerate() {
                let live = e < limit;
                a = a.min(if live { i } else { N });
                z = z.max(if live { i } else { 0 });
            }
            let z = z.max((best + up).min(88));
            // Targets reach from a − 1 to z + 8.
            let need = z + 10 - a;
            macro_rules! narrow {
                ($w:literal) => {{
                    tr.lo = a.min(N - $w);
                    let lo_t = a.saturating_sub(1).min(89 - $w);
                    tr.step::<$w, $w>(lo_t, t, row, avx2);
                }};
            }
            if need <= 16 {
                narrow!(16)
            } else if need <= 24 {
                narrow!(24)
            } else if need <= 32 {
                narrow!(32)
            } else if need <= 48 {
                narrow!(48)
            } else {
                tr.lo = 0;
                tr.step::<N, N>(0, t, row, avx2);
            }
            best = tr.err.iter().position(|&e| e == 0.0).unwrap_or(0);
        }
        headers[b] = trace_back(&back, best, &mut nibbles[b * spb..b * spb + block.len()]);
    }
    (nibbles, headers)
}

/// Mono IMA (hardware rounding) by the live-range trellis at `reach`
/// (the benchmark's quality-against-speed table).
pub(crate) fn encode_adaptive(x: &[i16], rate: u32, reach: f32, up: usize) -> Encoded {
    let avx2 = avx2();
    lay_out(IMA, Codec::Ima, &[x], rate, None, |x| {
        adaptive(IMA, x, Rounding::Hardware, avx2, reach, up)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::ima::tests::{replay, replay_in, signal, XBOX};
    use crate::codec::ima::trellis::dense_search;

    /// At unbounded reach every index stays live, so the live-range search is
    /// the exact trellis, bit for bit; at a finite reach it stays deterministic
    /// across builds (AVX2 and portable agree) and never wins over the exact one.
    #[test]
    fn the_live_range_trellis_at_infinite_reach_is_the_exact_one() {
        let x = signal();
        for layout in [IMA, XBOX] {
            let exact = dense_search(layout, &x, Rounding::Hardware, false, N);
            let live = adaptive(layout, &x, Rounding::Hardware, false, f32::INFINITY, 0);
            assert!(
                live == exact,
                "{} frames a block: differs",
                layout.samples_per_block
            );
            let pruned = adaptive(layout, &x, Rounding::Hardware, false, 1.0, 8);
            #[cfg(target_arch = "x86_64")]
            if is_x86_feature_detected!("avx2") {
                let fast = adaptive(layout, &x, Rounding::Hardware, true, 1.0, 8);
                assert!(fast == pruned, "AVX2 and portable live range differ");
            }
            let e = replay_in(layout, &x, &exact.0, &exact.1, Rounding::Hardware);
            let p = replay_in(layout, &x, &pruned.0, &pruned.1, Rounding::Hardware);
            eprintln!(
                "{} frames a block: exact {e}, reach 1 {p}",
                layout.samples_per_block
            );
            assert!(p >= e, "pruned {p} beat the exact trellis {e}");
        }
    }

    /// The beam over predictors per index: one per index is the trellis over
    /// indices (exact integer errors, so no worse than the f32 trellis), and
    /// more per index decode to less error still.
    #[test]
    fn a_wider_beam_decodes_to_less_error() {
        let x = signal();
        let trellis = dense_search(IMA, &x, Rounding::Hardware, false, N);
        let t = replay(&x, &trellis.0, &trellis.1, Rounding::Hardware);
        let e: Vec<u64> = [1, 4]
            .iter()
            .map(|&k| {
                let b = beam_search(IMA, &x, Rounding::Hardware, k);
                replay(&x, &b.0, &b.1, Rounding::Hardware)
            })
            .collect();
        eprintln!("trellis {t}, beam 1 {}, beam 4 {}", e[0], e[1]);
        assert!(
            e[0] as f64 <= t as f64 * 1.001,
            "beam 1 {} vs trellis {t}",
            e[0]
        );
        assert!(e[1] < e[0], "beam 4 {} vs beam 1 {}", e[1], e[0]);
    }
}
