//! The IMA encoder's trellis (Viterbi) over step indices: each step index of a
//! window keeps the least-error path reaching it, each sample extends each by the
//! five nibbles that lead to distinct indices, and a block is decided at its end.
//! Shared by IMA WAV and Xbox ADPCM (their layouts differ only in block size).

use super::{diff, Layout, Rounding, STEPS};

/// Whether this CPU runs the trellis's AVX2 build (the same bits as the portable one).
pub(super) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Step indices padded to a multiple of the vector width.
pub(super) const N: usize = 96;
/// Padding either side of the candidate arrays. A window of targets reads its
/// moves' candidates up to 8 indices below and 16 above the sources' window; those
/// lanes are set to "unreachable" each sample, so nothing stale is read.
const PAD: usize = 16;
/// Length of a candidate array.
const CN: usize = N + 2 * PAD;
/// Indices a nibble of magnitude 4, 5, 6, 7 adds (the INDEX_STEP table's raises).
const RAISES: [usize; 4] = [2, 4, 6, 8];
/// Traceback bytes per sample: a nibble per step index (at the index), then the
/// sources of index 0 and index 88 (the two a nibble alone does not name, where
/// the index clamps).
pub(super) const BACK: usize = N + 2;
const SRC0: usize = N;
const SRC88: usize = N + 1;

/// Step indices a block's first samples search over all of (the header's step
/// index is free, so the block starts from every index).
const DENSE_START: usize = 2;

/// The window widths the trellis is built for (lanes of step indices kept per
/// sample); `N` is every index, the exact trellis.
pub(crate) const WINDOWS: [usize; 5] = [16, 24, 32, 48, N];

/// The window a lookahead runs: every index (the exact trellis over indices)
/// from 1 on. A 32-index window reached 214× real time against the exact
/// trellis's 95× (`bench_codecs --quick`), but with 4 dB more noise over the demo
/// banks and 10 dB more on the bridge bank: an export is offline, so the noise
/// weighs more than the time.
pub(crate) fn window_for(_lookahead: usize) -> usize {
    N
}

/// The trellis over step indices, one sample at a time: each step index in a
/// window of `W` consecutive indices holds the least-error path reaching it
/// (error relative to the best, predictor). The window follows the best index,
/// reaching further below it than above (`below`): a path only loses one index
/// per sample, so a smaller step that will win when the signal falls must already
/// be kept, while larger steps are reached from the best in a sample or two. At
/// the full width (`N`) it is the exact Viterbi search over indices. Errors are
/// f32 renormalised to the best each sample: only differences between competing
/// paths matter, and those stay small enough for f32 to tell apart; the
/// arithmetic is elementwise, so the AVX2 build and the portable one give the
/// same bits.
pub(super) struct Trellis {
    /// `diffs[m][i]`: magnitude `m`'s difference at step index `i` (0 past 88).
    diffs: [[i32; N]; 8],
    pub(super) err: [f32; N],
    pred: [i32; N],
    /// Candidates per move into the next sample, at `PAD + source index`: the
    /// low move (nearest of magnitudes 0..3, to index − 1) and the four raises.
    cand_err: [[f32; CN]; 5],
    cand_pred: [[i32; CN]; 5],
    /// The low move's nibble (with the sign), and the sign alone.
    low_nib: [i32; CN],
    sign: [i32; CN],
    new_err: [f32; N],
    new_nib: [i32; N],
    /// First index of the window the states are in.
    pub(super) lo: usize,
    /// The least-error index (the first of equals).
    best: usize,
    /// How far below the best index a window starts.
    below: usize,
}

#[inline(always)]
fn win<T, const W: usize>(a: &[T], at: usize) -> &[T; W] {
    a[at..at + W].try_into().unwrap()
}

#[inline(always)]
fn win_mut<T, const W: usize>(a: &mut [T], at: usize) -> &mut [T; W] {
    (&mut a[at..at + W]).try_into().unwrap()
}

