//! Panning: equal-power stereo from the emitter's direction in the listener's
//! frame. The direction is projected on the listener's right axis (forward × up):
//! `p = dir·right ∈ −1..=1`, angle `θ = (p + 1)·π/4`, gains `(cos θ, sin θ)`, so
//! `L² + R² = 1` wherever the emitter is. More channels later: a panner maps the
//! same unit direction to one gain per speaker; [`gains`] is that function for two.

use super::space::{Listener, Vec3};

/// Equal-power stereo gains `[left, right]` for an emitter at `position`.
/// An emitter at the listener's own position is centred.
pub fn gains(listener: &Listener, position: Vec3) -> [f32; 2] {
    let dir = (position - listener.position).normalized();
    let p = dir.dot(listener.right()).clamp(-1.0, 1.0);
    let theta = (p + 1.0) * std::f64::consts::FRAC_PI_4;
    [theta.cos() as f32, theta.sin() as f32]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_power_everywhere_and_hard_at_the_sides() {
        let l = Listener::default();
        let right = gains(&l, Vec3::new(5.0, 0.0, 0.0));
        assert!(right[0].abs() < 1e-6 && (right[1] - 1.0).abs() < 1e-6);
        let ahead = gains(&l, Vec3::new(0.0, 0.0, -5.0));
        assert!((ahead[0] - ahead[1]).abs() < 1e-6);
        for a in 0..36 {
            let t = f64::from(a) * 10f64.to_radians();
            let g = gains(&l, Vec3::new(t.cos(), 0.3, t.sin()));
            assert!((g[0] * g[0] + g[1] * g[1] - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn the_direction_is_taken_from_where_the_listener_stands_and_faces() {
        // A listener away from the origin, turned to face +x: its right is +z. What
        // a player hears depends on the emitter's position relative to the listener,
        // not on where either is in the world.
        let l = Listener {
            position: Vec3::new(10.0, 0.0, 5.0),
            forward: Vec3::new(1.0, 0.0, 0.0),
            up: Vec3::new(0.0, 1.0, 0.0),
            velocity: Vec3::ZERO,
        };
        let at = |dx: f64, dz: f64| gains(&l, l.position + Vec3::new(dx, 0.0, dz));
        let right = at(0.0, 3.0);
        assert!(
            right[0].abs() < 1e-6 && (right[1] - 1.0).abs() < 1e-6,
            "{right:?}"
        );
        let left = at(0.0, -3.0);
        assert!(
            (left[0] - 1.0).abs() < 1e-6 && left[1].abs() < 1e-6,
            "{left:?}"
        );
        let ahead = at(4.0, 0.0);
        assert!((ahead[0] - ahead[1]).abs() < 1e-6, "{ahead:?}");
        // On the listener itself: centred.
        let here = gains(&l, l.position);
        assert!((here[0] - here[1]).abs() < 1e-6, "{here:?}");
    }
}
