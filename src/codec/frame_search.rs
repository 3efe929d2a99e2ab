//! The closed-loop search PS-ADPCM and DSP-ADPCM share: frames of a fixed number
//! of samples, each with a header byte (filter or coefficient pair, and a shift or
//! scale) and a nibble per sample, decoded from the last two samples.
//!
//! Per frame, from each kept history, the likeliest headers (each filter's
//! fitting step and its neighbours, the filters with least open-loop residual
//! first) are coded greedily (each nibble the nearest level), exactly as the
//! decoder computes, stopping a candidate once it passes the worst error still
//! kept. With lookahead the best two headers are then re-coded by a small trellis
//! over nibbles (each sample tries the levels either side of the target and keeps
//! the `2 + lookahead` best partial paths), so a nibble may miss now to predict
//! better later; and `lookahead` histories survive each frame (a beam), so a
//! frame may be chosen worse now for a better next one. Greedy results stay
//! candidates, so lookahead never loses to greedy.

/// Most samples per frame (PS-ADPCM's 28).
pub(crate) const MAX_SAMPLES: usize = 28;

/// A frame format and its decoder's arithmetic.
pub(crate) trait FrameModel {
    /// Samples per frame.
    const SAMPLES: usize;
    /// Prediction filters (or coefficient pairs): the header's high nibble.
    fn filters(&self) -> u8;
    /// How many filters to code, those whose open-loop residual is least.
    const TRY_FILTERS: usize;
    /// At lookahead 1: how many of the best greedy headers the trellis re-codes,
    const RECODE: usize;
    /// and from what frame error on, in quarters of the mean chosen frame error
    /// so far.
    const GATE: u64;
    /// The header of `filter` whose nibble step is `1 << q`, if the format has it.
    fn header(&self, filter: u8, q: i32) -> Option<u8>;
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
    let width = lookahead.clamp(1, MAX_BEAM);
    let n_frames = x.len().div_ceil(M::SAMPLES);
    // Coded frames of surviving paths, `width` per frame: (parent slot, coded).
    let mut trace: Vec<(u8, Coded)> = Vec::with_capacity(n_frames * width);
    let mut beam = vec![Path {
        hist: (0, 0),
        err: 0,
        parent: 0,
        slot: 0,
    }];
    let mut pool: Vec<(u8, Coded)> = Vec::new();
    let mut next: Vec<Path> = Vec::with_capacity(width + 1);
    // How many of the greedy results the trellis re-codes: the best at lookahead
    // 1, the best two above.
    let recode = if lookahead >= 2 { 2 } else { M::RECODE };
    // Sum of the chosen frames' error so far: at lookahead 1 the trellis re-codes
    // only frames whose greedy error reaches GATE × the mean so far, where the
    // noise is (the SNR is total signal over total error, so quiet frames add
    // little either way).
    let mut chosen_err = 0u64;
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
            let (hs, n_hs) = likely_headers(m, t, path.hist);
            for &h in &hs[..n_hs] {
                let limit = if next.len() == width {
                    next[width - 1].err
                } else {
                    u64::MAX
                };
                let limit = limit
                    .min(top[recode - 1].0.saturating_add(path.err))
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
            // The gate: `M::GATE` quarters of the mean chosen frame error so far
            // (0 re-codes every frame that greedy did not code exactly).
            let worth = lookahead >= 2
                || (top[0].0 > 0
                    && top[0].0.saturating_mul(4 * f as u64) >= chosen_err.saturating_mul(M::GATE));
            if lookahead > 0 && worth {
                for &(e, h) in &top[..recode] {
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
        chosen_err += next[0].err - beam[usize::from(pool[next[0].slot as usize].0)].err;
        // Keep only the survivors' coded frames (the row padded to `width`).
        for (i, q) in next.iter_mut().enumerate() {
            let kept = pool[q.slot as usize];
            trace.push(kept);
            q.slot = i as u32;
            q.parent = kept.0;
        }
        let last = trace[trace.len() - 1];
        trace.resize(trace.len() + width - next.len(), last);
        std::mem::swap(&mut beam, &mut next);
    }
    let mut out = vec![(0u8, [0u8; MAX_SAMPLES]); n_frames];
    let mut slot = 0usize;
    for f in (0..n_frames).rev() {
        let (parent, coded) = trace[f * width + slot];
        out[f] = coded;
        slot = usize::from(parent);
    }
    out
}

/// Most headers [`likely_headers`] returns.
const MAX_HEADERS: usize = 3 * 8;

/// The headers worth coding, most promising first: the [`FrameModel::TRY_FILTERS`]
/// filters whose open-loop residual (predicted from the source, starting from the
/// decoder's history) has the least energy, each with the step that just holds
/// that residual's peak and the steps either side — in order of residual energy,
/// so the early-out bound tightens at once. Coding every step of every filter
/// finds the same frame except where a finer step clips (within 0.02 dB per bank
/// on the demo clips, `bench_codecs`) at four times the cost.
fn likely_headers<M: FrameModel>(m: &M, t: &[i32], hist: (i32, i32)) -> ([u8; MAX_HEADERS], usize) {
    // (energy, peak, filter)
    let mut open = [(0i64, 0i32, 0u8); 8];
    let n_f = usize::from(m.filters()).min(8);
    for (f, o) in open[..n_f].iter_mut().enumerate() {
        // Any of the filter's headers predicts the same.
        let Some(h) = (0..=30).find_map(|q| m.header(f as u8, q)) else {
            *o = (i64::MAX, i32::MAX, f as u8);
            continue;
        };
        let (mut s1, mut s2) = hist;
        let (mut energy, mut peak) = (0i64, 0i32);
        for &x in t {
            let r = x - m.predict(h, s1, s2);
            energy += i64::from(r) * i64::from(r);
            peak = peak.max(r.abs());
            (s1, s2) = (x, s1);
        }
        *o = (energy, peak, f as u8);
    }
    open[..n_f].sort_unstable();
    let mut out = [0u8; MAX_HEADERS];
    let mut n = 0;
    for &(_, peak, f) in &open[..n_f.min(M::TRY_FILTERS)] {
        if peak == i32::MAX {
            continue;
        }
        // Nibbles reach ±7.5 steps after rounding: the finest step that holds it.
        let mut fit = 0;
        while fit < 30 && (15i64 << fit) < 2 * i64::from(peak) {
            fit += 1;
        }
        for q in [fit, fit + 1, fit - 1] {
            if let Some(h) = m.header(f, q) {
                out[n] = h;
                n += 1;
            }
        }
        if m.header(f, fit).is_none() && m.header(f, fit - 1).is_none() {
            // Past the coarsest step: the coarsest is all there is.
            let coarsest = (0..=30).rev().find_map(|q| m.header(f, q));
            if let Some(h) = coarsest {
                if !out[..n].contains(&h) {
                    out[n] = h;
                    n += 1;
                }
            }
        }
    }
    (out, n)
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

/// Most partial paths [`trellis`] keeps.
const MAX_TRELLIS: usize = 8;

/// Code a frame with a trellis of `width` partial paths over nibbles: each
/// sample, every path tries the two levels either side of its target (one past
/// the range), and the `width` least-error extensions survive.
fn trellis<M: FrameModel>(
    m: &M,
    t: &[i32],
    hist: (i32, i32),
    h: u8,
    width: usize,
) -> (u64, (i32, i32), [u8; MAX_SAMPLES]) {
    const W: usize = MAX_TRELLIS;
    let width = width.clamp(1, W);
    let q = m.q(h);
    let (mut s1, mut s2, mut err) = ([0i32; W], [0i32; W], [0u64; W]);
    (s1[0], s2[0]) = hist;
    let mut n_paths = 1;
    // Per sample and kept path: parent path << 4 | nibble.
    let mut back = [[0u8; W]; MAX_SAMPLES];
    for (j, &x) in t.iter().enumerate() {
        let (mut ce, mut cs, mut code) = ([0u64; 2 * W], [0i32; 2 * W], [0u8; 2 * W]);
        let mut n = 0;
        for p in 0..n_paths {
            let pred = m.predict(h, s1[p], s2[p]);
            let lo = ((x - pred) >> q).clamp(-8, 7);
            let hi = (lo + 1).min(7);
            for level in [lo, hi].into_iter().take(if hi == lo { 1 } else { 2 }) {
                let (out, hv) = m.reconstruct(level, h, pred);
                let e = i64::from(x - i32::from(out));
                ce[n] = err[p] + (e * e) as u64;
                cs[n] = hv;
                code[n] = (p as u8) << 4 | (level & 15) as u8;
                n += 1;
            }
        }
        // The `width` least-error candidates, in order (selection: n ≤ 16).
        let k = width.min(n);
        for a in 0..k {
            let mut best = a;
            for c in a + 1..n {
                if ce[c] < ce[best] {
                    best = c;
                }
            }
            ce.swap(a, best);
            cs.swap(a, best);
            code.swap(a, best);
        }
        let old_s1 = s1;
        for a in 0..k {
            s2[a] = old_s1[usize::from(code[a] >> 4)];
            s1[a] = cs[a];
            err[a] = ce[a];
            back[j][a] = code[a];
        }
        n_paths = k;
    }
    // Trace back the best (first) path.
    let mut nib = [0u8; MAX_SAMPLES];
    let mut slot = 0usize;
    for j in (0..t.len()).rev() {
        let c = back[j][slot];
        nib[j] = c & 15;
        slot = usize::from(c >> 4);
    }
    (err[0], (s1[0], s2[0]), nib)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A toy model: one header, prediction = s1, step 1 << 4.
    struct Toy;
    impl FrameModel for Toy {
        const SAMPLES: usize = 28;
        const TRY_FILTERS: usize = 1;
        const RECODE: usize = 1;
        const GATE: u64 = 0;
        fn filters(&self) -> u8 {
            1
        }
        fn header(&self, _: u8, q: i32) -> Option<u8> {
            (q == 4).then_some(0)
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
