//! Mode shapes: the partial ratios of bars, plates, shells and bells, and how
//! strongly a strike at a point excites each mode.

use super::{Shape, BELL};

/// The frequency ratios of the first `count` modes of `shape` (a bell has 12 at
/// most), with the plate's `(m, n)` indices (zero for the others).
pub fn shape_ratios(shape: Shape, count: usize, aspect: f64) -> Vec<(f64, usize, usize)> {
    match shape {
        Shape::Bar => {
            let b1 = bar_beta(1);
            (1..=count)
                .map(|n| ((bar_beta(n) / b1).powi(2), n, 0))
                .collect()
        }
        Shape::Plate => {
            // Enough (m, n) pairs to hold the lowest `count`: the number of pairs with
            // m² + (n/a)² ≤ R² is about π·R²·a/4.
            let k = (2.0 * (count as f64 * aspect).sqrt()).ceil() as usize + 2;
            let mut all: Vec<(f64, usize, usize)> = (1..=k)
                .flat_map(|m| (1..=k).map(move |n| (m, n)))
                .map(|(m, n)| {
                    let f = (m * m) as f64 + (n as f64 / aspect).powi(2);
                    (f, m, n)
                })
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let f1 = all[0].0;
            all.truncate(count);
            all.iter_mut().for_each(|x| x.0 /= f1);
            all
        }
        Shape::Shell => {
            let f = |n: f64| n * (n * n - 1.0) / (n * n + 1.0).sqrt();
            let f2 = f(2.0);
            (2..count + 2).map(|n| (f(n as f64) / f2, n, 0)).collect()
        }
        Shape::Bell => BELL.iter().take(count).map(|&r| (r, 0, 0)).collect(),
    }
}

/// βₙ of the free–free beam (unit length): the n-th root of `cos β · cosh β = 1`
/// above zero, by Newton's method on `cos β − 1/cosh β` from `(n + ½)π`.
fn bar_beta(n: usize) -> f64 {
    let mut b = (n as f64 + 0.5) * std::f64::consts::PI;
    for _ in 0..20 {
        let g = b.cos() - 1.0 / b.cosh();
        let dg = -b.sin() + b.sinh() / (b.cosh() * b.cosh());
        b -= g / dg;
    }
    b
}

/// The free–free beam's n-th mode shape at `x` (0..=1), in a form that stays exact
/// for large β: `cos βx + cosh βx − σ(sin βx + sinh βx)` with
/// `σ = (cosh β − cos β)/(sinh β − sin β)`, the hyperbolic parts rewritten through
/// `1 − σ = (cos β − sin β − e^{−β})/(sinh β − sin β)`.
fn bar_shape(n: usize, x: f64) -> f64 {
    let b = bar_beta(n);
    let d = b.cos() - b.sin() - (-b).exp();
    let one_minus = d / (b.sinh() - b.sin());
    let sigma = 1.0 - one_minus;
    // ½·e^{βx}·(1 − σ) = ½·d·e^{β(x−1)}·e^β/(sinh β − sin β).
    let scale = 2.0 / (1.0 - (-2.0 * b).exp() - 2.0 * b.sin() * (-b).exp());
    let grow = 0.5 * d * (b * (x - 1.0)).exp() * scale;
    let decay = 0.5 * (-b * x).exp() * (1.0 + sigma);
    (b * x).cos() + grow + decay - sigma * (b * x).sin()
}

/// The weight of a mode (`shape`, indices as from [`shape_ratios`]) struck at
/// `(x, y)`.
pub fn mode_weight(shape: Shape, (m, n): (usize, usize), x: f64, y: f64) -> f64 {
    use std::f64::consts::PI;
    match shape {
        Shape::Bar => bar_shape(m, x),
        Shape::Plate => (m as f64 * PI * x).sin() * (n as f64 * PI * y).sin(),
        Shape::Shell | Shape::Bell => 1.0,
    }
}
