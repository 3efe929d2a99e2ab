//! Curves: mappings from a parameter value to a gain, pitch, rate or cutoff.

use serde::{Deserialize, Serialize};

/// The shape a curve follows between its end points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "kebab-case")]
pub enum Shape {
    /// Straight line.
    #[default]
    Linear,
    /// Quarter sine, `sin(t·π/2)`: the rising half of an equal-power fade. Give
    /// `from` in descending order for the falling half.
    EqualPower,
    /// Geometric interpolation between `to[0]` and `to[1]` (both non-zero, same
    /// sign): equal ratios per equal step — right for frequencies and rates.
    Exponential,
    /// Smoothstep `3t² − 2t³`: flat at both ends.
    SCurve,
    /// Piecewise linear through `points` (`[input, output]` pairs, inputs increasing);
    /// `from` and `to` are ignored.
    Breakpoints,
}

/// A mapping from a parameter value to an output value.
///
/// The input is normalised to `t = (x − from[0]) / (from[1] − from[0])`, clamped to
/// `0..=1`, shaped, then mapped onto `to[0]..to[1]`. Inputs outside `from` clamp to
/// the end values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Curve {
    /// The shape between the end points.
    #[serde(default)]
    pub shape: Shape,
    /// Input range (parameter units); the two values must differ. Default `[0, 1]`.
    #[serde(default = "unit", deserialize_with = "super::exact::array")]
    pub from: [f64; 2],
    /// Output range (units of the target: dB, semitones, Hz…). Default `[0, 1]`.
    #[serde(default = "unit", deserialize_with = "super::exact::array")]
    pub to: [f64; 2],
    /// For `breakpoints`: at least two `[input, output]` pairs, inputs strictly increasing.
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "super::exact::vec"
    )]
    pub points: Vec<[f64; 2]>,
}

fn unit() -> [f64; 2] {
    [0.0, 1.0]
}

