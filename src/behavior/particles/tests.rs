//! Unit tests of the pool tables and the particle filter.

use super::scheduler::ParticleFilter;
use super::*;

#[test]
fn no_repeat_table_keeps_the_weights_and_never_repeats() {
    let w = [1.0, 2.0, 3.0, 4.0];
    let t = no_repeat_table(&w);
    let n = w.len();
    // Stationary distribution of P(j|i) is the normalised weights.
    let total: f64 = w.iter().sum();
    for j in 0..n {
        let mut into = 0.0;
        for i in 0..n {
            let p = t[i][j] - if j == 0 { 0.0 } else { t[i][j - 1] };
            if i == j {
                assert!(p.abs() < 1e-12, "self-transition {i}: {p}");
            }
            into += w[i] / total * p;
        }
        assert!((into - w[j] / total).abs() < 1e-9, "clip {j}: {into}");
    }
}

#[test]
fn the_four_step_one_pole_matches_the_plain_recursion() {
    let mut f = ParticleFilter::new(FilterKind::OnePole, 1200.0, 48_000.0);
    let ParticleFilter::OnePole { a, .. } = f else {
        unreachable!()
    };
    let x: Vec<f32> = (0..203)
        .map(|i| ((i * 7919) % 23) as f32 / 11.0 - 1.0)
        .collect();
    let mut want = x.clone();
    let mut y = 0.0f32;
    for v in &mut want {
        y += a * (*v - y);
        *v = y;
    }
    let mut got = x.clone();
    // In uneven pieces, as periods split it.
    for piece in got.chunks_mut(37) {
        f.process(piece);
    }
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-5, "{g} vs {w}");
    }
}

#[test]
fn a_dominant_weight_still_never_repeats() {
    for w in [[1.0, 1.0, 10.0], [0.0, 1.0, 1e6], [1e-9, 1.0, 1.0]] {
        let t = no_repeat_table(&w);
        for (i, row) in t.iter().enumerate().take(w.len()) {
            assert!(row.iter().all(|c| c.is_finite()), "{w:?}: row {i} {row:?}");
            let p_self = row[i] - if i == 0 { 0.0 } else { row[i - 1] };
            if w[i] > 0.0 {
                assert!(p_self.abs() < 1e-12, "{w:?}: clip {i} repeats ({p_self})");
            }
        }
    }
}

#[test]
fn bags_hold_clips_in_proportion() {
    assert_eq!(bag_for(&[1.0, 2.0, 0.0, 1.0]), vec![0, 1, 1, 3]);
}

#[test]
fn the_factored_no_repeat_table_draws_as_the_full_table_does() {
    // Above FULL_TABLE_CLIPS the factored form is used; it must give the chain the
    // full table gives (same P(j | i)), and never the last clip again.
    let w: Vec<f64> = (0..80).map(|i| f64::from(1 + (i * 7) % 11)).collect();
    let full = no_repeat_table(&w);
    let NextTable::Factored { v, .. } = NextTable::build(&w) else {
        panic!("80 clips use the factored form");
    };
    let table = NextTable::build(&w);
    for i in [0, 1, 40, 79] {
        let rest: f64 = v.iter().sum::<f64>() - v[i];
        for j in 0..w.len() {
            let p_full = full[i][j] - if j == 0 { 0.0 } else { full[i][j - 1] };
            let p_fact = if i == j { 0.0 } else { v[j] / rest };
            assert!(
                (p_full - p_fact).abs() < 1e-9,
                "{i}→{j}: {p_full} vs {p_fact}"
            );
        }
        for k in 0..1000 {
            let u = f64::from(k) / 1000.0;
            assert_ne!(table.next(i, u), Some(i), "u = {u}");
        }
    }
}
