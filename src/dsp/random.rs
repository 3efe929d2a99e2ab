//! Draws from an instance's seeded generator shared by the algorithms.

/// A uniform draw in `[0, 1)` with 53 bits of resolution.
pub(crate) fn unit(rng: &mut impl rand::Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}
