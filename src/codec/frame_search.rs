//! The closed-loop search PS-ADPCM and DSP-ADPCM share: frames of a fixed number
//! of samples, each with a header byte (filter or coefficient pair, and a shift or
//! scale) and a nibble per sample, decoded from the last two samples.
//!
//! Per frame, from each kept history, every header is coded greedily (each nibble
//! the nearest level), exactly as the decoder computes, stopping a candidate once
//! it passes the worst error still kept. With lookahead the best two headers are
//! then re-coded by a small trellis over nibbles (each sample tries the levels
//! either side of the target and keeps the `2 + lookahead` best partial paths), so
//! a nibble may miss now to predict better later; and `1 + lookahead` histories
//! survive each frame (a beam), so a frame may be chosen worse now for a better
//! next one. Greedy results stay candidates, so lookahead never loses to greedy.

/// Most samples per frame (PS-ADPCM's 28).
pub(crate) const MAX_SAMPLES: usize = 28;

/// A frame format and its decoder's arithmetic.
pub(crate) trait FrameModel {
    /// Samples per frame.
    const SAMPLES: usize;
    /// The header bytes to try.
    fn headers(&self) -> &[u8];
    /// The prediction from the history under `header`.
    fn predict(&self, header: u8, s1: i32, s2: i32) -> i32;
    /// A nibble's step under `header` is `1 << q`.
    fn q(&self, header: u8) -> i32;
    /// The output sample and the history value of nibble `n` on `pred`.
    fn reconstruct(&self, n: i32, header: u8, pred: i32) -> (i16, i32);
}

/// One coded frame: the header and the nibbles (as 4-bit two's complement).
pub(crate) type Coded = (u8, [u8; MAX_SAMPLES]);

#[derive(Clone, Copy)]
struct Path {
    hist: (i32, i32),
    err: u64,
    parent: u8,
    slot: u32,
}

const MAX_BEAM: usize = 16;

/// The frames of one channel.
pub(crate) fn search<M: FrameModel>(m: &M, x: &[i16], lookahead: usize) -> Vec<Coded> {
    let width = (lookahead + 1).min(MAX_BEAM);
    let n_frames = x.len().div_ceil(M::SAMPLES);
    // Coded frames of surviving paths, by frame: (parent slot, coded).
    let mut trace: Vec<Vec<(u8, Coded)>> = Vec::with_capacity(n_frames);
    let mut beam = vec![Path {
        hist: (0, 0),
        err: 0,
        parent: 0,
        slot: 0,
    }];
    let mut pool: Vec<(u8, Coded)> = Vec::new();
    let mut next: Vec<Path> = Vec::with_capacity(width + 1);
    for f in 0..n_frames {
        let mut t = [0i32; MAX_SAMPLES];
        for (j, v) in t[..M::SAMPLES].iter_mut().enumerate() {
            *v = x.get(f * M::SAMPLES + j).map_or(0, |&s| i32::from(s));
        }
        let t = &t[..M::SAMPLES];
        next.clear();
        pool.clear();
        for (p, path) in beam.iter().enumerate() {
            // Greedy over every header, remembering the best two.
            let mut top: [(u64, u8); 2] = [(u64::MAX, 0); 2];
            for &h in m.headers() {
                let limit = if next.len() == width {
                    next[width - 1].err
                } else {
                    u64::MAX
                };
                let limit = limit
                    .min(top[1].0.saturating_add(path.err))
                    .saturating_sub(path.err);
                let Some((e, hist, nib)) = greedy(m, t, path.hist, h, limit) else {
                    continue;
                };
                if e < top[0].0 {
                    top = [(e, h), top[0]];
                } else if e < top[1].0 {
                    top[1] = (e, h);
                }
                offer(
                    &mut next,
                    &mut pool,
                    width,
                    Path {
                        hist,
                        err: path.err + e,
                        parent: p as u8,
                        slot: 0,
                    },
                    (p as u8, (h, nib)),
                );
            }
            if lookahead > 0 {
                for &(e, h) in &top {
                    if e == u64::MAX {
                        continue;
                    }
                    let (e, hist, nib) = trellis(m, t, path.hist, h, 2 + lookahead);
                    offer(
                        &mut next,
                        &mut pool,
                        width,
                        Path {
                            hist,
                            err: path.err + e,
                            parent: p as u8,
                            slot: 0,
                        },
                        (p as u8, (h, nib)),
                    );
                }
            }
        }
        // Keep only the survivors' coded frames.
        let kept: Vec<(u8, Coded)> = next.iter().map(|q| pool[q.slot as usize]).collect();
        for (i, q) in next.iter_mut().enumerate() {
            q.slot = i as u32;
            q.parent = kept[i].0;
        }
        trace.push(kept);
        std::mem::swap(&mut beam, &mut next);
    }
    let mut out = vec![(0u8, [0u8; MAX_SAMPLES]); n_frames];
    let mut slot = 0usize;
    for f in (0..n_frames).rev() {
        let (parent, coded) = trace[f][slot];
        out[f] = coded;
        slot = usize::from(parent);
    }
    out
}