/// Why a curve is invalid. The message names the offending field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CurveError {
    /// A number is NaN or infinite.
    #[error("{field}: {value} is not a finite number")]
    NotFinite {
        /// `from`, `to` or `points`.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// `from[0] == from[1]`.
    #[error("from: the two input values must differ")]
    EmptyInput,
    /// Exponential with a zero end point or end points of different sign.
    #[error("to: an exponential curve needs two non-zero outputs of the same sign")]
    ExponentialSign,
    /// Breakpoints fewer than two, or inputs not increasing.
    #[error("points: {0}")]
    Points(&'static str),
    /// A number beyond [`MAX_CURVE_MAGNITUDE`], or a non-zero one below
    /// [`MIN_CURVE_MAGNITUDE`] (subnormal or nearly so), where the arithmetic of
    /// the shapes would overflow or lose every digit.
    #[error("{field}: {value} is outside the curve range (0, or ±{MIN_CURVE_MAGNITUDE:e} ..= ±{MAX_CURVE_MAGNITUDE:e})")]
    Magnitude {
        /// `from`, `to` or `points`.
        field: &'static str,
        /// The value.
        value: f64,
    },
}

/// Largest magnitude of any number in a curve. With every number within it (and
/// non-zero ones above [`MIN_CURVE_MAGNITUDE`]) every shape evaluates to a finite
/// number between its end points, whatever the input.
pub const MAX_CURVE_MAGNITUDE: f64 = 1e12;

/// Smallest magnitude of a non-zero number in a curve.
pub const MIN_CURVE_MAGNITUDE: f64 = 1e-12;

fn magnitude_ok(v: f64) -> bool {
    v == 0.0 || (MIN_CURVE_MAGNITUDE..=MAX_CURVE_MAGNITUDE).contains(&v.abs())
}

impl Curve {
    /// A linear curve from `from` to `to`.
    pub fn linear(from: [f64; 2], to: [f64; 2]) -> Self {
        Self {
            shape: Shape::Linear,
            from,
            to,
            points: Vec::new(),
        }
    }

    /// Check every field.
    ///
    /// # Errors
    /// The first problem found, naming its field.
    pub fn validate(&self) -> Result<(), CurveError> {
        for (field, vals) in [("from", &self.from), ("to", &self.to)] {
            if let Some(&v) = vals.iter().find(|v| !v.is_finite()) {
                return Err(CurveError::NotFinite { field, value: v });
            }
        }
        match self.shape {
            Shape::Breakpoints => {
                if self.points.len() < 2 {
                    return Err(CurveError::Points(
                        "needs at least two [input, output] pairs",
                    ));
                }
                if let Some(&v) = self.points.iter().flatten().find(|v| !v.is_finite()) {
                    return Err(CurveError::NotFinite {
                        field: "points",
                        value: v,
                    });
                }
                if let Some(&v) = self.points.iter().flatten().find(|v| !magnitude_ok(**v)) {
                    return Err(CurveError::Magnitude {
                        field: "points",
                        value: v,
                    });
                }
                if self.points.windows(2).any(|w| w[1][0] <= w[0][0]) {
                    return Err(CurveError::Points("inputs must be strictly increasing"));
                }
            }
            _ => {
                for (field, vals) in [("from", &self.from), ("to", &self.to)] {
                    if let Some(&v) = vals.iter().find(|v| !magnitude_ok(**v)) {
                        return Err(CurveError::Magnitude { field, value: v });
                    }
                }
                if self.from[0] == self.from[1] {
                    return Err(CurveError::EmptyInput);
                }
                if self.shape == Shape::Exponential
                    && (self.to[0] == 0.0
                        || self.to[1] == 0.0
                        || (self.to[0] < 0.0) != (self.to[1] < 0.0))
                {
                    return Err(CurveError::ExponentialSign);
                }
            }
        }
        Ok(())
    }

    /// Evaluate at `x`. Real-time safe; assumes [`validate`](Self::validate) passed.
    pub fn eval(&self, x: f64) -> f64 {
        if self.shape == Shape::Breakpoints {
            return breakpoints(&self.points, x);
        }
        let t = ((x - self.from[0]) / (self.from[1] - self.from[0])).clamp(0.0, 1.0);
        let [a, b] = self.to;
        match self.shape {
            Shape::Linear => a + (b - a) * t,
            Shape::EqualPower => a + (b - a) * (t * std::f64::consts::FRAC_PI_2).sin(),
            Shape::SCurve => a + (b - a) * t * t * (3.0 - 2.0 * t),
            Shape::Exponential => a * (b / a).powf(t),
            Shape::Breakpoints => unreachable!("handled above"),
        }
    }
}

fn breakpoints(points: &[[f64; 2]], x: f64) -> f64 {
    let (first, last) = (points[0], points[points.len() - 1]);
    if x <= first[0] {
        return first[1];
    }
    if x >= last[0] {
        return last[1];
    }
    // Curves have a handful of points: a linear scan beats a binary search here.
    let i = points
        .iter()
        .position(|p| p[0] > x)
        .unwrap_or(points.len() - 1);
    let ([x0, y0], [x1, y1]) = (points[i - 1], points[i]);
    y0 + (y1 - y0) * (x - x0) / (x1 - x0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(shape: Shape, to: [f64; 2]) -> Curve {
        Curve {
            shape,
            from: [0.0, 10.0],
            to,
            points: vec![],
        }
    }

    #[test]
    fn shapes_hit_their_end_points_and_midpoints() {
        let lin = curve(Shape::Linear, [2.0, 4.0]);
        assert_eq!(
            (lin.eval(0.0), lin.eval(5.0), lin.eval(10.0)),
            (2.0, 3.0, 4.0)
        );
        let exp = curve(Shape::Exponential, [100.0, 10_000.0]);
        assert!((exp.eval(5.0) - 1000.0).abs() < 1e-9);
        let ep = curve(Shape::EqualPower, [0.0, 1.0]);
        assert!((ep.eval(5.0) - 0.5f64.sqrt()).abs() < 1e-12);
        let s = curve(Shape::SCurve, [0.0, 1.0]);
        assert_eq!(s.eval(5.0), 0.5);
    }

    #[test]
    fn out_of_range_inputs_clamp() {
        let lin = curve(Shape::Linear, [2.0, 4.0]);
        assert_eq!(lin.eval(-100.0), 2.0);
        assert_eq!(lin.eval(1e9), 4.0);
        let bp = Curve {
            shape: Shape::Breakpoints,
            points: vec![[0.0, 1.0], [1.0, 3.0], [3.0, -1.0]],
            ..Curve::linear([0.0, 1.0], [0.0, 1.0])
        };
        assert_eq!(
            (bp.eval(-1.0), bp.eval(0.5), bp.eval(2.0), bp.eval(9.0)),
            (1.0, 2.0, 1.0, -1.0)
        );
    }

    #[test]
    fn invalid_curves_are_rejected_with_their_field() {
        let mut c = curve(Shape::Linear, [0.0, f64::NAN]);
        assert!(matches!(
            c.validate(),
            Err(CurveError::NotFinite { field: "to", .. })
        ));
        c.to = [0.0, 1.0];
        c.from = [3.0, 3.0];
        assert_eq!(c.validate(), Err(CurveError::EmptyInput));
        let e = curve(Shape::Exponential, [-1.0, 1.0]);
        assert_eq!(e.validate(), Err(CurveError::ExponentialSign));
        let bp = Curve {
            shape: Shape::Breakpoints,
            points: vec![[0.0, 1.0], [0.0, 2.0]],
            ..Curve::linear([0.0, 1.0], [0.0, 1.0])
        };
        assert!(matches!(bp.validate(), Err(CurveError::Points(_))));
    }
}