impl Trellis {
    pub(super) fn new(rounding: Rounding, below: usize) -> Box<Trellis> {
        let mut d = Box::new(Trellis {
            diffs: [[0; N]; 8],
            err: [f32::INFINITY; N],
            pred: [0; N],
            cand_err: [[f32::INFINITY; CN]; 5],
            cand_pred: [[0; CN]; 5],
            low_nib: [0; CN],
            sign: [0; CN],
            new_err: [f32::INFINITY; N],
            new_nib: [0; N],
            lo: 0,
            best: 0,
            below,
        });
        for (m, row) in d.diffs.iter_mut().enumerate() {
            for (i, &step) in STEPS.iter().enumerate() {
                row[i] = diff(step, m as i32, rounding);
            }
        }
        d
    }

    /// A block header: the exact sample, and any step index at no cost.
    pub(super) fn start(&mut self, sample: i16) {
        self.err = [f32::INFINITY; N];
        self.err[..89].fill(0.0);
        self.pred = [i32::from(sample); N];
        self.lo = 0;
        self.best = 0;
    }

    /// A block header with the step index limited to the window of `w` from
    /// `lo`, following on from `centre` (the last block's end index).
    fn start_at(&mut self, sample: i16, lo: usize, w: usize, centre: usize) {
        self.err = [f32::INFINITY; N];
        self.err[lo..(lo + w).min(89)].fill(0.0);
        self.pred = [i32::from(sample); N];
        self.lo = lo;
        self.best = centre;
    }

    /// Where the next window of `WD` targets starts, from this one of `WS`: below
    /// the best index by `below`, within what the candidate padding covers, and
    /// inside the table.
    fn next_lo<const WS: usize, const WD: usize>(&self) -> usize {
        let lo = self.lo as isize;
        let want = self.best as isize - self.below as isize;
        let top = if WD >= 89 { N - WD } else { 89 - WD } as isize;
        want.clamp(lo - 8, lo + WS as isize - WD as isize + 15)
            .clamp(0, top) as usize
    }