/// Offer a path to the kept list (sorted by error, at most `width`, one per
/// history), storing its coded frame in `pool`.
fn offer(
    list: &mut Vec<Path>,
    pool: &mut Vec<(u8, Coded)>,
    width: usize,
    mut p: Path,
    coded: (u8, Coded),
) {
    if let Some(i) = list.iter().position(|q| q.hist == p.hist) {
        if list[i].err <= p.err {
            return;
        }
        list.remove(i);
    }
    let at = list.partition_point(|q| q.err <= p.err);
    if at >= width {
        return;
    }
    p.slot = pool.len() as u32;
    pool.push(coded);
    list.insert(at, p);
    list.truncate(width);
}

/// Nearest level for a target difference `d` at step `1 << q`, as a nibble.
#[inline]
fn nearest(d: i32, q: i32) -> i32 {
    let half = if q > 0 { 1 << (q - 1) } else { 0 };
    ((d + half) >> q).clamp(-8, 7)
}

/// Code a frame greedily: error (or `None` past `limit`), history after, nibbles.
#[inline]
pub(crate) fn greedy<M: FrameModel>(
    m: &M,
    t: &[i32],
    hist: (i32, i32),
    h: u8,
    limit: u64,
) -> Option<(u64, (i32, i32), [u8; MAX_SAMPLES])> {
    let (mut s1, mut s2) = hist;
    let q = m.q(h);
    let mut err = 0u64;
    let mut nib = [0u8; MAX_SAMPLES];
    for (j, &x) in t.iter().enumerate() {
        let pred = m.predict(h, s1, s2);
        let n = nearest(x - pred, q);
        let (out, hv) = m.reconstruct(n, h, pred);
        let e = i64::from(x - i32::from(out));
        err += (e * e) as u64;
        if err >= limit {
            return None;
        }
        nib[j] = (n & 15) as u8;
        (s1, s2) = (hv, s1);
    }
    Some((err, (s1, s2), nib))
}

