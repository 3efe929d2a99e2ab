//! Positions, velocities and motion in a scene: metres and metres per second in a
//! right-handed world frame (the listener's orientation says which way is ahead).

use std::ops::{Add, Mul, Sub};

/// A point or direction in metres (or a velocity in m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec3 {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// z, metres.
    pub z: f64,
}

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3::new(0.0, 0.0, 0.0);

    /// A vector from its components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }

    /// From `[x, y, z]` as scene files write it.
    pub const fn from_array(a: [f64; 3]) -> Self {
        Self::new(a[0], a[1], a[2])
    }

    /// The dot product.
    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// The cross product.
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }

    /// Length.
    pub fn length(self) -> f64 {
        self.dot(self).sqrt()
    }

    /// Every component finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }

    /// This vector scaled to unit length (zero stays zero).
    pub fn normalized(self) -> Vec3 {
        let l = self.length();
        if l > 0.0 {
            self * (1.0 / l)
        } else {
            Vec3::ZERO
        }
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl Sub for Vec3 {
    type Output = Vec3;
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl Mul<f64> for Vec3 {
    type Output = Vec3;
    fn mul(self, k: f64) -> Vec3 {
        Vec3::new(self.x * k, self.y * k, self.z * k)
    }
}

/// Where the listener is, which way it faces and how it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Listener {
    /// Position, metres.
    pub position: Vec3,
    /// The direction ahead (need not be unit length).
    pub forward: Vec3,
    /// The direction up (need not be unit length, nor exactly orthogonal to forward).
    pub up: Vec3,
    /// Velocity, m/s (for Doppler; the listener is not moved by it).
    pub velocity: Vec3,
}

impl Default for Listener {
    /// At the origin, facing −z with +y up (OpenAL's default orientation).
    fn default() -> Self {
        Self {
            position: Vec3::ZERO,
            forward: Vec3::new(0.0, 0.0, -1.0),
            up: Vec3::new(0.0, 1.0, 0.0),
            velocity: Vec3::ZERO,
        }
    }
}

impl Listener {
    /// The listener's right-hand direction, unit length: forward × up.
    pub fn right(&self) -> Vec3 {
        self.forward.cross(self.up).normalized()
    }
}

/// How an emitter moves: from a position at a constant velocity, or along a
/// keyframed path (linear between keys, standing still before the first and after
/// the last).
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    /// At `position` at scene time `since_s`, moving at `velocity` from then on.
    Steady {
        /// Position at `since_s`.
        position: Vec3,
        /// Velocity, m/s.
        velocity: Vec3,
        /// Scene time of `position`, seconds.
        since_s: f64,
    },
    /// Keys `(seconds, position)` in increasing time (at least one).
    Path(Vec<(f64, Vec3)>),
}

impl Motion {
    /// Position and velocity at scene time `t` seconds; `cursor` remembers the
    /// path segment of the last call so that time moving forward costs O(1).
    pub fn at(&self, t: f64, cursor: &mut usize) -> (Vec3, Vec3) {
        match self {
            Motion::Steady {
                position,
                velocity,
                since_s,
            } => (*position + *velocity * (t - since_s), *velocity),
            Motion::Path(keys) => {
                let last = keys.len() - 1;
                if t <= keys[0].0 || last == 0 {
                    let p = if t <= keys[0].0 {
                        keys[0].1
                    } else {
                        keys[last].1
                    };
                    return (p, Vec3::ZERO);
                }
                if t >= keys[last].0 {
                    return (keys[last].1, Vec3::ZERO);
                }
                let mut i = (*cursor).min(last - 1);
                if keys[i].0 > t {
                    i = 0;
                }
                while keys[i + 1].0 <= t {
                    i += 1;
                }
                *cursor = i;
                let (t0, p0) = keys[i];
                let (t1, p1) = keys[i + 1];
                let v = (p1 - p0) * (1.0 / (t1 - t0));
                (p0 + v * (t - t0), v)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_interpolates_and_gives_the_segment_velocity() {
        let m = Motion::Path(vec![
            (0.0, Vec3::new(-10.0, 0.0, 0.0)),
            (1.0, Vec3::new(0.0, 0.0, 0.0)),
            (3.0, Vec3::new(0.0, 4.0, 0.0)),
        ]);
        let mut c = 0;
        let (p, v) = m.at(0.5, &mut c);
        assert_eq!(
            (p, v),
            (Vec3::new(-5.0, 0.0, 0.0), Vec3::new(10.0, 0.0, 0.0))
        );
        let (p, v) = m.at(2.0, &mut c);
        assert_eq!((p, v), (Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.0, 2.0, 0.0)));
        // Back in time after a forward call still finds the right segment.
        assert_eq!(m.at(0.25, &mut c).0, Vec3::new(-7.5, 0.0, 0.0));
        assert_eq!(m.at(9.0, &mut c), (Vec3::new(0.0, 4.0, 0.0), Vec3::ZERO));
    }

    #[test]
    fn right_is_forward_cross_up() {
        let l = Listener::default();
        assert_eq!(l.right(), Vec3::new(1.0, 0.0, 0.0));
    }
}