    /// One sample: every kept index's path extends by its five moves, each index
    /// of the target window (from `lo_t`) keeps its best incoming one. Writes the
    /// traceback into `back`.
    #[inline(always)]
    fn step_body<const WS: usize, const WD: usize>(
        &mut self,
        lo_t: usize,
        t: i32,
        back: &mut [u8; BACK],
    ) {
        let lo = self.lo;
        // Unreachable beside the sources, where the targets' moves may read.
        for r in 0..5 {
            self.cand_err[r][lo..lo + PAD].fill(f32::INFINITY);
            self.cand_err[r][PAD + lo + WS..2 * PAD + lo + WS].fill(f32::INFINITY);
        }
        {
            // Candidates from every source index.
            let pred: &[i32; WS] = win(&self.pred, lo);
            let err: &[f32; WS] = win(&self.err, lo);
            let dd: [&[i32; WS]; 8] = [
                win(&self.diffs[0], lo),
                win(&self.diffs[1], lo),
                win(&self.diffs[2], lo),
                win(&self.diffs[3], lo),
                win(&self.diffs[4], lo),
                win(&self.diffs[5], lo),
                win(&self.diffs[6], lo),
                win(&self.diffs[7], lo),
            ];
            let [ce0, ce1, ce2, ce3, ce4] = &mut self.cand_err;
            let ce: [&mut [f32; WS]; 5] = [
                win_mut(ce0, PAD + lo),
                win_mut(ce1, PAD + lo),
                win_mut(ce2, PAD + lo),
                win_mut(ce3, PAD + lo),
                win_mut(ce4, PAD + lo),
            ];
            let [cp0, cp1, cp2, cp3, cp4] = &mut self.cand_pred;
            let cp: [&mut [i32; WS]; 5] = [
                win_mut(cp0, PAD + lo),
                win_mut(cp1, PAD + lo),
                win_mut(cp2, PAD + lo),
                win_mut(cp3, PAD + lo),
                win_mut(cp4, PAD + lo),
            ];
            let low_nib: &mut [i32; WS] = win_mut(&mut self.low_nib, PAD + lo);
            let sign_out: &mut [i32; WS] = win_mut(&mut self.sign, PAD + lo);
            for i in 0..WS {
                let pred = pred[i];
                let err = err[i];
                let d = t - pred;
                let neg = d < 0;
                let ad = d.abs();
                let mut best_d = dd[0][i];
                let mut best_m = 0;
                let mut best_gap = (ad - best_d).abs();
                for (m, row) in dd.iter().enumerate().take(4).skip(1) {
                    let dm = row[i];
                    let gap = (ad - dm).abs();
                    let better = gap < best_gap;
                    best_gap = if better { gap } else { best_gap };
                    best_d = if better { dm } else { best_d };
                    best_m = if better { m as i32 } else { best_m };
                }
                let sign = if neg { 8 } else { 0 };
                let p = (if neg { pred - best_d } else { pred + best_d }).clamp(-32768, 32767);
                let e = (t - p) as f32;
                ce[0][i] = err + e * e;
                cp[0][i] = p;
                low_nib[i] = best_m | sign;
                sign_out[i] = sign;
                for r in 0..4 {
                    let dm = dd[4 + r][i];
                    let p = (if neg { pred - dm } else { pred + dm }).clamp(-32768, 32767);
                    let e = (t - p) as f32;
                    ce[1 + r][i] = err + e * e;
                    cp[1 + r][i] = p;
                }
            }
        }
        // Into every target index: the low move from j + 1 and the raises from
        // j − 2k (fixed offsets into the candidate arrays, so the loads are
        // contiguous).
        {
            let at = PAD + lo_t + 1;
            let (le, lp, ln): (&[f32; WD], &[i32; WD], &[i32; WD]) = (
                win(&self.cand_err[0], at),
                win(&self.cand_pred[0], at),
                win(&self.low_nib, at),
            );
            macro_rules! raise {
                ($r:literal) => {{
                    let at = PAD + lo_t - RAISES[$r];
                    let r: (&[f32; WD], &[i32; WD], &[i32; WD]) = (
                        win(&self.cand_err[1 + $r], at),
                        win(&self.cand_pred[1 + $r], at),
                        win(&self.sign, at),
                    );
                    r
                }};
            }
            let (e4, p4, g4) = raise!(0);
            let (e5, p5, g5) = raise!(1);
            let (e6, p6, g6) = raise!(2);
            let (e7, p7, g7) = raise!(3);
            let ne: &mut [f32; WD] = win_mut(&mut self.new_err, lo_t);
            let np: &mut [i32; WD] = win_mut(&mut self.pred, lo_t);
            let nn: &mut [i32; WD] = win_mut(&mut self.new_nib, lo_t);
            for j in 0..WD {
                let (mut be, mut bp, mut bn) = (le[j].to_bits(), lp[j], ln[j]);
                // Selects by mask, not `if`: written as `if`, LLVM chose which
                // array to load from instead (a branch per candidate, no vectors),
                // which made the whole trellis three times slower.
                macro_rules! take {
                    ($e:ident, $p:ident, $g:ident, $m:literal) => {
                        let (e, p, n) = ($e[j], $p[j], $m | $g[j]);
                        let mask = -i32::from(e < f32::from_bits(be));
                        be ^= (be ^ e.to_bits()) & mask as u32;
                        bp ^= (bp ^ p) & mask;
                        bn ^= (bn ^ n) & mask;
                    };
                }
                take!(e4, p4, g4, 4);
                take!(e5, p5, g5, 5);
                take!(e6, p6, g6, 6);
                take!(e7, p7, g7, 7);
                ne[j] = f32::from_bits(be);
                np[j] = bp;
                nn[j] = bn;
            }
        }
        // The edges, where the index clamps: the low move from 0 stays at 0, and
        // raises past 88 land on 88.
        // 0 for 88: no raise from index 0 reaches it, so 0 says "not an edge move".
        let (mut src0, mut src88) = (1u8, 0u8);
        if lo_t == 0 {
            let c = self.cand_err[0][PAD];
            if c < self.new_err[0] {
                self.new_err[0] = c;
                self.pred[0] = self.cand_pred[0][PAD];
                self.new_nib[0] = self.low_nib[PAD];
                src0 = 0;
            }
        }
        if lo_t + WD > 88 {
            for (r, &raise) in RAISES.iter().enumerate() {
                for i in 89 - raise..89 {
                    let c = self.cand_err[1 + r][PAD + i];
                    if c < self.new_err[88] {
                        self.new_err[88] = c;
                        self.pred[88] = self.cand_pred[1 + r][PAD + i];
                        self.new_nib[88] = (4 + r as i32) | self.sign[PAD + i];
                        src88 = i as u8;
                    }
                }
            }
            // Past the table: nothing lives there.
            self.new_err[89..].fill(f32::INFINITY);
        }
        // Renormalise to the best.
        // Errors are ≥ 0, whose bit patterns order as their values do: an integer
        // minimum (which vectorises; a float one must honour NaN and does not).
        let ne: &[f32; WD] = win(&self.new_err, lo_t);
        let mut best_bits = i32::MAX;
        for &e in ne {
            best_bits = best_bits.min(e.to_bits() as i32);
        }
        let best = f32::from_bits(best_bits as u32);
        if WD < N {
            // Nothing lives outside the window: the live-range search
            // (`adaptive`) may place its next sources anywhere.
            self.err = [f32::INFINITY; N];
        }
        let er: &mut [f32; WD] = win_mut(&mut self.err, lo_t);
        for j in 0..WD {
            er[j] = ne[j] - best;
        }
        // Only a narrow window needs the best index each sample (to follow it).
        if WD < N {
            self.best = lo_t + er.iter().position(|&e| e == 0.0).unwrap_or(0);
        }
        let nn: &[i32; WD] = win(&self.new_nib, lo_t);
        let bk: &mut [u8; WD] = win_mut(back, lo_t);
        for j in 0..WD {
            bk[j] = nn[j] as u8;
        }
        back[SRC0] = src0;
        back[SRC88] = src88;
        self.lo = lo_t;
    }