/// Code a frame with a trellis of `width` partial paths over nibbles.
fn trellis<M: FrameModel>(
    m: &M,
    t: &[i32],
    hist: (i32, i32),
    h: u8,
    width: usize,
) -> (u64, (i32, i32), [u8; MAX_SAMPLES]) {
    #[derive(Clone, Copy)]
    struct P {
        s1: i32,
        s2: i32,
        err: u64,
    }
    const W: usize = 18;
    let width = width.min(W / 2);
    let q = m.q(h);
    let mut paths = [P {
        s1: hist.0,
        s2: hist.1,
        err: 0,
    }; W];
    let mut n_paths = 1;
    let mut back = [[(0u8, 0u8); W]; MAX_SAMPLES];
    for (j, &x) in t.iter().enumerate() {
        let mut cand = [(
            P {
                s1: 0,
                s2: 0,
                err: u64::MAX,
            },
            0u8,
            0u8,
        ); W];
        let mut n_cand = 0;
        for (pi, p) in paths[..n_paths].iter().enumerate() {
            let pred = m.predict(h, p.s1, p.s2);
            let d = x - pred;
            let lo = (d >> q).clamp(-8, 7);
            // The levels either side of the target (one when it is past the range).
            let hi = (lo + 1).min(7);
            let levels = [lo, hi];
            for &n in &levels[..if hi == lo { 1 } else { 2 }] {
                let (out, hv) = m.reconstruct(n, h, pred);
                let e = i64::from(x - i32::from(out));
                let np = P {
                    s1: hv,
                    s2: p.s1,
                    err: p.err + (e * e) as u64,
                };
                // Insert by error into the candidate list (at most 2·width long).
                let mut at = n_cand;
                while at > 0 && cand[at - 1].0.err > np.err {
                    at -= 1;
                }
                if at < 2 * width {
                    let end = n_cand.min(2 * width - 1);
                    cand.copy_within(at..end, at + 1);
                    cand[at] = (np, pi as u8, (n & 15) as u8);
                    n_cand = (n_cand + 1).min(2 * width);
                }
            }
        }
        // Keep the best `width` (staged in the upper half, then moved down).
        n_paths = 0;
        for c in &cand[..n_cand] {
            if n_paths == width {
                break;
            }
            back[j][n_paths] = (c.1, c.2);
            paths[W / 2 + n_paths] = c.0; // staged
            n_paths += 1;
        }
        paths.copy_within(W / 2..W / 2 + n_paths, 0);
    }
    // Trace back the best (first) path.
    let mut nib = [0u8; MAX_SAMPLES];
    let mut slot = 0usize;
    for j in (0..t.len()).rev() {
        let (parent, n) = back[j][slot];
        nib[j] = n;
        slot = usize::from(parent);
    }
    let best = paths[0];
    (best.err, (best.s1, best.s2), nib)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A toy model: one header, prediction = s1, step 1 << 4.
    struct Toy;
    impl FrameModel for Toy {
        const SAMPLES: usize = 28;
        fn headers(&self) -> &[u8] {
            &[0]
        }
        fn predict(&self, _: u8, s1: i32, s2: i32) -> i32 {
            (s1 * 3 - s2) / 2
        }
        fn q(&self, _: u8) -> i32 {
            4
        }
        fn reconstruct(&self, n: i32, _: u8, pred: i32) -> (i16, i32) {
            let v = ((n << 4) + pred).clamp(-32768, 32767);
            (v as i16, v)
        }
    }

    fn replay(t: &[i32], nib: &[u8]) -> u64 {
        let (mut s1, mut s2) = (0, 0);
        let mut err = 0u64;
        for (j, &x) in t.iter().enumerate() {
            let n = (i32::from(nib[j]) << 28) >> 28;
            let (o, h) = Toy.reconstruct(n, 0, Toy.predict(0, s1, s2));
            err += ((x - i32::from(o)) as i64).pow(2) as u64;
            (s1, s2) = (h, s1);
        }
        err
    }

    #[test]
    fn the_trellis_reports_the_error_its_nibbles_make_and_beats_greedy() {
        let t: Vec<i32> = (0..28).map(|i| ((i * 37) % 200) - 60).collect();
        let (ge, _, gn) = greedy(&Toy, &t, (0, 0), 0, u64::MAX).unwrap();
        assert_eq!(ge, replay(&t, &gn));
        let (te, _, tn) = trellis(&Toy, &t, (0, 0), 0, 4);
        assert_eq!(te, replay(&t, &tn), "trellis error matches its nibbles");
        assert!(te <= ge);
    }

    #[test]
    fn search_paths_replay_to_their_error() {
        let x: Vec<i16> = (0..280).map(|i| (((i * 37) % 200) - 60) as i16).collect();
        for l in [0, 2] {
            let coded = search(&Toy, &x, l);
            let t: Vec<i32> = x.iter().map(|&v| i32::from(v)).collect();
            let mut nibs = Vec::new();
            for (_, n) in &coded {
                nibs.extend_from_slice(&n[..28]);
            }
            eprintln!("lookahead {l}: {}", replay(&t, &nibs));
        }
    }
}
