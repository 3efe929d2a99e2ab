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
    /// Ticks per time constant, `tick / τ` (infinite for `τ = 0`): the coefficient of
    /// a part of a tick is `1 − e^(−part · ticks_per_tau)`.
    ticks_per_tau: f64,
    snap: f64,
}

impl Smoother {
    /// A smoother at `value` with time constant `tau_s` seconds, ticked every
    /// `tick_s` seconds; `range` sets the snapping threshold.
    pub fn new(value: f64, tau_s: f64, tick_s: f64, range: f64) -> Self {
        let (coeff, ticks_per_tau) = if tau_s <= 0.0 {
            (1.0, f64::INFINITY)
        } else {
            (1.0 - (-tick_s / tau_s).exp(), tick_s / tau_s)
        };
        Self {
            current: value,
            target: value,
            coeff,
            ticks_per_tau,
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

    /// Follow the target for `part` of a tick (`0 < part < 1`), as the continuous
    /// exponential does: a change of target inside a tick splits it into parts, so
    /// the value at the tick's end is that of a change made at its exact time. Does
    /// not snap; [`finish_tick`](Self::finish_tick) ends the tick.
    pub fn advance_part(&mut self, part: f64) {
        let c = if self.ticks_per_tau.is_finite() {
            -(-part * self.ticks_per_tau).exp_m1()
        } else {
            1.0
        };
        self.current += (self.target - self.current) * c;
    }

    /// The last part of a tick split by [`advance_part`](Self::advance_part): follow
    /// the target for `part` of a tick, snap as [`tick`](Self::tick) does, and return
    /// the new value.
    pub fn finish_tick(&mut self, part: f64) -> f64 {
        self.advance_part(part);
        if (self.target - self.current).abs() <= self.snap {
            self.current = self.target;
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
    fn a_tick_split_in_parts_lands_where_the_exponential_does() {
        // τ = 50 ms, 64-frame ticks at 48 kHz; a step to 1 made 40 frames into a
        // tick: at the tick's end the value is 1 − e^(−24 frames / τ).
        let (tick, tau) = (64.0 / 48_000.0, 0.05);
        let mut s = Smoother::new(0.0, tau, tick, 1.0);
        s.advance_part(40.0 / 64.0);
        assert_eq!(s.value(), 0.0, "no change before the step");
        s.set_target(1.0);
        let v = s.finish_tick(24.0 / 64.0);
        let want = 1.0 - (-(24.0 / 48_000.0) / tau).exp();
        assert!((v - want).abs() < 1e-12, "{v} vs {want}");
        // Two parts make one whole tick.
        let (mut a, mut b) = (
            Smoother::new(0.0, tau, tick, 1.0),
            Smoother::new(0.0, tau, tick, 1.0),
        );
        a.set_target(1.0);
        b.set_target(1.0);
        a.advance_part(0.25);
        assert!((a.finish_tick(0.75) - b.tick()).abs() < 1e-12);
    }

    #[test]
    fn zero_time_constant_jumps() {
        let mut s = Smoother::new(0.0, 0.0, 0.001, 1.0);
        s.set_target(0.5);
        assert_eq!(s.tick(), 0.5);
    }
}