    /// The least-error index of a window of `w` from `lo` (the first of equals).
    fn best_in(&self, w: usize) -> usize {
        let end = (self.lo + w).min(89);
        self.lo
            + self.err[self.lo..end]
                .iter()
                .position(|&e| e == 0.0)
                .unwrap_or(0)
    }

    /// One sample, with AVX2 where the CPU has it (the same arithmetic).
    #[inline]
    pub(super) fn step<const WS: usize, const WD: usize>(
        &mut self,
        lo_t: usize,
        t: i32,
        back: &mut [u8; BACK],
        avx2: bool,
    ) {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the caller checked that the CPU supports AVX2.
            unsafe { self.step_avx2::<WS, WD>(lo_t, t, back) };
            return;
        }
        let _ = avx2;
        self.step_body::<WS, WD>(lo_t, t, back);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn step_avx2<const WS: usize, const WD: usize>(
        &mut self,
        lo_t: usize,
        t: i32,
        back: &mut [u8; BACK],
    ) {
        self.step_body::<WS, WD>(lo_t, t, back);
    }
}

/// The index a path at `j` came from, by its nibble (and, where the index
/// clamped, the sources the step stored).
#[inline]
fn source(j: usize, nib: u8, back: &[u8; BACK]) -> usize {
    let m = usize::from(nib & 7);
    if m < 4 {
        if j == 0 {
            usize::from(back[SRC0])
        } else {
            j + 1
        }
    } else if j == 88 && back[SRC88] != 0 {
        usize::from(back[SRC88])
    } else {
        j - RAISES[m - 4]
    }
}

