//! Window and kernel functions for windowed-sinc filters.
//!
//! Used by the load-time resampler (`clip::resample`) and the `Sinc` interpolation
//! tier (`interp`); both build their tables from these definitions so they agree.

use std::f64::consts::PI;

/// Zeroth-order modified Bessel function of the first kind, by its power series.
///
/// Converges quickly for the arguments a Kaiser window uses (β ≤ 20): terms fall
/// below 1e-21 of the sum well before 100 iterations.
pub(crate) fn bessel_i0(x: f64) -> f64 {
    let half = x * 0.5;
    let mut term = 1.0;
    let mut sum = 1.0;
    for k in 1..200 {
        let f = half / k as f64;
        term *= f * f;
        sum += term;
        if term < sum * 1e-21 {
            break;
        }
    }
    sum
}

/// Kaiser window at `x` in `[-1, 1]` (0 outside), shape `beta`.
pub(crate) fn kaiser(x: f64, beta: f64) -> f64 {
    Kaiser::new(beta).at(x)
}

/// A Kaiser window of one shape, for tabulating many points: its normalisation
/// `I₀(β)` is summed once instead of at every point (half the work of a table), and
/// [`Kaiser::at`] gives exactly what [`kaiser`] gives.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Kaiser {
    beta: f64,
    norm: f64,
}

impl Kaiser {
    /// The window of shape `beta`.
    pub(crate) fn new(beta: f64) -> Self {
        Kaiser {
            beta,
            norm: bessel_i0(beta),
        }
    }

    /// The window at `x` in `[-1, 1]` (0 outside).
    pub(crate) fn at(&self, x: f64) -> f64 {
        if !(-1.0..=1.0).contains(&x) {
            return 0.0;
        }
        bessel_i0(self.beta * (1.0 - x * x).sqrt()) / self.norm
    }
}

/// Normalised sinc: `sin(πx) / (πx)`, 1 at 0.
pub(crate) fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        let px = PI * x;
        px.sin() / px
    }
}

/// Kaiser β for a stop-band attenuation of `atten_db` (Kaiser's empirical formula).
pub(crate) fn kaiser_beta(atten_db: f64) -> f64 {
    if atten_db > 50.0 {
        0.1102 * (atten_db - 8.7)
    } else if atten_db > 21.0 {
        0.5842 * (atten_db - 21.0).powf(0.4) + 0.07886 * (atten_db - 21.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bessel_matches_known_values() {
        // Abramowitz & Stegun table 9.8: I0(1) = 1.2660658778, I0(5) = 27.239871823.
        assert!((bessel_i0(1.0) - 1.266_065_877_8).abs() < 1e-9);
        assert!((bessel_i0(5.0) - 27.239_871_823).abs() < 1e-7);
    }

    #[test]
    fn kaiser_is_one_at_centre_and_zero_outside() {
        assert!((kaiser(0.0, 8.0) - 1.0).abs() < 1e-15);
        assert_eq!(kaiser(1.5, 8.0), 0.0);
        assert!(kaiser(0.99, 8.0) < 0.01);
    }
}
