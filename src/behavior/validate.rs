//! Checks shared by the behaviour file and every algorithm's settings.

use std::collections::BTreeMap;

use crate::diagnostic::{FieldPath, Report};
use crate::param::ParamSpec;

/// Check one parameter's declaration.
pub(crate) fn validate_param(name: &str, p: &ParamSpec, at: &FieldPath, r: &mut Report<'_>) {
    let fields = [
        ("min", p.min),
        ("max", p.max),
        ("default", p.default),
        ("smoothing_ms", p.smoothing_ms),
    ];
    let mut finite = true;
    for (field, v) in fields {
        if !v.is_finite() {
            r.error(&at.k(field), format!("{v} is not a finite number"));
            finite = false;
        }
    }
    if !finite {
        return;
    }
    if p.max <= p.min {
        r.error(
            &at.k("max"),
            format!(
                "parameter {name}: max ({}) must be greater than min ({})",
                p.max, p.min
            ),
        );
    } else if !(p.min..=p.max).contains(&p.default) {
        r.error(
            &at.k("default"),
            format!(
                "parameter {name}: default {} is outside {}..{}",
                p.default, p.min, p.max
            ),
        );
    }
    if p.smoothing_ms < 0.0 {
        r.error(&at.k("smoothing_ms"), "must be ≥ 0");
    }
    if p.is_switch() {
        let n = p.values.len() as f64;
        if p.min != 0.0 || p.max != n - 1.0 {
            r.error(
                &at.k("values"),
                format!(
                    "switch {name}: {} values need min = 0 and max = {}",
                    p.values.len(),
                    n - 1.0
                ),
            );
        }
        if p.values.len() < 2 {
            r.error(&at.k("values"), "a switch needs at least two values");
        }
        for (i, v) in p.values.iter().enumerate() {
            if v.trim().is_empty() || v.parse::<f64>().is_ok() {
                r.error(
                    &at.k("values").i(i),
                    "a value name must be a non-empty word, not a number",
                );
            } else if p.values[..i].contains(v) {
                r.error(&at.k("values").i(i), format!("value {v:?} is named twice"));
            }
        }
    }
}

/// Validate that `name` is a declared parameter; returns whether it is.
pub(crate) fn check_param(
    params: &BTreeMap<String, ParamSpec>,
    name: &str,
    at: &FieldPath,
    r: &mut Report<'_>,
) -> bool {
    if params.contains_key(name) {
        return true;
    }
    let known: Vec<&str> = params.keys().map(String::as_str).collect();
    let help = crate::diagnostic::did_you_mean(name, known.iter().copied());
    r.error_help(
        at,
        format!(
            "no parameter named {name:?} (declared: {})",
            if known.is_empty() {
                "none".to_owned()
            } else {
                known.join(", ")
            }
        ),
        help,
    );
    false
}

/// Report `count` items (`noun`, e.g. "layers") over `max` in `holder` (e.g. "a
/// crossfader"); returns whether it was over, so the caller can stop before checking
/// each of a huge list.
pub(crate) fn too_many(
    r: &mut Report<'_>,
    at: &FieldPath,
    count: usize,
    max: usize,
    noun: &str,
    holder: &str,
) -> bool {
    if count <= max {
        return false;
    }
    r.error(at, format!("{count} {noun}: {holder} holds at most {max}"));
    true
}