/// Follow a block's traceback from step index `j` at its last sample: its nibbles
/// (written into `nibbles`, the block's; its first sample is the header's) and the
/// header's step index.
pub(super) fn trace_back(back: &[[u8; BACK]], mut j: usize, nibbles: &mut [u8]) -> u8 {
    for k in (1..nibbles.len()).rev() {
        let row = &back[k];
        let nib = row[j];
        nibbles[k] = nib;
        j = source(j, nib, row);
    }
    j as u8
}

/// How far below the best index a window starts. Few: the paths that win later
/// are mostly those that kept a larger step than the best one so far (a smaller
/// step is one sample away, a larger one overloads less on the next rise), and
/// reaching further down costs SNR at every width (`bench_codecs`).
fn below_for(_w: usize) -> usize {
    2
}

/// [`search`] at lookahead ≥ 1: the trellis over step indices at `window`
/// (one of [`WINDOWS`]), each block decided at its end (its best end index traced
/// back to the header's).
pub(super) fn dense_search(
    layout: Layout,
    x: &[i16],
    rounding: Rounding,
    avx2: bool,
    window: usize,
) -> (Vec<u8>, Vec<u8>) {
    dense_search_at(layout, x, rounding, avx2, window, below_for(window.min(N)))
}

/// [`dense_search`] with the window's reach below the best index given.
pub(crate) fn dense_search_at(
    layout: Layout,
    x: &[i16],
    rounding: Rounding,
    avx2: bool,
    window: usize,
    below: usize,
) -> (Vec<u8>, Vec<u8>) {
    match window {
        16 => windowed::<16>(layout, x, rounding, avx2, below),
        24 => windowed::<24>(layout, x, rounding, avx2, below),
        32 => windowed::<32>(layout, x, rounding, avx2, below),
        48 => windowed::<48>(layout, x, rounding, avx2, below),
        _ => windowed::<N>(layout, x, rounding, avx2, below),
    }
}

fn windowed<const W: usize>(
    layout: Layout,
    x: &[i16],
    rounding: Rounding,
    avx2: bool,
    below: usize,
) -> (Vec<u8>, Vec<u8>) {
    let spb = layout.samples_per_block;
    let n = x.len();
    let mut nibbles = vec![0u8; n];
    let mut headers = vec![0u8; n.div_ceil(spb)];
    let mut tr = Trellis::new(rounding, below.min(W));
    let mut back = vec![[0u8; BACK]; spb];
    // Short blocks (Xbox's 64 frames) start within the window around the last
    // block's end index rather than from every index: the dense start would be
    // a fifth of their cost.
    let short = W < N && spb < 256;
    let mut last_end = 0usize;
    for (b, block) in x.chunks(spb).enumerate() {
        let windowed_start = short && b > 0;
        if windowed_start {
            let lo = last_end
                .saturating_sub(tr.below)
                .min(89usize.saturating_sub(W));
            tr.start_at(block[0], lo, W, last_end);
        } else {
            tr.start(block[0]);
        }
        for (k, &t) in block.iter().enumerate().skip(1) {
            let (t, row) = (i32::from(t), &mut back[k]);
            if windowed_start {
                let lo_t = tr.next_lo::<W, W>();
                tr.step::<W, W>(lo_t, t, row, avx2);
            } else if W == N || k <= DENSE_START {
                tr.step::<N, N>(0, t, row, avx2);
            } else if k == DENSE_START + 1 {
                tr.best = tr.best_in(N);
                let lo_t = tr.next_lo::<N, W>();
                tr.step::<N, W>(lo_t, t, row, avx2);
            } else {
                let lo_t = tr.next_lo::<W, W>();
                tr.step::<W, W>(lo_t, t, row, avx2);
            }
        }
        let j = if !windowed_start && (W == N || block.len() <= DENSE_START + 1) {
            tr.best_in(N)
        } else {
            tr.best_in(W)
        };
        last_end = j;
        headers[b] = trace_back(&back, j, &mut nibbles[b * spb..b * spb + block.len()]);
    }
    (nibbles, headers)
}
