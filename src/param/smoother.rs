//! One-pole parameter smoothing at control rate.

/// Follows a target exponentially with a time constant, updated once per control tick.
///
/// Bound (documented and tested): after a step of size `d`, the value moves by at
/// most `|d| · (1 − e^(−T/τ))` per tick of `T` seconds, i.e. never faster than
/// `|d| / τ` per second. It snaps to the target once within 1e-9 of the range, so a
/// settled smoother costs nothing and is exactly at its target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoother {
    current: f64,
    target: f64,
    coeff: f64,
    snap: f64,
}

impl Smoother {
    /// A smoother at `value` with time constant `tau_s` seconds, ticked every
    /// `tick_s` seconds; `range` sets the snapping threshold.
    pub fn new(value: f64, tau_s: f64, tick_s: f64, range: f64) -> Self {
        let coeff = if tau_s <= 0.0 {
            1.0
        } else {
            1.0 - (-tick_s / tau_s).exp()
        };
        Self {
            current: value,
            target: value,
            coeff,
            snap: range.abs() * 1e-9,
        }
    }

    /// Set the value to follow.
    pub fn set_target(&mut self, target: f64) {
        self.target = target;
    }

    /// Jump straight to `value` (no smoothing), e.g. on reset.
    pub fn jump(&mut self, value: f64) {
        self.current = value;
        self.target = value;
    }

    /// Advance one control tick and return the new value.
    pub fn tick(&mut self) -> f64 {
        let d = self.target - self.current;
        if d.abs() <= self.snap {
            self.current = self.target;
        } else {
            self.current += d * self.coeff;
        }
        self.current
    }

    /// The current (smoothed) value.
    pub fn value(&self) -> f64 {
        self.current
    }

    /// The value being followed.
    pub fn target(&self) -> f64 {
        self.target
    }

    /// Whether the value has reached its target.
    pub fn is_settled(&self) -> bool {
        self.current == self.target
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_respects_the_documented_bound_and_settles() {
        let tick = 64.0 / 48_000.0;
        let tau = 0.05;
        let mut s = Smoother::new(0.0, tau, tick, 1.0);
        s.set_target(1.0);
        let bound = 1.0 - (-tick / tau).exp();
        let mut prev = 0.0;
        for _ in 0..10_000 {
            let v = s.tick();
            assert!(v - prev <= bound + 1e-15);
            prev = v;
        }
        assert!(s.is_settled());
        assert_eq!(s.value(), 1.0);
    }

    #[test]
    fn zero_time_constant_jumps() {
        let mut s = Smoother::new(0.0, 0.0, 0.001, 1.0);
        s.set_target(0.5);
        assert_eq!(s.tick(), 0.5);
    }
}
