//! Moving a loop onto a codec's frame grid: PS-ADPCM's hardware can only jump to
//! a frame's start, so the loop must start and end on 28-sample boundaries.
//!
//! The clip is resampled so that the loop's length becomes a whole number of
//! frames (at most half a frame per loop of change: a loop of 0.1 s at 48 kHz
//! moves by under 0.3 %, 5 cents), and the loop start is moved later to the next
//! boundary, reading the loop as the periodic signal it plays as — so the loop body
//! is exactly one period and the seam is as smooth as the source's own loop.

use super::LoopPoints;

/// `channels` resampled and cut so that the loop is `grid`-aligned; the clip ends
/// at the loop end. The loop is at least `min_frames` grid cells long.
pub(crate) fn to_grid(
    channels: &[&[f32]],
    lp: LoopPoints,
    grid: usize,
    min_frames: usize,
) -> (Vec<Vec<f32>>, LoopPoints) {
    let len = lp.len();
    let new_len = (((len + grid / 2) / grid).max(min_frames)) * grid;
    // Output samples per input sample.
    let ratio = new_len as f64 / len as f64;
    let start = (lp.start as f64 * ratio).ceil() as usize;
    let start = start.div_ceil(grid) * grid;
    let total = start + new_len;
    let out = channels
        .iter()
        .map(|x| {
            (0..total)
                .map(|j| {
                    // The source position, exact when the ratio is 1.
                    let t = (j as f64 * len as f64) / new_len as f64;
                    if j < start {
                        cubic(t, |i| x[i.clamp(0, x.len() as i64 - 1) as usize])
                    } else {
                        let (s, l) = (lp.start as i64, len as i64);
                        cubic(t, |i| x[(s + (i - s).rem_euclid(l)) as usize])
                    }
                })
                .collect()
        })
        .collect();
    (out, LoopPoints { start, end: total })
}

/// Catmull-Rom interpolation at `t` over samples `at(i)`: exact at whole `t`, and
/// continuous in slope, so a resampled loop keeps its smoothness.
fn cubic(t: f64, at: impl Fn(i64) -> f32) -> f32 {
    let i = t.floor() as i64;
    let f = t - i as f64;
    let (p0, p1, p2, p3) = (
        f64::from(at(i - 1)),
        f64::from(at(i)),
        f64::from(at(i + 1)),
        f64::from(at(i + 2)),
    );
    let v = p1
        + 0.5
            * f
            * (p2 - p0
                + f * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + f * (3.0 * (p1 - p2) + p3 - p0)));
    v as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sine of 5 periods per 1000 samples over 1300: a seamless loop of 1000.
    const W: f64 = std::f64::consts::TAU * 5.0 / 1000.0;

    fn five_periods() -> Vec<f32> {
        (0..1300).map(|i| (W * i as f64).sin() as f32).collect()
    }

    /// The 1000-sample loop at 150 moved onto the 28-sample grid.
    fn on_grid(x: &[f32]) -> (Vec<f32>, LoopPoints) {
        let (mut out, lp) = to_grid(
            &[x],
            LoopPoints {
                start: 150,
                end: 1150,
            },
            28,
            2,
        );
        (out.remove(0), lp)
    }

    #[test]
    fn an_aligned_loop_is_left_alone() {
        let x: Vec<f32> = (0..200).map(|i| (i as f32 * 0.1).sin()).collect();
        let (out, lp) = to_grid(
            &[&x],
            LoopPoints {
                start: 56,
                end: 168,
            },
            28,
            2,
        );
        assert_eq!(
            lp,
            LoopPoints {
                start: 56,
                end: 168
            }
        );
        assert_eq!(&out[0][..], &x[..168]);
    }

    #[test]
    fn a_loop_lands_on_the_grid_and_keeps_its_period() {
        let (y, lp) = on_grid(&five_periods());
        assert_eq!(lp.start % 28, 0);
        assert_eq!(lp.len() % 28, 0);
        assert_eq!(lp.len(), 1008);
        let step = |a: f32, b: f32| (a - b).abs();
        let max_step = y.windows(2).map(|w| step(w[0], w[1])).fold(0.0, f32::max);
        let seam = step(y[lp.end - 1], y[lp.start]);
        assert!(seam <= max_step * 1.01, "seam {seam} vs steps {max_step}");
    }

    /// What the stretched clip holds, sample by sample, not only its seam (added
    /// by the mutation-testing pass, issue 17): moved to a 1008-sample loop, every
    /// output sample j is the (periodic) source at t = j·1000/1008. Catmull-Rom's
    /// error on a sine of 0.031 rad a sample is below 1e-6 and f32 rounding 6e-8;
    /// reading a sample early or late, or at the wrong fraction, errs by up to the
    /// sine's step, 0.031.
    #[test]
    fn the_stretched_clip_is_the_source_read_at_the_new_positions() {
        let (y, lp) = on_grid(&five_periods());
        assert_eq!(lp.len(), 1008);
        let worst = y
            .iter()
            .enumerate()
            .map(|(j, &y)| (f64::from(y) - (W * j as f64 * 1000.0 / 1008.0).sin()).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-4, "worst error {worst}");
    }
}
