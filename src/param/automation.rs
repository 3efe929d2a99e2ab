//! Parameter automation for offline renders: a constant, a ramp over the render, or
//! breakpoints in seconds (`NAME=V`, `NAME=A..B`, `NAME=T:V,T:V,...` on the CLI).

/// How one parameter moves during an offline render.
#[derive(Debug, Clone, PartialEq)]
pub enum Automation {
    /// Held at one value.
    Constant(f64),
    /// Linear from the first value at 0 s to the second at the end of the render.
    Ramp(f64, f64),
    /// Piecewise linear through `(seconds, value)` pairs, times increasing; held
    /// before the first and after the last.
    Breakpoints(Vec<(f64, f64)>),
    /// Held values: each `(seconds, value)` holds from its time until the next
    /// (the first also before it) — how switch parameters move.
    Steps(Vec<(f64, f64)>),
}

/// Why an automation string was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum AutomationError {
    /// Not of the form `NAME=...`.
    #[error("{0:?}: expected NAME=V, NAME=A..B or NAME=T:V,T:V,...")]
    Syntax(String),
    /// A number that does not parse or is not finite.
    #[error("{text:?}: {what} {value:?} is not a finite number")]
    Number {
        /// The whole argument.
        text: String,
        /// `value` or `time`.
        what: &'static str,
        /// The offending piece.
        value: String,
    },
    /// Breakpoint times not strictly increasing, or negative.
    #[error("{0:?}: breakpoint times must be ≥ 0 and strictly increasing")]
    Times(String),
}

fn number(text: &str, what: &'static str, piece: &str) -> Result<f64, AutomationError> {
    match piece.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(AutomationError::Number {
            text: text.to_owned(),
            what,
            value: piece.to_owned(),
        }),
    }
}

impl Automation {
    /// Parse `NAME=SPEC` into the name and its automation.
    ///
    /// # Errors
    /// [`AutomationError`] naming the argument and the bad piece.
    pub fn parse(text: &str) -> Result<(String, Automation), AutomationError> {
        let (name, spec) = text
            .split_once('=')
            .filter(|(n, s)| !n.trim().is_empty() && !s.trim().is_empty())
            .ok_or_else(|| AutomationError::Syntax(text.to_owned()))?;
        let automation = if spec.contains(':') {
            let mut points = Vec::new();
            for pair in spec.split(',') {
                let (t, v) = pair
                    .split_once(':')
                    .ok_or_else(|| AutomationError::Syntax(text.to_owned()))?;
                points.push((number(text, "time", t)?, number(text, "value", v)?));
            }
            if points[0].0 < 0.0 || points.windows(2).any(|w| w[1].0 <= w[0].0) {
                return Err(AutomationError::Times(text.to_owned()));
            }
            Automation::Breakpoints(points)
        } else if let Some((a, b)) = spec.split_once("..") {
            Automation::Ramp(number(text, "value", a)?, number(text, "value", b)?)
        } else {
            Automation::Constant(number(text, "value", spec)?)
        };
        Ok((name.trim().to_owned(), automation))
    }

    /// The value at `t` seconds into a render lasting `duration` seconds.
    pub fn value_at(&self, t: f64, duration: f64) -> f64 {
        match self {
            Automation::Constant(v) => *v,
            Automation::Ramp(a, b) => {
                let u = if duration > 0.0 {
                    (t / duration).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                a + (b - a) * u
            }
            Automation::Steps(points) => points
                .iter()
                .rev()
                .find(|p| p.0 <= t)
                .map_or(points[0].1, |p| p.1),
            Automation::Breakpoints(points) => {
                let (t0, v0) = points[0];
                if t <= t0 {
                    return v0;
                }
                match points.iter().position(|p| p.0 > t) {
                    None => points[points.len() - 1].1,
                    Some(i) => {
                        let ((ta, va), (tb, vb)) = (points[i - 1], points[i]);
                        va + (vb - va) * (t - ta) / (tb - ta)
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_three_forms() {
        assert_eq!(
            Automation::parse("rpm=3000").unwrap(),
            ("rpm".into(), Automation::Constant(3000.0))
        );
        assert_eq!(
            Automation::parse("rpm=800..7000").unwrap().1,
            Automation::Ramp(800.0, 7000.0)
        );
        assert_eq!(
            Automation::parse("x=-1..-2").unwrap().1,
            Automation::Ramp(-1.0, -2.0)
        );
        assert_eq!(
            Automation::parse("load=0:1,2.5:0").unwrap().1,
            Automation::Breakpoints(vec![(0.0, 1.0), (2.5, 0.0)])
        );
    }

    #[test]
    fn rejects_nan_and_bad_syntax() {
        assert!(matches!(
            Automation::parse("rpm=nan"),
            Err(AutomationError::Number { .. })
        ));
        assert!(matches!(
            Automation::parse("rpm=inf..1"),
            Err(AutomationError::Number { .. })
        ));
        assert!(matches!(
            Automation::parse("rpm"),
            Err(AutomationError::Syntax(_))
        ));
        assert!(matches!(
            Automation::parse("=3"),
            Err(AutomationError::Syntax(_))
        ));
        assert!(matches!(
            Automation::parse("a=1:0,1:2"),
            Err(AutomationError::Times(_))
        ));
        assert!(matches!(
            Automation::parse("a=1:0,x"),
            Err(AutomationError::Syntax(_))
        ));
    }

    #[test]
    fn evaluates_ramps_and_breakpoints() {
        let r = Automation::Ramp(0.0, 10.0);
        assert_eq!(r.value_at(2.0, 8.0), 2.5);
        let b = Automation::Breakpoints(vec![(1.0, 0.0), (3.0, 4.0)]);
        assert_eq!(
            (
                b.value_at(0.0, 9.0),
                b.value_at(2.0, 9.0),
                b.value_at(5.0, 9.0)
            ),
            (0.0, 2.0, 4.0)
        );
    }
}
